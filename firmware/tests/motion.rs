//! Motion a real arm can follow, on the controller with the simulated plant, recorded at
//! the control rate (1 kHz): velocity, acceleration and jerk within the limits in every
//! mode, every stop a ramp (only the e-stop zeroes at once), straight lines straight,
//! and the safety holes of the stop logic closed.

mod rig;

use chasles_core::path::LinePath;
use chasles_core::{Joints, Pose};
use chasles_firmware::board::PLANT_END_STOP_MARGIN;
use chasles_firmware::controller::JOINT_MOVE_HEADROOM;
use chasles_firmware::model;
use chasles_wire::*;
use rig::*;

/// The commanded velocities of `ticks` ticks (one row per tick, the one before first).
fn record(r: &mut Rig, ticks: u32) -> Vec<[f32; DOF]> {
    let mut out = vec![r.ctl.commanded()];
    for _ in 0..ticks {
        r.step();
        out.push(r.ctl.commanded());
    }
    out
}

fn worst_speed_ratio(r: &Rig, rows: &[[f32; DOF]]) -> f32 {
    let lim = r.ctl.chain().limits();
    rows.iter()
        .flat_map(|v| (0..DOF).map(move |i| v[i].abs() / lim[i].velocity))
        .fold(0.0, f32::max)
}

/// The commanded velocities of the next `ticks` ticks, without the current one (to
/// append to rows that end with it: a repeated row would read as a jerk).
fn record_more(r: &mut Rig, ticks: u32) -> Vec<[f32; DOF]> {
    record(r, ticks).split_off(1)
}

fn keepalive(r: &mut Rig, ticks: u32) -> Vec<[f32; DOF]> {
    let mut out = Vec::new();
    for _ in 0..ticks / 100 {
        r.send(Command::Heartbeat);
        out.extend(record_more(r, 100));
    }
    out
}

