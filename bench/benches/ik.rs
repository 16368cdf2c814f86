//! Inverse kinematics and one control step on a UR5, chasles (f64, f32) side by side
//! with peers on the same arm and targets: `ik-geo` (closed form, all solutions) and
//! `k`'s Jacobian solver (numeric). Success rates and a solution cross-check are printed
//! before timing.

use std::hint::black_box;

use chasles_bench::ikgeo::{ikgeo_puma, ikgeo_target, ikgeo_ur5};
use chasles_bench::{arm5, configs, criterion, k_ur5, panda, print_ratios, puma, ur5};
use chasles_core::control::{pose_law, PoseLaw, PoseLawConfig};
use chasles_core::ik::{solve_numeric, AnalyticIk, NumericConfig};
use chasles_core::{wrap_angle, Chain, Joints, Pose};
use chasles_host::accel::solve_analytic;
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
    // The same cross-check on the spherical-wrist family (PUMA-560).
    let cp = puma::<f64>();
    let ikp = AnalyticIk::new(&cp).expect("PUMA is spherical-wrist");
    let geop = ikgeo_puma(&cp);
    let targetsp: Vec<Pose<f64>> = q64.iter().map(|q| cp.fk(q)).collect();
    let (mut ours_exact, mut geo_exact, mut geo_in_ours, mut ours_in_geo) = (0, 0, 0, 0);
    for g in &targetsp {
        let ours_v: Vec<Vec<f64>> = ikp
            .solve(g)
            .unwrap()
            .exact()
            .map(|q| q.iter().copied().collect())
            .collect();
        let (r, t) = ikgeo_target(g, cp.home());
        let gs: Vec<Vec<f64>> = geop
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
        "closed form, 1000 PUMA-560 poses: chasles {ours_exact} exact solutions, ik-geo \
         {geo_exact}; ik-geo's found by chasles {geo_in_ours}, chasles' found by ik-geo \
         {ours_in_geo}"
    );
    assert!(
        geo_in_ours == geo_exact && ours_in_geo == ours_exact && ours_exact > 0,
        "PUMA-560: the closed-form solution sets differ"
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
    // The host's solver: the same code compiled for AVX2 + FMA, chosen at run time
    // (the portable copy where the CPU lacks them).
    println!(
        "closed form, dispatched: AVX2 + FMA copy in use: {}",
        chasles_host::accel::has_avx2_fma()
    );
    grp.bench_function("chasles_f64_dispatch", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(solve_analytic(&ik64, black_box(&targets[i])).map(|s| s.len()))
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
    grp.bench_function("chasles_puma_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(ikp.solve(black_box(&targetsp[i])).map(|s| s.len()))
        })
    });
    let geop_t: Vec<_> = targetsp
        .iter()
        .map(|g| ikgeo_target(g, cp.home()))
        .collect();
    grp.bench_function("chasles_puma_f64_dispatch", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(solve_analytic(&ikp, black_box(&targetsp[i])).map(|s| s.len()))
        })
    });
    grp.bench_function("ik_geo_puma_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            let (r, t) = geop_t[i];
            black_box(geop.ik(black_box(r), black_box(t)).len())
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
    let cfg = PoseLawConfig::default();
    grp.bench_function("chasles_f64", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(
                pose_law(
                    &c64,
                    black_box(&seeds[i]),
                    &targets[i],
                    PoseLaw::ResolvedRate,
                    &cfg,
                )
                .is_ok(),
            )
        })
    });
    let cfg32 = PoseLawConfig::<f32>::default();
    grp.bench_function("chasles_f32", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % n;
            black_box(
                pose_law(
                    &c32,
                    black_box(&seeds32[i]),
                    &targets32[i],
                    PoseLaw::ResolvedRate,
                    &cfg32,
                )
                .is_ok(),
            )
        })
    });
    grp.finish();
}

/// A near-limit target, its warm seed and its cold seed.
type NearLimitCase<const N: usize> = (Pose<f64>, Joints<f64, N>, Joints<f64, N>);

/// Numeric IK near the joint limits, as in `core/tests/ik_limits.rs`: targets from
/// random configurations inside the limits with one joint (7-DoF: the joint cycles)
/// within 0.05 rad of a limit; warm seeds 0.3 rad away projected into the limits, no
/// restarts; cold seeds anywhere inside the limits, 30 restarts. Every target is
/// reachable; the success counts are asserted before timing.
fn near_limit_cases<const N: usize>(c: &Chain<f64, N>, seed: u64) -> Vec<NearLimitCase<N>> {
    let l = *c.limits();
    let mut s = seed;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut cases = Vec::new();
    for k in 0..1000 {
        let mut q =
            Joints::<f64, N>::from_fn(|i, _| l[i].lower + (l[i].upper - l[i].lower) * next());
        let j = k % N;
        let d = 0.05 * next();
        q[j] = if k % 2 == 0 {
            l[j].lower + d
        } else {
            l[j].upper - d
        };
        let mut warm = q + Joints::<f64, N>::from_fn(|_, _| 0.6 * next() - 0.3);
        for i in 0..N {
            warm[i] = warm[i].clamp(l[i].lower, l[i].upper);
        }
        let cold =
            Joints::<f64, N>::from_fn(|i, _| l[i].lower + (l[i].upper - l[i].lower) * next());
        cases.push((c.fk(&q), warm, cold));
    }
    cases
}

