//! The review's hazards on the controller, each reproduced: a late retry, a jog that
//! preempts a move, late ticks, a Cartesian jog's stop, a combined jog into narrowed
//! limits, and limits too small to stop with. All but the preemption failed on the
//! controller before the fixes (figures in the comments).

mod rig;

use chasles_wire::{self as wire, *};
use rig::*;

/// A copy of a `ClearFault` that arrives after its reply was forgotten is refused, not
/// executed: before, copy 3 of one `chasles clear` arriving at 2.21 s cleared an e-stop
/// another operator latched at 0.70 s.
#[test]
fn a_late_retry_is_refused_and_never_runs_again() {
    let mut r = Rig::new();
    r.ok(Command::EStop);
    let clear = Command::ClearFault {
        fault: Fault::EStop,
    };
    assert_eq!(request_seq(&mut r, 900, clear.clone()), Ok(Reply::Done));
    // Another operator e-stops; the first copy's retry comes after the reply's TTL.
    r.run(700);
    r.ok(Command::EStop);
    r.run(wire::REPLY_TTL_MS + 100);
    assert_eq!(
        request_seq(&mut r, 900, clear.clone()),
        Err(Refusal::StaleRetry)
    );
    assert_eq!(
        r.ctl.fault(),
        Some(Fault::EStop),
        "the late copy cleared it"
    );
    // Pushed out of the reply cache by newer requests, within the TTL: the same.
    assert_eq!(request_seq(&mut r, 901, clear.clone()), Ok(Reply::Done));
    for k in 0..(chasles_firmware::controller::REPLY_SLOTS as u32 + 2) {
        r.ok(Command::SetWatchdog {
            timeout_ms: 400 + k as u16,
        });
    }
    r.ok(Command::EStop);
    assert_eq!(request_seq(&mut r, 901, clear), Err(Refusal::StaleRetry));
    assert_eq!(r.ctl.fault(), Some(Fault::EStop));
    println!(
        "figure: late retry: a ClearFault copy {} ms after the first, and one pushed out of the reply cache by {} newer requests, both refused StaleRetry; the e-stop latched in between stayed latched",
        wire::REPLY_TTL_MS + 100,
        chasles_firmware::controller::REPLY_SLOTS + 2
    );
}

/// A retry within the window of a program's or a stream's command gets the first
/// copy's reply back, and the command is not executed again: before, those replies were
/// not kept, so a retried `ProgramRun` (its reply lost on the line) was answered
/// `StaleRetry` while the program ran — the host gave up supervising a moving arm.
#[test]
fn a_retried_program_or_stream_command_gets_its_first_reply() {
    let mut r = Rig::new();
    let open = request_seq(&mut r, 700, Command::ProgramClear);
    let Ok(Reply::ProgramOpened { program }) = open else {
        panic!("{open:?}")
    };
    assert_eq!(request_seq(&mut r, 700, Command::ProgramClear), open);
    let segment = |d: f32, blend: f32| ProgramSegment {
        target: SegmentTarget::Joints(jv(&near_ready([d, -d, d, 0.0, 0.0, 0.0]))),
        scale: MotionScale::FULL,
        blend,
    };
    for (k, (d, blend)) in [(0.3, 0.05), (0.0, 0.0)].into_iter().enumerate() {
        let append = Command::ProgramAppend {
            program,
            index: k as u8,
            segment: segment(d, blend),
        };
        let first = request_seq(&mut r, 710 + k as u32, append.clone());
        assert_eq!(first, Ok(Reply::ProgramAppended { count: k as u8 + 1 }));
        assert_eq!(request_seq(&mut r, 710 + k as u32, append), first);
    }
    let run = Command::ProgramRun { program };
    let started = request_seq(&mut r, 720, run.clone());
    assert!(
        matches!(started, Ok(Reply::ProgramStarted { segments: 2, .. })),
        "{started:?}"
    );
    r.run(50);
    let progress = r.ctl.telemetry().program;
    assert_eq!(request_seq(&mut r, 720, run), started, "the retry's reply");
    assert_eq!(
        r.ctl.telemetry().program,
        progress,
        "the program did not restart"
    );
    r.ok(Command::Stop);
    r.run(2000);
    let stream = Command::StreamJoints {
        stream_seq: 1,
        target: jv(&near_ready([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])),
        scale: MotionScale::FULL,
        deadline_ms: 200,
    };
    let first = request_seq(&mut r, 730, stream.clone());
    assert!(matches!(first, Ok(Reply::StreamTarget { .. })), "{first:?}");
    assert_eq!(request_seq(&mut r, 730, stream), first);
}

