//! Inverse kinematics and one control step on a UR5, chasles (f64, f32) side by side
//! with peers on the same arm and targets: `ik-geo` (closed form, all solutions) and
//! `k`'s Jacobian solver (numeric). Success rates and a solution cross-check are printed
//! before timing.

use std::hint::black_box;

use chasles_bench::ikgeo::{ikgeo_target, ikgeo_ur5};
use chasles_bench::rng::Rng;
use chasles_bench::{configs, criterion, k_ur5, panda, print_ratios, ur5};
use chasles_core::control::{resolved_rate, ResolvedRateConfig};
use chasles_core::ik::{solve_numeric, AnalyticIk, NumericConfig};
use chasles_core::{wrap_angle, Joints, Pose};
use criterion::Criterion;
use ik_geo::robot::IKSolver;
use k::nalgebra::{Isometry3, Translation3, UnitQuaternion};
use k::InverseKinematicsSolver;

fn k_target(g: &Pose<f64>) -> Isometry3<f64> {
    let m = k::nalgebra::Matrix3::from_fn(|i, j| g.rotation[(i, j)]);
    let rot = k::nalgebra::Rotation3::from_matrix_unchecked(m);
    Isometry3::from_parts(
        Translation3::new(g.translation.x, g.translation.y, g.translation.z),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

fn same(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| wrap_angle(x - y).abs() < tol)
}

fn bench(cr: &mut Criterion) {
    let c64 = ur5::<f64>();
    let c32 = ur5::<f32>();
    let ik64 = AnalyticIk::new(&c64).expect("UR5 is UR-like");
    let ik32 = AnalyticIk::new(&c32).expect("UR5 is UR-like");
    let geo = ikgeo_ur5(&c64);
    let kc = k_ur5();

    let qs = configs(1000);
    let q64: Vec<Joints<f64, 6>> = qs.iter().map(|q| Joints::from_column_slice(q)).collect();
    let targets: Vec<Pose<f64>> = q64.iter().map(|q| c64.fk(q)).collect();
    let targets32: Vec<Pose<f32>> = targets.iter().map(|g| g.cast()).collect();
    // Seeds within 0.3 rad of the generating configuration (deterministic).
    let pert = configs(2000);
    let seeds: Vec<Joints<f64, 6>> = q64
        .iter()
        .zip(pert.iter().skip(1000))
        .map(|(q, d)| q + Joints::from_column_slice(d) * (0.3 / core::f64::consts::PI))
        .collect();

    // --- Cross-check and success rates (same arm, same targets) ---
    let (mut ours_exact, mut geo_exact, mut geo_in_ours, mut ours_in_geo) = (0, 0, 0, 0);
    for g in &targets {
        let ours = ik64.solve(g).unwrap();
        let ours_v: Vec<Vec<f64>> = ours.exact().map(|q| q.iter().copied().collect()).collect();
        let (r, t) = ikgeo_target(g, c64.home());
        let gs: Vec<Vec<f64>> = geo
            .ik(r, t)
            .into_iter()
            .filter(|(_, ls)| !ls)
            .map(|(q, _)| q.iter().copied().collect())
            .collect();
        ours_exact += ours_v.len();
        geo_exact += gs.len();
        geo_in_ours += gs
            .iter()
            .filter(|q| ours_v.iter().any(|o| same(o, q, 1e-6)))
            .count();
        ours_in_geo += ours_v
            .iter()
            .filter(|q| gs.iter().any(|o| same(o, q, 1e-6)))
            .count();
    }
    println!(
        "closed form, 1000 UR5 poses: chasles {ours_exact} exact solutions, ik-geo {geo_exact}; \
         ik-geo's found by chasles {geo_in_ours}, chasles' found by ik-geo {ours_in_geo}"
    );
    let mut ncfg = NumericConfig::<f64>::default();
    ncfg.position_tolerance = 1e-6;
    ncfg.orientation_tolerance = 1e-6;
    let mut ncfg32 = NumericConfig::<f32>::default();
    ncfg32.position_tolerance = 1e-4;
    ncfg32.orientation_tolerance = 1e-4;
    let ksolver = k::JacobianIkSolver::new(1e-6, 1e-6, 0.5, 100);
    let (mut ok64, mut ok32, mut okk, mut it64) = (0, 0, 0, 0u64);
    for ((g, g32), s) in targets.iter().zip(&targets32).zip(&seeds) {
        let r = solve_numeric(&c64, g, &[*s], &ncfg).unwrap();
        ok64 += usize::from(r.converged);
        it64 += u64::from(r.iterations);
        let r32 = solve_numeric(&c32, g32, &[s.cast()], &ncfg32).unwrap();
        ok32 += usize::from(r32.converged);
        kc.set_joint_positions_unchecked(s.as_slice());
        if ksolver.solve(&kc, &k_target(g)).is_ok() {
            let e = kc.end_transform();
            let dp = (e.translation.vector - k_target(g).translation.vector).norm();
            okk += usize::from(dp < 1e-5);
        }
    }
    println!(
        "numeric, 1000 targets, seeds within 0.3 rad: chasles f64 {ok64}/1000 (1e-6 m/rad, \
         mean {:.1} iterations), chasles f32 {ok32}/1000 (1e-4), k {okk}/1000 (1e-6)",
        it64 as f64 / 1000.0
    );

    // --- Timings ---
    let n = 64;
    let mut grp = cr.benchmark_group("ik_closed_form_all_solutions");
    grp.bench_function("chasles_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(ik64.solve(black_box(&targets[i])).map(|s| s.len()))
        })
    });
    grp.bench_function("chasles_f32", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(ik32.solve(black_box(&targets32[i])).map(|s| s.len()))
        })
    });
    let geo_t: Vec<_> = targets
        .iter()
        .map(|g| ikgeo_target(g, c64.home()))
        .collect();
    grp.bench_function("ik_geo_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            let (r, t) = geo_t[i];
            black_box(geo.ik(black_box(r), black_box(t)).len())
        })
    });
    grp.finish();

    let mut grp = cr.benchmark_group("ik_numeric_seed_within_0.3rad");
    grp.bench_function("chasles_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(solve_numeric(&c64, &targets[i], &[seeds[i]], &ncfg).map(|r| r.converged))
        })
    });
    let seeds32: Vec<Joints<f32, 6>> = seeds.iter().map(|s| s.cast()).collect();
    grp.bench_function("chasles_f32", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(
                solve_numeric(&c32, &targets32[i], &[seeds32[i]], &ncfg32).map(|r| r.converged),
            )
        })
    });
    let kt: Vec<_> = targets.iter().map(k_target).collect();
    grp.bench_function("k_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            kc.set_joint_positions_unchecked(seeds[i].as_slice());
            black_box(ksolver.solve(&kc, &kt[i]).is_ok())
        })
    });
    grp.finish();

    let mut grp = cr.benchmark_group("resolved_rate_step");
    let cfg = ResolvedRateConfig::default();
    grp.bench_function("chasles_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(resolved_rate(&c64, black_box(&seeds[i]), &targets[i], &cfg).is_ok())
        })
    });
    let cfg32 = ResolvedRateConfig::<f32>::default();
    grp.bench_function("chasles_f32", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(resolved_rate(&c32, black_box(&seeds32[i]), &targets32[i], &cfg32).is_ok())
        })
    });
    grp.finish();
}

