//! Streamed targets on the controller with the simulated plant, recorded at the control
//! rate (1 kHz): a 30 Hz stream of a smooth path and of random steps stays within the
//! velocity, acceleration and jerk limits on every tick and never stops between
//! targets; a stream that stalls ramps to a stop; targets outside the limits are
//! clamped; late targets are ignored, and a stream that ended (its deadline, a stop)
//! takes none of its later targets; poses are solved on the device.

mod rig;

use chasles_core::Joints;
use chasles_testkit::rng::Rng;
use chasles_wire::*;
use core::f32::consts::TAU;
use rig::*;

/// The control ticks between targets of a 30 Hz stream at 1 kHz.
const PERIOD: u32 = 33;

fn stream(r: &mut Rig, seq: u32, q: &[f32; DOF]) -> Result<Reply, Refusal> {
    r.request(Command::StreamJoints {
        stream_seq: seq,
        target: jv(q),
        scale: MotionScale::FULL,
        deadline_ms: 100,
    })
}

/// What a stream run recorded: the commanded velocities every tick, and the measured
/// positions with the path's own position at the same tick.
struct Run {
    rows: Vec<[f32; DOF]>,
    lag: f32,
    slowest: f32,
}

/// Streams `path(t)` at 30 Hz for `seconds` and records every tick.
fn run_stream(r: &mut Rig, seconds: f32, path: impl Fn(f32) -> [f32; DOF]) -> Run {
    let mut rows = vec![r.ctl.commanded()];
    let (mut lag, mut slowest) = (0f32, f32::INFINITY);
    let ticks = (seconds * 1000.0) as u32;
    let mut seq = 0u32;
    for k in 0..ticks {
        if k % PERIOD == 0 {
            seq += 1;
            match stream(r, seq, &path(k as f32 * DT)) {
                Ok(Reply::StreamTarget { clamped: 0, .. }) => {}
                other => panic!("target {seq}: {other:?}"),
            }
        } else {
            r.step();
        }
        rows.push(r.ctl.commanded());
        assert_eq!(r.ctl.mode(), Mode::Streaming, "tick {k}");
        if k > 500 {
            let p = Joints::from(path(k as f32 * DT));
            lag = lag.max((p - r.q()).amax());
            let speed = r.ctl.commanded().iter().fold(0f32, |m, v| m.max(v.abs()));
            slowest = slowest.min(speed);
        }
    }
    Run { rows, lag, slowest }
}

fn assert_within_limits(r: &Rig, rows: &[[f32; DOF]]) {
    let lim = r.ctl.chain().limits();
    let speed = rows
        .iter()
        .flat_map(|v| (0..DOF).map(move |i| v[i].abs() / lim[i].velocity))
        .fold(0.0, f32::max);
    let accel = worst_accel_ratio(r, rows);
    let jerk = worst_jerk_ratio(r, rows);
    assert!(speed <= 1.01, "speed {speed} of the limit");
    assert!(accel <= 1.01, "acceleration {accel} of the limit");
    assert!(jerk <= 1.01, "jerk {jerk} of the limit");
}

#[test]
fn a_smooth_30_hz_stream_is_followed_within_the_limits_without_stopping() {
    let mut r = Rig::new();
    let mut g = Rng(11);
    let amp: [f32; DOF] = core::array::from_fn(|_| 0.2 + 0.4 * g.unit() as f32);
    let freq: [f32; DOF] = core::array::from_fn(|_| 0.2 + 0.3 * g.unit() as f32);
    let phase: [f32; DOF] = core::array::from_fn(|_| TAU * g.unit() as f32);
    let path = |t: f32| {
        let mut d = [0f32; DOF];
        for i in 0..DOF {
            d[i] = amp[i] * ((TAU * freq[i] * t + phase[i]).sin() - phase[i].sin());
        }
        near_ready(d)
    };
    let vmax = (0..DOF)
        .map(|i| amp[i] * TAU * freq[i])
        .fold(0f32, f32::max);
    let run = run_stream(&mut r, 6.0, path);
    assert_within_limits(&r, &run.rows);
    // Never stopped between targets: some joint always moves.
    assert!(run.slowest > 1e-3, "the arm stopped: {}", run.slowest);
    // The lag behind the path: each target is planned to rest, so the arm runs no
    // faster than it can brake within its lead on the path: it trails the path by
    // about its braking distance at the path's speed (v²/2a + v·a/j), plus the path's
    // travel in the two target periods a target is stale and converged on.
    let lim = r.ctl.chain().limits();
    let (a, j) = (0..DOF).fold((f32::INFINITY, f32::INFINITY), |(a, j), i| {
        (a.min(lim[i].acceleration), j.min(lim[i].jerk))
    });
    let bound = vmax * vmax / (2.0 * a) + vmax * a / j + vmax * 2.0 * PERIOD as f32 * DT;
    eprintln!(
        "smooth 30 Hz stream: lag {:.4} rad at path speeds up to {vmax:.2} rad/s \
         (bound {bound:.4} rad)",
        run.lag
    );
    assert!(run.lag < bound, "lag {} rad, bound {bound}", run.lag);
}

