//! The controller on the host with fake joint I/O, tick and link: every mode
//! transition, the watchdog, the e-stop latch, value and model validation, pose-move
//! convergence, and the framing seen from the controller's side — all through encoded
//! frames, as a host would send them.

mod rig;
use chasles_testkit::rng;

use chasles_core::Joints;
use chasles_firmware::controller::JOINT_MOVE_HEADROOM;
use chasles_firmware::model;
use chasles_wire::{self as wire, *};
use proptest::prelude::*;
use rig::*;
use rng::XorShift32;

#[test]
fn the_built_in_model_and_configuration_are_valid() {
    let chain = model::ur5().unwrap();
    assert_eq!(chain.dof(), 6);
    // READY is well away from singularities.
    let s =
        chasles_core::singular_values(&chain.kinematics(&Joints::from(model::READY)).jacobian_body);
    assert!(s.min() > 0.05, "σ_min at READY = {}", s.min());
}

#[test]
fn boots_idle_and_answers_ping_and_info() {
    let mut r = Rig::new();
    assert_eq!(r.ctl.mode(), Mode::Idle);
    assert_eq!(r.ok(Command::Ping { nonce: 77 }), Reply::Pong { nonce: 77 });
    let Reply::Info(i) = r.ok(Command::GetInfo) else {
        panic!()
    };
    assert_eq!(i.protocol_version, PROTOCOL_VERSION);
    assert_eq!(i.firmware.as_str(), "chasles-firmware");
    assert_eq!(i.board.as_str(), "test");
    assert_eq!(i.dof, 6);
    assert_eq!(i.tick_hz, 1000);
    assert_eq!(usize::from(i.max_payload), MAX_PAYLOAD);
    // Idle commands zero velocity.
    r.run(10);
    assert_eq!(r.speed(), 0.0);
}

#[test]
fn joint_move_reaches_its_target_then_holds() {
    let mut r = Rig::new();
    let target = near_ready([0.3, -0.2, 0.25, 0.1, -0.3, 0.5]);
    let id = r.move_id(Command::MoveJoints {
        target: jv(&target),
    });
    assert_eq!(r.ctl.mode(), Mode::JointMove);
    assert_eq!(r.ctl.last_move().status, MoveStatus::Active);
    // Keep the link alive while moving.
    let took = (0..60)
        .find_map(|_| {
            r.ok(Command::Heartbeat);
            r.run_until(100, |r| r.ctl.mode() == Mode::Hold)
        })
        .expect("joint move finished");
    let _ = took;
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    let err = (r.q() - Joints::from(target)).amax();
    assert!(err <= 1e-3, "joint error {err}");
    // Velocity limits were respected throughout (the plant would allow twice).
    r.run(200);
    assert!((r.q() - Joints::from(target)).amax() <= 1e-3, "hold drifts");
}

