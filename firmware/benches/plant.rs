//! One control tick (1 ms, 8 sub-steps) of the simulator's physical plants: the UR5 on
//! torque drives, holding a pose against gravity and following a commanded velocity;
//! and six STS3215 servos on the emulated bus, with the firmware's Feetech driver's
//! traffic of a tick (one SYNC READ, one SYNC WRITE).
//! `cargo bench -p chasles-firmware --features sim --bench plant`; the time per tick
//! against the 1 ms it simulates is the simulator's speed-up bound (the controller's
//! own step, with the driver's calls, comes on top: its `last_step_cost` in
//! telemetry, a few µs).

use chasles_firmware::board::physics::arm::ur5_wire_inertias;
use chasles_firmware::board::physics::feetech_servo::ServoParams;
use chasles_firmware::board::physics::servo_arm::{ServoArm, ServoFaults};
use chasles_firmware::board::sim::{ur5_torque_plant, Physics};
use chasles_firmware::hardware::JointIo;
use chasles_firmware::plant::TrueJoints;
use chasles_firmware::{model, wire};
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

/// Six servos on the UR5's chain and inertias with gravity off (an STS3215 cannot
/// carry a UR5: this times a six-joint arm on the servo plant, the bus emulation and
/// the driver), moving back and forth.
fn servo_tick(c: &mut Criterion) {
    let chain = model::ur5().expect("the UR5 model").cast::<f64>();
    let dynamics =
        wire::dynamics_from_wire::<f64, 6>(chain, &ur5_wire_inertias()).expect("the UR5 inertias");
    let lim = chain.limits();
    let mut p = ServoArm::new(
        chain,
        dynamics.home_inertias(),
        0.0,
        false,
        (lim.map(|l| l.lower), lim.map(|l| l.upper)),
        model::READY.map(f64::from),
        ServoParams::sts3215(),
        1e-3,
        &ServoFaults::default(),
    )
    .expect("the servo plant builds");
    let mut k = 0u32;
    c.bench_function("six-servo plant + Feetech driver: one 1 ms tick", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let v = if (k / 500).is_multiple_of(2) {
                0.2
            } else {
                -0.2
            };
            p.step();
            // The controller's reads and command of a tick, on the emulated bus.
            let _ = std::hint::black_box(p.read_raw());
            let _ = std::hint::black_box(p.read_positions());
            let _ = p.command_velocities(&[v; 6]);
            std::hint::black_box(p.true_positions())
        });
    });
}

criterion_group!(benches, tick, servo_tick);
criterion_main!(benches);
