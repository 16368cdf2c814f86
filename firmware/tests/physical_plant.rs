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
        Self::on(ctl, physics)
    }

    /// With the real board's configuration (tracking bound 0.05, not the emulator's
    /// 0.25).
    fn board(physics: &Physics) -> Self {
        let (ctl, _) = board::simulated_arm_with(
            Identity::new("t", CostUnit::Cycles),
            chasles_firmware::Config::default(),
        )
        .unwrap();
        Self::on(ctl, physics)
    }

    fn on(ctl: Controller<DOF>, physics: &Physics) -> Self {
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

/// The tool's position at the true joints `q` (m).
fn tool(a: &Arm, q: [f32; DOF]) -> [f64; 3] {
    let p = a.ctl.chain().fk(&chasles_core::Joints::from(q)).translation;
    [f64::from(p.x), f64::from(p.y), f64::from(p.z)]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Starts a 15 cm straight line along base x from the pose at READY.
fn start_line(a: &mut Arm) {
    let g = a.ctl.chain().fk(&chasles_core::Joints::from(model::READY));
    let mut target = g;
    target.translation.x += 0.15;
    match a.ok(Command::MoveLine {
        target: WirePose::from_pose(&target),
        tolerance: rig::tol(),
        scale: MotionScale::FULL,
    }) {
        Reply::MoveStarted { .. } | Reply::MovePlanned { .. } => {}
        other => panic!("{other:?}"),
    }
}

fn settled(physics: &Physics) -> Arm {
    let mut a = Arm::board(physics);
    a.ok(Command::SetInertias {
        links: ur5_wire_inertias(),
    });
    for _ in 0..300 {
        a.step();
    }
    a
}

/// A 15 cm straight line of the tool on the torque plant meets an obstacle on the
/// joint that turns the most along it, 40 % of the way, with the real board's
/// tracking bound (0.05 m for a line): the other joints keep the tool on its way as
/// best they can, the tool falls behind its reference on the line, and the firmware
/// faults with the line's `TrackingError` and ramps the arm to a stop. Bounds: the
/// fault within 300 ms of the contact (measured 142 ms), the tool at most 10 cm past
/// the point of contact (measured 82 mm: the line's bound is the tool's 5 cm from its
/// reference, and the other joints drive on until then). A line has no per-joint
/// check, so a blocked joint is caught late; with the emulator's own bound, 0.25, the
/// line even steers around the obstacle and ends `Stalled`.
#[test]
fn a_collision_during_a_line_move_faults_and_stops_the_tool_within_a_bound() {
    // The line without obstacle: which joint turns the most, and by how much.
    let mut free = settled(&Physics::default());
    let q0 = free.q();
    start_line(&mut free);
    let mut q_end = q0;
    for _ in 0..5_000 {
        free.step();
        q_end = free.q();
        let last = free.ctl.last_move();
        if last.status != MoveStatus::Active {
            assert_eq!(last.status, MoveStatus::Reached, "{last:?}");
            break;
        }
    }
    let (j, dq) = (0..DOF)
        .map(|j| (j, f64::from(q_end[j] - q0[j])))
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .unwrap();
    assert!(dq.abs() > 0.05, "the line barely turns joint {j}: {dq}");
    let at = f64::from(q0[j]) + 0.4 * dq;

    let mut a = settled(&Physics {
        faults: Faults {
            obstacles: vec![(j, at)],
            ..Faults::default()
        },
        ..Physics::default()
    });
    start_line(&mut a);
    let (mut contact, mut faulted) = (None, None);
    let mut p_contact = [0.0; 3];
    let mut beyond = 0f64;
    for k in 0..10_000u32 {
        a.step();
        let p = tool(&a, a.q());
        if contact.is_none() && !a.drives.plant().arm().contacts().is_empty() {
            contact = Some(k);
            p_contact = p;
        }
        if contact.is_some() {
            beyond = beyond.max(dist(p, p_contact));
        }
        if faulted.is_none() && a.ctl.fault().or(a.ctl.pending_fault()).is_some() {
            faulted = Some(k);
        }
        if a.ctl.mode() == Mode::Faulted {
            break;
        }
    }
    let contact = contact.expect("the joint met the obstacle");
    let faulted = faulted.unwrap_or_else(|| {
        panic!(
            "no fault: contact at {contact}, mode {:?}, last move {:?}, tracking {:?}, q {:?}, tool moved {beyond}",
            a.ctl.mode(),
            a.ctl.last_move(),
            a.ctl.tracking_error(),
            a.q()
        )
    });
    // A line's tracking error is the tool's distance from its reference on the line
    // (no one joint: joint 255).
    assert_eq!(
        a.ctl.fault(),
        Some(Fault::TrackingError { joint: u8::MAX }),
        "obstacle on joint {j}"
    );
    assert_eq!(a.ctl.mode(), Mode::Faulted, "the ramp ran out");
    for _ in 0..500 {
        a.step();
        beyond = beyond.max(dist(tool(&a, a.q()), p_contact));
    }
    let v = a.drives.plant().arm().velocities();
    assert!(v.iter().all(|v| v.abs() < 2e-2), "not at rest: {v:?}");
    eprintln!(
        "line move, obstacle on joint {j} at {at:.3} rad: contact at tick {contact}, TrackingError {} ms later; the tool travelled {:.1} mm past the contact point",
        faulted - contact,
        beyond * 1e3
    );
    assert!(
        faulted >= contact && faulted - contact < 300,
        "{contact} -> {faulted}"
    );
    assert!(beyond < 0.1, "the tool went {beyond} m past the contact");
}

/// A brown-out in the middle of a joint move on the torque plant (the real board's
/// tracking bound, 0.05 rad): from 1 s on the drives have 5 % of their torque, the
/// shoulder cannot carry the arm, the tracking error grows past its bound and the
/// firmware faults with `TrackingError` (a ramped stop the drives cannot carry out
/// either), within 300 ms (measured: 127 ms).
#[test]
fn a_brownout_during_a_move_ends_in_a_tracking_error() {
    let mut a = settled(&Physics {
        faults: Faults {
            brownout: Some(sim_brownout(1.0, 0.05)),
            ..Faults::default()
        },
        ..Physics::default()
    });
    match a.ok(Command::MoveJointsScaled {
        target: jv(&near_ready([0.6, -0.4, 0.5, 0.0, 0.0, 0.0])),
        scale: MotionScale {
            speed: 0.2,
            accel: 0.2,
        },
    }) {
        Reply::MoveStarted { .. } | Reply::MovePlanned { .. } => {}
        other => panic!("{other:?}"),
    }
    let start = a.now;
    let mut faulted = None;
    for _ in 0..5_000 {
        a.step();
        if faulted.is_none() && a.ctl.fault().or(a.ctl.pending_fault()).is_some() {
            faulted = Some(a.now);
        }
        if a.ctl.mode() == Mode::Faulted {
            break;
        }
    }
    let faulted = faulted.expect("the firmware faulted");
    let fault = a.ctl.fault();
    // The plant's clock began with the arm (300 ticks of settling, then the move).
    let brownout_tick = 1000;
    eprintln!(
        "brown-out to 5 % at 1.0 s (the move began at tick {start}): {fault:?} at tick {faulted}, {} ms after the brown-out",
        faulted - brownout_tick
    );
    assert!(
        matches!(fault, Some(Fault::TrackingError { .. })),
        "{fault:?}"
    );
    assert!(
        faulted > brownout_tick && faulted - brownout_tick < 300,
        "{faulted}"
    );
}

fn sim_brownout(at: f64, fraction: f64) -> chasles_firmware::board::physics::torque_arm::Brownout {
    chasles_firmware::board::physics::torque_arm::Brownout { at, fraction }
}
