//! Rigid-body dynamics of the bundled UR5 (`host/data/ur5.urdf`, UR's published masses
//! and centres of mass) in chasles, f64 and f32: inverse dynamics (RNEA), gravity
//! torques, Coriolis torques, the mass matrix (CRBA) and forward dynamics (Cholesky).
//! The peer crate `k` has no dynamics; Pinocchio's published figures (about 0.5 µs for
//! the gravity torques and 0.8 µs for RNEA on a 6-DoF arm, one laptop core) are the
//! reference, from C++ outside this run.

use std::hint::black_box;

use chasles_bench::{configs, ur5_dynamics};
use chasles_core::{Joints, Wrench};
use criterion::{criterion_group, criterion_main, Criterion};

fn bench(c: &mut Criterion) {
    let m64 = ur5_dynamics();
    let m32 = m64.cast::<f32>();
    let n = 64;
    let (qs, vs, as_) = (configs(n), configs(n + 7), configs(n + 13));
    let j64 = |x: &[[f64; 6]]| -> Vec<Joints<f64, 6>> {
        x.iter().map(|q| Joints::from_column_slice(q)).collect()
    };
    let (q64, qd64, qdd64) = (j64(&qs), j64(&vs[7..]), j64(&as_[13..]));
    let c32 =
        |x: &[Joints<f64, 6>]| -> Vec<Joints<f32, 6>> { x.iter().map(|q| q.cast()).collect() };
    let (q32, qd32, qdd32) = (c32(&q64), c32(&qd64), c32(&qdd64));
    let tau64: Vec<Joints<f64, 6>> = (0..n)
        .map(|i| m64.inverse_dynamics(&q64[i], &qd64[i], &qdd64[i], None))
        .collect();
    // Forward dynamics inverts inverse dynamics on these states (checked before timing).
    for i in 0..n {
        let back = m64
            .forward_dynamics(&q64[i], &qd64[i], &tau64[i], None)
            .expect("UR5 mass matrix is positive definite");
        assert!((back - qdd64[i]).amax() < 1e-8, "forward/inverse mismatch");
    }
    let wrench = Wrench::<f64>::new(0.0, 0.0, -20.0, 0.1, 0.0, 0.0);

    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % n;
        i
    };
    let mut g = c.benchmark_group("ur5 dynamics");
    g.bench_function("chasles f64 rnea", |b| {
        b.iter(|| {
            let k = next();
            black_box(m64.inverse_dynamics(
                black_box(&q64[k]),
                black_box(&qd64[k]),
                black_box(&qdd64[k]),
                None,
            ))
        })
    });
    g.bench_function("chasles f64 rnea + tip wrench", |b| {
        b.iter(|| {
            let k = next();
            black_box(m64.inverse_dynamics(
                black_box(&q64[k]),
                black_box(&qd64[k]),
                black_box(&qdd64[k]),
                Some(black_box(&wrench)),
            ))
        })
    });
    g.bench_function("chasles f64 gravity", |b| {
        b.iter(|| black_box(m64.gravity_torques(black_box(&q64[next()]))))
    });
    g.bench_function("chasles f64 coriolis", |b| {
        b.iter(|| {
            let k = next();
            black_box(m64.coriolis_torques(black_box(&q64[k]), black_box(&qd64[k])))
        })
    });
    g.bench_function("chasles f64 mass matrix", |b| {
        b.iter(|| black_box(m64.mass_matrix(black_box(&q64[next()]))))
    });
    g.bench_function("chasles f64 forward dynamics", |b| {
        b.iter(|| {
            let k = next();
            black_box(m64.forward_dynamics(
                black_box(&q64[k]),
                black_box(&qd64[k]),
                black_box(&tau64[k]),
                None,
            ))
        })
    });
    g.bench_function("chasles f32 rnea", |b| {
        b.iter(|| {
            let k = next();
            black_box(m32.inverse_dynamics(
                black_box(&q32[k]),
                black_box(&qd32[k]),
                black_box(&qdd32[k]),
                None,
            ))
        })
    });
    g.bench_function("chasles f32 gravity", |b| {
        b.iter(|| black_box(m32.gravity_torques(black_box(&q32[next()]))))
    });
    g.bench_function("chasles f32 mass matrix", |b| {
        b.iter(|| black_box(m32.mass_matrix(black_box(&q32[next()]))))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
