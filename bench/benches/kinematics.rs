//! FK, FK + spatial + body Jacobian, and manipulability of a UR5 in chasles (f64, f32),
//! side by side with the `k` crate (same arm, same configurations, same run).

use std::hint::black_box;

use chasles_bench::{configs, ur5, UR5_DH};
use chasles_core::{manipulability, Joints};
use criterion::{criterion_group, criterion_main, Criterion};
use k::nalgebra::{Translation3, UnitQuaternion, Vector3};

/// The UR5 in `k`: each node carries the previous DH row's fixed part as its origin and
/// a rotation about its z axis; a fixed end node carries the last row's fixed part.
fn k_ur5() -> k::SerialChain<f64> {
    let fixed = |(a, alpha, d): (f64, f64, f64)| {
        // Tz(d) Tx(a) Rx(α) (θ offsets are zero).
        k::nalgebra::Isometry3::from_parts(
            Translation3::new(a, 0.0, d),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha),
        )
    };
    let mut nodes = Vec::new();
    for i in 0..6 {
        let origin = if i == 0 {
            k::nalgebra::Isometry3::identity()
        } else {
            fixed(UR5_DH[i - 1])
        };
        nodes.push(
            k::NodeBuilder::new()
                .name(&format!("j{i}"))
                .origin(origin)
                .joint_type(k::JointType::Rotational {
                    axis: Vector3::z_axis(),
                })
                .into_node(),
        );
    }
    nodes.push(
        k::NodeBuilder::new()
            .name("tool")
            .origin(fixed(UR5_DH[5]))
            .joint_type(k::JointType::Fixed)
            .into_node(),
    );
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    k::SerialChain::new_unchecked(k::Chain::from_nodes(nodes))
}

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
    g.bench_function("chasles f64 fk", |b| {
        b.iter(|| black_box(c64.fk(black_box(&q64[next()]))))
    });
    g.bench_function("chasles f32 fk", |b| {
        b.iter(|| black_box(c32.fk(black_box(&q32[next()]))))
    });
    g.bench_function("k f64 fk", |b| {
        b.iter(|| {
            kc.set_joint_positions_unchecked(black_box(&qs[next()]));
            black_box(kc.end_transform())
        })
    });
    g.bench_function("chasles f64 fk+J^s+J^b", |b| {
        b.iter(|| black_box(c64.kinematics(black_box(&q64[next()]))))
    });
    g.bench_function("chasles f32 fk+J^s+J^b", |b| {
        b.iter(|| black_box(c32.kinematics(black_box(&q32[next()]))))
    });
    g.bench_function("k f64 fk+jacobian", |b| {
        b.iter(|| {
            kc.set_joint_positions_unchecked(black_box(&qs[next()]));
            kc.update_transforms();
            black_box(k::jacobian(&kc))
        })
    });
    g.bench_function("chasles f64 manipulability", |b| {
        b.iter(|| black_box(manipulability(&c64.jacobian_space(black_box(&q64[next()])))))
    });
    g.bench_function("chasles f32 manipulability", |b| {
        b.iter(|| black_box(manipulability(&c32.jacobian_space(black_box(&q32[next()])))))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
