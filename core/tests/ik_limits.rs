//! Numeric IK success rates when the solution lies near a joint limit: a 7-DoF
//! (Panda-like, its real limits) and a 5-DoF arm, targets from random configurations
//! with one or two joints within 0.05 rad of a limit, warm seeds (0.3 rad away,
//! projected into the limits) and cold seeds (anywhere inside the limits, with
//! restarts). Every target is reachable by construction (FK of a configuration inside
//! the limits); the tests assert the rate and that every answer respects the limits.

use chasles_core::ik::{solve_numeric, NumericConfig};
use chasles_core::{robots, Chain, Joints};

mod common;
use common::Rng;

/// A configuration inside the limits with `near` joints (distinct, random) within
/// 0.05 rad of one of their limits.
fn near_limit<const N: usize>(c: &Chain<f64, N>, rng: &mut Rng, near: usize) -> Joints<f64, N> {
    let l = c.limits();
    let mut q = Joints::<f64, N>::from_fn(|i, _| rng.range(l[i].lower, l[i].upper));
    let mut picked = [false; N];
    for _ in 0..near {
        let mut i = (rng.unit() * N as f64) as usize % N;
        while picked[i] {
            i = (i + 1) % N;
        }
        picked[i] = true;
        let d = rng.range(0.0, 0.05);
        q[i] = if rng.unit() < 0.5 {
            l[i].lower + d
        } else {
            l[i].upper - d
        };
    }
    q
}

struct Rates {
    warm: usize,
    cold: usize,
    n: usize,
}

fn rates<const N: usize>(c: &Chain<f64, N>, n: usize, seed: u64) -> Rates {
    let mut rng = Rng(seed);
    let mut cfg = NumericConfig::default();
    cfg.position_tolerance = 1e-6;
    cfg.orientation_tolerance = 1e-6;
    let mut cold_cfg = cfg;
    cold_cfg.restarts = 30;
    let (mut warm, mut cold) = (0, 0);
    let l = c.limits();
    for k in 0..n {
        let q = near_limit(c, &mut rng, 1 + k % 2);
        let g = c.fk(&q);
        let mut s = q + Joints::<f64, N>::from_fn(|_, _| rng.range(-0.3, 0.3));
        for i in 0..N {
            s[i] = s[i].clamp(l[i].lower, l[i].upper);
        }
        let r = solve_numeric(c, &g, &[s], &cfg).unwrap();
        assert!(r.q.iter().zip(l).all(|(x, l)| l.contains(*x)));
        if r.converged {
            assert!(c.fk(&r.q).max_abs_diff(&g) < 1e-5);
            warm += 1;
        }
        let s = Joints::<f64, N>::from_fn(|i, _| rng.range(l[i].lower, l[i].upper));
        let r = solve_numeric(c, &g, &[s], &cold_cfg).unwrap();
        assert!(r.q.iter().zip(l).all(|(x, l)| l.contains(*x)));
        if r.converged {
            assert!(c.fk(&r.q).max_abs_diff(&g) < 1e-5);
            cold += 1;
        }
    }
    eprintln!("warm {warm}/{n}, cold {cold}/{n}");
    Rates { warm, cold, n }
}

#[test]
fn seven_dof_near_limits() {
    // Measured: warm 995/1000, cold 1000/1000 (the goal is 100 % of both).
    let r = rates(
        &robots::panda().expect("Panda"),
        1000,
        0x9E37_79B9_7F4A_7C15,
    );
    assert!(r.warm * 1000 >= 995 * r.n, "warm {}/{}", r.warm, r.n);
    assert!(r.cold * 1000 >= 999 * r.n, "cold {}/{}", r.cold, r.n);
}

#[test]
fn five_dof_near_limits() {
    // Measured: warm 998/1000, cold 985/1000 (the goal is 100 % of both).
    let r = rates(
        &robots::arm5().expect("5-DoF arm"),
        1000,
        0x2545_F491_4F6C_DD1D,
    );
    assert!(r.warm * 1000 >= 995 * r.n, "warm {}/{}", r.warm, r.n);
    assert!(r.cold * 1000 >= 980 * r.n, "cold {}/{}", r.cold, r.n);
}
