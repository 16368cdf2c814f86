//! One control tick (1 ms, 8 sub-steps) of the simulator's physical plant: the UR5 on
//! torque drives, holding a pose against gravity and following a commanded velocity.
//! `cargo bench -p chasles-firmware --features sim --bench plant`; the time per tick
//! against the 1 ms it simulates is the simulator's speed-up bound.

use chasles_firmware::board::sim::{ur5_torque_plant, Physics};
use chasles_firmware::plant::TrueJoints;
use criterion::{criterion_group, criterion_main, Criterion};

fn tick(c: &mut Criterion) {
    let mut p = ur5_torque_plant(&Physics::default(), 1e-3).expect("the UR5 plant builds");
    let mut k = 0u32;
    c.bench_function("ur5 torque plant: one 1 ms tick", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            // A slow back-and-forth on every joint, with a torque feed-forward.
            let v = if (k / 500).is_multiple_of(2) {
                0.2
            } else {
                -0.2
            };
            p.feed_forward(&[0.0, -40.0, -10.0, -1.0, 0.0, 0.0]);
            p.command(&[v; 6]);
            p.step();
            std::hint::black_box(p.true_positions())
        });
    });
}

criterion_group!(benches, tick);
criterion_main!(benches);