#[test]
fn a_30_hz_stream_of_random_steps_stays_within_the_limits() {
    let mut r = Rig::new();
    let mut g = Rng(5);
    let steps: Vec<[f32; DOF]> = (0..200)
        .map(|_| near_ready(core::array::from_fn(|_| 0.6 * (g.unit() as f32 - 0.5))))
        .collect();
    let run = run_stream(&mut r, 6.0, |t| steps[(t * 30.0) as usize % steps.len()]);
    assert_within_limits(&r, &run.rows);
    assert!(run.slowest > 1e-3, "the arm stopped: {}", run.slowest);
}

#[test]
fn a_stalled_stream_ramps_to_a_stop_within_its_deadline_and_the_stopping_time() {
    let mut r = Rig::new();
    let far = near_ready([1.5, -0.8, 0.9, 1.0, -1.2, 1.4]);
    let id = match stream(&mut r, 1, &far) {
        Ok(Reply::StreamTarget { move_id, .. }) => move_id,
        other => panic!("{other:?}"),
    };
    let mut rows = vec![r.ctl.commanded()];
    for _ in 0..98 {
        r.step();
        rows.push(r.ctl.commanded());
    }
    assert_eq!(r.ctl.mode(), Mode::Streaming);
    let speed = r.ctl.commanded().iter().fold(0f32, |m, v| m.max(v.abs()));
    assert!(speed > 0.1, "moving when the deadline passes: {speed}");
    // No target since tick 0: at the 100 ms deadline the stop ramps (the
    // acceleration limit holds), and the arm holds within the stopping time.
    let mut stopped = None;
    for k in 0..2000 {
        r.step();
        rows.push(r.ctl.commanded());
        if r.ctl.commanded().iter().all(|v| v.abs() < 1e-6) && r.ctl.mode() == Mode::Hold {
            stopped = Some(k);
            break;
        }
    }
    let stopped = stopped.expect("stopped and holding");
    assert_eq!(r.finished(id), Some(MoveStatus::StreamEnded));
    for _ in 0..5 {
        r.step();
        rows.push(r.ctl.commanded());
    }
    assert_within_limits(&r, &rows);
    // From speed v under a_max and j_max: about v/a + a/j; 0.6 s is ample at the
    // UR5-class limits (10 rad/s², 100 rad/s³) from this speed.
    eprintln!("stream stall: stopped {stopped} ms after the deadline, from {speed:.3} rad/s");
    assert!(stopped < 600, "{stopped} ticks to stop");
}

#[test]
fn targets_outside_the_limits_are_clamped_and_never_passed() {
    let mut r = Rig::new();
    let lim = *r.ctl.chain().limits();
    let mut q = near_ready([0.0; DOF]);
    q[1] = lim[1].upper + 3.0;
    match stream(&mut r, 1, &q) {
        Ok(Reply::StreamTarget { clamped, .. }) => assert_eq!(clamped, 0b10),
        other => panic!("{other:?}"),
    }
    for k in 0..3000 {
        if k % PERIOD == 0 {
            let _ = stream(&mut r, 2 + k, &q);
        } else {
            r.step();
        }
        assert!(
            r.q()[1] <= lim[1].upper + 1e-4,
            "past the limit: {}",
            r.q()[1]
        );
    }
    assert!(
        (r.q()[1] - lim[1].upper).abs() < 1e-3,
        "at the clamped target"
    );
}