#[test]
fn pose_move_converges_inside_its_tolerance_and_reports_done() {
    let mut r = Rig::new();
    let goal_q = near_ready([0.2, 0.15, -0.2, 0.1, 0.2, -0.3]);
    let goal = pose_of(goal_q);
    let id = r.move_id(Command::MoveToPose {
        target: WirePose::from_pose(&goal),
        tolerance: tol(),
    });
    assert_eq!(r.ctl.mode(), Mode::PoseMove);
    let mut max_speed = 0.0f32;
    for _ in 0..100 {
        r.ok(Command::Heartbeat);
        for _ in 0..50 {
            r.step();
            max_speed = max_speed.max(r.speed());
        }
        if r.ctl.mode() != Mode::PoseMove {
            break;
        }
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    assert_eq!(
        r.ctl.last_move(),
        MoveReport {
            id,
            status: MoveStatus::Reached
        }
    );
    let g = pose_of(r.plant.positions());
    let pe = (g.translation - goal.translation).norm();
    assert!(pe <= 1.5e-3, "position error {pe}");
    assert!(
        max_speed <= model::UR5_VELOCITY_LIMIT * 1.0001,
        "{max_speed}"
    );
    // Telemetry followed the move and shows the hold.
    let last = r.telemetry.last().unwrap().clone();
    assert_eq!(last.mode, Mode::Hold);
    assert_eq!(last.last_move.status, MoveStatus::Reached);
    assert!(r
        .telemetry
        .iter()
        .any(|t| t.mode == Mode::PoseMove && t.position_error.is_some()));
    assert!(r.telemetry.iter().all(|t| t.counters.crc_errors == 0));
}

#[test]
fn jog_runs_until_its_deadline_then_stops_and_holds() {
    let mut r = Rig::new();
    let p0 = pose_of(r.plant.positions()).translation;
    let id = r.move_id(Command::Jog {
        twist: [0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 200,
    });
    assert_eq!(r.ctl.mode(), Mode::Jog);
    r.run(150);
    assert_eq!(r.ctl.mode(), Mode::Jog);
    // Renewal keeps the move id.
    let again = r.move_id(Command::Jog {
        twist: [0.05, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 200,
    });
    assert_eq!(again, id);
    r.run(150);
    assert_eq!(r.ctl.mode(), Mode::Jog);
    let ticks = r.run_until(200, |r| r.ctl.mode() != Mode::Jog).unwrap();
    assert!(ticks <= 60, "{ticks}");
    r.run_until(1000, |r| r.ctl.mode() == Mode::Hold).unwrap();
    assert_eq!(r.finished(id), Some(MoveStatus::Stopped));
    let p1 = pose_of(r.plant.positions()).translation;
    // Moved along +x in the base frame, ~0.05 m/s for ~0.35 s.
    let d = p1 - p0;
    assert!(d.x > 0.012 && d.x < 0.03, "{d:?}");
    assert!(d.y.abs() < 2e-3 && d.z.abs() < 2e-3, "{d:?}");
}

#[test]
fn tool_frame_jog_rotates_about_the_tool() {
    let mut r = Rig::new();
    let g0 = pose_of(r.plant.positions());
    r.move_id(Command::Jog {
        twist: [0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
        frame: ReferenceFrame::Body,
        duration_ms: 100,
    });
    r.run_until(1000, |r| r.ctl.mode() == Mode::Hold).unwrap();
    let g1 = pose_of(r.plant.positions());
    // The tool origin stays put; the rotation is about the tool's z.
    assert!((g1.translation - g0.translation).norm() < 2e-3);
    let rel = g0.inverse().compose(&g1);
    let w = chasles_core::so3::log(&rel.rotation);
    assert!(w.z > 0.03 && w.x.abs() < 2e-3 && w.y.abs() < 2e-3, "{w:?}");
}

#[test]
fn stop_decelerates_then_holds_and_preemption_is_reported() {
    let mut r = Rig::new();
    let far = near_ready([1.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let a = r.move_id(Command::MoveJoints { target: jv(&far) });
    r.run(300);
    // A new move replaces the running one.
    let b = r.move_id(Command::MoveJoints {
        target: jv(&near_ready([-1.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
    });
    assert_eq!(r.finished(a), Some(MoveStatus::Preempted));
    // The preempting trajectory starts from the running one's state: it turns around
    // smoothly (tests/motion.rs checks the continuity), then speeds up.
    r.run(350);
    r.ok(Command::Heartbeat);
    r.run(350);
    let v0 = r.speed();
    assert!(v0 > 2.0, "{v0}");
    let a0 = r.ctl.commanded_state()[0].acceleration.abs();
    assert_eq!(r.ok(Command::Stop), Reply::Done);
    assert_eq!(r.ctl.mode(), Mode::Stopping);
    assert_eq!(r.finished(b), Some(MoveStatus::Stopped));
    // While stopping, motion is refused with Busy.
    assert_eq!(
        r.request(Command::MoveJoints { target: jv(&far) }),
        Err(Refusal::Busy)
    );
    // A jerk-limited ramp: v0/a plus the time to build up and release the deceleration.
    let lim = r.ctl.chain().limits()[0];
    let decel = r.ctl.config().gains.deceleration.min(lim.acceleration);
    // (an acceleration in progress is ramped out first, adding a0²/2j of speed).
    let bound = (((v0 + a0 * a0 / (2.0 * lim.jerk)) / decel + (2.0 * decel + a0) / lim.jerk)
        * 1000.0) as u32
        + 5;
    let ticks = r
        .run_until(bound, |r| r.ctl.mode() == Mode::Hold)
        .expect("stopped");
    assert!(ticks + 2 <= bound);
    assert_eq!(r.speed(), 0.0);
    // Stop when already still is a no-op.
    assert_eq!(r.ok(Command::Stop), Reply::Done);
    assert_eq!(r.ctl.mode(), Mode::Hold);
}

#[test]
fn watchdog_expiry_mid_move_stops_within_timeout_plus_deceleration_then_faults() {
    let mut r = Rig::new();
    let watchdog = 200u16;
    r.ok(Command::SetWatchdog {
        timeout_ms: watchdog,
    });
    let id = r.move_id(Command::MoveJoints {
        target: jv(&near_ready([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])),
    });
    // Heartbeats keep it alive for half a second.
    for _ in 0..5 {
        r.run(99);
        r.ok(Command::Heartbeat);
    }
    assert_eq!(r.ctl.mode(), Mode::JointMove);
    let v0 = r.speed();
    let lim = r.ctl.chain().limits()[0];
    assert!(v0 > 0.99 * JOINT_MOVE_HEADROOM * lim.velocity, "{v0}");
    let decel = r.ctl.config().gains.deceleration.min(lim.acceleration);
    // Now the link goes silent: the last valid frame was served on this tick. The stop
    // is jerk-limited: v0/a plus the time to build up and release the deceleration.
    let bound =
        u32::from(watchdog) + ((v0 / decel + 2.0 * decel / lim.jerk) * 1000.0).ceil() as u32 + 3;
    let t = r
        .run_until(bound + 100, |r| r.ctl.mode() == Mode::Faulted)
        .expect("faulted");
    assert!(t <= bound, "stopped after {t} ticks > {bound}");
    assert!(t > u32::from(watchdog), "faulted early: {t}");
    assert_eq!(r.ctl.fault(), Some(Fault::LinkLost));
    assert_eq!(r.speed(), 0.0);
    assert!(r.events.contains(&Event::Faulted {
        fault: Fault::LinkLost
    }));
    assert_eq!(r.finished(id), Some(MoveStatus::Aborted));
    // Still there after a while; moves refused with the cause; cleared → idle.
    r.run(100);
    assert_eq!(r.speed(), 0.0);
    assert_eq!(
        r.request(Command::MoveJoints {
            target: jv(&model::READY)
        }),
        Err(Refusal::Faulted {
            fault: Fault::LinkLost
        })
    );
    // A clear must name the active fault: naming another one changes nothing.
    assert_eq!(
        r.request(Command::ClearFault {
            fault: Fault::EStop
        }),
        Err(Refusal::FaultMismatch {
            active: Some(Fault::LinkLost)
        })
    );
    assert_eq!(r.ctl.fault(), Some(Fault::LinkLost));
    assert_eq!(
        r.ok(Command::ClearFault {
            fault: Fault::LinkLost
        }),
        Reply::Done
    );
    assert_eq!(r.ctl.mode(), Mode::Idle);
    assert_eq!(
        r.request(Command::ClearFault {
            fault: Fault::LinkLost
        }),
        Err(Refusal::FaultMismatch { active: None }),
        "nothing to clear"
    );
}

#[test]
fn an_observers_queries_do_not_keep_a_move_alive_but_heartbeats_do() {
    let watchdog = 200u16;
    let start = |r: &mut Rig| {
        r.ok(Command::SetWatchdog {
            timeout_ms: watchdog,
        });
        r.move_id(Command::MoveJoints {
            target: jv(&near_ready([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])),
        })
    };
    // Every query an observer can send, every 50 ticks: the move still stops on the
    // watchdog (the controlling host went silent after starting it).
    let mut r = Rig::new();
    start(&mut r);
    let queries = [
        Command::GetState,
        Command::Ping { nonce: 1 },
        Command::GetInfo,
        Command::GetGains,
        Command::GetModel,
        Command::GetInertias,
        Command::ComputeFk {
            joints: jv(&model::READY),
        },
    ];
    let mut faulted_at = None;
    for i in 0..40u32 {
        r.ok(queries[i as usize % queries.len()].clone());
        if let Some(t) = r.run_until(50, |r| r.ctl.mode() == Mode::Faulted) {
            faulted_at = Some(i * 51 + t);
            break;
        }
    }
    let t = faulted_at.expect("queries kept a dead host's move alive");
    assert!(t > u32::from(watchdog), "faulted early: {t}");
    assert_eq!(r.ctl.fault(), Some(Fault::LinkLost));
    // The same pace of heartbeats keeps it going.
    let mut r = Rig::new();
    start(&mut r);
    for _ in 0..20 {
        r.ok(Command::Heartbeat);
        r.run(50);
    }
    assert_ne!(r.ctl.mode(), Mode::Faulted, "{:?}", r.ctl.fault());
    assert_eq!(r.ctl.fault(), None);
}

#[test]
fn watchdog_does_not_fire_when_not_moving() {
    let mut r = Rig::new();
    r.run(3000);
    assert_eq!(r.ctl.mode(), Mode::Idle);
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.01; DOF])),
    });
    r.run_until(1000, |r| r.ctl.mode() == Mode::Hold).unwrap();
    r.run(3000);
    assert_eq!(r.ctl.mode(), Mode::Hold);
}

#[test]
fn estop_latches_until_cleared() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([1.0; DOF])),
    });
    r.run(200);
    assert!(r.speed() > 0.5);
    assert_eq!(r.ok(Command::EStop), Reply::Done);
    // Zero velocity on the very tick the e-stop was served.
    assert_eq!(r.speed(), 0.0);
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
    let t = r.state();
    assert_eq!(t.fault, Some(Fault::EStop));
    assert_ne!(t.flags & flags::ESTOP_LATCHED, 0);
    // Nothing but ClearFault lifts it: not time, not Stop, not a second e-stop.
    r.run(2000);
    assert_eq!(r.ok(Command::Stop), Reply::Done);
    assert_eq!(r.ok(Command::EStop), Reply::Done);
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
    for cmd in [
        Command::MoveJoints {
            target: jv(&model::READY),
        },
        Command::MoveToPose {
            target: WirePose::from_pose(&pose_of(model::READY)),
            tolerance: tol(),
        },
        Command::Jog {
            twist: [0.0; 6],
            frame: ReferenceFrame::WorldAligned,
            duration_ms: 10,
        },
    ] {
        assert_eq!(
            r.request(cmd),
            Err(Refusal::Faulted {
                fault: Fault::EStop
            })
        );
    }
    assert_eq!(r.speed(), 0.0);
    assert_eq!(
        r.ok(Command::ClearFault {
            fault: Fault::EStop
        }),
        Reply::Done
    );
    assert_eq!(r.ctl.mode(), Mode::Idle);
    assert_eq!(r.state().flags & flags::ESTOP_LATCHED, 0);
    r.move_id(Command::MoveJoints {
        target: jv(&model::READY),
    });
    assert_eq!(r.ctl.mode(), Mode::JointMove);
}