#[test]
fn a_joint_move_from_rest_stays_within_velocity_acceleration_and_jerk() {
    let mut r = Rig::new();
    let target = near_ready([2.0, -0.5, 0.8, 1.0, -1.5, 2.5]);
    let (id, planned) = match r.ok(Command::MoveJointsScaled {
        target: jv(&target),
        scale: MotionScale::FULL,
    }) {
        Reply::MovePlanned { move_id, duration } => (move_id, duration),
        other => panic!("{other:?}"),
    };
    assert!(planned > 0.5 && planned < 5.0, "{planned}");
    let mut rows = Vec::new();
    let mut states = Vec::new();
    for _ in 0..((planned * 1000.0) as u32 / 100 + 10) {
        r.send(Command::Heartbeat);
        for _ in 0..100 {
            r.step();
            rows.push(r.ctl.commanded());
            states.push(r.ctl.commanded_state());
        }
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    assert!((r.q() - Joints::from(target)).amax() <= 1e-3);
    // At 1 kHz: never more than the default acceleration limit, nor the speed limit.
    assert!(
        worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3,
        "{}",
        worst_accel_ratio(&r, &rows)
    );
    assert!(worst_speed_ratio(&r, &rows) <= 1.0 + 1e-4);
    // The reference's acceleration changes by at most j_max·dt per tick (jerk).
    let lim = r.ctl.chain().limits();
    for w in states.windows(2) {
        for i in 0..DOF {
            let dj = (w[1][i].acceleration - w[0][i].acceleration).abs() / DT;
            assert!(dj <= lim[i].jerk * 1.01 + 1.0, "joint {i} jerk {dj}");
        }
    }
    // What the drives are sent, feedback included: within the jerk limit too (the
    // guard used to clip the feedback at a_max: 49.6x, with five joints frozen while
    // the sixth cruised at the speed limit).
    let jerk = worst_jerk_ratio(&r, &rows);
    assert!(jerk <= 1.0, "commanded jerk {jerk} of the limit");
    // The move started from rest: the first command is tiny, not a step.
    assert!(rows[0]
        .iter()
        .all(|v| v.abs() <= lim[0].acceleration * DT * 1.001));
}

/// A slow joint move (1 % of the speed limit, 184 s) keeps its reference's jerk limit
/// (`JOINT_MOVE_HEADROOM` of the joint's) to 0.1 % in its final ramp, 183.8 s in, and
/// ends on time: the move's time is compensated. With the plain f32 sum `t += dt` it
/// ran 0.7 % fast from 128 s, and the final ramp's reference changed its acceleration
/// by 1.007·j·dt a tick.
#[test]
fn a_slow_joint_move_keeps_its_jerk_limit_hours_of_ticks_in() {
    let mut r = Rig::new();
    let target = near_ready([5.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let (id, planned) = match r.ok(Command::MoveJointsScaled {
        target: jv(&target),
        scale: MotionScale {
            speed: 0.01,
            accel: 1.0,
        },
    }) {
        Reply::MovePlanned { move_id, duration } => (move_id, duration),
        other => panic!("{other:?}"),
    };
    assert!(planned > 180.0 && planned < 190.0, "{planned}");
    let j = r.ctl.chain().limits()[0].jerk * JOINT_MOVE_HEADROOM;
    let mut prev = r.ctl.commanded_state()[0];
    let (mut worst, mut ticks, mut ended) = (0f64, 0u32, None);
    while r.finished(id).is_none() && ticks < 200_000 {
        r.send(Command::Heartbeat);
        for _ in 0..100 {
            r.step();
            ticks += 1;
            let s = r.ctl.commanded_state()[0];
            let da = f64::from(s.acceleration) - f64::from(prev.acceleration);
            worst = worst.max(da.abs() / f64::from(DT));
            if ended.is_none() && r.finished(id).is_some() {
                ended = Some(ticks);
            }
            prev = s;
        }
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    assert!(worst <= f64::from(j) * (1.0 + 1e-3), "jerk {worst} of {j}");
    assert!(
        worst >= f64::from(j) * 0.99,
        "the ramps were sampled: {worst}"
    );
    // Reached at the first tick at or past the planned duration.
    let end = f64::from(ended.unwrap()) * f64::from(DT);
    println!("jerk {worst} of {j}; reached at {end} s of {planned}");
    assert!(
        (end - f64::from(planned)).abs() <= 2e-3,
        "reached at {end} s of {planned}"
    );
}

#[test]
fn preempting_a_joint_move_keeps_the_command_continuous() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([1.5, 0.0, -0.5, 0.0, 0.0, 0.0])),
    });
    let mut rows = record(&mut r, 400);
    let before = r.ctl.commanded_state();
    // Reverse mid-motion.
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([-1.0, 0.3, 0.5, 0.0, 0.0, 0.0])),
    });
    let after = r.ctl.commanded_state();
    for (a, b) in before.iter().zip(after.iter()) {
        assert!(
            (a.velocity - b.velocity).abs() <= 10.0 * DT * 1.01,
            "{a:?} {b:?}"
        );
        assert!(
            (a.acceleration - b.acceleration).abs() <= 100.0 * DT * 1.01,
            "{a:?} {b:?}"
        );
    }
    rows.push(r.ctl.commanded());
    rows.extend(keepalive(&mut r, 3000));
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3);
    // The command's jerk across the preemption (it was 100x: the guard clipped the
    // feedback at a_max).
    let jerk = worst_jerk_ratio(&r, &rows);
    assert!(jerk <= 1.0, "commanded jerk {jerk} of the limit");
    assert_eq!(r.ctl.mode(), Mode::Hold);
}

