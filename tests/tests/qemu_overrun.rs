//! Loop and receive-path overruns on the Cortex-M image under QEMU, where they can be
//! shown without the host's load in the way:
//!
//! - under `-icount shift=0` the guest's clock advances by the instructions it runs
//!   (1 ns each), so a tick is 1,000,000 instructions whatever the host is doing — as
//!   long as the guest never sleeps: a sleeping guest's clock follows the host's, and a
//!   host that wakes QEMU late shows as a late or missed tick (seen in CI: a 2 s flood
//!   that covered 470 ticks, and steps "costing" 99 % of a tick). So the flood runs on
//!   the `chasles-qemu-spin` image, the firmware with its `wfi` replaced by a spin on
//!   what the interrupt handlers change. A garbage flood with pings interleaved,
//!   faster than the 115,200-baud line rate in the device's own time, mid pose move,
//!   misses no tick, answers every ping, drops no byte and no reply, and the control
//!   step's worst cost is read from the device;
//! - the `chasles-qemu-stall` image (the firmware with a loop that stops for 250 ms
//!   every 2000 ticks while the UART interrupt keeps filling the 1 KiB receive ring)
//!   overflows the ring: every byte lost is counted in `rx_overruns`, the stall in
//!   `loop_overruns` and by the `Overrun` fault — counted, not silent.
//!
//! Both need the QEMU images (`CHASLES_QEMU_ELF`; the spin and stall images beside
//! it): ignored without them (reported as skipped), failing in CI (`CI=true`).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use chasles_core::robots::UR5_READY as READY;
use chasles_tests::board::{qemu_image, Board, Client};
use chasles_tests::rng::XorShift32;
use chasles_tests::scenarios::POSE_TOLERANCE;
use chasles_wire::{self as wire, Command, Fault, JointVec, Mode, MoveStatus, Reply};

/// The UART's configured line rate, in bytes per second (8N1: 10 bits a byte).
const LINE_RATE: u64 = 115_200 / 10;
/// Device ticks (1 ms of guest time each) the flood lasts at least: enough for more
/// than 50 telemetry samples at one per 10 ticks.
const FLOOD_TICKS: u32 = 800;
/// SysTick counts (the image's step-cost unit) per 1 kHz tick: the 25 MHz core clock.
const CYCLES_PER_TICK: u32 = 25_000;

/// Sorts the replies that arrived: each pending ping answered with its nonce.
fn collect(c: &mut Client, pending: &mut HashMap<u32, u32>) -> u32 {
    let mut answered = 0;
    for r in c.take_responses() {
        if let Some(want) = pending.remove(&r.seq) {
            assert_eq!(r.result, Ok(Reply::Pong { nonce: want }), "seq {}", r.seq);
            answered += 1;
        }
    }
    answered
}

