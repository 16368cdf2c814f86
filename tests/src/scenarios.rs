//! The end-to-end scenarios, run against every board (`tests/firmware_sim.rs`,
//! `tests/firmware_qemu.rs`) over a real pseudo-terminal.

use std::time::{Duration, Instant};

use chasles_core::Pose;
use chasles_wire::{
    Command, Fault, JointVec, Mode, ModelError, MoveStatus, Refusal, Reply, Tolerance,
    PROTOCOL_VERSION,
};

use crate::board::{Board, ClientError, Kind};
use crate::rng::XorShift32;

/// The firmware's built-in start configuration (`chasles_firmware::model::READY`).
pub use chasles_core::robots::UR5_READY as READY;

/// Where the scenarios' pose moves stop: within 1 mm and 5 mrad of the target.
pub const POSE_TOLERANCE: Tolerance = Tolerance {
    position: 1e-3,
    orientation: 5e-3,
};

fn offset(dq: [f32; 6]) -> [f32; 6] {
    let mut q = READY;
    for (a, d) in q.iter_mut().zip(dq) {
        *a += d;
    }
    q
}

/// Connect, check the protocol version and identity.
pub fn connect_and_identify(board: &Board) {
    let mut c = board.connect();
    let Ok(Reply::Info(info)) = c.request(Command::GetInfo) else {
        panic!("no Info")
    };
    assert_eq!(info.protocol_version, PROTOCOL_VERSION);
    assert_eq!(info.firmware.as_str(), "chasles-firmware");
    assert_eq!(info.dof, 6);
    assert_eq!(info.tick_hz, 1000);
    let board_name = match board.kind {
        Kind::Sim => "sim",
        Kind::Qemu => "qemu-mps2-an386",
    };
    assert_eq!(info.board.as_str(), board_name);
    // Telemetry flows at the advertised rate (50 Hz by default): at least a few in 0.5 s.
    let t0 = c.telemetry.len();
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(500) {
        c.pump(Duration::from_millis(20)).expect("link");
    }
    assert!(
        c.telemetry.len() - t0 >= 10,
        "{} telemetry frames in 0.5 s",
        c.telemetry.len() - t0
    );
    let t = c.telemetry.last().expect("telemetry").clone();
    assert_eq!(t.mode, Mode::Idle);
    assert_eq!(t.positions.len(), 6);
}

