//! Instruction-count probe for the closed-form IK under valgrind/callgrind:
//! `ik_count <what> <iterations>` with `what` one of `ik64`, `ik32`, `geo` (ik-geo on
//! the same UR5 and targets), `puma64` (the spherical-wrist family, PUMA-560) or `none`
//! (set-up only, to subtract).
//!
//! Instructions per solve = (count(N) − count(0)) / N, e.g.
//! `valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.out target/release/examples/ik_count ik64 10000`.
//!
//! `ik_count time <what> [rounds]`: wall-clock ns per solve, minimum and median over
//! rounds of 20,000 solves (the minimum is the least disturbed by other load).
use std::hint::black_box;

use chasles_bench::{configs, ur5};
use chasles_core::ik::AnalyticIk;
use chasles_core::{chain_from_dh, DhConvention, DhRow, Joints, Limits, Pose};
use ik_geo::nalgebra as ng;
use ik_geo::robot::IKSolver;

/// The UR5 for ik-geo, as in `benches/ik.rs`.
fn ikgeo_ur5(c: &chasles_core::Chain<f64, 6>) -> ik_geo::robot::Robot {
    let s = c.space_screws();
    let mut pts: Vec<_> = s.iter().map(|x| x.angular().cross(&x.linear())).collect();
    let (w5, w6) = (s[4].angular(), s[5].angular());
    let c56 = w5.dot(&w6);
    let d = pts[5] - pts[4];
    let t5 = (d.dot(&w5) - c56 * d.dot(&w6)) / (1.0 - c56 * c56);
    pts[4] += w5 * t5;
    pts[5] = pts[4];
    let mut h = ng::Matrix3x6::<f64>::zeros();
    let mut p = ng::Matrix3x6::<f64>::zeros().insert_column(6, 0.0);
    for i in 0..6 {
        let w = s[i].angular();
        h.set_column(i, &ng::Vector3::new(w.x, w.y, w.z));
        let d = if i == 0 { pts[0] } else { pts[i] - pts[i - 1] };
        p.set_column(i, &ng::Vector3::new(d.x, d.y, d.z));
    }
    let t = c.home().translation - pts[5];
    p.set_column(6, &ng::Vector3::new(t.x, t.y, t.z));
    ik_geo::robot::three_parallel_two_intersecting(h, p)
}

/// The PUMA-560 (standard DH).
fn puma() -> chasles_core::Chain<f64, 6> {
    let h = core::f64::consts::FRAC_PI_2;
    let (a, alpha, d) = (
        [0.0, 0.4318, 0.0203, 0.0, 0.0, 0.0],
        [h, 0.0, -h, h, -h, 0.0],
        [0.0, 0.0, 0.15005, 0.4318, 0.0, 0.0],
    );
    let rows: [DhRow<f64>; 6] =
        core::array::from_fn(|i| DhRow::revolute(a[i], alpha[i], d[i], 0.0));
    chain_from_dh(
        &rows,
        DhConvention::Standard,
        &Pose::identity(),
        [Limits::unlimited(); 6],
    )
    .expect("PUMA table is valid")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("time") {
        let what = args.get(2).map_or("ik64", String::as_str);
        let rounds: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(50);
        let mut t: Vec<f64> = (0..rounds)
            .map(|_| {
                let t0 = std::time::Instant::now();
                black_box(run(what, 20_000));
                t0.elapsed().as_secs_f64() * 1e9 / 20_000.0
            })
            .collect();
        t.sort_by(f64::total_cmp);
        println!("{what}: min {:.1} ns, median {:.1} ns", t[0], t[rounds / 2]);
        return;
    }
    let what = args.get(1).map_or("ik64", String::as_str);
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let acc = run(what, n);
    println!("{what} {n}: {acc} solutions");
}

fn run(what: &str, n: usize) -> usize {
    let c = ur5::<f64>();
    let c32 = ur5::<f32>();
    let ik = AnalyticIk::new(&c).expect("UR5 is UR-like");
    let ik32 = AnalyticIk::new(&c32).expect("UR5 is UR-like");
    let geo = ikgeo_ur5(&c);
    let targets: Vec<Pose<f64>> = configs(64)
        .iter()
        .map(|q| c.fk(&Joints::from_column_slice(q)))
        .collect();
    let targets32: Vec<Pose<f32>> = targets.iter().map(|g| g.cast()).collect();
    let geo_t: Vec<_> = targets
        .iter()
        .map(|g| {
            let r = g.rotation * c.home().rotation.transpose();
            (
                ng::Matrix3::from_fn(|i, j| r[(i, j)]),
                ng::Vector3::new(g.translation.x, g.translation.y, g.translation.z),
            )
        })
        .collect();
    let cp = puma();
    let ikp = AnalyticIk::new(&cp).expect("PUMA is spherical-wrist");
    let targetsp: Vec<Pose<f64>> = configs(64)
        .iter()
        .map(|q| cp.fk(&Joints::from_column_slice(q)))
        .collect();
    let mut acc = 0usize;
    for i in 0..n {
        let k = i % 64;
        acc += match what {
            "ik64" => ik.solve(black_box(&targets[k])).map_or(0, |s| s.len()),
            "ik32" => ik32.solve(black_box(&targets32[k])).map_or(0, |s| s.len()),
            "puma64" => ikp.solve(black_box(&targetsp[k])).map_or(0, |s| s.len()),
            "geo" => {
                let (r, t) = black_box(geo_t[k]);
                geo.ik(r, t).len()
            }
            _ => 0,
        };
    }
    acc
}