fn state(c: &mut Client) -> wire::Telemetry {
    c.state()
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_icount_flood_above_line_rate_misses_no_tick_and_answers_every_request() {
    let elf = qemu_image().with_file_name("chasles-qemu-spin");
    assert!(
        elf.is_file(),
        "{} missing: `cargo xtask firmware` builds it beside the firmware",
        elf.display()
    );
    let b = Board::qemu_with(&elf, &["-icount", "shift=0"]);
    let mut c = b.connect();
    assert_eq!(
        c.request(Command::SetTelemetry { period_ticks: 10 }).ok(),
        Some(Reply::Done)
    );
    // A straight-line pose move (the costliest control step) runs under the flood.
    let mut q = READY;
    q[0] += 0.5;
    q[1] += 0.3;
    q[2] -= 0.4;
    let goal = c.fk(&q);
    let id = match c.request(Command::MoveToPose {
        target: goal,
        tolerance: POSE_TOLERANCE,
    }) {
        Ok(Reply::MoveStarted { move_id }) => move_id,
        r => panic!("MoveToPose: {r:?}"),
    };
    let before = state(&mut c);
    assert_eq!(before.mode, Mode::PoseMove, "{before:?}");
    let seen_before = c.telemetry.len();
    let t0 = Instant::now();
    let mut rng = XorShift32(0x0B5E_55ED);
    let (mut sent, mut answered, mut bytes) = (0u32, 0u32, 0u64);
    let mut pending = HashMap::new();
    // The flood lasts 2 s of wall time and at least FLOOD_TICKS of the device's own
    // time (under `-icount` a slow or loaded host runs the guest slower than real
    // time), capped at 60 s of wall time.
    let device_tick = |c: &Client| c.telemetry.last().map_or(before.tick, |t| t.tick);
    while t0.elapsed() < Duration::from_millis(2000)
        || (device_tick(&c).wrapping_sub(before.tick) < FLOOD_TICKS
            && t0.elapsed() < Duration::from_secs(60))
    {
        let n = 64 + (rng.next_u32() % 256) as usize;
        let g = rng.bytes(n);
        c.send_raw(&g).expect("link");
        bytes += n as u64;
        // The controlling host's heartbeat (since v4 pings do not feed the watchdog).
        let beat = c.send(Command::Heartbeat).expect("link");
        bytes += wire::encode(&wire::Request {
            seq: beat,
            command: Command::Heartbeat,
        })
        .expect("encodes")
        .len() as u64
            + 1;
        let nonce = rng.next_u32();
        let seq = c.send(Command::Ping { nonce }).expect("link");
        // The frame and its leading delimiter.
        bytes += wire::encode(&wire::Request {
            seq,
            command: Command::Ping { nonce },
        })
        .expect("frame")
        .len() as u64
            + 1;
        pending.insert(seq, nonce);
        sent += 1;
        c.pump(Duration::ZERO).expect("link");
        answered += collect(&mut c, &mut pending);
    }
    // Late replies: QEMU takes in what the pty still holds at the guest's pace.
    let end = Instant::now() + Duration::from_secs(20);
    while Instant::now() < end && !pending.is_empty() {
        c.pump(Duration::from_millis(10)).expect("link");
        answered += collect(&mut c, &mut pending);
    }
    let late = t0.elapsed();
    let after = state(&mut c);
    // The steps under the flood, as sampled by telemetry (every 10th tick).
    let flood_steps: Vec<u32> = c.telemetry[seen_before..]
        .iter()
        .filter(|t| t.tick > before.tick && t.tick <= after.tick)
        .map(|t| t.counters.last_step_cost)
        .collect();
    let flood_worst = flood_steps.iter().copied().max().unwrap_or(0);
    let k0 = before.counters;
    let k1 = after.counters;
    let ticks = after.tick.wrapping_sub(before.tick);
    // Bytes per second of the device's own clock (a tick is 1 ms of guest time).
    let rate = bytes * 1000 / u64::from(ticks.max(1));
    let bad = (k1.crc_errors + k1.truncated + k1.oversized + k1.undecodable)
        - (k0.crc_errors + k0.truncated + k0.oversized + k0.undecodable);
    assert!(sent > 100, "only {sent} pings");
    assert!(
        rate >= LINE_RATE,
        "the flood reached only {rate} B/s of device time (line rate {LINE_RATE} B/s)"
    );
    assert_eq!(
        k1.loop_overruns - k0.loop_overruns,
        0,
        "ticks missed under the flood"
    );
    assert_eq!(
        answered,
        sent,
        "{} pings unanswered after {late:?}: {k0:?} → {k1:?}",
        sent - answered
    );
    assert_eq!(k1.tx_dropped - k0.tx_dropped, 0, "output dropped");
    assert_eq!(k1.rx_overruns - k0.rx_overruns, 0, "received bytes lost");
    assert!(bad > 0, "the garbage was not counted");
    // The step cost is counted from the tick's start to the step's end (so it includes
    // the wake-up and what was served before the step); under the flood it stays
    // inside the tick.
    assert!(
        flood_steps.len() > 50,
        "{} steps sampled",
        flood_steps.len()
    );
    assert!(
        flood_worst > 0 && flood_worst < CYCLES_PER_TICK,
        "a step under the flood took {flood_worst} of {CYCLES_PER_TICK} cycles"
    );
    // The move under the flood completes.
    let t = c
        .watch_until(Duration::from_secs(20), |t| {
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("pose move finishes");
    assert_eq!(t.last_move.status, MoveStatus::Reached, "{t:?}");
    assert_eq!(
        t.counters.loop_overruns, k0.loop_overruns,
        "ticks missed later"
    );
    // Cycles are SysTick counts at 25 MHz; under shift=0 one is 40 instructions.
    println!(
        "figure: QEMU -icount shift=0 flood (spinning image): {bytes} bytes ({sent} pings among garbage) in \
         {ticks} ticks of device time = {rate} B/s ({:.1}× the {LINE_RATE} B/s line rate), \
         mid pose move: 0 missed ticks, {answered}/{sent} pings answered, tx_dropped 0, \
         rx_overruns 0, {bad} bad frames counted, the move reached its target; control step \
         (from the tick's start to the step's end) under the flood: worst of {} sampled \
         steps {flood_worst} cycles = {} instructions, {:.1} % of the tick",
        rate as f64 / LINE_RATE as f64,
        flood_steps.len(),
        u64::from(flood_worst) * 40,
        f64::from(flood_worst) * 100.0 / f64::from(CYCLES_PER_TICK),
    );
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_receive_ring_overrun_is_counted_not_silent() {
    let elf = qemu_image().with_file_name("chasles-qemu-stall");
    assert!(
        elf.is_file(),
        "{} missing: `cargo xtask firmware` builds it beside the firmware",
        elf.display()
    );
    let b = Board::qemu(&elf);
    let mut c = b.connect();
    // Quiet: only replies on the line.
    let _ = c.request_with(
        Command::SetTelemetry { period_ticks: 0 },
        Duration::from_secs(2),
    );
    let before = state(&mut c);
    let _ = c.take_responses();
    let t0 = Instant::now();
    let mut rng = XorShift32(0x5EED_0001);
    let (mut sent, mut bytes) = (0u32, 0u64);
    // seq → (nonce, bytes on the line: the leading delimiter and the frame).
    let mut pending: HashMap<u32, (u32, u64)> = HashMap::new();
    let (mut answered, mut answered_bytes) = (0u32, 0u64);
    let mut take = |c: &mut Client, pending: &mut HashMap<u32, (u32, u64)>| {
        for r in c.take_responses() {
            if let Some((want, len)) = pending.remove(&r.seq) {
                assert_eq!(r.result, Ok(Reply::Pong { nonce: want }), "seq {}", r.seq);
                answered += 1;
                answered_bytes += len;
            }
        }
    };
    // 16 pings every 20 ms (about 11 kB/s) for 4.5 s: through at least two stalls
    // (one every 2 s of device time), about 2.8 kB into a 1 KiB ring during each, and
    // slow enough for QEMU to keep up between the stalls.
    let mut batch = 0u32;
    while t0.elapsed() < Duration::from_millis(4500) {
        let due = t0 + Duration::from_millis(20) * batch;
        while Instant::now() < due {
            c.pump(due - Instant::now()).expect("link");
            take(&mut c, &mut pending);
        }
        batch += 1;
        for _ in 0..16 {
            let nonce = rng.next_u32();
            let seq = c.send(Command::Ping { nonce }).expect("link");
            let len = wire::encode(&wire::Request {
                seq,
                command: Command::Ping { nonce },
            })
            .expect("frame")
            .len() as u64
                + 1;
            bytes += len;
            pending.insert(seq, (nonce, len));
            sent += 1;
        }
        c.pump(Duration::ZERO).expect("link");
        take(&mut c, &mut pending);
    }
    // Late replies: until none has come for 1.5 s (QEMU on a loaded host may still be
    // taking in what the pty holds), at most 30 s.
    let end = Instant::now() + Duration::from_secs(30);
    let mut quiet_since = Instant::now();
    while Instant::now() < end && quiet_since.elapsed() < Duration::from_millis(1500) {
        let n = pending.len();
        c.pump(Duration::from_millis(10)).expect("link");
        take(&mut c, &mut pending);
        if pending.len() != n {
            quiet_since = Instant::now();
        }
    }
    let lost_frame_bytes: u64 = pending.values().map(|(_, len)| len).sum();
    let longest = pending.values().map(|(_, len)| *len).max().unwrap_or(0);
    // A request can itself fall into a later stall's overflow: ask again.
    let after = (0..10)
        .find_map(
            |_| match c.request_with(Command::GetState, Duration::from_secs(1)) {
                Ok(Reply::State(t)) => Some(t),
                _ => None,
            },
        )
        .expect("the device answers GetState");
    let lost_bytes = u64::from(after.counters.rx_overruns - before.counters.rx_overruns);
    let missed = after.counters.loop_overruns - before.counters.loop_overruns;
    let ticks = after.tick.wrapping_sub(before.tick);
    let lost = sent - answered;
    let stalls = u64::from(ticks / 2000) + 1;
    assert!(lost > 0, "no ping lost: the ring never overflowed");
    assert!(
        lost_bytes > 0,
        "{lost} pings lost and rx_overruns did not move: a silent overrun"
    );
    // Counted byte for byte: what the device saw covers what it answered, and the
    // lost pings are covered by the bytes counted as lost (one gap per stall can also
    // cut the frame on each side of it).
    assert!(
        answered_bytes <= bytes - lost_bytes,
        "{answered} pings ({answered_bytes} bytes) answered from {} bytes seen",
        bytes - lost_bytes
    );
    assert!(
        lost_frame_bytes <= lost_bytes + 2 * longest * stalls,
        "{lost} pings ({lost_frame_bytes} bytes) lost but only {lost_bytes} bytes counted \
         lost ({stalls} stalls)"
    );
    // The stall itself is seen too: missed ticks, and the Overrun fault.
    assert!(missed >= 240, "{missed} missed ticks for a 250 ms stall");
    assert_eq!(after.fault, Some(Fault::Overrun), "{after:?}");
    assert_eq!(
        c.request(Command::ClearFault {
            fault: Fault::Overrun
        })
        .ok(),
        Some(Reply::Done),
        "the Overrun fault clears"
    );
    // And the link is usable again.
    let j = JointVec::from_slice(&READY).expect("6");
    assert!(matches!(
        c.request(Command::ComputeFk { joints: j }),
        Ok(Reply::Fk(_))
    ));
    println!(
        "figure: QEMU receive ring (1 KiB, loop stalled 250 ms every 2000 ticks): {sent} pings \
         ({bytes} bytes) written through at most {stalls} stall window(s): {lost} lost \
         ({lost_frame_bytes} bytes), rx_overruns +{lost_bytes} bytes (covering the lost pings \
         but the frames cut at each gap's edges), loop_overruns +{missed}, Overrun fault \
         latched and cleared; the answered pings' {answered_bytes} bytes all arrived"
    );
}
