//! Instruction-count probe for the closed-form IK under valgrind/callgrind:
//! `ik_count <what> <iterations>` with `what` one of `ik64`, `ikx` (`ik64` through
//! the host's AVX2 dispatch, `chasles_host::accel`), `pumax` (likewise for `puma64`), `ik32`, `geo` (ik-geo on
//! the same UR5 and targets), `puma64` (the spherical-wrist family, PUMA-560),
//! `geopuma` (ik-geo's spherical-wrist solver on the same PUMA and targets) or `none`
//! (set-up only, to subtract).
//!
//! Instructions per solve = (count(N) − count(0)) / N, e.g.
//! `valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.out target/release/examples/ik_count ik64 10000`.
//!
//! `ik_count time <what> [rounds]`: wall-clock ns per solve, minimum and median over
//! rounds of 20,000 solves (the minimum is the least disturbed by other load).
use std::hint::black_box;

use chasles_bench::ikgeo::{ikgeo_puma, ikgeo_target, ikgeo_ur5};
use chasles_bench::{configs, puma, ur5};
use chasles_core::ik::AnalyticIk;
use chasles_core::{Joints, Pose};
use ik_geo::robot::IKSolver;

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
    let geo_t: Vec<_> = targets.iter().map(|g| ikgeo_target(g, c.home())).collect();
    let cp = puma::<f64>();
    let ikp = AnalyticIk::new(&cp).expect("PUMA is spherical-wrist");
    let targetsp: Vec<Pose<f64>> = configs(64)
        .iter()
        .map(|q| cp.fk(&Joints::from_column_slice(q)))
        .collect();
    let geop = ikgeo_puma(&cp);
    let geop_t: Vec<_> = targetsp
        .iter()
        .map(|g| ikgeo_target(g, cp.home()))
        .collect();
    let mut acc = 0usize;
    for i in 0..n {
        let k = i % 64;
        acc += match what {
            "ik64" => ik.solve(black_box(&targets[k])).map_or(0, |s| s.len()),
            "ikx" => chasles_host::accel::solve_analytic(&ik, black_box(&targets[k]))
                .map_or(0, |s| s.len()),
            "pumax" => chasles_host::accel::solve_analytic(&ikp, black_box(&targetsp[k]))
                .map_or(0, |s| s.len()),
            "ik32" => ik32.solve(black_box(&targets32[k])).map_or(0, |s| s.len()),
            "puma64" => ikp.solve(black_box(&targetsp[k])).map_or(0, |s| s.len()),
            "geopuma" => {
                let (r, t) = black_box(geop_t[k]);
                geop.ik(r, t).len()
            }
            "geo" => {
                let (r, t) = black_box(geo_t[k]);
                geo.ik(r, t).len()
            }
            _ => 0,
        };
    }
    acc
}