/// A jog that preempts a joint move starts from the command sent, not the move's
/// reference (the review measured 48x the jerk limit on the first tick when they
/// differ; this scenario's difference is small, and the guard bounds any): within the
/// acceleration and jerk limits on every tick.
#[test]
fn a_jog_preempting_a_move_starts_from_the_command_sent() {
    let mut r = Rig::new();
    r.move_id(Command::MoveJoints {
        target: jv(&near_ready([1.5, -0.5, 0.8, 0.0, 0.0, 0.0])),
    });
    r.run(400);
    let mut rows = vec![r.ctl.commanded()];
    r.send(Command::Jog {
        twist: [0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 300,
    });
    for _ in 0..1200 {
        r.step();
        rows.push(r.ctl.commanded());
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    let a = worst_accel_ratio(&r, &rows);
    assert!(a <= 1.0 + 1e-3, "acceleration {a}x");
    let j = worst_jerk_ratio(&r, &rows);
    assert!(j <= 1.01, "jerk {j}x");
    println!("figure: jog preempting a joint move: commanded acceleration {a:.4}x a_max·dt, jerk {j:.4}x j_max");
}

/// A late tick changes the command by one period's `a_max·dt` at most, and its
/// acceleration by one period's `j_max·dt`, for stalls of 1, 4, 20 and 300 ticks,
/// mid-move and mid-jog (before: 5x after 4 ticks; a 20-tick
/// stall's Overrun stop raised the velocity 0.974 -> 1.151 rad/s, 17.7x; after 300
/// ticks a jog dropped to zero in one tick, 130x).
#[test]
fn late_ticks_never_step_the_command_past_one_periods_change() {
    for stall in [1u32, 4, 20, 300] {
        for jog in [false, true] {
            let mut r = Rig::new();
            if jog {
                r.move_id(Command::Jog {
                    twist: [0.0, 0.0, 0.2, 0.0, 0.0, 0.0],
                    frame: ReferenceFrame::WorldAligned,
                    duration_ms: 250,
                });
            } else {
                r.move_id(Command::MoveJoints {
                    target: jv(&near_ready([2.0, -0.5, 0.8, 1.0, -1.5, 2.5])),
                });
            }
            r.run(200);
            let mut rows = vec![r.ctl.commanded()];
            // The loop stalls: the plant moves on with the held command.
            for _ in 0..stall {
                r.plant.advance();
                r.now += 1;
            }
            for _ in 0..2500 {
                r.step();
                rows.push(r.ctl.commanded());
                if r.now.is_multiple_of(100) {
                    r.send(Command::Heartbeat);
                }
            }
            let a = worst_accel_ratio(&r, &rows);
            assert!(a <= 1.0 + 1e-3, "stall {stall}, jog {jog}: {a}x a_max·dt");
            let j = worst_jerk_ratio(&r, &rows);
            assert!(j <= 1.01, "stall {stall}, jog {jog}: {j}x the jerk limit");
            println!(
                "figure: stall of {stall} ticks mid-{}: commanded acceleration {a:.4}x a_max·dt, jerk {j:.4}x j_max",
                if jog { "jog" } else { "move" }
            );
        }
    }
}

/// A Cartesian jog and its stop stay on the commanded line: the twist is ramped, not
/// the joints (a 0.5 m/s jog went 6.8 cm off its line during the stop ramp before; the
/// jog is now capped at the straight lines' 0.25 m/s).
#[test]
fn a_cartesian_jogs_stop_stays_on_its_line() {
    let mut r = Rig::new();
    let start = pose_of(r.plant.positions()).translation;
    r.move_id(Command::Jog {
        twist: [0.25, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 400,
    });
    let mut off = 0f32;
    let mut rows = vec![r.ctl.commanded()];
    for _ in 0..2000 {
        r.step();
        rows.push(r.ctl.commanded());
        let p = pose_of(r.plant.positions()).translation - start;
        off = off.max((p.y * p.y + p.z * p.z).sqrt());
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    let travelled = (pose_of(r.plant.positions()).translation - start).x;
    assert!(travelled > 0.08, "{travelled}");
    assert!(off <= 1e-3, "{} mm off the line", off * 1e3);
    let a = worst_accel_ratio(&r, &rows);
    assert!(a <= 1.0 + 1e-3, "acceleration {a}x");
    let j = worst_jerk_ratio(&r, &rows);
    assert!(j <= 1.01, "jerk {j}x");
    println!(
        "figure: Cartesian jog at 0.25 m/s for 0.4 s and its stop: {:.3} m travelled, {:.3} mm off the line at most (bound 1 mm), acceleration {a:.4}x, jerk {j:.4}x",
        travelled,
        off * 1e3
    );
    // Faster than the Cartesian cap: refused, naming the speed.
    let fast = r.request(Command::Jog {
        twist: [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 400,
    });
    assert_eq!(
        fast,
        Err(Refusal::OutOfRange {
            param: Param::JogLinearSpeed
        })
    );
}

/// A model whose acceleration or jerk limit is too small to stop with is refused (a
/// jerk of 1e-5 was taken as a narrowing; every stop then timed out on its first tick
/// and zeroed the velocity at once).
#[test]
fn limits_too_small_to_stop_with_are_refused() {
    let mut r = Rig::new();
    let Reply::Model(m) = r.ok(Command::GetModel) else {
        panic!("no model")
    };
    for (accel, jerk) in [(1e-30, 100.0), (10.0, 1e-5)] {
        let mut bad = m.clone();
        bad.limits[2].acceleration = accel;
        bad.limits[2].jerk = jerk;
        let before = r.snapshot();
        assert_eq!(
            r.request(Command::SetModel(bad)),
            Err(Refusal::InvalidModel(ModelError::LimitBelowFloor {
                joint: 2
            }))
        );
        assert_eq!(r.snapshot(), before);
    }
    println!("figure: models with an acceleration limit of 1e-30 or a jerk limit of 1e-5 refused (LimitBelowFloor), nothing changed");
}

/// A jog that rotates and translates into limits narrowed around the arm stays within
/// the jerk limit and inside the limits (200x the jerk limit before: the acceleration
/// reversed within one tick at the braking cap).
#[test]
fn a_combined_jog_into_narrowed_limits_brakes_within_the_jerk_limit() {
    let mut r = Rig::new();
    let Reply::Model(mut m) = r.ok(Command::GetModel) else {
        panic!("no model")
    };
    let q = r.plant.positions();
    for (l, qi) in m.limits.iter_mut().zip(q) {
        l.lower = qi - 0.15;
        l.upper = qi + 0.15;
    }
    assert_eq!(r.ok(Command::SetModel(m)), Reply::Done);
    let lim = *r.ctl.chain().limits();
    let mut rows = vec![r.ctl.commanded()];
    for k in 0..3000 {
        if k % 200 == 0 {
            r.send(Command::Jog {
                twist: [0.2, 0.0, -0.1, 0.0, 0.0, 0.8],
                frame: ReferenceFrame::WorldAligned,
                duration_ms: 300,
            });
        }
        r.step();
        rows.push(r.ctl.commanded());
        for (qi, l) in r.plant.positions().iter().zip(lim.iter()) {
            assert!(
                *qi >= l.lower - 1e-4 && *qi <= l.upper + 1e-4,
                "{qi} outside {l:?}"
            );
        }
    }
    assert_eq!(r.ctl.fault(), None);
    let j = worst_jerk_ratio(&r, &rows);
    assert!(j <= 1.01, "jerk {j}x");
    let a = worst_accel_ratio(&r, &rows);
    assert!(a <= 1.0 + 1e-3, "acceleration {a}x");
    // It got there: some joint ended near its narrowed limit.
    let near = r
        .plant
        .positions()
        .iter()
        .zip(lim.iter())
        .any(|(qi, l)| (l.upper - qi).min(qi - l.lower) < 0.02);
    assert!(near, "no joint reached a limit");
    println!(
        "figure: combined jog (0.22 m/s, 0.8 rad/s) into limits narrowed to ±0.15 rad: inside them, acceleration {a:.4}x, jerk {j:.4}x"
    );
}

/// Distance of the tool origin from the x axis through `start` (the line of a jog
/// along x).
fn off_x_line(r: &Rig, start: &chasles_core::Vec3<f32>) -> f32 {
    let p = pose_of(r.plant.positions()).translation - start;
    (p.y * p.y + p.z * p.z).sqrt()
}

/// A jog renewed with the reversed twist, and a jog ended by a fault (the watchdog, an
/// overrun), stop on their line: the reviewer measured 14.1 mm off after a reversed
/// renewal and 5.6–6.8 mm off for the fault stops, which ramped joint by joint.
#[test]
fn a_reversed_jog_and_a_jog_ended_by_a_fault_stay_on_their_line() {
    let jog = |vx: f32, ms: u16| Command::Jog {
        twist: [vx, 0.0, 0.0, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: ms,
    };
    // Reversed renewal.
    let mut r = Rig::new();
    let start = pose_of(r.plant.positions()).translation;
    r.move_id(jog(0.25, 400));
    let mut rows = vec![r.ctl.commanded()];
    let mut off = 0f32;
    for k in 0..1500 {
        if k == 300 {
            r.send(jog(-0.25, 300));
        }
        r.step();
        rows.push(r.ctl.commanded());
        off = off.max(off_x_line(&r, &start));
    }
    assert_eq!(r.ctl.mode(), Mode::Hold);
    let j = worst_jerk_ratio(&r, &rows);
    assert!(off <= 1e-3, "reversed: {} mm off", off * 1e3);
    assert!(j <= 1.01, "reversed: jerk {j}x");
    println!(
        "figure: jog at 0.25 m/s renewed reversed: {:.3} mm off its line at most, jerk {j:.4}x",
        off * 1e3
    );
    // The watchdog (no heartbeat) and an overrun end a jog on its line.
    for overrun in [false, true] {
        let mut r = Rig::new();
        r.ok(Command::SetWatchdog { timeout_ms: 250 });
        let start = pose_of(r.plant.positions()).translation;
        r.move_id(jog(0.25, 2000));
        let mut rows = vec![r.ctl.commanded()];
        let mut off = 0f32;
        for k in 0..2000 {
            if overrun && k == 200 {
                // Five missed ticks in a row: Overrun.
                for _ in 0..5 {
                    r.plant.advance();
                    r.now += 1;
                }
            }
            if overrun && k % 100 == 0 {
                r.send(Command::Heartbeat);
            }
            r.step();
            rows.push(r.ctl.commanded());
            off = off.max(off_x_line(&r, &start));
        }
        let want = if overrun {
            Fault::Overrun
        } else {
            Fault::LinkLost
        };
        assert_eq!(r.ctl.fault(), Some(want));
        let j = worst_jerk_ratio(&r, &rows);
        assert!(off <= 1e-3, "{want:?}: {} mm off", off * 1e3);
        assert!(j <= 1.01, "{want:?}: jerk {j}x");
        println!(
            "figure: jog at 0.25 m/s ended by {want:?}: {:.3} mm off its line at most, jerk {j:.4}x",
            off * 1e3
        );
    }
}

/// A jog renewed by its id (`JogRenew`) takes only that jog: once anyone's `Stop`
/// ended it, its renewals are refused and the arm ramps to rest. Before, the next
/// renewal (a plain `Jog`) started it again under a new id, 100 ms after the stop,
/// for as long as the jogging host kept renewing.
#[test]
fn a_jog_renewal_never_restarts_a_jog_someone_stopped() {
    let mut r = Rig::new();
    let twist = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0];
    let renew = |id: u32| Command::JogRenew {
        move_id: id,
        twist,
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 400,
    };
    let id = r.move_id(Command::Jog {
        twist,
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 400,
    });
    for _ in 0..3 {
        r.run(100);
        assert_eq!(r.request(renew(id)), Ok(Reply::MoveStarted { move_id: id }));
    }
    assert_eq!(r.ctl.mode(), Mode::Jog);
    assert!(r.speed() > 1e-3, "jogging");
    // Someone else stops the arm; the jogging host's renewals keep coming.
    r.ok(Command::Stop);
    for _ in 0..10 {
        assert_eq!(r.request(renew(id)), Err(Refusal::JogEnded));
        r.run(100);
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Stopped));
    assert_eq!(r.state().last_move.id, id, "no new move started");
    assert!(r.speed() < 1e-6, "the arm came to rest");
    // A renewal of another id, or of a jog whose deadline passed: the same.
    let id2 = r.move_id(Command::Jog {
        twist,
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 100,
    });
    assert_ne!(id2, id);
    assert_eq!(r.request(renew(id)), Err(Refusal::JogEnded));
    r.run(300);
    assert_eq!(r.request(renew(id2)), Err(Refusal::JogEnded));
    r.run(1000);
    assert_eq!(r.state().last_move.id, id2);
    assert!(r.speed() < 1e-6);
}