#[test]
fn every_stop_ramps_and_only_the_estop_zeroes_at_once() {
    let far = near_ready([2.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // Stop.
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints { target: jv(&far) });
    let mut rows = record(&mut r, 400);
    r.ok(Command::Stop);
    rows.extend(record(&mut r, 1500));
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3, "stop");
    // The stop ramps from what the drives were sent, not from the reference (which
    // stepped the velocity by the feedback term on its first tick: 46x the jerk).
    let jerk = worst_jerk_ratio(&r, &rows);
    assert!(
        jerk <= 1.0 + 1e-2,
        "stop: commanded jerk {jerk} of the limit"
    );

    // Watchdog.
    let mut r = Rig::new();
    r.ok(Command::SetWatchdog { timeout_ms: 100 });
    r.move_id(Command::MoveJoints { target: jv(&far) });
    let rows = record(&mut r, 2500);
    assert_eq!(r.ctl.fault(), Some(Fault::LinkLost));
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3, "watchdog");

    // Jog deadline, and a renewed jog reversing.
    let mut r = Rig::new();
    let jog = |vx: f32| Command::Jog {
        twist: [vx, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 300,
    };
    r.move_id(jog(0.2));
    let mut rows = record(&mut r, 250);
    r.move_id(jog(-0.2));
    rows.extend(record(&mut r, 1500));
    assert_eq!(r.ctl.mode(), Mode::Hold, "{:?}", r.ctl.fault());
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3, "jog");

    // A sensor fault mid-move ramps, then latches.
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints { target: jv(&far) });
    let mut rows = record(&mut r, 400);
    let mut q = r.plant.positions();
    q[2] = f32::NAN;
    r.plant.set_positions(q);
    rows.extend(record_more(&mut r, 1500));
    assert_eq!(r.ctl.fault(), Some(Fault::SensorFault { joint: 2 }));
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3, "sensor");

    // The e-stop zeroes on the tick it is served.
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints { target: jv(&far) });
    r.run(400);
    assert!(r.speed() > 1.0);
    assert_eq!(r.ok(Command::EStop), Reply::Done);
    assert_eq!(r.ctl.commanded(), [0.0; DOF]);
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
}

