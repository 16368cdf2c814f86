//! Teleoperation between two simulators, each behind a broker (`chasles serve`): a
//! script moves the leader while `teleop` streams its joints to the follower, and an
//! observer watches both. The follower tracks the leader within a stated lag; an
//! e-stop of the leader e-stops the follower; a leader that goes away leaves the
//! follower stopped with a ramp.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use chasles_host::client::Update;
use chasles_host::client::{Client, ClientConfig};
use chasles_host::emulator::Emulator;
use chasles_host::teleop::{teleop, TeleopEnd, TeleopOptions};
use chasles_tests::cli_harness::{serve, start_qemu, start_sim, ur5_urdf, Chasles};
use chasles_tests::recording::limit_ratios;
use chasles_wire::{Fault, Mode, MotionScale, MoveStatus, Telemetry};

fn session(socket: &str) -> Client {
    let mut cfg = ClientConfig::default();
    cfg.reply_timeout = Duration::from_secs(1);
    Client::connect_with(&format!("unix:{socket}"), cfg).expect("a session through the broker")
}

fn run_teleop(
    leader: &str,
    follower: &str,
    stop: &Arc<AtomicBool>,
) -> std::thread::JoinHandle<TeleopEnd> {
    let (mut l, mut f) = (session(leader), session(follower));
    let stop = stop.clone();
    std::thread::spawn(move || {
        let opts = TeleopOptions {
            rate_hz: 50.0,
            scale: MotionScale::FULL,
            map: (0..6).collect(),
            duration: Some(Duration::from_secs(60)),
        };
        match teleop(&mut l, &mut f, &opts, &stop) {
            Ok(r) => r.end,
            Err(e) => TeleopEnd::LeaderLost(format!("teleop failed: {e}")),
        }
    })
}

