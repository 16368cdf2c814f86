//! The fault-injection scenarios, each a function of the [`Board`] it runs on, so the
//! host simulator and the Cortex-M image under QEMU run the same code
//! (`tests/fault_injection.rs` lists both): link loss mid-move (port closed; port open
//! but silent), a garbage flood interleaved with valid requests at the link's full
//! rate, truncated and mangled frames at every byte position, duplicated and reordered
//! sequence numbers, invalid model uploads, commands outside the limits, the e-stop in
//! every mode, and reconnecting after a fault.
//!
//! Every scenario also checks, from all the telemetry it saw, that the arm never left
//! its position limits nor exceeded its velocity limits. Each measured figure is printed
//! as a line starting with `figure:` (collected by `cargo xtask robustness`) only after
//! — or right before — the assertions that hold it.

use std::time::{Duration, Instant};

use chasles_wire::WireChainError;
use chasles_wire::{
    self as wire, flags, Command, Fault, Gains, JointVec, Mode, Model, ModelError, MoveStatus,
    Param, ReferenceFrame, Refusal, Reply, Request, Telemetry, Tolerance, WirePose,
};

use crate::board::{Board, Client, ClientError, Kind, Port};
use crate::rng::XorShift32;

// The firmware's start configuration.
use crate::scenarios::POSE_TOLERANCE;
use chasles_core::robots::UR5_READY as READY;

fn joints(q: &[f32]) -> JointVec {
    JointVec::from_slice(q).expect("≤ 8 joints")
}

fn offset(dq: [f32; 6]) -> [f32; 6] {
    let mut q = READY;
    for (a, d) in q.iter_mut().zip(dq) {
        *a += d;
    }
    q
}

fn model(c: &mut Client) -> Model {
    match c.request(Command::GetModel) {
        Ok(Reply::Model(m)) => m,
        r => panic!("GetModel: {r:?}"),
    }
}

fn gains(c: &mut Client) -> Gains {
    match c.request(Command::GetGains) {
        Ok(Reply::Gains(g)) => g,
        r => panic!("GetGains: {r:?}"),
    }
}

fn refused(r: Result<Reply, ClientError>) -> Refusal {
    match r {
        Err(ClientError::Refused(e)) => e,
        r => panic!("expected a refusal, got {r:?}"),
    }
}

fn started(r: Result<Reply, ClientError>) -> u32 {
    match r {
        Ok(Reply::MoveStarted { move_id }) => move_id,
        r => panic!("expected MoveStarted, got {r:?}"),
    }
}

/// Every telemetry frame inside the model's position limits and within its velocity
/// limits (the controller's limit handling scales in `f32`: 0.1 % slack).
fn assert_within_limits(m: &Model, ts: &[Telemetry]) {
    for t in ts {
        for (j, ((q, v), l)) in t
            .positions
            .iter()
            .zip(t.velocities.iter())
            .zip(m.limits.iter())
            .enumerate()
        {
            assert!(
                *q >= l.lower && *q <= l.upper,
                "tick {}: joint {j} at {q} outside [{}, {}]",
                t.tick,
                l.lower,
                l.upper
            );
            assert!(
                v.abs() <= l.velocity * 1.001,
                "tick {}: joint {j} at {v} rad/s over its limit {}",
                t.tick,
                l.velocity
            );
        }
    }
}

fn pump_for(c: &mut Client, d: Duration) {
    let end = Instant::now() + d;
    while Instant::now() < end {
        c.pump(Duration::from_millis(10)).expect("link");
    }
}

fn bad_frames(t: &Telemetry) -> u32 {
    let k = t.counters;
    k.crc_errors + k.truncated + k.oversized + k.undecodable
}

// ----- link loss -----

/// How long past the watchdog a link-loss scenario waits, in wall time, for the stop
/// (a failure's timeout only): the boards run simulated time in lockstep, which falls
/// behind wall time on a loaded host (measured 3–4× slower with six busy processes on
/// two cores); the bounds themselves are in the device's ticks.
const STOP_WAIT: Duration = Duration::from_secs(20);

/// The watchdog the link-loss scenarios set, per board. On QEMU it is longer: QEMU
/// polls a hung-up pty once a second (and drops the guest's output meanwhile), so the
/// port-closed watcher sees nothing for up to a second; and a 300 ms watchdog on a
/// loaded 2-core host fires while the host is still pinging (measured: `LinkLost`
/// during the acceleration, with 16 ticks missed and 563 telemetry frames dropped).
fn watchdog_ms(kind: Kind) -> u16 {
    match kind {
        Kind::Sim => 300,
        Kind::Qemu => 1500,
    }
}

/// Starts a fast joint move that outlasts the watchdog (joint 0 first to −6.1 rad, then
/// toward +6.1 rad, inside its ±2π limits: 12.2 rad at 3.15 rad/s, so that the move
/// cannot end by itself before the watchdog fires even when the host reads the state
/// late behind QEMU's telemetry backlog) with telemetry every tick; returns the
/// device's state at the last valid frame it will get (a `GetState` reply).
/// The last frame that feeds the watchdog (a heartbeat) was served between these two
/// states' ticks: the host sees neither the tick it was served at nor how long the
/// device took to serve the requests around it, so a bound from below counts from
/// `before` and a bound from above from `after`.
struct Feed {
    before: Telemetry,
    after: Telemetry,
}