#[test]
fn a_straight_line_keeps_the_tool_on_the_segment_and_reaches_the_target() {
    let mut r = Rig::new();
    let start = pose_of(model::READY);
    let mut goal = start;
    goal.translation += chasles_core::Vec3::new(0.12, -0.1, 0.08);
    goal.rotation *= chasles_core::so3::rot_z(0.3);
    let (id, planned) = match r.ok(Command::MoveLine {
        target: WirePose::from_pose(&goal),
        tolerance: tol(),
        scale: MotionScale::FULL,
    }) {
        Reply::MovePlanned { move_id, duration } => (move_id, duration),
        other => panic!("{other:?}"),
    };
    assert!(planned > 0.5, "{planned}");
    let path = LinePath::new(&start, &goal).unwrap();
    let d = (goal.translation - start.translation).normalize();
    let chain = model::ur5().unwrap();
    let mut worst = 0f32;
    let mut rows = Vec::new();
    for _ in 0..60 {
        r.send(Command::Heartbeat);
        for _ in 0..100 {
            r.step();
            rows.push(r.ctl.commanded());
            let p = chain.fk(&r.q()).translation - start.translation;
            worst = worst.max(p.cross(&d).norm());
        }
        if r.finished(id).is_some() {
            break;
        }
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    // Into hold: a line that ends within its tolerance while the command still moves
    // ramps down first (holding at once demanded zero: 99x the jerk limit).
    for _ in 0..5 {
        r.send(Command::Heartbeat);
        for _ in 0..100 {
            r.step();
            rows.push(r.ctl.commanded());
        }
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(r.speed() <= 1e-3, "{}", r.speed());
    assert!(worst <= 1e-3, "left the line by {worst} m");
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3);
    let jerk = worst_jerk_ratio(&r, &rows);
    assert!(jerk <= 1.0 + 1e-2, "commanded jerk {jerk} of the limit");
    let g: Pose<f32> = chain.fk(&r.q());
    assert!((g.translation - goal.translation).norm() <= 1e-3);
    assert!(path.length() > 0.1);
}

#[test]
fn a_line_out_of_reach_is_refused_with_its_own_error() {
    let mut r = Rig::new();
    let mut goal = pose_of(model::READY);
    goal.translation = chasles_core::Vec3::new(2.0, 0.0, 0.3);
    assert_eq!(
        r.request(Command::MoveLine {
            target: WirePose::from_pose(&goal),
            tolerance: tol(),
            scale: MotionScale::FULL,
        }),
        Err(Refusal::PathUnreachable)
    );
    assert_eq!(r.ctl.mode(), Mode::Idle);
}

#[test]
fn motion_scales_out_of_range_are_refused() {
    let mut r = Rig::new();
    for (speed, accel) in [(0.0, 1.0), (1.0, 1.5), (f32::NAN, 1.0), (0.5, -0.1)] {
        let e = r.request(Command::MoveJointsScaled {
            target: jv(&model::READY),
            scale: MotionScale { speed, accel },
        });
        assert!(
            matches!(e, Err(Refusal::OutOfRange { .. } | Refusal::NotFinite)),
            "{speed} {accel}: {e:?}"
        );
    }
    // Half the speed takes longer.
    let t = |r: &mut Rig, speed| match r.ok(Command::MoveJointsScaled {
        target: jv(&near_ready([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])),
        scale: MotionScale { speed, accel: 1.0 },
    }) {
        Reply::MovePlanned { duration, .. } => duration,
        o => panic!("{o:?}"),
    };
    let full = t(&mut r, 1.0);
    let mut r = Rig::new();
    let half = t(&mut r, 0.5);
    assert!(half > 1.4 * full, "{half} vs {full}");
}

// ----- safety holes of the stop logic -----

fn gains(r: &mut Rig) -> Gains {
    match r.ok(Command::GetGains) {
        Reply::Gains(g) => g,
        o => panic!("{o:?}"),
    }
}

#[test]
fn deceleration_and_damping_have_floors_and_gains_are_refused_while_moving() {
    let mut r = Rig::new();
    let g = gains(&mut r);
    for (bad, param) in [
        (
            Gains {
                deceleration: 1e-6,
                ..g
            },
            Param::Deceleration,
        ),
        (Gains { damping: 0.0, ..g }, Param::Damping),
        (
            Gains {
                sigma_threshold: 0.0,
                ..g
            },
            Param::SigmaThreshold,
        ),
    ] {
        assert_eq!(
            r.request(Command::SetGains(bad)),
            Err(Refusal::OutOfRange { param })
        );
    }
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([2.0, 0.0, 0.0, 0.0, 0.0, 0.0])),
    });
    r.run(100);
    assert_eq!(
        r.request(Command::SetGains(g)),
        Err(Refusal::WrongMode {
            mode: Mode::JointMove
        })
    );
    r.ok(Command::Stop);
    assert_eq!(
        r.request(Command::SetGains(g)),
        Err(Refusal::WrongMode {
            mode: Mode::Stopping
        })
    );
}

#[test]
fn a_persistent_bad_reading_is_reported_once_and_never_replaces_an_estop() {
    let mut r = Rig::new();
    let mut q = r.plant.positions();
    q[1] = f32::NAN;
    r.plant.set_positions(q);
    r.run(500);
    let faults = r
        .events
        .iter()
        .filter(|e| matches!(e, Event::Faulted { .. }))
        .count();
    assert_eq!(faults, 1);
    assert_eq!(r.ctl.fault(), Some(Fault::SensorFault { joint: 1 }));

    let mut r = Rig::new();
    r.ok(Command::EStop);
    let mut q = r.plant.positions();
    q[0] = f32::INFINITY;
    r.plant.set_positions(q);
    r.run(200);
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
}

#[test]
fn an_encoder_glitch_faults_as_a_sensor_fault() {
    let mut r = Rig::new();
    r.run(10);
    let mut q = r.plant.positions();
    q[3] += 0.5; // far more than 3.15 rad/s allows in 1 ms
    r.plant.set_positions(q);
    r.step();
    assert_eq!(
        r.ctl.pending_fault().or(r.ctl.fault()),
        Some(Fault::SensorFault { joint: 3 })
    );
}