fn gap(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn the_follower_tracks_the_leader_and_stops_with_it() {
    let (sim_a, sim_b) = (start_sim(), start_sim());
    let (leader_broker, leader) = serve(sim_a.port(), "teleop-leader");
    let (_follower_broker, follower) = serve(sim_b.port(), "teleop-follower");
    let mut script = session(&leader);
    // The script polls both arms between heartbeats; on a loaded machine a poll can
    // outlast the default watchdog, which would fault the leader (LinkLost) and end the
    // session for a reason that is not the one under test.
    script.set_watchdog(Duration::from_secs(2)).unwrap();
    let mut watch = session(&follower);
    let stop = Arc::new(AtomicBool::new(false));

    // 1. Two leader moves at 30 % speed; the follower tracks them.
    let mut t = run_teleop(&leader, &follower, &stop);
    let q0 = script.state().unwrap().positions.to_vec();
    let mut worst = 0f32;
    for d in [
        [0.5f32, -0.3, 0.4, 0.3, -0.4, 0.5],
        [-0.2, 0.2, -0.3, 0.0, 0.3, -0.2],
    ] {
        let target: Vec<f32> = q0.iter().zip(d).map(|(q, d)| q + d).collect();
        script
            .move_joints_scaled(
                &target,
                MotionScale {
                    speed: 0.3,
                    accel: 0.3,
                },
            )
            .expect("leader move");
        let t0 = Instant::now();
        loop {
            // The script controls the leader's move: it keeps the move's watchdog fed.
            script.heartbeat().unwrap();
            let l = script.state().unwrap();
            let f = watch.state().unwrap();
            if f.mode != Mode::Streaming {
                let end = std::mem::replace(&mut t, std::thread::spawn(|| TeleopEnd::Done)).join();
                panic!("the follower does not stream: {f:?}; teleop: {end:?}");
            }
            worst = worst.max(gap(&l.positions, &f.positions));
            if l.mode == Mode::Hold && gap(&l.positions, &f.positions) < 2e-3 {
                break;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the follower did not settle"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    // At 30 % of the UR5-class limits (0.95 rad/s), the follower trails by its braking
    // distance plus the leader's travel in a read-stream cycle or two.
    eprintln!("teleop: worst leader-follower gap {worst:.4} rad");
    assert!(worst < 0.2, "gap {worst} rad");

    // 2. An e-stop of the leader e-stops the follower.
    script.estop().unwrap();
    assert_eq!(t.join().unwrap(), TeleopEnd::LeaderEstop);
    let f = watch.state().unwrap();
    assert_eq!((f.mode, f.fault), (Mode::Faulted, Some(Fault::EStop)));
    script.clear_fault(Fault::EStop).unwrap();
    watch.clear_fault(Fault::EStop).unwrap();
    // Clearing took control of the follower's broker: give it back (a new observer).
    drop(watch);
    let mut watch = session(&follower);

    // 3. Someone stops the follower (an observer's Stop, through its broker): the
    // session ends, and the leader's next readings move nothing.
    let t = run_teleop(&leader, &follower, &stop);
    let t0 = Instant::now();
    while watch.state().unwrap().mode != Mode::Streaming {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "the follower streams"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    watch.stop().unwrap();
    assert_eq!(t.join().unwrap(), TeleopEnd::FollowerStopped);
    std::thread::sleep(Duration::from_millis(300));
    let f = watch.state().unwrap();
    assert_eq!(
        (f.mode, f.last_move.status),
        (Mode::Hold, MoveStatus::Stopped),
        "{f:?}"
    );

    // 4. The leader goes away mid-motion: the follower ramps to a stop and holds.
    let t = run_teleop(&leader, &follower, &stop);
    let target: Vec<f32> = q0.iter().map(|q| q + 0.6).collect();
    script
        .move_joints_scaled(
            &target,
            MotionScale {
                speed: 0.3,
                accel: 0.3,
            },
        )
        .unwrap();
    for _ in 0..6 {
        script.heartbeat().unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(script);
    drop(leader_broker);
    drop(sim_a);
    let end = t.join().unwrap();
    assert!(
        matches!(&end, TeleopEnd::LeaderLost(e) if !e.starts_with("teleop failed")),
        "{end:?}"
    );
    let t0 = Instant::now();
    let f = loop {
        let f = watch.state().unwrap();
        if f.mode != Mode::Streaming && f.mode != Mode::Stopping
            || t0.elapsed() > Duration::from_secs(5)
        {
            break f;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(f.mode, Mode::Hold, "{f:?}");
    assert_eq!(f.last_move.status, MoveStatus::Stopped, "{f:?}");
    assert!(f.velocities.iter().all(|v| v.abs() < 1e-6), "{f:?}");
}

/// `chasles teleop` from the command tool, joints mapped by their URDF names: a script
/// moves the leader (a simulator) while the follower's telemetry is recorded at
/// 1 kHz through its broker. The follower streams, stays within its velocity,
/// acceleration and jerk limits on every tick, ends where the leader is, and the
/// session ends when its time is up, the follower held.
///
/// With `pause`, the teleop process is stopped (SIGSTOP) that long once the follower
/// streams; with `stop_in_pause` as well, someone stops the follower during that pause.
fn teleop_from_the_command_tool(
    follower_emu: &Emulator,
    name: &str,
    pause: Option<Duration>,
    stop_in_pause: bool,
) {
    let sim_a = start_sim();
    let (_leader_broker, leader) = serve(sim_a.port(), &format!("{name}-leader"));
    let (_follower_broker, follower) = serve(follower_emu.port(), &format!("{name}-follower"));
    // Telemetry every tick, set by a session that then lets go of the follower.
    let model = {
        let mut c = session(&follower);
        c.set_telemetry(1).unwrap();
        c.model().unwrap()
    };
    let mut watch = session(&follower);
    let mut script = session(&leader);
    script.set_watchdog(Duration::from_secs(2)).unwrap();
    let urdf = ur5_urdf();
    let urdf = urdf.to_str().unwrap();
    let mut t = Chasles::new([
        "teleop",
        "--leader",
        &format!("unix:{leader}"),
        "--follower",
        &format!("unix:{follower}"),
        "--leader-urdf",
        urdf,
        "--follower-urdf",
        urdf,
        "--rate",
        "30",
        "--for",
        "5",
        "--json",
    ])
    .spawn();
    let q0 = script.state().unwrap().positions.to_vec();
    let target: Vec<f32> = q0
        .iter()
        .zip([0.4f32, -0.3, 0.3, 0.3, -0.3, 0.4])
        .map(|(q, d)| q + d)
        .collect();
    let half = MotionScale {
        speed: 0.5,
        accel: 0.5,
    };
    let mut frames: Vec<Telemetry> = Vec::new();
    let t0 = Instant::now();
    let mut moved = false;
    let mut paused = pause.is_none();
    while t0.elapsed() < Duration::from_millis(6500) {
        if !moved && t0.elapsed() > Duration::from_millis(800) {
            script
                .move_joints_scaled(&target, half)
                .expect("leader move");
            moved = true;
        }
        if let (false, Some(p)) = (paused, pause) {
            let streaming = frames.last().is_some_and(|f| f.mode == Mode::Streaming);
            if streaming && t0.elapsed() > Duration::from_millis(1200) {
                // The teleop host stalls (as a loaded laptop can) past its stream's
                // deadline, with the leader moving.
                signal(t.pid(), "-STOP");
                if stop_in_pause {
                    // Past the stream's deadline: the lapse's ramp (or the hold after it)
                    // is on when the operator's stop comes.
                    std::thread::sleep(p / 2);
                    watch.stop().expect("the operator's stop");
                    std::thread::sleep(p - p / 2);
                } else {
                    std::thread::sleep(p);
                }
                signal(t.pid(), "-CONT");
                paused = true;
            }
        }
        script.heartbeat().unwrap();
        for u in watch.updates(Duration::from_millis(50)) {
            if let Update::Telemetry(f) = u.expect("telemetry") {
                frames.push(f);
            }
        }
    }
    if stop_in_pause {
        // The teleop host, back, finds its stream stopped by someone else: the session
        // is over, and the follower stays where the stop held it.
        let run = t.wait().code(1);
        let out: serde_json::Value = serde_json::from_str(&run.stdout).expect("JSON");
        assert_eq!(out["end"], "FollowerStopped", "{out}");
        assert_eq!(out["resumed"], 0, "{out}");
        let stopped_at = frames
            .iter()
            .rposition(|f| f.mode == Mode::Streaming)
            .expect("it streamed");
        let after = &frames[stopped_at + 1..];
        assert!(after.len() > 1000, "{} frames after the stop", after.len());
        let rest = &after.last().unwrap().positions;
        let held = after[after.len() - 1000..]
            .iter()
            .map(|f| gap(&f.positions, rest))
            .fold(0f32, f32::max);
        assert!(held < 1e-4, "the follower moved {held} rad after the stop");
        return;
    }
    let out = t.wait().json();
    assert_eq!(out["end"], "Done", "{out}");
    if pause.is_some() {
        // The follower ramped to a stop at the deadline; a new stream took the leader
        // up again from there.
        assert!(out["resumed"].as_u64().unwrap() >= 1, "{out}");
        let ended: Vec<_> = frames
            .windows(2)
            .filter(|w| w[0].mode == Mode::Streaming && w[1].mode != Mode::Streaming)
            .collect();
        assert!(
            ended.len() >= 2,
            "the stream lapsed and a new one ended at the end"
        );
        // The lapse ramped the follower to a stop before the new stream took it up.
        let first_end = frames
            .windows(2)
            .position(|w| w[0].mode == Mode::Streaming && w[1].mode != Mode::Streaming)
            .unwrap();
        let rested = frames[first_end + 1..]
            .iter()
            .take_while(|f| f.mode != Mode::Streaming)
            .any(|f| f.mode == Mode::Hold && f.velocities.iter().all(|v| v.abs() < 1e-4));
        assert!(rested, "the follower came to rest between the streams");
    }
    assert!(out["targets"].as_u64().unwrap() > 100, "{out}");
    let streaming: Vec<Telemetry> = frames
        .iter()
        .filter(|f| f.mode == Mode::Streaming)
        .cloned()
        .collect();
    // QEMU on a loaded machine runs slower than real time: fewer ticks in the 5 s.
    assert!(
        streaming.len() > 500,
        "{} streaming frames",
        streaming.len()
    );
    let r = limit_ratios(&frames, &model.limits, 1e-3);
    eprintln!("{name}: {} frames, {r}", frames.len());
    assert!(r.within(1.01), "{r}");
    // It followed the move: at the end the follower is where the leader went (or, on
    // an emulator slower than real time, which the session's 5 s of host time gave
    // fewer ticks, on its way there: more than half of it).
    let last = frames.last().unwrap();
    let end_gap = gap(&last.positions, &target);
    if frames.len() > 5000 {
        assert!(end_gap < 2e-3, "{:?} vs {target:?}", last.positions);
    } else {
        assert!(
            end_gap < 0.5 * gap(&q0, &target),
            "{:?} vs {target:?}",
            last.positions
        );
    }
    let moving = streaming
        .iter()
        .map(|f| f.velocities.iter().fold(0f32, |m, v| m.max(v.abs())))
        .fold(0f32, f32::max);
    assert!(moving > 0.1, "the follower did not move: {moving}");
}

fn signal(pid: u32, sig: &str) {
    let ok = std::process::Command::new("kill")
        .args([sig, &pid.to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill {sig} {pid}");
}

#[test]
fn chasles_teleop_drives_a_sim_follower_within_its_limits() {
    teleop_from_the_command_tool(&start_sim(), "teleop-cli", None, false);
}

/// A teleop host that stalls for 400 ms (past its 150 ms stream deadline) while the
/// leader moves: the follower ramps to a stop at the deadline, within its limits, and
/// the session goes on with a new stream (`resumed`) that follows the leader to its
/// target.
#[test]
fn a_teleop_host_stalled_past_its_deadline_resumes_with_a_new_stream() {
    teleop_from_the_command_tool(
        &start_sim(),
        "teleop-stalled",
        Some(Duration::from_millis(400)),
        false,
    );
}

/// The same stall, and someone stops the follower while the lapsed stream ramps down:
/// the teleop host, back, ends the session (`FollowerStopped`) instead of following
/// the leader again through the operator's stop, and the follower stays held.
#[test]
fn a_stop_during_a_stalled_teleops_lapse_ends_the_session() {
    teleop_from_the_command_tool(
        &start_sim(),
        "teleop-stopped",
        Some(Duration::from_millis(400)),
        true,
    );
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_chasles_teleop_drives_the_qemu_image_within_its_limits() {
    teleop_from_the_command_tool(&start_qemu(), "teleop-qemu", None, false);
}