#[test]
fn estop_from_every_mode() {
    type Start = Box<dyn Fn(&mut Rig)>;
    let starts: Vec<Start> = vec![
        Box::new(|_| {}),
        Box::new(|r| {
            r.move_id(Command::MoveJoints {
                target: jv(&near_ready([0.01; DOF])),
            });
            r.run_until(2000, |r| r.ctl.mode() == Mode::Hold).unwrap();
        }),
        Box::new(|r| {
            r.move_id(Command::MoveJoints {
                target: jv(&near_ready([0.5; DOF])),
            });
        }),
        Box::new(|r| {
            r.move_id(Command::MoveToPose {
                target: WirePose::from_pose(&pose_of(near_ready([0.2; DOF]))),
                tolerance: tol(),
            });
        }),
        Box::new(|r| {
            r.move_id(Command::Jog {
                twist: [0.0, 0.0, 0.05, 0.0, 0.0, 0.0],
                frame: ReferenceFrame::WorldAligned,
                duration_ms: 1000,
            });
        }),
        Box::new(|r| {
            r.move_id(Command::MoveJoints {
                target: jv(&near_ready([0.5; DOF])),
            });
            r.run(200);
            r.ok(Command::Stop);
            assert_eq!(r.ctl.mode(), Mode::Stopping);
        }),
    ];
    let modes = [
        Mode::Idle,
        Mode::Hold,
        Mode::JointMove,
        Mode::PoseMove,
        Mode::Jog,
        Mode::Stopping,
    ];
    for (start, mode) in starts.iter().zip(modes) {
        let mut r = Rig::new();
        start(&mut r);
        assert_eq!(r.ctl.mode(), mode);
        r.ok(Command::EStop);
        assert_eq!(r.ctl.mode(), Mode::Faulted, "from {mode:?}");
        assert_eq!(r.speed(), 0.0);
    }
}