#[test]
fn an_arm_outside_its_limits_can_be_driven_back_but_not_further_out() {
    let mut r = Rig::new();
    let Reply::Model(mut m) = r.ok(Command::GetModel) else {
        panic!()
    };
    // Narrow joint 0's limits so the arm is 0.1 rad above the upper one.
    m.limits[0].upper = model::READY[0] - 0.1;
    m.limits[0].lower = model::READY[0] - 1.0;
    r.ok(Command::SetModel(m));
    let back = near_ready([-0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let id = r.move_id(Command::MoveJoints { target: jv(&back) });
    keepalive(&mut r, 3000);
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    assert!((r.q()[0] - back[0]).abs() < 1e-3);
    // A target outside the limits is refused as before.
    assert_eq!(
        r.request(Command::MoveJoints {
            target: jv(&model::READY)
        }),
        Err(Refusal::JointOutOfLimits { joint: 0 })
    );
}

/// Stopped while still outside its range (a limit narrowed past it), a joint is held
/// where it stopped: before, the hold's target was clamped to the limit and the hold
/// pulled the joint there at the hold's gain after the operator's stop (0.62 rad in
/// 2 s here; at up to 1.4 rad/s on the simulator).
#[test]
fn an_arm_stopped_outside_its_limits_is_held_where_it_stopped() {
    let mut r = Rig::new();
    let Reply::Model(mut m) = r.ok(Command::GetModel) else {
        panic!()
    };
    m.limits[0].upper = model::READY[0] - 0.7;
    m.limits[0].lower = model::READY[0] - 1.5;
    r.ok(Command::SetModel(m));
    let back = near_ready([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let Reply::MovePlanned { move_id: id, .. } = r.ok(Command::MoveJointsScaled {
        target: jv(&back),
        scale: MotionScale {
            speed: 0.05,
            accel: 1.0,
        },
    }) else {
        panic!("not planned")
    };
    keepalive(&mut r, 600);
    let stopped = r.q()[0];
    assert!(
        stopped > model::READY[0] - 0.7 + 0.5,
        "at {stopped}: not outside the limit as the test means"
    );
    r.ok(Command::Stop);
    // The ramp (from 0.16 rad/s: under a millimetre), then the hold.
    let mut moved = 0.0_f32;
    for k in 0..2000 {
        if k % 100 == 0 {
            r.send(Command::Heartbeat);
        }
        r.step();
        moved = moved.max((r.q()[0] - stopped).abs());
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Stopped));
    assert!(moved < 0.01, "joint 0 moved {moved} rad after the stop");
    assert_eq!(r.state().mode, Mode::Hold);
}

#[test]
fn an_upload_may_narrow_the_hard_limits_but_never_widen_them() {
    let mut r = Rig::new();
    let Reply::Model(m) = r.ok(Command::GetModel) else {
        panic!()
    };
    let mut wide = m.clone();
    wide.limits[2].upper = f32::INFINITY;
    assert_eq!(
        r.request(Command::SetModel(wide)),
        Err(Refusal::InvalidModel(ModelError::WiderThanHardLimits {
            joint: 2
        }))
    );
    let mut fast = m.clone();
    fast.limits[4].velocity *= 2.0;
    assert_eq!(
        r.request(Command::SetModel(fast)),
        Err(Refusal::InvalidModel(ModelError::WiderThanHardLimits {
            joint: 4
        }))
    );
    let mut jerky = m.clone();
    jerky.limits[1].jerk = f32::INFINITY;
    assert_eq!(
        r.request(Command::SetModel(jerky)),
        Err(Refusal::InvalidModel(ModelError::Chain(
            chasles_wire::WireChainError::JerkLimit { joint: 1 }
        )))
    );
    let mut narrow = m.clone();
    narrow.limits[4].velocity *= 0.5;
    narrow.limits[4].acceleration *= 0.5;
    assert_eq!(r.ok(Command::SetModel(narrow)), Reply::Done);
}

#[test]
fn consecutive_missed_ticks_fault_and_a_single_one_does_not() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.5; DOF])),
    });
    r.run(50);
    // One missed tick: counted, tolerated.
    r.now += 1;
    r.step();
    r.run(5);
    assert_eq!(r.ctl.mode(), Mode::JointMove);
    // Five in a row: the loop cannot keep up — stop with a ramp and fault.
    r.now += 5;
    r.step();
    assert_eq!(r.ctl.pending_fault(), Some(Fault::Overrun));
    r.run_until(3000, |r| r.ctl.mode() == Mode::Faulted)
        .unwrap();
    assert_eq!(r.ctl.fault(), Some(Fault::Overrun));
}