fn bench_near_limits<const N: usize>(cr: &mut Criterion, c: &Chain<f64, N>, name: &str, seed: u64) {
    let cases = near_limit_cases(c, seed);
    let mut warm = NumericConfig::<f64>::default();
    warm.position_tolerance = 1e-6;
    warm.orientation_tolerance = 1e-6;
    let mut cold = warm;
    cold.restarts = 30;
    let count = |cfg: &NumericConfig<f64>, pick: fn(&NearLimitCase<N>) -> Joints<f64, N>| {
        let mut iters: Vec<u32> = Vec::new();
        let mut ok = 0;
        for case in &cases {
            let r = solve_numeric(c, &case.0, &[pick(case)], cfg).expect("valid input");
            ok += usize::from(r.converged);
            iters.push(r.iterations);
        }
        iters.sort_unstable();
        (ok, iters[iters.len() / 2], iters[iters.len() - 1])
    };
    let (ok_w, med_w, max_w) = count(&warm, |x| x.1);
    let (ok_c, med_c, max_c) = count(&cold, |x| x.2);
    println!(
        "numeric, {name}, 1000 targets with a joint within 0.05 rad of a limit (1e-6): \
         warm (seed 0.3 rad away) {ok_w}/1000, iterations median {med_w} max {max_w}; \
         cold (seed anywhere, 30 restarts) {ok_c}/1000, iterations median {med_c} max {max_c}"
    );
    assert_eq!(
        (ok_w, ok_c),
        (1000, 1000),
        "{name}: every target is reachable"
    );
    let mut grp = cr.benchmark_group(format!("ik_numeric_{name}_near_limit"));
    grp.bench_function("chasles_f64_warm", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % cases.len();
            let (g, s, _) = &cases[i];
            black_box(solve_numeric(c, black_box(g), &[*s], &warm).map(|r| r.converged))
        })
    });
    grp.bench_function("chasles_f64_cold", |b| {
        let mut i = 0;
        b.iter(|| {
            i = (i + 1) % cases.len();
            let (g, _, s) = &cases[i];
            black_box(solve_numeric(c, black_box(g), &[*s], &cold).map(|r| r.converged))
        })
    });
    grp.finish();
}

fn main() {
    let mut c = criterion();
    bench(&mut c);
    bench_near_limits(&mut c, &panda(), "7dof", 0x9E37_79B9_7F4A_7C15);
    bench_near_limits(&mut c, &arm5(), "5dof", 0x2545_F491_4F6C_DD1D);
    c.final_summary();
    print_ratios(
        "ik_closed_form_all_solutions",
        &[
            (
                "closed form UR5, all solutions (goal ≥ 3×)",
                "ik_geo_f64",
                "chasles_f64",
            ),
            (
                "closed form UR5, dispatched (AVX2 + FMA copy)",
                "ik_geo_f64",
                "chasles_f64_dispatch",
            ),
            (
                "closed form PUMA-560, all solutions",
                "ik_geo_puma_f64",
                "chasles_puma_f64",
            ),
            (
                "closed form PUMA-560, dispatched",
                "ik_geo_puma_f64",
                "chasles_puma_f64_dispatch",
            ),
            (
                "PUMA-560 time / UR5 time (goal: ≥ 1/1.5)",
                "chasles_f64",
                "chasles_puma_f64",
            ),
            (
                "PUMA-560 time / UR5 time, dispatched",
                "chasles_f64_dispatch",
                "chasles_puma_f64_dispatch",
            ),
        ],
    );
    print_ratios(
        "ik_numeric_seed_within_0.3rad",
        &[("numeric, seeds within 0.3 rad", "k_f64", "chasles_f64")],
    );
    for name in ["7dof", "5dof"] {
        let group = format!("ik_numeric_{name}_near_limit");
        for id in ["chasles_f64_warm", "chasles_f64_cold"] {
            match chasles_bench::median_ns(&group, id) {
                Some(t) => println!("median {group}/{id}: {:.2} µs", t / 1000.0),
                None => println!("median {group}/{id}: not measured in this run"),
            }
        }
    }
}