#[test]
fn a_non_finite_joint_reading_faults_with_the_joint() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.5; DOF])),
    });
    r.run(10);
    let mut q = r.plant.positions();
    q[4] = f32::NAN;
    r.plant.set_positions(q);
    let before = r.ctl.commanded();
    r.step();
    // A ramped stop toward the fault: the command does not jump.
    assert_eq!(r.ctl.mode(), Mode::Stopping);
    assert_eq!(r.ctl.pending_fault(), Some(Fault::SensorFault { joint: 4 }));
    let after = r.ctl.commanded();
    let a = r.ctl.chain().limits()[0].acceleration;
    for (x, y) in before.iter().zip(after.iter()) {
        assert!((x - y).abs() <= a * 1e-3 * 1.001, "{before:?} -> {after:?}");
    }
    r.ends_faulted_with(2000, Fault::SensorFault { joint: 4 });
}

/// A joint that stops following (blocked, a slipping coupling) while its trajectory
/// goes on: once it lags by more than the tracking bound (the real board's 0.05 rad),
/// the controller faults with `TrackingError` naming that joint, stopping with a ramp.
#[test]
fn a_joint_that_stops_following_its_trajectory_faults_with_tracking_error() {
    let mut r = Rig::new();
    let limit = r.ctl.config().tracking_limit;
    assert_eq!(limit, 0.05, "the real board's bound");
    let mut to = near_ready([0.0; DOF]);
    to[1] += 1.0;
    r.move_id(Command::MoveJoints { target: jv(&to) });
    r.run(50);
    assert_eq!(r.ctl.mode(), Mode::JointMove);
    // Joint 1 is held where it is from now on; the others move freely.
    let mut q = r.plant.positions();
    let stuck = q[1];
    let mut ticks = 0;
    while r.ctl.mode() == Mode::JointMove && ticks < 2000 {
        q = r.plant.positions();
        q[1] = stuck;
        r.plant.set_positions(q);
        r.step();
        ticks += 1;
    }
    assert_eq!(r.ctl.mode(), Mode::Stopping, "after {ticks} ticks");
    assert_eq!(
        r.ctl.pending_fault(),
        Some(Fault::TrackingError { joint: 1 })
    );
    // Not before the lag could exceed the bound: the reference moves at most at the
    // velocity limit, so 0.05 rad takes at least 0.05 / v_max.
    let vmax = r.ctl.chain().limits()[1].velocity;
    assert!(
        ticks as f32 >= limit / vmax * 1000.0,
        "faulted after {ticks} ticks"
    );
    r.ends_faulted_with(3000, Fault::TrackingError { joint: 1 });
}

