//! Jerk-limited trajectories, chasles f64 and f32: one 6-joint plan (from rest, and
//! re-planned from a mid-motion state as on a preemption), one 6-joint sample (the
//! per-tick cost), the 1-D re-plan of a path parameter whose speed cap dropped below
//! its current speed, and one `velocity_step`. Limits are the chain's defaults
//! (10 rad/s², 100 rad/s³) with 3.15 rad/s.

use std::hint::black_box;

use chasles_core::trajectory::{velocity_step, AxisLimits, AxisState, JointTrajectory, Profile};
use chasles_core::Real;
use criterion::{criterion_group, criterion_main, Criterion};

fn limits<T: Real>() -> [AxisLimits<T>; 6] {
    let l = AxisLimits {
        velocity: T::of_f64(3.15),
        acceleration: T::of_f64(10.0),
        jerk: T::of_f64(100.0),
    };
    [l; 6]
}

fn targets<T: Real>() -> [T; 6] {
    [1.2, -0.7, 2.5, 0.05, -1.9, 0.6].map(T::of_f64)
}

fn rest<T: Real>() -> [AxisState<T>; 6] {
    [0.1, 0.2, -0.3, 0.4, 0.0, -0.5].map(|p| AxisState::at_rest(T::of_f64(p)))
}

fn bench_type<T: Real>(cr: &mut Criterion, name: &str) {
    let (l, q, s0) = (limits::<T>(), targets::<T>(), rest::<T>());
    let traj = match JointTrajectory::plan(&s0, &q, &l) {
        Ok(t) => t,
        Err(e) => panic!("plan: {e}"),
    };
    // A mid-motion state: 40 % into the move, re-planned toward other targets.
    let mid = traj
        .sample(traj.duration() * T::of_f64(0.4))
        .map(|s| s.state());
    let q2 = [-0.4, 1.1, 0.0, -2.0, 0.8, 0.3].map(T::of_f64);

    let mut grp = cr.benchmark_group("trajectory_plan_6_joints");
    grp.bench_function(format!("{name}_from_rest"), |b| {
        b.iter(|| JointTrajectory::plan(black_box(&s0), black_box(&q), black_box(&l)));
    });
    grp.bench_function(format!("{name}_preempt_mid_motion"), |b| {
        b.iter(|| JointTrajectory::plan(black_box(&mid), black_box(&q2), black_box(&l)));
    });
    grp.finish();

    let mut grp = cr.benchmark_group("trajectory_sample_6_joints");
    let dur = traj.duration().as_f64();
    let mut k = 0u32;
    grp.bench_function(name, |b| {
        b.iter(|| {
            // Walk through the move at 1 kHz so every phase is sampled.
            k = (k + 1) % 4096;
            let t = T::of_f64(f64::from(k) / 4096.0 * dur);
            traj.sample(black_box(t))
        });
    });
    grp.finish();

    let mut grp = cr.benchmark_group("trajectory_1d");
    // Path parameter s ∈ [0, 0.5] m moving at 0.25 m/s when its cap drops to 0.1 m/s.
    let cap = AxisLimits {
        velocity: T::of_f64(0.1),
        acceleration: T::of_f64(1.0),
        jerk: T::of_f64(10.0),
    };
    let s = AxisState::new(T::of_f64(0.2), T::of_f64(0.25), T::of_f64(0.3));
    grp.bench_function(format!("{name}_replan_above_cap"), |b| {
        b.iter(|| Profile::plan(black_box(s), black_box(T::of_f64(0.5)), black_box(&cap)));
    });
    let Some(l0) = l.first().copied() else {
        return;
    };
    let x = AxisState::new(T::zero(), T::of_f64(1.0), T::of_f64(4.0));
    grp.bench_function(format!("{name}_velocity_step"), |b| {
        b.iter(|| {
            velocity_step(
                black_box(x),
                T::of_f64(black_box(-2.0)),
                &l0,
                T::of_f64(1e-3),
            )
        });
    });
    grp.finish();
}

fn benches(cr: &mut Criterion) {
    bench_type::<f64>(cr, "chasles_f64");
    bench_type::<f32>(cr, "chasles_f32");
}

criterion_group!(traj, benches);
criterion_main!(traj);