#[test]
fn the_braking_cap_keeps_a_jog_inside_the_limits_that_a_naive_stop_would_leave() {
    // The plant's end stops lie beyond the model's limits, so leaving the limits shows.
    let mut r = Rig::new();
    let Reply::Model(mut m) = r.ok(Command::GetModel) else {
        panic!()
    };
    // Joint 0 (the base) has 0.3 rad to its upper limit.
    m.limits[0].upper = model::READY[0] + 0.3;
    r.ok(Command::SetModel(m.clone()));
    // Jog the tool about the base axis (world z) at speed, toward that limit.
    let jog = Command::Jog {
        twist: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 200,
    };
    let mut worst = f32::MIN;
    for _ in 0..20 {
        r.ok(jog.clone());
        for _ in 0..100 {
            r.step();
            worst = worst.max(r.q()[0] - m.limits[0].upper);
        }
    }
    assert!(worst <= 1e-3, "past the limit by {worst}");
    // The same approach without the cap — full speed until the limit, then the
    // hardest stop the joint can make (one-period look-ahead, as before) — runs into
    // the plant's end stop, past the limit.
    let upper = m.limits[0].upper;
    let (vmax, a) = (model::UR5_VELOCITY_LIMIT, m.limits[0].acceleration);
    let mut plant = chasles_firmware::Plant::<1>::new(
        [upper - 0.3],
        [-10.0],
        [upper + PLANT_END_STOP_MARGIN],
        2.0 * vmax,
        DT,
    );
    let mut v = 0f32;
    let mut naive_worst = f32::MIN;
    use chasles_firmware::hardware::JointIo;
    for _ in 0..2000 {
        let q = plant.read_positions().unwrap()[0];
        let want = if q + v * DT < upper { vmax } else { 0.0 };
        v = if want > v {
            (v + a * DT).min(want)
        } else {
            (v - a * DT).max(want)
        };
        plant.command_velocities(&[v]).unwrap();
        plant.advance();
        naive_worst = naive_worst.max(plant.read_positions().unwrap()[0] - upper);
    }
    assert!(naive_worst >= PLANT_END_STOP_MARGIN - 1e-4, "{naive_worst}");
}

/// A sensor still dead when its fault is cleared faults again at once: no motion runs
/// on the frozen positions (a jog was accepted and drove joint 4 blind 0.2 rad past
/// its limit into the end stop, when only the first bad reading faulted).
#[test]
fn a_sensor_fault_cleared_while_the_sensor_is_dead_faults_again() {
    let mut r = Rig::new();
    r.run(5);
    let mut q = r.plant.positions();
    q[5] = f32::NAN;
    r.plant.set_positions(q);
    r.run(3);
    let fault = Fault::SensorFault { joint: 5 };
    assert_eq!(r.ctl.fault(), Some(fault));
    assert_eq!(r.ok(Command::ClearFault { fault }), Reply::Done);
    r.run(2);
    assert_eq!(
        r.ctl.fault(),
        Some(fault),
        "faulted again on the next reading"
    );
    let jog = Command::Jog {
        twist: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 200,
    };
    assert_eq!(r.request(jog), Err(Refusal::Faulted { fault }));
    let start = r.plant.positions();
    r.run(500);
    assert!(r.ctl.commanded().iter().all(|v| *v == 0.0));
    assert_eq!(r.plant.positions()[..5], start[..5], "nothing moved");
    let faults = r
        .events
        .iter()
        .filter(|e| matches!(e, Event::Faulted { fault: f } if *f == fault))
        .count();
    assert_eq!(faults, 2, "once per occurrence: before and after the clear");
}