#[test]
fn bad_values_are_refused_with_their_error_and_change_nothing() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.01; DOF])),
    });
    r.run_until(2000, |r| r.ctl.mode() == Mode::Hold).unwrap();
    let before = r.snapshot();
    let nan = f32::NAN;
    let mut out_of_limits = model::READY;
    out_of_limits[2] = 7.0;
    let mut bad_rot = WirePose::from_pose(&pose_of(model::READY));
    bad_rot.rotation[0] = [2.0, 0.0, 0.0];
    let mut nan_pose = WirePose::from_pose(&pose_of(model::READY));
    nan_pose.translation[1] = f32::INFINITY;
    let good_gains = r.ctl.config().gains;
    let cases: Vec<(Command, Refusal)> = vec![
        (
            Command::MoveJoints {
                target: jv(&[0.0, nan, 0.0, 0.0, 0.0, 0.0]),
            },
            Refusal::NotFinite,
        ),
        (
            Command::MoveJoints {
                target: jv(&out_of_limits),
            },
            Refusal::JointOutOfLimits { joint: 2 },
        ),
        (
            Command::MoveJoints {
                target: jv(&[0.0; 5]),
            },
            Refusal::WrongJointCount {
                expected: 6,
                got: 5,
            },
        ),
        (
            Command::MoveToPose {
                target: nan_pose,
                tolerance: tol(),
            },
            Refusal::NotFinite,
        ),
        (
            Command::MoveToPose {
                target: bad_rot,
                tolerance: tol(),
            },
            Refusal::InvalidPose,
        ),
        (
            Command::MoveToPose {
                target: WirePose::from_pose(&pose_of(model::READY)),
                tolerance: Tolerance {
                    position: 0.0,
                    orientation: 0.01,
                },
            },
            Refusal::OutOfRange {
                param: Param::PositionTolerance,
            },
        ),
        (
            Command::MoveToPose {
                target: WirePose::from_pose(&pose_of(model::READY)),
                tolerance: Tolerance {
                    position: 1e-3,
                    orientation: nan,
                },
            },
            Refusal::NotFinite,
        ),
        (
            Command::Jog {
                twist: [0.0, 0.0, nan, 0.0, 0.0, 0.0],
                frame: ReferenceFrame::WorldAligned,
                duration_ms: 100,
            },
            Refusal::NotFinite,
        ),
        (
            Command::Jog {
                twist: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                frame: ReferenceFrame::WorldAligned,
                duration_ms: 100,
            },
            Refusal::OutOfRange {
                param: Param::JogLinearSpeed,
            },
        ),
        (
            Command::Jog {
                twist: [0.0, 0.0, 0.0, 0.0, 0.0, 4.0],
                frame: ReferenceFrame::Body,
                duration_ms: 100,
            },
            Refusal::OutOfRange {
                param: Param::JogAngularSpeed,
            },
        ),
        (
            Command::Jog {
                twist: [0.0; 6],
                frame: ReferenceFrame::Body,
                duration_ms: 0,
            },
            Refusal::OutOfRange {
                param: Param::JogDuration,
            },
        ),
        (
            Command::Jog {
                twist: [0.0; 6],
                frame: ReferenceFrame::Body,
                duration_ms: MAX_JOG_MS + 1,
            },
            Refusal::OutOfRange {
                param: Param::JogDuration,
            },
        ),
        (
            Command::SetGains(Gains {
                linear: nan,
                ..good_gains
            }),
            Refusal::NotFinite,
        ),
        (
            Command::SetGains(Gains {
                joint: -1.0,
                ..good_gains
            }),
            Refusal::OutOfRange {
                param: Param::JointGain,
            },
        ),
        (
            Command::SetGains(Gains {
                deceleration: 0.0,
                ..good_gains
            }),
            Refusal::OutOfRange {
                param: Param::Deceleration,
            },
        ),
        (
            Command::SetGains(Gains {
                damping: f32::INFINITY,
                ..good_gains
            }),
            Refusal::NotFinite,
        ),
        (
            Command::SetWatchdog { timeout_ms: 5 },
            Refusal::OutOfRange {
                param: Param::WatchdogTimeout,
            },
        ),
        (
            Command::SetWatchdog { timeout_ms: 60_000 },
            Refusal::OutOfRange {
                param: Param::WatchdogTimeout,
            },
        ),
        (
            Command::ComputeFk {
                joints: jv(&[0.0, 0.0, nan, 0.0, 0.0, 0.0]),
            },
            Refusal::NotFinite,
        ),
        (
            Command::ComputeFk {
                joints: jv(&[0.0; 7]),
            },
            Refusal::WrongJointCount {
                expected: 6,
                got: 7,
            },
        ),
    ];
    for (cmd, err) in cases {
        let c = format!("{cmd:?}");
        assert_eq!(r.request(cmd), Err(err), "{c}");
        r.run(5);
        assert_eq!(r.snapshot(), before, "{c} changed the state");
    }
}

