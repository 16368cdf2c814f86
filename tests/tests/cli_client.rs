//! The client library (what every `chasles` device command stands on) against the host
//! simulator over a real pseudo-terminal: telemetry at 1 kHz without a lost frame,
//! line noise injected into a session, stale replies, reconnecting, and a move whose
//! request times out saying which request it was.

use std::time::Duration;

use chasles_host::client::{Channel, Client, ClientConfig, ClientError, Update, WaitOptions};
use chasles_tests::cli_harness::start_sim;
use chasles_wire::{MoveStatus, Tolerance};

#[test]
fn telemetry_at_1_khz_loses_nothing() {
    let sim = start_sim();
    let mut c = Client::connect(sim.port()).expect("connects");
    c.set_telemetry(1).expect("every tick");
    let before = c.state().expect("state").counters;
    c.clear_updates();
    let (mut frames, mut gaps, mut last) = (0u32, 0u32, None);
    for u in c.updates(Duration::from_secs(2)) {
        match u.expect("stream") {
            Update::Telemetry(t) => {
                frames += 1;
                last = Some(t.tick);
            }
            Update::Gap(g) => gaps += g.missed,
            Update::Restarted { .. } => panic!("the simulator did not restart"),
            Update::Event(_) => {}
        }
    }
    c.set_telemetry(20).expect("back to 50 Hz");
    let after = c.state().expect("state").counters;
    assert!(last.is_some());
    // Wall-clock 2 s at 1 kHz, less the ticks a loaded machine makes the simulator miss.
    assert!(frames > 500, "{frames} frames in 2 s");
    assert_eq!(gaps, 0, "frames lost");
    assert_eq!(
        after.tx_dropped, before.tx_dropped,
        "the device dropped telemetry"
    );
    let s = c.stats();
    assert_eq!(s.bad_crc + s.truncated + s.undecodable, 0, "{s:?}");
    drop(c);
    sim.stop();
}

#[test]
fn line_noise_stale_replies_and_reconnects_are_survived() {
    let sim = start_sim();
    let mut c = Client::connect(sim.port()).expect("connects");
    // Garbage with and without delimiters, then a request: the device resynchronises
    // (the client's leading 0x00 ends the noise) and answers.
    c.channel_mut()
        .send(&[0x13, 0x37, 0x00, 0xff, 0xfe, 0x01, 0x00, 0x42, 0x42])
        .expect("send");
    let t = c.state().expect("a reply after the noise");
    assert!(t.counters.crc_errors + t.counters.truncated + t.counters.undecodable > 0);
    // A request whose reply we never wait for leaves a stale reply on the line.
    c.ping().expect("ping");
    for _ in 0..20 {
        assert_eq!(c.state().expect("state").mode, chasles_wire::Mode::Idle);
    }
    // Close and reopen our side: the simulator keeps its line up.
    c.reconnect(Duration::from_secs(5)).expect("reconnects");
    assert_eq!(c.info().board.as_str(), "sim");
    c.ping().expect("ping after reconnect");
    drop(c);
    sim.stop();
}

#[test]
fn a_move_through_the_library() {
    let sim = start_sim();
    let mut c = Client::connect(sim.port()).expect("connects");
    let start = c.state().expect("state");
    let mut target = start.tool;
    target.translation[2] += 0.05;
    let id = c
        .move_to_pose(
            target,
            Tolerance {
                position: 1e-3,
                orientation: 1e-2,
            },
        )
        .expect("move starts");
    let mut updates = 0;
    let done = c
        .wait_move(id, &WaitOptions::default(), |_| updates += 1)
        .expect("move ends");
    assert_eq!(done.status, MoveStatus::Reached);
    assert!(updates > 5);
    let z = done.state.tool.translation[2];
    assert!((z - target.translation[2]).abs() < 2e-3, "z {z}");

    // A request that gets no reply in time says so. The simulator answers within
    // microseconds, so only a zero timeout (expired before the first read) and no
    // retries make the miss certain.
    let mut cfg = ClientConfig::default();
    cfg.reply_timeout = Duration::ZERO;
    cfg.retries = 0;
    c.set_config(cfg);
    let e = c
        .move_joints(&start.positions)
        .expect_err("a zero timeout is always missed");
    assert!(matches!(e, ClientError::Timeout { attempts: 1, .. }), "{e}");
    assert!(
        e.to_string().contains("waiting for reply to MoveJoints #"),
        "{e}"
    );
    c.set_config(ClientConfig::default());
    // The late reply is stale now, and ignored.
    std::thread::sleep(Duration::from_millis(20));
    c.stop().expect("stop");
    assert!(c.stats().stale_replies >= 1);
    drop(c);
    sim.stop();
}