/// A sensor that dies while an e-stop is latched is reported once the e-stop is
/// cleared (it used to be never reported, and a jog then ran blind).
#[test]
fn a_sensor_that_died_during_an_estop_faults_when_the_estop_is_cleared() {
    let mut r = Rig::new();
    r.run(5);
    r.ok(Command::EStop);
    let mut q = r.plant.positions();
    q[2] = f32::NAN;
    r.plant.set_positions(q);
    r.run(10);
    assert_eq!(
        r.ctl.fault(),
        Some(Fault::EStop),
        "the e-stop is not replaced"
    );
    assert_eq!(
        r.ok(Command::ClearFault {
            fault: Fault::EStop
        }),
        Reply::Done
    );
    r.run(2);
    let fault = Fault::SensorFault { joint: 2 };
    assert_eq!(r.ctl.fault(), Some(fault));
    let jog = Command::Jog {
        twist: [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 1000,
    };
    assert_eq!(r.request(jog), Err(Refusal::Faulted { fault }));
}

/// `Stop` while a line waits for the arm to stop (`MoveLine` sent mid-move) cancels
/// the line: the stop ramps on and ends in hold, the line's move ends `Stopped`. It
/// used to answer `Done` and change nothing; the line started 478 ticks later.
#[test]
fn stop_cancels_a_line_waiting_for_the_arm_to_stop() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
    });
    r.run(300);
    let mut goal = pose_of(model::READY);
    goal.translation += chasles_core::Vec3::new(0.05, -0.05, 0.05);
    let line = match r.ok(Command::MoveLine {
        target: WirePose::from_pose(&goal),
        tolerance: tol(),
        scale: MotionScale::FULL,
    }) {
        Reply::MovePlanned { move_id, .. } => move_id,
        o => panic!("{o:?}"),
    };
    r.run(20);
    assert_eq!(r.ctl.mode(), Mode::Stopping);
    let before = r.ctl.commanded();
    assert_eq!(r.ok(Command::Stop), Reply::Done);
    assert_eq!(r.finished(line), Some(MoveStatus::Stopped));
    let mut rows = vec![before, r.ctl.commanded()];
    for _ in 0..40 {
        r.send(Command::Heartbeat);
        rows.extend(record_more(&mut r, 100));
        assert_ne!(r.ctl.mode(), Mode::PoseMove, "the cancelled line started");
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(r.speed() <= 1e-3, "at rest: {}", r.speed());
    assert!(
        worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3,
        "the stop ramped on"
    );
}

/// A model upload while holding against a push (hold commanding a velocity) is
/// refused `Busy` and changes nothing: switching to idle cut the velocity to zero in
/// one tick (−0.79 rad/s to 0, 78× a_max·dt), and narrowed limits would be narrower
/// than what the drives are doing (984× a_max·dt, measured). Once at rest it is taken.
#[test]
fn a_model_upload_is_refused_while_hold_pushes_back() {
    let mut r = Rig::new();
    let id = r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])),
    });
    keepalive(&mut r, 2000);
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    // Joint 1 pushed by 0.2 rad over 100 ms; hold pushes back.
    for _ in 0..100 {
        let mut q = r.plant.positions();
        q[1] += 2e-3;
        r.plant.set_positions(q);
        r.step();
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(r.speed() > 0.1, "hold pushes back: {}", r.speed());
    let Reply::Model(m) = r.ok(Command::GetModel) else {
        panic!("no model")
    };
    let before = r.snapshot();
    assert_eq!(r.request(Command::SetModel(m.clone())), Err(Refusal::Busy));
    assert_eq!(r.snapshot(), before);
    let mut rows = vec![r.ctl.commanded()];
    rows.extend(keepalive(&mut r, 3000));
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3);
    assert!(r.speed() <= 1e-4, "back at rest: {}", r.speed());
    assert_eq!(r.ok(Command::SetModel(m)), Reply::Done);
    assert_eq!(r.ctl.mode(), Mode::Idle);
}