/// Numeric IK on the 7-DoF Panda (its real limits) with the solution near a limit: one
/// joint within 0.05 rad of a limit, seeds 0.3 rad away projected into the limits.
fn bench_7dof(cr: &mut Criterion) {
    let c = panda();
    let l = *c.limits();
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut next = move || rng.unit();
    let mut cases = Vec::new();
    for k in 0..1000 {
        let mut q =
            Joints::<f64, 7>::from_fn(|i, _| l[i].lower + (l[i].upper - l[i].lower) * next());
        let j = k % 7;
        let d = 0.05 * next();
        q[j] = if k % 2 == 0 {
            l[j].lower + d
        } else {
            l[j].upper - d
        };
        let mut seed = q + Joints::<f64, 7>::from_fn(|_, _| 0.6 * next() - 0.3);
        for i in 0..7 {
            seed[i] = seed[i].clamp(l[i].lower, l[i].upper);
        }
        cases.push((c.fk(&q), seed));
    }
    let mut cfg = NumericConfig::<f64>::default();
    cfg.position_tolerance = 1e-6;
    cfg.orientation_tolerance = 1e-6;
    let ok = cases
        .iter()
        .filter(|(g, s)| solve_numeric(&c, g, &[*s], &cfg).is_ok_and(|r| r.converged))
        .count();
    println!("numeric, Panda 7-DoF, 1000 targets with a joint within 0.05 rad of a limit, seeds 0.3 rad away: {ok}/1000 converged (1e-6)");
    let mut grp = cr.benchmark_group("ik_numeric_7dof_near_limit");
    grp.bench_function("chasles_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % cases.len();
            let (g, s) = &cases[i];
            black_box(solve_numeric(&c, black_box(g), &[*s], &cfg).map(|r| r.converged))
        })
    });
    grp.finish();
}

fn main() {
    let mut c = criterion();
    bench(&mut c);
    bench_7dof(&mut c);
    c.final_summary();
    print_ratios(
        "ik_closed_form_all_solutions",
        &[(
            "closed form, all solutions (goal ≥ 3×)",
            "ik_geo_f64",
            "chasles_f64",
        )],
    );
    print_ratios(
        "ik_numeric_seed_within_0.3rad",
        &[("numeric, seeds within 0.3 rad", "k_f64", "chasles_f64")],
    );
}
