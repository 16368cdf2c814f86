//! The firmware on the physical plant (`chasles-sim --plant torque`): the built-in
//! UR5-class arm as rigid bodies on current-controlled drives, stepped in lockstep with
//! the controller as the simulator does (one plant tick, then one control step).
#![cfg(feature = "sim")]

mod rig;

use chasles_firmware::board::physics::arm::ur5_wire_inertias;
use chasles_firmware::board::physics::torque_arm::{Faults, TorqueArm};
use chasles_firmware::board::sim::{self, Physics};
use chasles_firmware::board::sim_drives::SimDrives;
use chasles_firmware::plant::TrueJoints;
use chasles_firmware::{board, model, Controller, Identity};
use chasles_wire::*;
use rig::{jv, near_ready, Channel, Clock, DOF};

struct Arm {
    ctl: Controller<DOF>,
    drives: SimDrives<DOF, TorqueArm<DOF>>,
    channel: Channel,
    now: u32,
}

impl Arm {
    fn new(physics: &Physics) -> Self {
        let (ctl, _) = board::simulated_arm(Identity::new("t", CostUnit::Cycles)).unwrap();
        let plant = sim::ur5_torque_plant(physics, 1e-3).unwrap();
        let mut a = Self {
            ctl,
            drives: SimDrives::direct(plant),
            channel: Channel {
                write_cap: usize::MAX,
                ..Channel::default()
            },
            now: 0,
        };
        a.step();
        a
    }

    /// One tick; a heartbeat every 100 ms, as a host sends them.
    fn step(&mut self) {
        if self.now.is_multiple_of(100) {
            let f = chasles_wire::encode(&Request {
                seq: self.now + 1,
                command: Command::Heartbeat,
            })
            .unwrap();
            self.channel.inbox.extend(f.iter());
        }
        self.drives.plant_mut().step();
        self.now += 1;
        self.ctl
            .tick(&mut self.drives, &mut self.channel, &Clock(self.now));
        self.channel.outbox.clear();
    }

    fn q(&self) -> [f32; DOF] {
        self.drives.plant().true_positions()
    }

    fn ok(&mut self, c: Command) -> Reply {
        let name = format!("{c:?}");
        self.ctl
            .handle(c)
            .unwrap_or_else(|e| panic!("{name}: {e:?}"))
    }
}

/// The tracking errors of a move: the firmware's (its largest joint's `|θ_ref − θ|`
/// each tick) and the shoulder's and elbow's (the joints that carry the arm against
/// gravity), true position against the commanded one.
#[derive(Debug, Default)]
struct Tracking {
    /// RMS and peak of the firmware's tracking error (rad).
    firmware: (f64, f64),
    /// RMS and peak over the shoulder and the elbow (rad).
    carrying: (f64, f64),
}

/// Settles the arm on its drives (it sags onto them at start), then runs a joint
/// move to `target`: its tracking errors and how it ended.
fn tracked_move(a: &mut Arm, target: [f32; DOF]) -> (Tracking, MoveStatus) {
    for _ in 0..500 {
        a.step();
    }
    let id = match a.ok(Command::MoveJoints {
        target: jv(&target),
    }) {
        Reply::MoveStarted { move_id } => move_id,
        other => panic!("{other:?}"),
    };
    let (mut fw2, mut fw_peak, mut n) = (0f64, 0f64, 0u32);
    let (mut c2, mut c_peak) = (0f64, 0f64);
    for _ in 0..20_000 {
        a.step();
        if let Some(e) = a.ctl.tracking_error() {
            let e = f64::from(e);
            fw2 += e * e;
            fw_peak = fw_peak.max(e);
            n += 1;
            let c = a.ctl.commanded_state();
            let q = a.q();
            for j in [1, 2] {
                let e = f64::from(c[j].position - q[j]);
                c2 += e * e / 2.0;
                c_peak = c_peak.max(e.abs());
            }
        }
        let last = a.ctl.last_move();
        if last.id == id && last.status != MoveStatus::Active {
            let n = f64::from(n.max(1));
            let t = Tracking {
                firmware: ((fw2 / n).sqrt(), fw_peak),
                carrying: ((c2 / n).sqrt(), c_peak),
            };
            return (t, last.status);
        }
    }
    panic!("the move did not end in 20 s")
}

const TARGET: [f32; DOF] = [0.8, -0.6, 0.9, 0.7, -0.8, 0.9];