/// A joint move that ends just short of a position limit follows its own stop: the
/// guard's braking cap credits the deceleration under way. The cap from zero
/// acceleration undercut it near the end, the command stepped down to the cap (50x
/// the jerk limit at 0.01 rad short) and the tracking error grew to 0.047 rad of the
/// 0.05 that faults.
#[test]
fn a_joint_move_ending_near_a_limit_is_not_cut_by_the_braking_cap() {
    let mut r = Rig::new();
    let upper = r.ctl.chain().limits()[0].upper;
    let mut target = model::READY;
    target[0] = upper - 0.01;
    let id = r.move_id(Command::MoveJoints {
        target: jv(&target),
    });
    let mut rows = vec![r.ctl.commanded()];
    let mut worst_tracking = 0f32;
    for _ in 0..40 {
        r.send(Command::Heartbeat);
        for _ in 0..100 {
            r.step();
            rows.push(r.ctl.commanded());
            worst_tracking = worst_tracking.max(r.ctl.tracking_error().unwrap_or(0.0));
        }
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    // The feed-forward is the reference's mean over each tick: the arm follows the
    // reference to 1e-4 rad (it led by 7e-4 while decelerating on the sample's own
    // velocity).
    assert!(worst_tracking <= 1e-4, "tracking error {worst_tracking}");
    let jerk = worst_jerk_ratio(&r, &rows);
    assert!(jerk <= 1.0 + 1e-2, "commanded jerk {jerk} of the limit");
}

/// When a line ends within its tolerance with the command still moving, the ramp into
/// hold is reported as hold and does not refuse the next move: one sent at once is
/// taken, planned from the state the ramp passes through (continuous).
#[test]
fn a_move_right_after_a_line_is_taken_while_it_settles() {
    let mut r = Rig::new();
    let mut goal = pose_of(model::READY);
    goal.translation += chasles_core::Vec3::new(0.12, -0.1, 0.08);
    goal.rotation *= chasles_core::so3::rot_z(0.3);
    let line = match r.ok(Command::MoveLine {
        target: WirePose::from_pose(&goal),
        tolerance: tol(),
        scale: MotionScale::FULL,
    }) {
        Reply::MovePlanned { move_id, .. } => move_id,
        other => panic!("{other:?}"),
    };
    let mut rows = vec![r.ctl.commanded()];
    let mut settling = false;
    while r.finished(line).is_none() && rows.len() < 6000 {
        if rows.len() % 100 == 0 {
            r.send(Command::Heartbeat);
        }
        r.step();
        rows.push(r.ctl.commanded());
    }
    assert_eq!(r.finished(line), Some(MoveStatus::Reached));
    settling |= r.speed() > 1e-4;
    assert_eq!(r.ctl.mode(), Mode::Hold);
    let next = near_ready([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]);
    r.move_id(Command::MoveJoints { target: jv(&next) });
    rows.push(r.ctl.commanded());
    rows.extend(keepalive(&mut r, 3000));
    assert!(
        settling,
        "the line ended still moving (the case under test)"
    );
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(worst_accel_ratio(&r, &rows) <= 1.0 + 1e-3);
    let jerk = worst_jerk_ratio(&r, &rows);
    assert!(jerk <= 1.0 + 1e-2, "commanded jerk {jerk} of the limit");
}