/// Upload a model (checked: an invalid one is refused and the old stays), then move
/// to a pose and see it reached in telemetry.
pub fn upload_model_then_move_to_pose(board: &Board) {
    let mut c = board.connect();
    let Ok(Reply::Model(mut m)) = c.request(Command::GetModel) else {
        panic!("no model")
    };
    for l in m.limits.iter_mut() {
        l.velocity = 2.0;
    }
    assert_eq!(
        c.request(Command::SetModel(m.clone())).ok(),
        Some(Reply::Done)
    );
    let mut bad = m.clone();
    bad.screws[2][3] = 0.7; // ω no longer unit
    match c.request(Command::SetModel(bad)) {
        Err(ClientError::Refused(Refusal::InvalidModel(ModelError::Chain(
            chasles_wire::WireChainError::AxisNotUnit { joint: 2 },
        )))) => {}
        r => panic!("invalid model: {r:?}"),
    }
    assert_eq!(c.request(Command::GetModel).ok(), Some(Reply::Model(m)));

    let goal = c.fk(&offset([0.25, 0.2, -0.25, 0.15, 0.2, -0.3]));
    let id = match c.request(Command::MoveToPose {
        target: goal,
        tolerance: POSE_TOLERANCE,
    }) {
        Ok(Reply::MoveStarted { move_id }) => move_id,
        r => panic!("MoveToPose: {r:?}"),
    };
    let mut top_speed = 0.0f32;
    let t = c
        .watch_until(Duration::from_secs(20), |t| {
            top_speed = t.velocities.iter().fold(top_speed, |m, v| m.max(v.abs()));
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("pose move finishes");
    assert_eq!(t.last_move.status, MoveStatus::Reached, "{t:?}");
    assert_eq!(t.mode, Mode::Hold);
    let reached: Pose<f32> = t.tool.to_pose_unchecked();
    let want: Pose<f32> = goal.to_pose_unchecked();
    let pe = (reached.translation - want.translation).norm();
    assert!(pe < 1.5e-3, "tool {pe} m from the goal");
    assert!(
        top_speed > 0.2 && top_speed <= 2.0 * 1.001,
        "top speed {top_speed}"
    );
    assert!(t.velocities.iter().all(|v| *v == 0.0) || t.mode == Mode::Hold);
}

/// A burst of garbage mid-move is counted, costs at most the frame next to it, and
/// the move completes.
pub fn garbage_burst_mid_move(board: &Board) {
    let mut c = board.connect();
    let goal = c.fk(&offset([-0.3, 0.2, -0.2, 0.1, -0.2, 0.3]));
    let Ok(Reply::MoveStarted { move_id }) = c.request(Command::MoveToPose {
        target: goal,
        tolerance: POSE_TOLERANCE,
    }) else {
        panic!("no move")
    };
    c.watch_until(Duration::from_secs(5), |t| t.mode == Mode::PoseMove)
        .expect("moving");
    let garbage = XorShift32(0x9E37_79B9).bytes(2048);
    c.send_raw(&garbage).expect("link");
    // The first request after the burst may be lost with it; the next ones are
    // answered.
    let _ = c.request_with(Command::Ping { nonce: 7 }, Duration::from_millis(300));
    assert_eq!(
        c.request(Command::Ping { nonce: 8 }).ok(),
        Some(Reply::Pong { nonce: 8 })
    );
    let t = c
        .watch_until(Duration::from_secs(20), |t| {
            t.last_move.id == move_id && t.last_move.status != MoveStatus::Active
        })
        .expect("move finishes");
    assert_eq!(t.last_move.status, MoveStatus::Reached);
    let k = t.counters;
    assert!(
        k.crc_errors + k.truncated + k.oversized + k.undecodable > 0,
        "garbage not counted: {k:?}"
    );
    assert!(k.frames_ok > 3);
}

/// Closing the port mid-move: the watchdog stops the arm and faults `LinkLost`; the
/// host reconnects and sees it stopped.
pub fn closing_the_port_mid_move_stops_the_arm(board: &Board) {
    let watchdog_ms = 300u16;
    {
        let mut c = board.connect();
        assert_eq!(
            c.request(Command::SetWatchdog {
                timeout_ms: watchdog_ms
            })
            .ok(),
            Some(Reply::Done)
        );
        let far = offset([2.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let Ok(Reply::MoveStarted { .. }) = c.request(Command::MoveJoints {
            target: JointVec::from_slice(&far).expect("6"),
        }) else {
            panic!("no move")
        };
        let t = c
            .watch_until(Duration::from_secs(5), |t| {
                t.velocities.iter().any(|v| v.abs() > 1.0)
            })
            .expect("moving fast");
        assert_eq!(t.mode, Mode::JointMove);
        // The client (and its port) goes away here, mid-move.
    }
    // Watchdog 0.3 s + deceleration from ≤ 3.15 rad/s at 10 rad/s² (0.32 s); wait a
    // little longer than both.
    std::thread::sleep(Duration::from_millis(u64::from(watchdog_ms) + 700));
    let mut c = board.connect();
    // A loaded host can slow QEMU's clock: give the stop up to 5 s more to finish.
    let deadline = Instant::now() + Duration::from_secs(5);
    let a = loop {
        let a = c.state();
        if a.mode == Mode::Faulted || Instant::now() > deadline {
            break a;
        }
        assert_eq!(a.mode, Mode::Stopping, "{a:?}");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(a.mode, Mode::Faulted, "{a:?}");
    assert_eq!(a.fault, Some(Fault::LinkLost));
    assert!(a.velocities.iter().all(|v| *v == 0.0), "{:?}", a.velocities);
    std::thread::sleep(Duration::from_millis(200));
    let b = c.state();
    for (p, q) in a.positions.iter().zip(b.positions.iter()) {
        assert!((p - q).abs() < 1e-6, "the arm still moves: {p} → {q}");
    }
    // Motion is refused with the cause until cleared.
    match c.request(Command::MoveJoints {
        target: JointVec::from_slice(&READY).expect("6"),
    }) {
        Err(ClientError::Refused(Refusal::Faulted {
            fault: Fault::LinkLost,
        })) => {}
        r => panic!("{r:?}"),
    }
    assert_eq!(
        c.request(Command::ClearFault {
            fault: Fault::LinkLost
        })
        .ok(),
        Some(Reply::Done)
    );
    assert_eq!(c.state().mode, Mode::Idle);
}
