//! FK, FK + spatial + body Jacobian, and manipulability of a UR5 in chasles (f64, f32),
//! side by side with the `k` crate (same arm, same configurations, same run). Both read
//! the arm from `host/data/ur5.urdf`; the ratios are printed at the end.

use std::hint::black_box;

use chasles_bench::{configs, criterion, k_ur5, print_ratios, ur5};
use chasles_core::{Joints, Manipulability};
use criterion::Criterion;

fn bench(c: &mut Criterion) {
    let qs = configs(64);
    let c64 = ur5::<f64>();
    let c32 = ur5::<f32>();
    let q64: Vec<Joints<f64, 6>> = qs.iter().map(|q| Joints::from_column_slice(q)).collect();
    let q32: Vec<Joints<f32, 6>> = q64.iter().map(|q| q.cast()).collect();
    let kc = k_ur5();

    // Same arm: k's end pose equals ours (checked before timing anything).
    for (q, qv) in qs.iter().zip(&q64) {
        kc.set_joint_positions_unchecked(q);
        let tk = kc.end_transform().to_homogeneous();
        let ours = c64.fk(qv).to_homogeneous();
        let err = (0..4)
            .flat_map(|r| (0..4).map(move |col| (r, col)))
            .map(|(r, col)| (tk[(r, col)] - ours[(r, col)]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "k and chasles disagree on the UR5 by {err}");
    }

    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % qs.len();
        i
    };
    let mut g = c.benchmark_group("ur5");
    g.bench_function("chasles_f64_fk", |b| {
        b.iter(|| black_box(c64.fk(black_box(&q64[next()]))))
    });
    g.bench_function("chasles_f32_fk", |b| {
        b.iter(|| black_box(c32.fk(black_box(&q32[next()]))))
    });
    g.bench_function("k_f64_fk", |b| {
        b.iter(|| {
            kc.set_joint_positions_unchecked(black_box(&qs[next()]));
            black_box(kc.end_transform())
        })
    });
    g.bench_function("chasles_f64_fk_js_jb", |b| {
        b.iter(|| black_box(c64.kinematics(black_box(&q64[next()]))))
    });
    g.bench_function("chasles_f32_fk_js_jb", |b| {
        b.iter(|| black_box(c32.kinematics(black_box(&q32[next()]))))
    });
    g.bench_function("k_f64_fk_jacobian", |b| {
        b.iter(|| {
            kc.set_joint_positions_unchecked(black_box(&qs[next()]));
            kc.update_transforms();
            black_box(k::jacobian(&kc))
        })
    });
    g.bench_function("chasles_f64_manipulability", |b| {
        b.iter(|| {
            black_box(Manipulability::of(
                &c64.jacobian_space(black_box(&q64[next()])),
            ))
        })
    });
    g.bench_function("chasles_f32_manipulability", |b| {
        b.iter(|| {
            black_box(Manipulability::of(
                &c32.jacobian_space(black_box(&q32[next()])),
            ))
        })
    });
    g.finish();
}

fn main() {
    let mut c = criterion();
    bench(&mut c);
    c.final_summary();
    print_ratios(
        "ur5",
        &[
            ("FK (goal ≥ 3×)", "k_f64_fk", "chasles_f64_fk"),
            (
                "FK + J^s + J^b vs k FK + Jacobian (goal ≥ 8×)",
                "k_f64_fk_jacobian",
                "chasles_f64_fk_js_jb",
            ),
        ],
    );
}