#[test]
fn a_late_target_is_refused_and_changes_nothing() {
    let mut r = Rig::new();
    let a = near_ready([0.3, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let b = near_ready([-0.3, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // A stream opens with its first target, number 1.
    assert_eq!(
        stream(&mut r, 10, &a),
        Err(Refusal::WrongMode { mode: Mode::Idle })
    );
    assert!(stream(&mut r, 1, &a).is_ok());
    assert!(stream(&mut r, 10, &a).is_ok());
    assert_eq!(
        stream(&mut r, 9, &b),
        Err(Refusal::StaleTarget { latest: 10 })
    );
    assert_eq!(
        stream(&mut r, 10, &b),
        Err(Refusal::StaleTarget { latest: 10 })
    );
    for k in 0..1500 {
        if k % PERIOD == 0 {
            assert!(stream(&mut r, 11 + k, &a).is_ok());
        } else {
            r.step();
        }
    }
    assert!((r.q() - Joints::from(a)).amax() < 1e-3);
    // Bad deadlines are refused by name.
    assert_eq!(
        r.request(Command::StreamJoints {
            stream_seq: 99_999,
            target: jv(&a),
            scale: MotionScale::FULL,
            deadline_ms: 5,
        }),
        Err(Refusal::OutOfRange {
            param: Param::StreamDeadline
        })
    );
}

#[test]
fn streamed_poses_are_solved_on_the_device_and_an_unreachable_one_is_held_off() {
    let mut r = Rig::new();
    let goal = near_ready([0.2, -0.1, 0.15, 0.1, -0.1, 0.2]);
    let pose = |q: [f32; DOF]| WirePose::from_pose(&pose_of(q));
    let send = |r: &mut Rig, seq: u32, target: WirePose| {
        r.request(Command::StreamPose {
            stream_seq: seq,
            target,
            scale: MotionScale::FULL,
            deadline_ms: 100,
        })
    };
    // Ten targets along a small path, then the goal.
    let mut seq = 0;
    for k in 0..=10 {
        let s = k as f32 / 10.0;
        let q = near_ready([0.2 * s, -0.1 * s, 0.15 * s, 0.1 * s, -0.1 * s, 0.2 * s]);
        seq += 1;
        assert!(matches!(
            send(&mut r, seq, pose(q)),
            Ok(Reply::StreamTarget { .. })
        ));
        r.run(PERIOD - 1);
    }
    // Unreachable: 5 m away. Refused; the last target stays and the stream lives on.
    let mut far = pose(goal);
    far.translation[0] += 5.0;
    seq += 1;
    assert_eq!(send(&mut r, seq, far), Err(Refusal::PoseUnreachable));
    r.run(60);
    seq += 1;
    assert_eq!(send(&mut r, seq, far), Err(Refusal::PoseUnreachable));
    r.run(60);
    assert_eq!(r.ctl.mode(), Mode::Streaming);
    let p = pose_of(r.q().into());
    let g = pose_of(goal);
    assert!(
        (p.translation - g.translation).norm() < 1e-3,
        "at the last reachable pose"
    );
}

/// Streams `q` (targets 1..=`n`, one every [`PERIOD`] ticks) and lets the arm get
/// there; the stream's move id.
fn stream_to(r: &mut Rig, n: u32, q: &[f32; DOF]) -> u32 {
    let mut id = 0;
    for seq in 1..=n {
        match stream(r, seq, q) {
            Ok(Reply::StreamTarget { move_id, .. }) => id = move_id,
            other => panic!("target {seq}: {other:?}"),
        }
        r.run(PERIOD - 1);
    }
    id
}

#[test]
fn a_stream_that_ended_takes_none_of_its_later_targets() {
    let mut r = Rig::new();
    let a = near_ready([0.3, -0.2, 0.2, 0.1, 0.0, 0.0]);
    let b = near_ready([-0.3, 0.2, -0.2, -0.1, 0.3, 0.4]);
    // Its deadline passes: it ramps to a stop and ends.
    let id = stream_to(&mut r, 5, &a);
    r.run(400);
    assert_eq!(r.finished(id), Some(MoveStatus::StreamEnded));
    assert_eq!(r.ctl.mode(), Mode::Hold);
    // A late target of it (the host was slow, or kept sending) moves nothing.
    let (before, q) = (r.snapshot(), r.q());
    assert_eq!(
        stream(&mut r, 6, &b),
        Err(Refusal::WrongMode { mode: Mode::Hold })
    );
    r.run(200);
    assert_eq!(r.snapshot(), before);
    assert!((r.q() - q).amax() < 1e-5, "the arm stayed");
    // A new stream (from 1) moves again.
    let id2 = stream_to(&mut r, 3, &b);
    assert_ne!(id2, id);
    assert_eq!(r.ctl.mode(), Mode::Streaming);
    // Someone stops the arm mid-stream: the host's next targets are refused, the stop
    // ramps through and holds.
    r.ok(Command::Stop);
    assert_eq!(
        stream(&mut r, 4, &a),
        Err(Refusal::WrongMode {
            mode: Mode::Stopping
        })
    );
    r.run(1500);
    assert_eq!(r.finished(id2), Some(MoveStatus::Stopped));
    assert_eq!(
        stream(&mut r, 5, &a),
        Err(Refusal::WrongMode { mode: Mode::Hold })
    );
    r.run(200);
    assert_eq!(r.ctl.mode(), Mode::Hold);
    assert!(r.speed() < 1e-6);
}

#[test]
fn stale_pose_targets_do_not_keep_a_stream_alive() {
    let mut r = Rig::new();
    let a = near_ready([0.2, -0.1, 0.1, 0.0, 0.1, 0.0]);
    let id = stream_to(&mut r, 5, &a);
    let mut far = WirePose::from_pose(&pose_of(a));
    far.translation[0] += 5.0;
    // Copies of old, unreachable pose targets keep coming past the 100 ms deadline:
    // refused as stale, they do not renew it.
    for _ in 0..10 {
        assert_eq!(
            r.request(Command::StreamPose {
                stream_seq: 3,
                target: far,
                scale: MotionScale::FULL,
                deadline_ms: 100,
            }),
            Err(if r.ctl.mode() == Mode::Streaming {
                Refusal::StaleTarget { latest: 5 }
            } else {
                Refusal::WrongMode { mode: r.ctl.mode() }
            })
        );
        r.run(30);
    }
    assert_eq!(r.finished(id), Some(MoveStatus::StreamEnded));
}

/// A target taken at high speed near a position limit with a small acceleration scale
/// cannot brake before the limit at that scale: it is planned at the full limits
/// instead of past the limit (where the guard would hold the joint and the tracking
/// check fault).
#[test]
fn a_slow_target_near_a_limit_taken_at_speed_brakes_in_time() {
    let mut r = Rig::new();
    let lim = *r.ctl.chain().limits();
    let mut q = near_ready([0.0; DOF]);
    q[1] = lim[1].upper - 0.05;
    assert!(stream(&mut r, 1, &q).is_ok());
    let mut seq = 1;
    let mut k = 0;
    while q[1] - r.q()[1] > 0.6 {
        r.step();
        k += 1;
        if k % PERIOD == 0 {
            seq += 1;
            assert!(stream(&mut r, seq, &q).is_ok());
        }
        assert!(k < 20_000, "never got near the limit");
    }
    let speed = r.ctl.commanded()[1];
    assert!(speed > 1.0, "fast near the limit: {speed}");
    q[1] = lim[1].upper - 0.04;
    seq += 1;
    let slow = MotionScale {
        speed: 1.0,
        accel: 0.05,
    };
    let send = |r: &mut Rig, seq: u32| {
        r.request(Command::StreamJoints {
            stream_seq: seq,
            target: jv(&q),
            scale: slow,
            deadline_ms: 100,
        })
    };
    assert!(matches!(send(&mut r, seq), Ok(Reply::StreamTarget { .. })));
    let mut rows = vec![r.ctl.commanded()];
    for k in 1..4000 {
        // (A request is a tick: a target's tick is recorded as any other.)
        if k % PERIOD == 0 {
            seq += 1;
            let got = send(&mut r, seq);
            assert!(
                matches!(got, Ok(Reply::StreamTarget { .. })),
                "tick {k}: {got:?}, q {}, v {}",
                r.q()[1],
                r.ctl.commanded()[1]
            );
        } else {
            r.step();
        }
        rows.push(r.ctl.commanded());
        assert!(
            r.q()[1] <= lim[1].upper + 1e-4,
            "past the limit: {}",
            r.q()[1]
        );
    }
    assert_eq!(r.ctl.fault(), None);
    assert!(
        (r.q()[1] - q[1]).abs() < 1e-3,
        "at the target: {}",
        r.q()[1]
    );
    assert_within_limits(&r, &rows);
}

#[test]
fn a_new_stream_may_start_while_the_last_ones_deadline_runs() {
    let mut r = Rig::new();
    let a = near_ready([0.3, -0.2, 0.2, 0.1, 0.0, 0.0]);
    let b = near_ready([-0.2, 0.1, -0.1, 0.0, 0.2, 0.3]);
    let first = stream_to(&mut r, 5, &a);
    // The host goes on to its next stream at once, from 1: it preempts.
    let second = stream_to(&mut r, 30, &b);
    assert_ne!(second, first);
    assert_eq!(r.finished(first), Some(MoveStatus::Preempted));
    assert_eq!(r.ctl.mode(), Mode::Streaming);
    assert!((r.q() - Joints::from(b)).amax() < 1e-3, "at b");
    // Its earlier targets are stale.
    assert_eq!(
        stream(&mut r, 29, &a),
        Err(Refusal::StaleTarget { latest: 30 })
    );
}

/// The same for a scaled joint move preempting at speed, toward a far target: it
/// brakes at the full acceleration, then keeps its speed scale.
#[test]
fn a_slow_move_taken_at_speed_near_a_limit_brakes_in_time_and_keeps_its_speed() {
    let mut r = Rig::new();
    let lim = *r.ctl.chain().limits();
    let mut q = near_ready([0.0; DOF]);
    q[1] = lim[1].upper - 0.05;
    assert!(matches!(
        r.request(Command::MoveJointsScaled {
            target: jv(&q),
            scale: MotionScale::FULL,
        }),
        Ok(Reply::MovePlanned { .. })
    ));
    let mut k = 0;
    while q[1] - r.q()[1] > 0.6 {
        // (The host's heartbeats keep the watchdog fed; a request is a tick.)
        if k % 100 == 0 {
            r.ok(Command::Heartbeat);
        } else {
            r.step();
        }
        k += 1;
        assert!(k < 20_000, "never got near the limit");
    }
    assert!(r.ctl.commanded()[1] > 1.0, "fast near the limit");
    let mut back = q;
    back[1] = near_ready([0.0; DOF])[1] - 0.5;
    let speed = 0.2;
    let Ok(Reply::MovePlanned { move_id: id, .. }) = r.request(Command::MoveJointsScaled {
        target: jv(&back),
        scale: MotionScale { speed, accel: 0.05 },
    }) else {
        panic!("the slow move refused")
    };
    let mut rows = vec![r.ctl.commanded()];
    let mut fastest_back = 0f32;
    while r.finished(id).is_none() {
        if rows.len() % 100 == 0 {
            r.ok(Command::Heartbeat);
        } else {
            r.step();
        }
        rows.push(r.ctl.commanded());
        assert!(
            r.q()[1] <= lim[1].upper + 1e-4,
            "past the limit: {}",
            r.q()[1]
        );
        fastest_back = fastest_back.max(-r.ctl.commanded()[1]);
        assert!(rows.len() < 60_000, "the move ended");
    }
    assert_eq!(r.finished(id), Some(MoveStatus::Reached));
    assert_eq!(r.ctl.fault(), None);
    assert!(
        fastest_back <= speed * lim[1].velocity * 1.02,
        "back at {fastest_back} rad/s, the scale allows {}",
        speed * lim[1].velocity
    );
    assert_within_limits(&r, &rows);
}

/// A stop while a lapsed stream ramps down (or holds after it) is the operator's: the
/// stream is reported stopped, not lapsed, so a streamer that resumes after its own
/// lapse (a late teleop host) sees it was stopped. Before, the status stayed
/// `StreamEnded` and teleop started a new stream through the operator's stop.
#[test]
fn a_stop_during_a_lapsed_streams_ramp_marks_it_stopped() {
    let mut r = Rig::new();
    let a = near_ready([0.6, -0.4, 0.4, 0.2, 0.0, 0.0]);
    for (wait, label) in [(0_u32, "the ramp"), (1500, "the hold")] {
        let id = stream_to(&mut r, 3, &a);
        // Its deadline passes while the arm still moves toward `a`.
        r.run_until(2000, |r| r.finished(id).is_some())
            .expect("the stream lapses");
        assert_eq!(r.finished(id), Some(MoveStatus::StreamEnded));
        r.run(wait);
        if wait == 0 {
            assert_eq!(r.ctl.mode(), Mode::Stopping, "{label}");
        } else {
            assert_eq!(r.ctl.mode(), Mode::Hold, "{label}");
        }
        r.events.clear();
        r.ok(Command::Stop);
        assert_eq!(r.finished(id), Some(MoveStatus::Stopped), "{label}");
        assert_eq!(r.state().last_move.status, MoveStatus::Stopped, "{label}");
        r.run(1500);
        assert_eq!(r.ctl.mode(), Mode::Hold, "{label}");
        assert!(r.speed() < 1e-6, "{label}");
        // Back toward the start for the next round.
        let id = stream_to(&mut r, 3, &near_ready([0.0; DOF]));
        r.run_until(3000, |r| r.finished(id).is_some());
        r.run(1500);
    }
}
