//! Numeric IK success rates when the solution lies near a joint limit: a 7-DoF
//! (Panda-like, its real limits) and a 5-DoF arm, targets from random configurations
//! with one or two joints within 0.05 rad of a limit, warm seeds (0.3 rad away,
//! projected into the limits, `restarts = 0`: one start's budget of 100 iterations,
//! which a stalled start spends on restarts near its best point) and cold seeds
//! (anywhere inside the limits, 30 restarts). Every target is reachable by
//! construction (FK of a configuration inside the limits); the tests assert the rate,
//! the iteration budget, and that every answer respects the limits.

use chasles_core::ik::{solve_numeric, NumericConfig};
use chasles_core::{chain_from_dh, Chain, DhConvention, DhRow, JointLimits, Joints, Pose, Vec3};

use chasles_testkit::rng::Rng;

const H: f64 = core::f64::consts::FRAC_PI_2;

// `..unlimited()`: the struct is about to gain acceleration/jerk fields.
#[allow(clippy::needless_update)]
fn lim(lower: f64, upper: f64) -> JointLimits<f64> {
    JointLimits {
        lower,
        upper,
        velocity: 2.0,
        ..JointLimits::unlimited()
    }
}

/// Franka Panda: modified DH and the manufacturer's position limits.
fn panda() -> Chain<f64, 7> {
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let al = [0.0, -H, H, H, -H, H, H];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let l = [
        lim(-2.8973, 2.8973),
        lim(-1.7628, 1.7628),
        lim(-2.8973, 2.8973),
        lim(-3.0718, -0.0698),
        lim(-2.8973, 2.8973),
        lim(-0.0175, 3.7525),
        lim(-2.8973, 2.8973),
    ];
    let rows: [DhRow<f64>; 7] = core::array::from_fn(|i| DhRow::revolute(a[i], al[i], d[i], 0.0));
    let tool = Pose::from_translation(Vec3::new(0.0, 0.0, 0.107));
    chain_from_dh(&rows, DhConvention::Modified, &tool, l).unwrap()
}

/// A 5-DoF arm (KUKA youBot-like: base yaw, three parallel pitch joints, wrist roll),
/// with asymmetric limits.
fn arm5() -> Chain<f64, 5> {
    let a = [0.033, 0.155, 0.135, 0.0, 0.0];
    let al = [H, 0.0, 0.0, H, 0.0];
    let d = [0.147, 0.0, 0.0, 0.0, 0.218];
    let l = [
        lim(-2.9496, 2.9496),
        lim(-1.1345, H),
        lim(-2.6354, 2.5481),
        lim(-1.7890, 1.7890),
        lim(-2.9234, 2.9234),
    ];
    let rows: [DhRow<f64>; 5] = core::array::from_fn(|i| DhRow::revolute(a[i], al[i], d[i], 0.0));
    chain_from_dh(&rows, DhConvention::Standard, &Pose::identity(), l).unwrap()
}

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
        assert!(r.iterations <= 100, "warm budget: {}", r.iterations);
        if r.converged {
            assert!(c.fk(&r.q).max_abs_diff(&g) < 1e-5);
            warm += 1;
        }
        let s = Joints::<f64, N>::from_fn(|i, _| rng.range(l[i].lower, l[i].upper));
        let r = solve_numeric(c, &g, &[s], &cold_cfg).unwrap();
        assert!(r.q.iter().zip(l).all(|(x, l)| l.contains(*x)));
        assert!(r.iterations <= 31 * 100, "cold budget: {}", r.iterations);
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
    // Measured: warm 1000/1000, cold 1000/1000 (before the box-constrained
    // Levenberg–Marquardt solver: 995 and 1000).
    let r = rates(&panda(), 1000, 0x9E37_79B9_7F4A_7C15);
    assert_eq!((r.warm, r.cold), (r.n, r.n), "warm, cold of {}", r.n);
}

#[test]
fn five_dof_near_limits() {
    // Measured: warm 1000/1000, cold 1000/1000 (before: 998 and 985).
    let r = rates(&arm5(), 1000, 0x2545_F491_4F6C_DD1D);
    assert_eq!((r.warm, r.cold), (r.n, r.n), "warm, cold of {}", r.n);
}

#[test]
fn other_targets_near_limits() {
    // Another 2000 targets per arm (other generator seeds), the same goal.
    let r = rates(&panda(), 2000, 0x1234_5678_9ABC_DEF1);
    assert_eq!((r.warm, r.cold), (r.n, r.n), "7-DoF warm, cold of {}", r.n);
    let r = rates(&arm5(), 2000, 0x0FED_CBA9_8765_4321);
    assert_eq!((r.warm, r.cold), (r.n, r.n), "5-DoF warm, cold of {}", r.n);
}

#[test]
fn unreachable_target_near_limits_reports_its_residual() {
    // 3 m away: out of reach of both arms. The answer is the best configuration found,
    // inside the limits, with `converged: false`, its residual, and the whole budget.
    let mut cfg = NumericConfig::default();
    cfg.restarts = 30;
    let g = Pose::from_translation(Vec3::new(3.0, 0.0, 0.5));
    let c = panda();
    let r = solve_numeric(&c, &g, &[Joints::zeros()], &cfg).unwrap();
    assert!(!r.converged);
    assert!(r.iterations <= 31 * 100, "{}", r.iterations);
    assert!(r.position_error > 2.0 && r.position_error.is_finite());
    assert!(r.q.iter().zip(c.limits()).all(|(x, l)| l.contains(*x)));
    let c = arm5();
    let r = solve_numeric(&c, &g, &[Joints::zeros()], &cfg).unwrap();
    assert!(!r.converged);
    assert!(r.iterations <= 31 * 100, "{}", r.iterations);
    assert!(r.position_error > 2.0 && r.position_error.is_finite());
    assert!(r.q.iter().zip(c.limits()).all(|(x, l)| l.contains(*x)));
}

#[test]
fn a_stalled_start_leaves_its_budget_to_restarts_unless_told_not_to() {
    // Out of reach: every start stalls at the closest point well before 100 iterations.
    let c = panda();
    let g = Pose::from_translation(Vec3::new(3.0, 0.0, 0.5));
    let mut cfg = NumericConfig::default();
    let pooled = solve_numeric(&c, &g, &[Joints::zeros()], &cfg).unwrap();
    assert_eq!(pooled.iterations, 100, "restarts spend the whole budget");
    cfg.restart_stalled = false;
    let local = solve_numeric(&c, &g, &[Joints::zeros()], &cfg).unwrap();
    assert!(
        local.iterations < 100,
        "one start only: {}",
        local.iterations
    );
    assert!(!pooled.converged && !local.converged);
    assert!(pooled.position_error <= local.position_error + 1e-12);
}