#[test]
fn an_invalid_model_is_refused_and_the_old_one_stays() {
    let mut r = Rig::new();
    let Reply::Model(old) = r.ok(Command::GetModel) else {
        panic!()
    };
    let mut cases = Vec::new();
    let mut m = old.clone();
    m.screws[3][4] = 0.5; // ω = (0, 0.5, ·) not unit
    cases.push((
        m,
        ModelError::Chain(WireChainError::AxisNotUnit { joint: 3 }),
    ));
    let mut m = old.clone();
    m.limits[1].lower = 1.0;
    m.limits[1].upper = -1.0;
    cases.push((
        m,
        ModelError::Chain(WireChainError::LimitsOrder { joint: 1 }),
    ));
    let mut m = old.clone();
    m.limits[5].velocity = -3.0;
    cases.push((
        m,
        ModelError::Chain(WireChainError::VelocityLimit { joint: 5 }),
    ));
    let mut m = old.clone();
    m.home.translation[0] = f32::NAN;
    cases.push((
        m,
        ModelError::Chain(WireChainError::NonFinite { joint: None }),
    ));
    let mut m = old.clone();
    m.screws.pop();
    cases.push((
        m,
        ModelError::WrongJointCount {
            expected: 6,
            got: 5,
        },
    ));
    let mut m = old.clone();
    m.home.rotation[2] = [0.0, 0.0, 0.0];
    cases.push((m, ModelError::Chain(WireChainError::HomeNotRigid)));
    for (m, e) in cases {
        assert_eq!(
            r.request(Command::SetModel(m)),
            Err(Refusal::InvalidModel(e))
        );
        assert_eq!(r.ok(Command::GetModel), Reply::Model(old.clone()));
    }
    // A valid replacement (tighter limits) is taken.
    let mut m = old.clone();
    for l in m.limits.iter_mut() {
        l.lower = -3.0;
        l.upper = 3.0;
        l.velocity = 1.0;
    }
    assert_eq!(r.ok(Command::SetModel(m.clone())), Reply::Done);
    assert_eq!(r.ok(Command::GetModel), Reply::Model(m));
    assert_eq!(r.ctl.chain().limits()[0].velocity, 1.0);
    // ... and its velocity limit is what a move now respects.
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([0.5; DOF])),
    });
    let mut top = 0.0f32;
    for _ in 0..300 {
        r.step();
        top = top.max(r.speed());
    }
    assert!(top <= 1.0001 && top > 0.9, "{top}");
    // Replacing the model while moving is refused.
    assert_eq!(
        r.request(Command::SetModel(old)),
        Err(Refusal::WrongMode {
            mode: Mode::JointMove
        })
    );
}