/// With the links' inertias uploaded the firmware sends the torque feed-forward
/// (RNEA of the commanded state, gravity included); without them, zeros, and the
/// drives' PD carries the arm alone. On the shoulder and the elbow, which carry the
/// arm, the feed-forward cuts the tracking error by more than 2.5 (RMS; measured 3.0)
/// and 2 (peak; measured 2.5);
/// the firmware's own figure (the worst joint, often a wrist, whose error is mostly
/// its friction and its rotor inertia, which the model does not know) drops less.
#[test]
fn gravity_feed_forward_cuts_the_tracking_error_on_the_torque_plant() {
    let physics = Physics::default();
    let mut off = Arm::new(&physics);
    let (without, st) = tracked_move(&mut off, near_ready(TARGET));
    assert_eq!(st, MoveStatus::Reached);

    let mut on = Arm::new(&physics);
    on.ok(Command::SetInertias {
        links: ur5_wire_inertias(),
    });
    let (with, st) = tracked_move(&mut on, near_ready(TARGET));
    assert_eq!(st, MoveStatus::Reached);
    let ratio = |a: f64, b: f64| a / b;
    eprintln!(
        "tracking error, feed-forward off -> on: shoulder+elbow RMS {:.2e} -> {:.2e} rad (x{:.1}), peak {:.2e} -> {:.2e} (x{:.1}); firmware RMS {:.2e} -> {:.2e} (x{:.1}), peak {:.2e} -> {:.2e} (x{:.1})",
        without.carrying.0, with.carrying.0, ratio(without.carrying.0, with.carrying.0),
        without.carrying.1, with.carrying.1, ratio(without.carrying.1, with.carrying.1),
        without.firmware.0, with.firmware.0, ratio(without.firmware.0, with.firmware.0),
        without.firmware.1, with.firmware.1, ratio(without.firmware.1, with.firmware.1),
    );
    assert!(
        without.carrying.0 > 2.5 * with.carrying.0,
        "{without:?} vs {with:?}"
    );
    assert!(
        without.carrying.1 > 2.0 * with.carrying.1,
        "{without:?} vs {with:?}"
    );
    assert!(
        without.firmware.0 > with.firmware.0,
        "{without:?} vs {with:?}"
    );
}

/// The base joint meets a stiff obstacle 0.3 rad into a 0.8 rad joint move: the
/// tracking error grows past the limit, the firmware faults with `TrackingError` and
/// ramps to a stop; the joint is held at the obstacle (it presses into it by at most
/// 0.01 rad) and the arm ends at rest.
#[test]
fn a_collision_ends_in_a_tracking_error_and_a_stop_at_the_obstacle() {
    let at = f64::from(model::READY[0]) + 0.3;
    let physics = Physics {
        faults: Faults {
            obstacles: vec![(0, at)],
            ..Faults::default()
        },
        ..Physics::default()
    };
    let mut a = Arm::new(&physics);
    a.ok(Command::SetInertias {
        links: ur5_wire_inertias(),
    });
    for _ in 0..300 {
        a.step();
    }
    match a.ok(Command::MoveJoints {
        target: jv(&near_ready([0.8, 0.0, 0.0, 0.0, 0.0, 0.0])),
    }) {
        Reply::MoveStarted { .. } => {}
        other => panic!("{other:?}"),
    }
    let mut contact = None;
    let mut faulted = None;
    let mut deepest = 0f64;
    for k in 0..10_000u32 {
        a.step();
        let q = f64::from(a.q()[0]);
        deepest = deepest.max(q - at);
        if contact.is_none() && !a.drives.plant().arm().contacts().is_empty() {
            contact = Some(k);
        }
        if faulted.is_none() && a.ctl.fault().is_some() {
            faulted = Some(k);
        }
        if a.ctl.mode() == Mode::Faulted {
            break;
        }
    }
    let contact = contact.expect("the joint met the obstacle");
    let faulted = faulted.expect("the firmware faulted");
    assert!(
        matches!(a.ctl.fault(), Some(Fault::TrackingError { joint: 0 })),
        "{:?}",
        a.ctl.fault()
    );
    assert_eq!(a.ctl.mode(), Mode::Faulted, "the ramp ran out");
    eprintln!(
        "contact at tick {contact}, TrackingError {} ms later, the joint pressed {deepest:.2e} rad into the obstacle",
        faulted - contact
    );
    assert!(
        faulted > contact && faulted - contact < 1000,
        "{contact} -> {faulted}"
    );
    assert!(deepest < 0.01, "pressed {deepest} rad into the obstacle");
    // At rest at the obstacle.
    for _ in 0..500 {
        a.step();
    }
    let v = a.drives.plant().arm().velocities();
    assert!(v.iter().all(|v| v.abs() < 1e-2), "{v:?}");
    assert!((f64::from(a.q()[0]) - at).abs() < 0.01);
}

/// The plant follows the firmware without faults on the default drives: a joint
/// move on the torque plant, with gravity off, reaches its target.
#[test]
fn a_move_is_reached_with_gravity_off() {
    let physics = Physics {
        gravity: false,
        ..Physics::default()
    };
    let mut a = Arm::new(&physics);
    let (t, st) = tracked_move(&mut a, near_ready(TARGET));
    assert_eq!(st, MoveStatus::Reached);
    assert!(t.firmware.1 < 0.01, "{t:?}");
    let q = a.q();
    let target = near_ready(TARGET);
    for j in 0..DOF {
        assert!((q[j] - target[j]).abs() < 2e-3, "joint {j}: {q:?}");
    }
}