fn start_fast_move(c: &mut Client, watchdog_ms: u16) -> Feed {
    // The slow way to the start under the longest watchdog: a loaded host must not
    // lose the link before the test begins.
    assert_eq!(
        c.request(Command::SetWatchdog {
            timeout_ms: wire::MAX_WATCHDOG_MS
        })
        .ok(),
        Some(Reply::Done)
    );
    let mut from = READY;
    from[0] -= 6.1;
    let id = started(c.request(Command::MoveJoints {
        target: joints(&from),
    }));
    let t = c
        .watch_until(Duration::from_secs(15), |t| {
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("the start position is reached");
    assert_eq!(t.last_move.status, MoveStatus::Reached, "{t:?}");
    assert_eq!(
        c.request(Command::SetWatchdog {
            timeout_ms: watchdog_ms
        })
        .ok(),
        Some(Reply::Done)
    );
    assert_eq!(
        c.request(Command::SetTelemetry { period_ticks: 1 }).ok(),
        Some(Reply::Done)
    );
    let mut to = READY;
    to[0] += 6.1;
    started(c.request(Command::MoveJoints {
        target: joints(&to),
    }));
    c.watch_until(Duration::from_secs(5), |t| {
        t.velocities.iter().any(|v| v.abs() > 2.0)
    })
    .expect("moving fast");
    // The last frame that feeds the watchdog (v4: a heartbeat, not a query), between
    // two states, whose replies tell the tick (queries do not feed the watchdog).
    let before = c.state();
    assert_eq!(c.request(Command::Heartbeat).ok(), Some(Reply::Done));
    let after = c.state();
    assert_eq!(after.mode, Mode::JointMove, "{after:?}");
    Feed { before, after }
}

/// How the arm stopped after the last valid frame: the ticks from it until the
/// velocities were zero, at least and at most (the frame was served inside the
/// [`Feed`] window), and the largest joint distance travelled from `feed.after` (at
/// most what was travelled from the frame itself).
struct Stop {
    ticks_min: u32,
    ticks_max: u32,
    dist: f32,
    /// The device's state when it was first seen stopped, the fault it latched after
    /// and its missed-tick count then (for the failure message).
    state: (Mode, Option<Fault>, Option<Fault>, u32),
}

fn measure_stop(feed: &Feed, telemetry: &[Telemetry]) -> Stop {
    let last = &feed.after;
    let stopped = telemetry
        .iter()
        .find(|t| t.tick > last.tick && t.velocities.iter().all(|v| *v == 0.0))
        .unwrap_or_else(|| panic!("never stopped ({} telemetry frames)", telemetry.len()));
    let dist = stopped
        .positions
        .iter()
        .zip(last.positions.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    Stop {
        ticks_min: stopped.tick - last.tick,
        ticks_max: stopped.tick - feed.before.tick,
        dist,
        state: (
            stopped.mode,
            stopped.fault,
            telemetry
                .iter()
                .find(|t| t.tick >= stopped.tick && t.fault.is_some())
                .and_then(|t| t.fault),
            stopped.counters.loop_overruns,
        ),
    }
}

/// Bounds: watchdog + the jerk-limited stop from the velocity limit (3.15 rad/s at
/// 10 rad/s² and 100 rad/s³: v/a + 2a/j = 515 ticks, plus a/j for an acceleration in
/// progress) + 20 ticks (steps a loaded host makes the simulator skip); distance: full
/// speed through the watchdog time plus the braking distance `v²/2a + v·a/2j`, +2 %,
/// + 20 ticks at full speed.
fn assert_stop_bounds(what: &str, wd: u16, stop: &Stop, g: &Gains, vmax: f32) {
    let (ticks, dist) = (stop.ticks_min, stop.dist);
    let (a, j) = (g.deceleration, chasles_core::chain::DEFAULT_JERK as f32);
    let decel_ticks = ((vmax / a + 3.0 * a / j) * 1000.0).ceil() as u32;
    let bound_ticks = u32::from(wd) + decel_ticks + 20;
    let bound_dist =
        (vmax * f32::from(wd) / 1000.0 + vmax * vmax / (2.0 * a) + vmax * a / (2.0 * j)) * 1.02
            + vmax * 0.02;
    // The stop is the watchdog's: not before it could fire (an arm that stopped for
    // another reason, e.g. its move ended, would fail here or on the LinkLost fault).
    assert!(
        stop.ticks_max > u32::from(wd),
        "{what}: stopped before the watchdog ({} ticks after the state before the last \
         heartbeat; mode, fault, the fault latched after and the missed ticks then: {:?})",
        stop.ticks_max,
        stop.state
    );
    assert!(
        ticks <= bound_ticks,
        "{what}: {ticks} > {bound_ticks} ticks"
    );
    assert!(dist <= bound_dist, "{what}: {dist} > {bound_dist} rad");
    println!(
        "figure: link loss ({what}, watchdog {wd} ms): stopped {ticks}–{} ticks after the \
         last valid frame (bound {bound_ticks}), travelled {dist:.3} rad (bound \
         {bound_dist:.3})",
        stop.ticks_max
    );
}

fn assert_link_lost_then_recover(c: &mut Client) {
    let a = c.state();
    assert_eq!(a.mode, Mode::Faulted, "{a:?}");
    assert_eq!(a.fault, Some(Fault::LinkLost));
    assert_eq!(a.last_move.status, MoveStatus::Aborted);
    assert!(a.velocities.iter().all(|v| *v == 0.0));
    assert_eq!(
        refused(c.request(Command::MoveJoints {
            target: joints(&READY)
        })),
        Refusal::Faulted {
            fault: Fault::LinkLost
        }
    );
    assert_eq!(
        c.request(Command::ClearFault {
            fault: Fault::LinkLost
        })
        .ok(),
        Some(Reply::Done)
    );
    assert_eq!(c.state().mode, Mode::Idle);
    // Usable again: a move back completes.
    let id = started(c.request(Command::MoveJoints {
        target: joints(&READY),
    }));
    let t = c
        .watch_until(Duration::from_secs(10), |t| {
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("move after recovery");
    assert_eq!(
        t.last_move.status,
        MoveStatus::Reached,
        "fault {:?}, counters {:?}",
        t.fault,
        t.counters
    );
}

/// Link loss, port closed mid-move: the host's port goes away; a watcher reopens it
/// without sending a byte and sees the watchdog stop the arm within the bound.
pub fn link_loss_port_closed(b: &Board) {
    let wd = watchdog_ms(b.kind);
    let mut c = b.connect();
    let m = model(&mut c);
    let g = gains(&mut c);
    let feed = start_fast_move(&mut c, wd);
    let mut seen = c.telemetry.clone();
    drop(c); // the port closes mid-move
    std::thread::sleep(Duration::from_millis(30));
    // Reopen without sending a byte (the watchdog stays unfed) and watch the stop in the
    // device's own telemetry (every tick).
    let port = Port::open(&b.pty).expect("reopen");
    let mut watcher = Client::new(port);
    let deadline = Instant::now() + Duration::from_millis(u64::from(wd)) + STOP_WAIT;
    while Instant::now() < deadline
        && !watcher
            .telemetry
            .iter()
            .any(|t| t.mode == Mode::Faulted && t.tick > feed.after.tick)
    {
        watcher.pump(Duration::from_millis(10)).expect("link");
    }
    seen.extend(watcher.telemetry.iter().cloned());
    // The watcher saw the arm still moving before the stop (not only its end).
    assert!(
        watcher
            .telemetry
            .iter()
            .any(|t| t.tick > feed.after.tick && t.mode == Mode::JointMove),
        "the watcher saw no telemetry from before the stop"
    );
    let stop = measure_stop(&feed, &watcher.telemetry);
    assert_stop_bounds(
        &format!("{:?}, port closed", b.kind),
        wd,
        &stop,
        &g,
        m.limits[0].velocity,
    );
    assert_within_limits(&m, &seen);
    // Reconnect (pinging) and recover.
    let mut c = b.connect();
    assert_link_lost_then_recover(&mut c);
    assert_within_limits(&m, &c.telemetry);
}

/// Link loss, port open but silent mid-move: the watchdog stops the arm within the
/// bound, monotonically; the fault is reported and cleared, and the arm moves again.
pub fn link_loss_bytes_stopped(b: &Board) {
    let wd = watchdog_ms(b.kind);
    let mut c = b.connect();
    let m = model(&mut c);
    let g = gains(&mut c);
    let feed = start_fast_move(&mut c, wd);
    let last = &feed.after;
    // The port stays open; the host just stops sending.
    let from = c.telemetry.len();
    let deadline = Instant::now() + Duration::from_millis(u64::from(wd)) + STOP_WAIT;
    while Instant::now() < deadline
        && !c.telemetry[from..]
            .iter()
            .any(|t| t.mode == Mode::Faulted && t.tick > last.tick)
    {
        c.pump(Duration::from_millis(10)).expect("link");
    }
    let stop = measure_stop(&feed, &c.telemetry[from..]);
    assert_stop_bounds(
        &format!("{:?}, bytes stopped", b.kind),
        wd,
        &stop,
        &g,
        m.limits[0].velocity,
    );
    // The decay is monotone: no joint speeds up once the watchdog's stop has ramped
    // off the acceleration the move had (a jerk-limited stop from an accelerating
    // command first gains up to a²/2j: it starts from what the drives were sent).
    let ramp_off = ((m.limits[0].acceleration / m.limits[0].jerk) * 1050.0).ceil() as u32;
    let after: Vec<&Telemetry> = c.telemetry[from..]
        .iter()
        .filter(|t| t.tick > last.tick + u32::from(wd) + 1 + ramp_off)
        .collect();
    for w in after.windows(2) {
        let a = w[0].velocities.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let b = w[1].velocities.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(b <= a + 1e-4, "speed rose while stopping: {a} → {b}");
    }
    assert_link_lost_then_recover(&mut c);
    assert_within_limits(&m, &c.telemetry);
}

// ----- garbage flood -----

/// A garbage flood interleaved with pings, as fast as the pty takes it, mid-move:
/// every ping is answered (each is delimited, so garbage can only cost the frame it is
/// glued to, and the pings are not glued to anything), no reply is dropped, no received
/// byte is lost, the loop keeps ticking, and the move completes.
pub fn garbage_flood(b: &Board) {
    let mut c = b.connect();
    let m = model(&mut c);
    assert_eq!(
        c.request(Command::SetTelemetry { period_ticks: 10 }).ok(),
        Some(Reply::Done)
    );
    // A quiet window first (idle: the watchdog is not armed): the overruns the
    // machine's load causes by itself.
    let quiet0 = c.state();
    pump_for(&mut c, Duration::from_millis(500));
    let quiet1 = c.state();
    let quiet_ticks = quiet1.tick - quiet0.tick;
    let quiet_overruns = quiet1.counters.loop_overruns - quiet0.counters.loop_overruns;
    // Mid-move, so the watchdog and the control law run under the flood too.
    let id = started(c.request(Command::MoveJoints {
        target: joints(&offset([0.6, -0.3, 0.3, 0.2, -0.2, 0.3])),
    }));
    let before = c.state();
    let t0 = Instant::now();
    let mut rng = XorShift32(0x1234_5678);
    let (mut sent, mut answered, mut garbage) = (0u32, 0u32, 0usize);
    let mut pending = std::collections::HashMap::new();
    // As fast as the pty takes it (writes block while it is full), reading replies in
    // between so the device's transmit side never backs up.
    while t0.elapsed() < Duration::from_millis(1500) {
        // The controlling host's heartbeat beside each ping (pings are queries: they
        // do not keep the move alive), as dense as the pings that fed it before v4.
        c.send(Command::Heartbeat).expect("link");
        let n = 64 + (rng.next_u32() % 512) as usize;
        let g = rng.bytes(n);
        garbage += n;
        c.send_raw(&g).expect("link");
        let nonce = rng.next_u32();
        let seq = c.send(Command::Ping { nonce }).expect("link");
        pending.insert(seq, nonce);
        sent += 1;
        c.pump(Duration::ZERO).expect("link");
        for r in c.take_responses() {
            if let Some(want) = pending.remove(&r.seq) {
                assert_eq!(r.result, Ok(Reply::Pong { nonce: want }), "seq {}", r.seq);
                answered += 1;
            }
        }
    }
    let flood = t0.elapsed();
    // Late replies (QEMU may still be taking in what the pty holds: one byte at a time
    // through its UART model, slower still on a loaded machine, where 5 s was once too
    // short for the last two). The wait ends as soon as every ping is answered.
    let end = Instant::now() + Duration::from_secs(20);
    while Instant::now() < end && !pending.is_empty() {
        c.pump(Duration::from_millis(10)).expect("link");
        for r in c.take_responses() {
            if let Some(want) = pending.remove(&r.seq) {
                assert_eq!(r.result, Ok(Reply::Pong { nonce: want }));
                answered += 1;
            }
        }
    }
    let after = c.state();
    let fraction = f64::from(answered) / f64::from(sent);
    let ticks = after.tick - before.tick;
    let wall_ms = t0.elapsed().as_millis() as u32;
    let overruns = after.counters.loop_overruns - before.counters.loop_overruns;
    let rate = garbage as f64 / flood.as_secs_f64() / 1000.0;
    let tx_dropped = after.counters.tx_dropped - before.counters.tx_dropped;
    let rx_lost = after.counters.rx_overruns - before.counters.rx_overruns;
    let bad = bad_frames(&after) - bad_frames(&before);
    // QEMU takes bytes in one at a time through its UART model: a slower flood.
    let least = match b.kind {
        Kind::Sim => 100,
        Kind::Qemu => 20,
    };
    assert!(sent > least, "only {sent} requests in the flood");
    assert_eq!(
        answered,
        sent,
        "{} of {sent} pings unanswered (tx_dropped {tx_dropped}, rx_overruns {rx_lost})",
        sent - answered
    );
    assert_eq!(
        tx_dropped, 0,
        "replies or telemetry dropped under the flood"
    );
    assert_eq!(rx_lost, 0, "received bytes lost under the flood");
    // The loop kept ticking through the flood (it reads at most 1 KiB a tick, which
    // costs microseconds) and, the boards being in lockstep, missed no tick: a host
    // stall replays the ticks it held up or slips simulated time, never a late step.
    // Simulated time may fall behind wall time on a loaded machine (QEMU's SysTick,
    // a host timer, ran at 47–73 % of wall time on one): the floor, on the simulator
    // only, catches a stalled loop, not a busy host.
    if b.kind == Kind::Sim {
        assert!(ticks * 2 >= wall_ms, "{ticks} ticks in {wall_ms} ms");
    }
    assert_eq!(
        overruns, 0,
        "{overruns} overruns in {ticks} ticks (quiet: {quiet_overruns} in {quiet_ticks})"
    );
    assert!(bad > 0, "the garbage was not counted");
    // The move under the flood completes.
    let t = c
        .watch_until(Duration::from_secs(10), |t| {
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("move finishes");
    assert_eq!(t.last_move.status, MoveStatus::Reached);
    assert_within_limits(&m, &c.telemetry);
    println!(
        "figure: garbage flood ({:?}): {garbage} bytes of garbage in {:.2} s ({rate:.0} kB/s) \
         with {sent} pings interleaved: {answered} answered ({:.2} %); {ticks} ticks in \
         {wall_ms} ms, {overruns} overruns (quiet: {quiet_overruns} in {quiet_ticks}); {bad} bad \
         frames counted; tx_dropped {tx_dropped}, rx_overruns {rx_lost}; the move under it \
         reached its target",
        b.kind,
        flood.as_secs_f64(),
        fraction * 100.0,
    );
}

// ----- truncated and mangled frames -----

/// Every strict prefix, single-byte deletion and single-bit flip of a request frame:
/// each counted by kind exactly once, none executed; the intact frame then executes.
pub fn truncated_and_mangled(b: &Board) {
    let mut c = b.connect();
    let m = model(&mut c);
    let before = c.state();
    let seq = 0x00AB_CDEF;
    let req = Request {
        seq,
        command: Command::MoveJoints {
            target: joints(&offset([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])),
        },
    };
    let frame = wire::encode(&req).expect("encodes");
    let body = &frame[..frame.len() - 1]; // without its delimiter
    let mut stream = Vec::new();
    let mut n = 0u32;
    // Every strict prefix (cut at every byte position), delimited.
    for k in 1..body.len() {
        stream.push(0);
        stream.extend_from_slice(&body[..k]);
        stream.push(0);
        n += 1;
    }
    // Every single-byte deletion, and every single-bit flip of every byte.
    for k in 0..body.len() {
        stream.push(0);
        stream.extend(
            body.iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|x| x.1),
        );
        stream.push(0);
        n += 1;
        for bit in 0..8 {
            let mut f = body.to_vec();
            f[k] ^= 1 << bit;
            // A flip to 0x00 splits the frame in two bad ones.
            n += if f[k] == 0 {
                u32::from(k > 0) + u32::from(k + 1 < f.len())
            } else {
                1
            };
            stream.push(0);
            stream.extend_from_slice(&f);
            stream.push(0);
        }
    }
    // In batches cut right after a delimiter (where the device's decoder is clean), each
    // followed by a ping round trip: the stream never outruns a board's receive buffer
    // (QEMU's UART ring holds 1 KiB), so what is counted is exactly what was sent.
    let mut pings = 0u32;
    let mut from = 0;
    for (i, &x) in stream.iter().enumerate() {
        if x == 0 && (i + 1 - from >= 200 || i + 1 == stream.len()) {
            c.send_raw(&stream[from..=i]).expect("link");
            from = i + 1;
            let nonce = 0x7000 + pings;
            assert_eq!(
                c.request_with(Command::Ping { nonce }, Duration::from_secs(10))
                    .ok(),
                Some(Reply::Pong { nonce }),
                "no reply after a batch of mangled frames"
            );
            pings += 1;
        }
    }
    assert_eq!(from, stream.len());
    let after = c.state();
    let counted = bad_frames(&after) - bad_frames(&before);
    assert_eq!(counted, n, "{:?} → {:?}", before.counters, after.counters);
    let fig = format!(
        "figure: truncated/mangled ({:?}): {n} bad frames from one {}-byte request, {counted} \
         counted (crc {}, truncated {}, undecodable {}); none executed, the intact frame then \
         executed",
        b.kind,
        body.len(),
        after.counters.crc_errors - before.counters.crc_errors,
        after.counters.truncated - before.counters.truncated,
        after.counters.undecodable - before.counters.undecodable,
    );
    assert!(
        c.take_responses().iter().all(|r| r.seq != seq),
        "a mangled frame was answered"
    );
    assert_eq!(after.mode, Mode::Idle);
    assert_eq!(after.last_move, before.last_move, "a mangled move ran");
    // The pings and this GetState, nothing else.
    assert_eq!(
        after.counters.frames_ok,
        before.counters.frames_ok + pings + 1
    );
    // The next valid request is answered, the intact one executes.
    c.send_raw(&frame).expect("link");
    let end = Instant::now() + Duration::from_secs(2);
    let r = loop {
        c.pump(Duration::from_millis(10)).expect("link");
        if let Some(r) = c.take_response(seq) {
            break r;
        }
        assert!(Instant::now() < end, "the intact frame was not answered");
    };
    assert!(matches!(r.result, Ok(Reply::MoveStarted { .. })), "{r:?}");
    pump_for(&mut c, Duration::from_millis(100));
    assert_within_limits(&m, &c.telemetry);
    println!("{fig}");
}

// ----- sequence numbers -----

fn wait_responses(c: &mut Client, n: usize) -> Vec<wire::Response> {
    let mut got = Vec::new();
    let end = Instant::now() + Duration::from_secs(2);
    while got.len() < n && Instant::now() < end {
        c.pump(Duration::from_millis(10)).expect("link");
        got.extend(c.take_responses());
    }
    got
}

/// Reordered, repeated and wrapping sequence numbers are echoed in order; a duplicated
/// state-changing request is answered with its first reply and executed once.
pub fn sequence_numbers(b: &Board) {
    let mut c = b.connect();
    let m = model(&mut c);
    // Reordered, repeated and wrapping sequence numbers: each reply carries the
    // request's number, in the order sent (the device serves frames in order).
    let seqs = [100u32, 100, 50, u32::MAX, 0, 200, 150, 150, 1];
    for (i, s) in seqs.iter().enumerate() {
        c.send_with_seq(*s, Command::Ping { nonce: i as u32 })
            .expect("link");
    }
    let got = wait_responses(&mut c, seqs.len());
    let pairs: Vec<(u32, Result<Reply, Refusal>)> =
        got.into_iter().map(|r| (r.seq, r.result)).collect();
    let want: Vec<(u32, Result<Reply, Refusal>)> = seqs
        .iter()
        .enumerate()
        .map(|(i, s)| (*s, Ok(Reply::Pong { nonce: i as u32 })))
        .collect();
    assert_eq!(pairs, want);

    // Exactly once: a duplicated state-changing frame (the host retrying after a lost
    // reply) is answered with the first reply and not executed again — one move, never
    // preempted by its own copy.
    let target = joints(&offset([0.2, 0.1, 0.0, 0.0, 0.0, 0.0]));
    c.send_with_seq(
        7,
        Command::MoveJoints {
            target: target.clone(),
        },
    )
    .expect("link");
    c.send_with_seq(
        7,
        Command::MoveJoints {
            target: target.clone(),
        },
    )
    .expect("link");
    let got = wait_responses(&mut c, 2);
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(got.iter().all(|r| r.seq == 7));
    let ids: Vec<u32> = got
        .iter()
        .map(|r| match r.result {
            Ok(Reply::MoveStarted { move_id }) => move_id,
            ref e => panic!("{e:?}"),
        })
        .collect();
    assert_eq!(ids[1], ids[0], "a duplicate gets the first reply");
    let t = c
        .watch_until(Duration::from_secs(10), |t| {
            t.last_move.id == ids[0] && t.last_move.status != MoveStatus::Active
        })
        .expect("move finishes");
    assert_eq!(t.last_move.status, MoveStatus::Reached);
    assert!(!c.events.iter().any(|e| matches!(
        e,
        wire::Event::MoveFinished {
            status: MoveStatus::Preempted,
            ..
        }
    )));
    for (p, q) in t.positions.iter().zip(target.iter()) {
        assert!((p - q).abs() < 2e-3, "{p} vs {q}");
    }
    println!(
        "figure: sequence numbers ({:?}): {} reordered/duplicated pings echoed in order; a \
         duplicated MoveJoints is answered with the first reply (move {} both times), executed \
         once, target reached",
        b.kind,
        seqs.len(),
        ids[0]
    );
    assert_within_limits(&m, &c.telemetry);
}

// ----- invalid model uploads -----

/// Invalid model uploads, idle and mid-move: each refused with its own `ModelError`;
/// the model, the gains and the move are kept.
pub fn invalid_models(b: &Board) {
    let mut c = b.connect();
    let good = model(&mut c);
    let g0 = Gains {
        joint: 4.0,
        ..gains(&mut c)
    };
    assert_eq!(c.request(Command::SetGains(g0)).ok(), Some(Reply::Done));
    let cases: Vec<(&str, Model, ModelError)> = {
        let mut v = Vec::new();
        let mut m = good.clone();
        m.screws[2][3] = 0.7;
        v.push((
            "axis not unit",
            m,
            ModelError::Chain(WireChainError::AxisNotUnit { joint: 2 }),
        ));
        let mut m = good.clone();
        m.screws[4][0] = f32::NAN;
        v.push((
            "NaN screw",
            m,
            ModelError::Chain(WireChainError::NonFinite { joint: Some(4) }),
        ));
        let mut m = good.clone();
        m.home.translation[1] = f32::NAN;
        v.push((
            "NaN home",
            m,
            ModelError::Chain(WireChainError::NonFinite { joint: None }),
        ));
        let mut m = good.clone();
        m.limits[1].velocity = f32::INFINITY;
        v.push((
            "infinite velocity limit",
            m,
            ModelError::Chain(WireChainError::NonFinite { joint: Some(1) }),
        ));
        let mut m = good.clone();
        let l = m.limits[3];
        m.limits[3].lower = l.upper;
        m.limits[3].upper = l.lower;
        v.push((
            "swapped limits",
            m,
            ModelError::Chain(WireChainError::LimitsOrder { joint: 3 }),
        ));
        let mut m = good.clone();
        m.limits[5].velocity = 0.0;
        v.push((
            "zero velocity",
            m,
            ModelError::Chain(WireChainError::VelocityLimit { joint: 5 }),
        ));
        let mut m = good.clone();
        m.home.rotation[0][0] = 2.0;
        v.push((
            "home not rigid",
            m,
            ModelError::Chain(WireChainError::HomeNotRigid),
        ));
        let mut m = good.clone();
        m.screws.pop();
        v.push((
            "5 screws",
            m,
            ModelError::WrongJointCount {
                expected: 6,
                got: 5,
            },
        ));
        v
    };
    // Idle.
    for (what, m, want) in &cases {
        assert_eq!(
            refused(c.request(Command::SetModel(m.clone()))),
            Refusal::InvalidModel(*want),
            "{what}"
        );
        assert_eq!(model(&mut c), good, "{what}: the model changed");
        assert_eq!(gains(&mut c), g0, "{what}: the gains changed");
    }
    // During a move (a long one: 2.5 rad, about 1.5 s, so that the refusals below
    // still find it running on a loaded machine, where each round trip to QEMU can
    // take 100 ms): a valid model is refused by mode, not applied (checked first, while
    // the move surely runs); then the invalid ones are refused for the same reasons as
    // when idle; the move goes on to its target.
    let id = started(c.request(Command::MoveJoints {
        target: joints(&offset([2.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
    }));
    let mut slower = good.clone();
    slower.limits[0].velocity = 1.0;
    assert_eq!(
        refused(c.request(Command::SetModel(slower))),
        Refusal::WrongMode {
            mode: Mode::JointMove
        }
    );
    let active = wire::MoveReport {
        id,
        status: MoveStatus::Active,
    };
    let s = c.state();
    assert_eq!(s.mode, Mode::JointMove);
    assert_eq!(s.last_move, active);
    for (what, m, want) in &cases {
        assert_eq!(
            refused(c.request(Command::SetModel(m.clone()))),
            Refusal::InvalidModel(*want),
            "{what} (moving)"
        );
    }
    assert_eq!(
        c.state().last_move,
        active,
        "the move ended before the invalid models were all sent: the check did not run mid-move"
    );
    let t = c
        .watch_until(Duration::from_secs(10), |t| {
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("move finishes");
    assert_eq!(t.last_move.status, MoveStatus::Reached);
    assert_eq!(model(&mut c), good);
    assert_eq!(gains(&mut c), g0);
    println!(
        "figure: invalid models ({:?}): {} kinds refused idle and mid-move with their own \
         ModelError; model, gains and the move kept",
        b.kind,
        cases.len()
    );
    assert_within_limits(&good, &c.telemetry);
}

// ----- commands outside limits -----

/// Commands outside the limits (and unknown / undecodable frames): each refused with its
/// own `Refusal`; nothing changes.
pub fn commands_outside_limits(b: &Board) {
    let mut c = b.connect();
    let m = model(&mut c);
    let g = gains(&mut c);
    let rot = WirePose {
        rotation: [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]],
        ..WirePose::IDENTITY
    };
    let goal = c.fk(&offset([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]));
    let tol = POSE_TOLERANCE;
    let mut over = READY;
    over[4] = m.limits[4].upper + 0.01;
    let mut nan = READY;
    nan[1] = f32::NAN;
    let cases: Vec<(&str, Command, Refusal)> = vec![
        (
            "joint over its limit",
            Command::MoveJoints {
                target: joints(&over),
            },
            Refusal::JointOutOfLimits { joint: 4 },
        ),
        (
            "5 joints",
            Command::MoveJoints {
                target: joints(&READY[..5]),
            },
            Refusal::WrongJointCount {
                expected: 6,
                got: 5,
            },
        ),
        (
            "NaN joint",
            Command::MoveJoints {
                target: joints(&nan),
            },
            Refusal::NotFinite,
        ),
        (
            "zero tolerance",
            Command::MoveToPose {
                target: goal,
                tolerance: Tolerance {
                    position: 0.0,
                    ..tol
                },
            },
            Refusal::OutOfRange {
                param: Param::PositionTolerance,
            },
        ),
        (
            "NaN tolerance",
            Command::MoveToPose {
                target: goal,
                tolerance: Tolerance {
                    orientation: f32::NAN,
                    ..tol
                },
            },
            Refusal::NotFinite,
        ),
        (
            "not a rotation",
            Command::MoveToPose {
                target: rot,
                tolerance: tol,
            },
            Refusal::InvalidPose,
        ),
        (
            "jog too fast",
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
            "jog 0 ms",
            Command::Jog {
                twist: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
                frame: ReferenceFrame::Body,
                duration_ms: 0,
            },
            Refusal::OutOfRange {
                param: Param::JogDuration,
            },
        ),
        (
            "jog NaN",
            Command::Jog {
                twist: [0.0, 0.0, f32::NAN, 0.0, 0.0, 0.0],
                frame: ReferenceFrame::Body,
                duration_ms: 10,
            },
            Refusal::NotFinite,
        ),
        (
            "negative gain",
            Command::SetGains(Gains { linear: -1.0, ..g }),
            Refusal::OutOfRange {
                param: Param::LinearGain,
            },
        ),
        (
            "NaN gain",
            Command::SetGains(Gains {
                deceleration: f32::NAN,
                ..g
            }),
            Refusal::NotFinite,
        ),
        (
            "watchdog 5 ms",
            Command::SetWatchdog { timeout_ms: 5 },
            Refusal::OutOfRange {
                param: Param::WatchdogTimeout,
            },
        ),
        (
            "watchdog 20 s",
            Command::SetWatchdog { timeout_ms: 20_000 },
            Refusal::OutOfRange {
                param: Param::WatchdogTimeout,
            },
        ),
        (
            "FK of 7 joints",
            Command::ComputeFk {
                joints: joints(&[0.0; 7]),
            },
            Refusal::WrongJointCount {
                expected: 6,
                got: 7,
            },
        ),
    ];
    let before = c.state();
    for (what, cmd, want) in &cases {
        assert_eq!(refused(c.request(cmd.clone())), *want, "{what}");
    }
    // Frames with a good CRC that are not a known command: answered with the seq.
    let mut unknown = postcard_request_header(0x51, wire::Command::COUNT);
    unknown.extend_from_slice(&[1, 2, 3]);
    let mut undecodable = postcard_request_header(0x52, 5); // MoveJoints, no body
    undecodable.push(9); // a length of 9 joints > MAX_JOINTS
    for p in [&unknown, &undecodable] {
        c.send_raw(&raw_frame(p)).expect("link");
    }
    let got = wait_responses(&mut c, 2);
    let mut got: Vec<(u32, Result<Reply, Refusal>)> =
        got.into_iter().map(|r| (r.seq, r.result)).collect();
    got.sort_by_key(|x| x.0);
    assert_eq!(
        got,
        vec![
            (0x51, Err(Refusal::UnknownCommand)),
            (0x52, Err(Refusal::Undecodable))
        ]
    );
    let after = c.state();
    assert_eq!(after.mode, Mode::Idle);
    assert_eq!(after.last_move, before.last_move);
    assert_eq!(gains(&mut c), g);
    assert_eq!(model(&mut c), m);
    match c.request(Command::GetInfo) {
        Ok(Reply::Info(i)) => assert_eq!(i.watchdog_ms, 500),
        r => panic!("{r:?}"),
    }
    println!(
        "figure: out-of-range commands ({:?}): {} kinds + unknown/undecodable frames refused \
         with their own Refusal, nothing changed",
        b.kind,
        cases.len()
    );
    assert_within_limits(&m, &c.telemetry);
}

/// postcard varints of a sequence number and a command index.
fn postcard_request_header(seq: u32, tag: u32) -> Vec<u8> {
    let mut v = Vec::new();
    for mut x in [seq, tag] {
        loop {
            let b = (x & 0x7f) as u8;
            x >>= 7;
            if x == 0 {
                v.push(b);
                break;
            }
            v.push(b | 0x80);
        }
    }
    v
}

/// A frame around an arbitrary payload (good CRC), with a leading delimiter.
fn raw_frame(payload: &[u8]) -> Vec<u8> {
    let mut raw = payload.to_vec();
    raw.extend_from_slice(&wire::frame::CRC32C.checksum(payload).to_le_bytes());
    let mut out = vec![0u8; raw.len() + raw.len() / 254 + 2];
    let n = wire::frame::cobs_encode(&raw, &mut out).expect("room");
    out.truncate(n);
    let mut f = vec![0u8];
    f.extend_from_slice(&out);
    f.push(0);
    f
}

// ----- e-stop -----

fn estop_and_check(c: &mut Client, what: &str) {
    let r = c.request(Command::EStop);
    assert_eq!(r.ok(), Some(Reply::Done), "{what}");
    // Zero on the tick it was served: the very next state shows it.
    let a = c.state();
    assert_eq!(a.mode, Mode::Faulted, "{what}: {a:?}");
    assert_eq!(a.fault, Some(Fault::EStop), "{what}");
    assert_ne!(a.flags & flags::ESTOP_LATCHED, 0, "{what}");
    assert!(a.velocities.iter().all(|v| *v == 0.0), "{what}: {a:?}");
    // Latched: motion refused, Stop does not clear it, time does not clear it.
    assert_eq!(
        refused(c.request(Command::MoveJoints {
            target: joints(&READY)
        })),
        Refusal::Faulted {
            fault: Fault::EStop
        },
        "{what}"
    );
    assert_eq!(
        refused(c.request(Command::Jog {
            twist: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
            frame: ReferenceFrame::WorldAligned,
            duration_ms: 100
        })),
        Refusal::Faulted {
            fault: Fault::EStop
        },
        "{what}"
    );
    assert_eq!(c.request(Command::Stop).ok(), Some(Reply::Done));
    pump_for(c, Duration::from_millis(150));
    let b = c.state();
    assert_eq!(
        b.fault,
        Some(Fault::EStop),
        "{what}: cleared without ClearFault"
    );
    for (p, q) in a.positions.iter().zip(b.positions.iter()) {
        assert!(
            (p - q).abs() < 1e-6,
            "{what}: moved after the e-stop {p} → {q}"
        );
    }
    assert!(c
        .telemetry
        .iter()
        .filter(|t| t.tick > a.tick)
        .all(|t| t.mode == Mode::Faulted && t.velocities.iter().all(|v| *v == 0.0)));
    assert_eq!(
        c.request(Command::ClearFault {
            fault: Fault::EStop
        })
        .ok(),
        Some(Reply::Done)
    );
    let s = c.state();
    assert_eq!(s.mode, Mode::Idle, "{what}");
    assert_eq!(s.flags & flags::ESTOP_LATCHED, 0);
}

/// The e-stop in every mode: zero velocity on the serving tick, latched until
/// `ClearFault`, latched across a reconnect.
pub fn estop_every_mode(b: &Board) {
    let mut c = b.connect();
    let m = model(&mut c);
    assert_eq!(
        c.request(Command::SetTelemetry { period_ticks: 5 }).ok(),
        Some(Reply::Done)
    );
    // Idle.
    assert_eq!(c.state().mode, Mode::Idle);
    estop_and_check(&mut c, "idle");
    // Hold (a finished move).
    let id = started(c.request(Command::MoveJoints {
        target: joints(&offset([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])),
    }));
    c.watch_until(Duration::from_secs(5), |t| {
        t.last_move.id == id && t.mode == Mode::Hold
    })
    .expect("hold");
    estop_and_check(&mut c, "hold");
    // Joint move, at speed.
    let id = started(c.request(Command::MoveJoints {
        target: joints(&offset([1.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
    }));
    c.watch_until(Duration::from_secs(5), |t| {
        t.velocities.iter().any(|v| v.abs() > 1.0)
    })
    .expect("joint move");
    estop_and_check(&mut c, "joint move");
    assert!(c.events.iter().any(|e| matches!(
        e,
        wire::Event::MoveFinished { move_id, status: MoveStatus::Aborted } if *move_id == id
    )));
    // Pose move.
    let q = c.state().positions;
    let mut far = [0.0f32; 6];
    far.copy_from_slice(&q);
    far[1] += 0.3;
    far[2] -= 0.3;
    let goal = c.fk(&far);
    started(c.request(Command::MoveToPose {
        target: goal,
        tolerance: POSE_TOLERANCE,
    }));
    c.watch_until(Duration::from_secs(5), |t| {
        t.mode == Mode::PoseMove && t.velocities.iter().any(|v| v.abs() > 0.1)
    })
    .expect("pose move");
    estop_and_check(&mut c, "pose move");
    // Jog.
    started(c.request(Command::Jog {
        twist: [0.0, 0.0, 0.05, 0.0, 0.0, 0.0],
        frame: ReferenceFrame::WorldAligned,
        duration_ms: 2000,
    }));
    c.watch_until(Duration::from_secs(5), |t| {
        t.mode == Mode::Jog && t.velocities.iter().any(|v| v.abs() > 0.01)
    })
    .expect("jog");
    estop_and_check(&mut c, "jog");
    // Stopping (decelerating after Stop).
    started(c.request(Command::MoveJoints {
        target: joints(&offset([-1.5, 0.0, 0.0, 0.0, 0.0, 0.0])),
    }));
    c.watch_until(Duration::from_secs(5), |t| {
        t.velocities.iter().any(|v| v.abs() > 2.0)
    })
    .expect("fast");
    assert_eq!(c.request(Command::Stop).ok(), Some(Reply::Done));
    estop_and_check(&mut c, "stopping");

    // A latched e-stop survives the host going away and coming back.
    assert_eq!(c.request(Command::EStop).ok(), Some(Reply::Done));
    drop(c);
    std::thread::sleep(Duration::from_millis(100));
    let mut c = b.connect();
    let s = c.state();
    assert_eq!(s.fault, Some(Fault::EStop), "{s:?}");
    assert!(s.velocities.iter().all(|v| *v == 0.0));
    assert_eq!(
        c.request(Command::ClearFault {
            fault: Fault::EStop
        })
        .ok(),
        Some(Reply::Done)
    );
    let id = started(c.request(Command::MoveJoints {
        target: joints(&READY),
    }));
    let t = c
        .watch_until(Duration::from_secs(10), |t| {
            t.last_move.id == id && t.last_move.status != MoveStatus::Active
        })
        .expect("move after reconnect");
    assert_eq!(t.last_move.status, MoveStatus::Reached);
    println!(
        "figure: e-stop ({:?}): latched with zero velocity on the serving tick in idle, hold, \
         joint move, pose move, jog and stopping; cleared only by ClearFault; latched across a \
         reconnect",
        b.kind
    );
    assert_within_limits(&m, &c.telemetry);
}