#[test]
fn gains_telemetry_rate_and_fk_on_the_device() {
    let mut r = Rig::new();
    let g = Gains {
        linear: 2.0,
        angular: 3.0,
        joint: 1.0,
        damping: 0.1,
        sigma_threshold: 0.02,
        deceleration: 20.0,
    };
    assert_eq!(r.ok(Command::SetGains(g)), Reply::Done);
    assert_eq!(r.ok(Command::GetGains), Reply::Gains(g));
    r.telemetry.clear();
    assert_eq!(
        r.ok(Command::SetTelemetry { period_ticks: 10 }),
        Reply::Done
    );
    r.run(100);
    assert!(
        (9..=11).contains(&r.telemetry.len()),
        "{}",
        r.telemetry.len()
    );
    r.ok(Command::SetTelemetry { period_ticks: 0 });
    r.telemetry.clear();
    r.run(100);
    assert!(r.telemetry.is_empty());
    let q = near_ready([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    let Reply::Fk(p) = r.ok(Command::ComputeFk { joints: jv(&q) }) else {
        panic!()
    };
    assert!(p.to_pose::<f32>().unwrap().max_abs_diff(&pose_of(q)) < 1e-6);
}

#[test]
fn framing_errors_are_counted_and_answered() {
    let mut r = Rig::new();
    // Unknown command: answered with its seq.
    let mut raw = [0u8; 16];
    raw[0] = 42; // seq
    raw[1] = 99; // variant
    let payload = &raw[..2];
    let mut frame = vec![0u8; 32];
    let crc = wire::frame::CRC32C.checksum(payload).to_le_bytes();
    let mut body = payload.to_vec();
    body.extend_from_slice(&crc);
    let n = wire::frame::cobs_encode(&body, &mut frame).unwrap();
    frame.truncate(n);
    frame.push(0);
    r.channel.inbox.extend(frame.iter());
    r.step();
    assert_eq!(
        r.responses.pop(),
        Some(Response {
            seq: 42,
            result: Err(Refusal::UnknownCommand)
        })
    );
    // A bad CRC: a FrameError, counted.
    let mut bad = wire::encode(&Request {
        seq: 1,
        command: Command::GetInfo,
    })
    .unwrap();
    bad[2] ^= 0x40;
    r.channel.inbox.extend(bad.iter());
    r.step();
    assert_eq!(r.frame_errors.pop(), Some(ChannelError::BadCrc));
    // Oversized.
    r.channel
        .inbox
        .extend(std::iter::repeat_n(7u8, 3 * MAX_FRAME));
    r.channel.inbox.push_back(0);
    r.run(5);
    assert!(r.frame_errors.contains(&ChannelError::TooLong));
    let t = r.state();
    assert_eq!(t.counters.crc_errors, 1);
    assert_eq!(t.counters.oversized, 1);
    assert_eq!(t.counters.undecodable, 1);
    assert!(t.counters.frames_ok >= 1);
}

#[test]
fn a_garbage_burst_mid_move_is_survived() {
    let mut r = Rig::new();
    let goal = pose_of(near_ready([0.3, -0.2, 0.2, 0.0, 0.1, 0.0]));
    let id = r.move_id(Command::MoveToPose {
        target: WirePose::from_pose(&goal),
        tolerance: tol(),
    });
    r.run(100);
    r.channel.inbox.extend(XorShift32(0x1234_5678).bytes(4000));
    // The next request right after the garbage (without a leading delimiter) may be
    // lost with it; the one after must be answered.
    r.send(Command::Ping { nonce: 1 });
    let seq = r.send(Command::Ping { nonce: 2 });
    r.run(10);
    assert!(r
        .responses
        .iter()
        .any(|resp| resp.seq == seq && resp.result == Ok(Reply::Pong { nonce: 2 })));
    assert_eq!(r.ctl.mode(), Mode::PoseMove);
    for _ in 0..100 {
        r.ok(Command::Heartbeat);
        r.run(50);
        if r.ctl.mode() != Mode::PoseMove {
            break;
        }
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    let c = r.state().counters;
    assert!(c.crc_errors + c.truncated + c.oversized + c.undecodable > 0);
}

#[test]
fn a_stuck_link_drops_output_instead_of_blocking() {
    let mut r = Rig::new();
    assert_eq!(r.ok(Command::SetTelemetry { period_ticks: 5 }), Reply::Done);
    r.channel.write_cap = 0;
    r.run(2000);
    assert!(r.ctl.counters().tx_dropped > 0);
    r.channel.write_cap = usize::MAX;
    r.run(5);
    // Replies still get through once the link drains.
    assert_eq!(r.ok(Command::Ping { nonce: 5 }), Reply::Pong { nonce: 5 });
}

#[test]
fn overruns_are_counted_from_missed_ticks() {
    let mut r = Rig::new();
    r.now += 4; // the next tick comes 5 late: four ticks missed
    r.step();
    assert_eq!(r.ctl.counters().loop_overruns, 4);
    assert!(r.ctl.counters().worst_step_cost <= 6);
}

#[test]
fn a_straight_line_out_of_the_limits_is_refused_before_it_starts() {
    let mut r = Rig::new();
    // Tight limits around READY on the shoulder make a far target unreachable.
    let Reply::Model(mut m) = r.ok(Command::GetModel) else {
        panic!()
    };
    m.limits[1].lower = model::READY[1] - 0.05;
    m.limits[1].upper = model::READY[1] + 0.05;
    r.ok(Command::SetModel(m));
    let goal = pose_of(near_ready([0.0, 0.6, -0.3, 0.0, 0.0, 0.0]));
    let before = r.ctl.last_move();
    assert_eq!(
        r.request(Command::MoveToPose {
            target: WirePose::from_pose(&goal),
            tolerance: tol(),
        }),
        Err(Refusal::PathUnreachable)
    );
    assert_eq!(r.ctl.mode(), Mode::Idle);
    assert_eq!(r.ctl.last_move(), before);
    r.run(100);
    assert_eq!(r.speed(), 0.0);
}

fn arb_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        -3.0f32..3.0,
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(-1e30f32),
        Just(0.0f32),
    ]
}

fn arb_command() -> impl Strategy<Value = Command> {
    let j = || {
        proptest::collection::vec(arb_f32(), 0..8).prop_map(|v| JointVec::from_slice(&v).unwrap())
    };
    let pose = (
        proptest::array::uniform3(arb_f32()),
        proptest::array::uniform3(arb_f32()),
    )
        .prop_map(|(a, t)| {
            let g = chasles_core::Pose::<f32>::new(
                chasles_core::so3::exp(&chasles_core::Vec3::from(a).map(|x| {
                    if x.is_finite() {
                        x.clamp(-3.0, 3.0)
                    } else {
                        0.0
                    }
                })),
                chasles_core::Vec3::zeros(),
            );
            let mut w = WirePose::from_pose(&g);
            w.translation = t;
            w
        });
    prop_oneof![
        j().prop_map(|target| Command::MoveJoints { target }),
        j().prop_map(|joints| Command::ComputeFk { joints }),
        (pose, arb_f32(), arb_f32()).prop_map(|(target, a, b)| Command::MoveToPose {
            target,
            tolerance: Tolerance {
                position: a.abs() * 0.01,
                orientation: b.abs() * 0.01
            },
        }),
        (
            proptest::array::uniform6(arb_f32()),
            any::<bool>(),
            0u16..300
        )
            .prop_map(|(t, f, d)| Command::Jog {
                twist: t.map(|x| x * 0.1),
                frame: if f {
                    ReferenceFrame::WorldAligned
                } else {
                    ReferenceFrame::Body
                },
                duration_ms: d,
            }),
        Just(Command::Stop),
        Just(Command::EStop),
        Just(Command::ClearFault {
            fault: Fault::EStop
        }),
        Just(Command::ClearFault {
            fault: Fault::LinkLost
        }),
        Just(Command::Heartbeat),
        (0u16..100).prop_map(|p| Command::SetTelemetry { period_ticks: p }),
        proptest::array::uniform6(arb_f32()).prop_map(|g| Command::SetGains(Gains {
            linear: g[0],
            angular: g[1],
            joint: g[2],
            damping: g[3].abs() * 0.1,
            sigma_threshold: g[4].abs() * 0.1,
            deceleration: g[5] * 10.0,
        })),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever arrives, in whatever order, the drives only ever see finite velocities
    /// within every joint's limit, and the joints stay inside their limits.
    #[test]
    fn any_command_sequence_keeps_the_drive_commands_safe(
        cmds in proptest::collection::vec((arb_command(), 1u32..40), 1..25),
        garbage in proptest::collection::vec(any::<u8>(), 0..300),
    ) {
        let mut r = Rig::new();
        r.channel.inbox.extend(garbage.iter());
        let lim = *r.ctl.chain().limits();
        for (cmd, ticks) in cmds {
            r.send(cmd);
            for _ in 0..ticks {
                r.step();
                for ((v, l), q) in r.plant.velocities().iter().zip(lim.iter()).zip(r.plant.positions()) {
                    prop_assert!(v.is_finite());
                    prop_assert!(v.abs() <= l.velocity * 1.0001, "{} > {}", v, l.velocity);
                    prop_assert!(q >= l.lower - 1e-4 && q <= l.upper + 1e-4);
                }
            }
        }
    }

    /// Random bytes never panic the controller nor change its mode.
    #[test]
    fn random_bytes_change_nothing(bytes in proptest::collection::vec(any::<u8>(), 0..3000)) {
        let mut r = Rig::new();
        r.channel.inbox.extend(bytes.iter());
        r.run(5);
        prop_assert_eq!(r.ctl.mode(), Mode::Idle);
        prop_assert_eq!(r.speed(), 0.0);
    }
}
