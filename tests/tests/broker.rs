//! The port broker (`chasles serve`) end to end: one controlling session and any number
//! of observers on one controller, against the host simulator (and the QEMU image when
//! `CHASLES_QEMU_ELF` is set). What it must show:
//! - an observer's queries are answered but never keep a dead host's move alive;
//! - an observer cannot move the arm or clear a fault (`NotController`), but may stop
//!   it (ramped) or e-stop it;
//! - a controller that goes away gets its arm stopped with a ramp at once;
//! - a retried request keeps its exactly-once meaning through the broker;
//! - `chasles` commands given the port find the broker by themselves, `chasles estop`
//!   among them, and the time from `chasles estop` starting to zero velocity;
//! - an e-stop is never queued behind another session's burst of requests: it is
//!   latched within 20 ms while a session floods 3 MB of queries, which get `Busy`
//!   beyond the session's window;
//! - a retry later than the retry window is refused `StaleRetry` by the broker, not
//!   forwarded;
//! - a waypoint program is its uploader's: a session that takes control later cannot
//!   append to it or run it, even by its name, nor learn its name from a refusal.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::time::{Duration, Instant};

use chasles_host::client::{Client, ClientConfig, ClientError, WaitOptions};
use chasles_tests::cli_harness::{scratch, start_qemu, start_sim, Background, Chasles, FakeDevice};
use chasles_wire::{
    self as wire, Command, DeviceMsg, Fault, Mode, MotionScale, MoveStatus, ProgramSegment,
    Refusal, Reply, Request, SegmentTarget,
};

/// The tests of this file one at a time: they measure latencies, and a second
/// simulator and broker running beside them on a 2-core machine would be measured too.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// `chasles serve` for `port`, with its sockets in a directory of this test's own; the
/// socket it prints.
fn serve(port: &str, name: &str) -> (Background, String, std::path::PathBuf) {
    let dir = scratch(name);
    // Private, whatever the umask made of it: the broker refuses a directory its group
    // or others may write to.
    std::fs::set_permissions(&dir, std::os::unix::fs::PermissionsExt::from_mode(0o700)).unwrap();
    let mut b = Chasles::on(port, &["serve"])
        .env("CHASLES_BROKER_DIR", &dir)
        .spawn();
    let socket = b.first_line();
    assert!(socket.ends_with(".sock"), "serve printed {socket:?}");
    (b, socket, dir)
}

fn session(socket: &str) -> Client {
    // What is tested is who may do what, not latency: an emulated board behind the
    // broker on a loaded 2-core machine can take longer than the default 200 ms per
    // attempt (a CI run saw three attempts of a state query time out, 610 ms).
    let mut cfg = ClientConfig::default();
    cfg.reply_timeout = Duration::from_secs(1);
    Client::connect_with(&format!("unix:{socket}"), cfg).expect("a session through the broker")
}

/// A long joint move from the ready-ish start (several seconds).
const FAR: [f32; 6] = [2.5, -2.5, 2.5, -2.5, 2.5, 2.5];

fn refused(r: Result<impl std::fmt::Debug, ClientError>) -> Refusal {
    match r {
        Err(ClientError::Refused { error, .. }) => error,
        other => panic!("not refused: {other:?}"),
    }
}

/// Polls `c`'s state every `every` until `f` holds (at most `max`); the state and when.
fn poll_until(
    c: &mut Client,
    max: Duration,
    every: Duration,
    mut f: impl FnMut(&wire::Telemetry) -> bool,
) -> (wire::Telemetry, Duration) {
    let t0 = Instant::now();
    loop {
        let s = c.state().expect("state through the broker");
        if f(&s) {
            return (s, t0.elapsed());
        }
        assert!(t0.elapsed() < max, "not within {max:?}: {s:?}");
        std::thread::sleep(every);
    }
}

fn observers_and_the_controller(port: &str, name: &str) {
    let (_serve, socket, _dir) = serve(port, name);
    let mut a = session(&socket);
    let mut b = session(&socket);
    if let Some(f) = a.state().unwrap().fault {
        a.clear_fault(f).unwrap();
    }
    let watchdog = Duration::from_millis(u64::from(a.info().watchdog_ms));

    // A controls: its move runs. B may look, not touch.
    let id = a.move_joints(&FAR).expect("the controller moves");
    assert_eq!(refused(b.move_joints(&FAR)), Refusal::NotController);
    assert_eq!(refused(b.heartbeat()), Refusal::NotController);
    assert_eq!(b.state().unwrap().mode, Mode::JointMove);

    // A goes silent (hung, not gone). B polls the state all along: the move still
    // stops on the device's watchdog.
    let (s, took) = poll_until(
        &mut b,
        Duration::from_secs(8),
        Duration::from_millis(20),
        |s| s.mode == Mode::Faulted,
    );
    assert_eq!(s.fault, Some(Fault::LinkLost), "{s:?}");
    assert_eq!(s.last_move.id, id);
    assert!(took >= watchdog / 2, "faulted after {took:?}");
    println!(
        "figure: broker ({name}): a silent controller's move faulted LinkLost {:.0} ms after \
         the move started while an observer polled the state every 20 ms",
        took.as_secs_f64() * 1e3
    );

    // Once A's lease lapses, B may take control; A, now an observer, may still e-stop.
    let t0 = Instant::now();
    loop {
        match b.clear_fault(Fault::LinkLost) {
            Ok(()) => break,
            Err(ClientError::Refused {
                error: Refusal::NotController,
                ..
            }) if t0.elapsed() < Duration::from_secs(5) => {
                std::thread::sleep(Duration::from_millis(100));
            }
            other => panic!("B taking control: {other:?}"),
        }
    }
    b.move_joints(&[0.5, -1.0, 1.0, 0.0, 0.5, 0.0])
        .expect("B moves");
    assert_eq!(refused(a.move_joints(&FAR)), Refusal::NotController);
    // A, an observer, stops B's move (ramped, no e-stop latched) without taking control.
    a.stop().expect("anyone may stop the arm");
    let (s, _) = poll_until(
        &mut b,
        Duration::from_secs(8),
        Duration::from_millis(20),
        |s| s.mode != Mode::JointMove && s.mode != Mode::Stopping,
    );
    assert_eq!(s.last_move.status, MoveStatus::Stopped, "{s:?}");
    assert_eq!(s.fault, None, "{s:?}");
    assert_eq!(refused(a.move_joints(&FAR)), Refusal::NotController);
    b.move_joints(&[0.5, -1.0, 1.0, 0.0, 0.5, 0.0])
        .expect("B still controls");
    a.estop().expect("anyone may e-stop");
    let s = b.state().unwrap();
    assert_eq!(s.fault, Some(Fault::EStop));
    assert!(s.velocities.iter().all(|v| *v == 0.0), "{s:?}");
    b.clear_fault(Fault::EStop).unwrap();
}

/// Six joints in a row (a program segment's target).
fn segment_to(q: &[f32]) -> ProgramSegment {
    ProgramSegment {
        target: SegmentTarget::Joints(q.iter().copied().collect()),
        scale: MotionScale {
            speed: 0.5,
            accel: 1.0,
        },
        blend: 0.0,
    }
}

fn a_program_is_its_uploaders(port: &str, name: &str) {
    let (_serve, socket, _dir) = serve(port, name);
    let mut a = session(&socket);
    let mut b = session(&socket);
    if let Some(f) = a.state().unwrap().fault {
        a.clear_fault(f).unwrap();
    }
    let q0 = a.state().unwrap().positions.to_vec();
    let away: Vec<f32> = q0.iter().map(|q| q + 0.2).collect();
    let theirs = a
        .upload_program(&[segment_to(&away), segment_to(&q0)])
        .expect("A uploads");
    // A's lease lapses; B takes control (a heartbeat is a control command).
    let t0 = Instant::now();
    while b.heartbeat().is_err() {
        assert!(t0.elapsed() < Duration::from_secs(5), "B never got control");
        std::thread::sleep(Duration::from_millis(100));
    }
    let before = b.state().unwrap();
    let mismatch = Refusal::ProgramMismatch { current: 0 };
    let opts = WaitOptions::default();
    assert_eq!(refused(b.run_program(&theirs, &opts, |_| {})), mismatch);
    let append = b.request(Command::ProgramAppend {
        program: theirs.program,
        index: 2,
        segment: segment_to(&away),
    });
    assert_eq!(refused(append), mismatch);
    // A name guessed wrong is refused without naming the device's program.
    let guess = b.request(Command::ProgramRun {
        program: theirs.program.wrapping_add(1),
    });
    assert_eq!(refused(guess), mismatch);
    let after = b.state().unwrap();
    assert_eq!(
        (after.mode, after.last_move.id),
        (before.mode, before.last_move.id),
        "nothing started"
    );
    // B's own program runs; A's name is gone with it.
    let mine = b
        .upload_program(&[segment_to(&away), segment_to(&q0)])
        .expect("B uploads");
    assert_ne!(mine.program, theirs.program);
    let report = b
        .run_program(&mine, &opts, |_| {})
        .expect("B's program runs");
    assert_eq!(report.status, MoveStatus::Reached);
    assert_eq!(report.segments.len(), 2);
}

fn a_controller_that_goes_away_is_stopped(port: &str, name: &str) {
    let (_serve, socket, _dir) = serve(port, name);
    let mut a = session(&socket);
    let mut b = session(&socket);
    if let Some(f) = b.state().unwrap().fault {
        a.clear_fault(f).unwrap();
    }
    let watchdog = Duration::from_millis(u64::from(a.info().watchdog_ms));
    let id = a.move_joints(&FAR).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(b.state().unwrap().mode, Mode::JointMove);
    let t0 = Instant::now();
    drop(a); // the program ended (or died): its connection closes
    let (s, _) = poll_until(
        &mut b,
        Duration::from_secs(8),
        Duration::from_millis(20),
        |s| s.last_move.id == id && s.last_move.status != MoveStatus::Active,
    );
    let stopped_in = t0.elapsed();
    assert_eq!(s.last_move.status, MoveStatus::Stopped, "{s:?}");
    assert!(
        stopped_in < watchdog,
        "the stop began after {stopped_in:?}, not before the {watchdog:?} watchdog"
    );
    let (s, _) = poll_until(
        &mut b,
        Duration::from_secs(8),
        Duration::from_millis(20),
        |s| s.mode == Mode::Hold,
    );
    assert_eq!(s.fault, None, "a ramped stop, not a fault: {s:?}");
}

fn frame(seq: u32, command: Command) -> Vec<u8> {
    wire::encode(&Request { seq, command }).unwrap().to_vec()
}

/// The reply to `seq` on a raw session.
fn raw_reply(s: &mut UnixStream, seq: u32) -> Result<Reply, Refusal> {
    let mut rx = wire::Decoder::new();
    let mut buf = [0u8; 1024];
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(3) {
        let n = s.read(&mut buf).unwrap_or(0);
        for &b in &buf[..n] {
            if let Some(Ok(p)) = rx.push(b) {
                if let Ok(DeviceMsg::Response(r)) = wire::decode::<DeviceMsg>(p) {
                    if r.seq == seq {
                        return r.result;
                    }
                }
            }
        }
    }
    panic!("no reply to #{seq}");
}

fn a_retry_through_the_broker_is_still_exactly_once(port: &str, name: &str) {
    let (_serve, socket, _dir) = serve(port, name);
    let mut s = UnixStream::connect(&socket).unwrap();
    s.write_all(&frame(1, Command::EStop)).unwrap();
    assert_eq!(raw_reply(&mut s, 1), Ok(Reply::Done));
    let clear = frame(
        2,
        Command::ClearFault {
            fault: Fault::EStop,
        },
    );
    s.write_all(&clear).unwrap();
    assert_eq!(raw_reply(&mut s, 2), Ok(Reply::Done));
    // A new e-stop latches; the session then retries its clear (same seq, same bytes),
    // as a host does after a lost reply: the device answers from its reply cache.
    s.write_all(&frame(3, Command::EStop)).unwrap();
    assert_eq!(raw_reply(&mut s, 3), Ok(Reply::Done));
    s.write_all(&clear).unwrap();
    assert_eq!(raw_reply(&mut s, 2), Ok(Reply::Done));
    let mut c = session(&socket);
    assert_eq!(
        c.state().unwrap().fault,
        Some(Fault::EStop),
        "the retried clear ran again and cleared the new e-stop"
    );
    // A new request (new seq) clears it.
    s.write_all(&frame(
        4,
        Command::ClearFault {
            fault: Fault::EStop,
        },
    ))
    .unwrap();
    assert_eq!(raw_reply(&mut s, 4), Ok(Reply::Done));
    assert_eq!(c.state().unwrap().fault, None);
}

/// A session spoken to frame by frame, without the client library.
struct Raw {
    s: UnixStream,
    rx: wire::Decoder,
    /// Telemetry frames seen.
    telemetry: u32,
}

impl Raw {
    fn connect(socket: &str) -> Self {
        Self {
            s: UnixStream::connect(socket).unwrap(),
            rx: wire::Decoder::new(),
            telemetry: 0,
        }
    }

    fn send(&mut self, seq: u32, command: Command) {
        self.s.write_all(&frame(seq, command)).unwrap();
    }

    /// Reads for `max` (or until the reply to `seq`, when given).
    fn read(&mut self, seq: Option<u32>, max: Duration) -> Option<Result<Reply, Refusal>> {
        let t0 = Instant::now();
        let mut buf = [0u8; 4096];
        loop {
            let left = max.saturating_sub(t0.elapsed());
            if left.is_zero() {
                return None;
            }
            self.s
                .set_read_timeout(Some(left.min(Duration::from_millis(50))))
                .unwrap();
            let n = match self.s.read(&mut buf) {
                Ok(0) => panic!("the broker closed the session"),
                Ok(n) => n,
                Err(_) => continue,
            };
            for &b in &buf[..n] {
                if let Some(Ok(p)) = self.rx.push(b) {
                    match wire::decode::<DeviceMsg>(p) {
                        Ok(DeviceMsg::Response(r)) if Some(r.seq) == seq => return Some(r.result),
                        Ok(DeviceMsg::Telemetry(_)) => self.telemetry += 1,
                        _ => {}
                    }
                }
            }
        }
    }
}

/// One session writes 3 MB of `GetState` as fast as the broker takes them while
/// another sends `EStop`: the e-stop's reply, and a state showing it latched, come
/// within 20 ms of sending it; the flood's requests beyond its window are refused
/// `Busy` at once, and telemetry reaches the other session all along.
fn an_estop_overtakes_a_flood(port: &str, name: &str) {
    let (_serve, socket, _dir) = serve(port, name);
    {
        let mut c = session(&socket);
        if let Some(f) = c.state().unwrap().fault {
            c.clear_fault(f).unwrap();
        }
    }
    let mut e = Raw::connect(&socket);
    let flood = UnixStream::connect(&socket).unwrap();
    let mut replies = flood.try_clone().unwrap();
    let mut writer = flood;
    let mut burst = Vec::new();
    let mut n = 0u32;
    while burst.len() < 3 << 20 {
        burst.extend(frame(n, Command::GetState));
        n += 1;
    }
    let bytes = burst.len();
    let t_flood = Instant::now();
    let written = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let so_far = written.clone();
    // The writer waits at a third of the flood until the e-stop is out, so the e-stop
    // always meets the flood mid-way (a descheduled test thread once found it over).
    let estop_sent = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let go = estop_sent.clone();
    let write = std::thread::spawn(move || {
        for chunk in burst.chunks(16 << 10) {
            writer.write_all(chunk)?;
            let done = so_far.fetch_add(chunk.len(), std::sync::atomic::Ordering::SeqCst);
            if done + chunk.len() >= bytes / 3 {
                let t = Instant::now();
                while !go.load(std::sync::atomic::Ordering::SeqCst)
                    && t.elapsed() < Duration::from_secs(5)
                {
                    std::thread::sleep(Duration::from_micros(50));
                }
            }
        }
        Ok::<_, std::io::Error>(t_flood.elapsed())
    });
    let read = std::thread::spawn(move || {
        let (mut states, mut busy, mut other) = (0u32, 0u32, 0u32);
        let mut rx = wire::Decoder::new();
        let mut buf = vec![0u8; 64 << 10];
        replies
            .set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        while states + busy + other < n && t_flood.elapsed() < Duration::from_secs(120) {
            let k = match replies.read(&mut buf) {
                Ok(0) => break, // dropped by the broker
                Ok(k) => k,
                Err(_) => continue,
            };
            for &b in &buf[..k] {
                let Some(Ok(p)) = rx.push(b) else { continue };
                if let Ok(DeviceMsg::Response(r)) = wire::decode::<DeviceMsg>(p) {
                    match r.result {
                        Ok(Reply::State(_)) => states += 1,
                        Err(Refusal::Busy) => busy += 1,
                        _ => other += 1,
                    }
                }
            }
        }
        (states, busy, other, t_flood.elapsed())
    });
    // The flood is under way (a third of it written); the other session still gets
    // its telemetry.
    e.read(None, Duration::from_millis(200));
    while written.load(std::sync::atomic::Ordering::SeqCst) < bytes / 3 {
        e.read(None, Duration::from_millis(5));
    }
    let telemetry = e.telemetry;
    let at_estop = written.load(std::sync::atomic::Ordering::SeqCst);

    let t0 = Instant::now();
    e.send(1, Command::EStop);
    estop_sent.store(true, std::sync::atomic::Ordering::SeqCst);
    let ack = e.read(Some(1), Duration::from_secs(30));
    let acked = t0.elapsed();
    e.send(2, Command::GetState);
    let state = e.read(Some(2), Duration::from_secs(30));
    let latched = t0.elapsed();
    println!(
        "figure: broker ({name}): EStop under a {:.1} MB GetState flood from another session \
         ({:.1} MB of it written when the e-stop was sent): acknowledged in {:.2} ms, state \
         with the e-stop latched read back {:.2} ms after sending",
        bytes as f64 / 1e6,
        at_estop as f64 / 1e6,
        acked.as_secs_f64() * 1e3,
        latched.as_secs_f64() * 1e3,
    );
    let (states, busy, other, flood_took) = read.join().unwrap();
    let wrote = write.join().unwrap();
    println!(
        "figure: broker ({name}): the flood's {n} requests: {states} answered with the state, \
         {busy} refused Busy, {other} other ({:.2} s; written in {:?})",
        flood_took.as_secs_f64(),
        wrote.map(|d| format!("{:.2} s", d.as_secs_f64()))
    );
    assert_eq!(ack, Some(Ok(Reply::Done)), "the e-stop's acknowledgement");
    match state {
        Some(Ok(Reply::State(t))) => assert_eq!(t.fault, Some(Fault::EStop), "{t:?}"),
        other => panic!("no state after the e-stop: {other:?}"),
    }
    assert!(
        telemetry > 0,
        "no telemetry reached the other session during the flood"
    );
    assert!(
        latched < Duration::from_millis(20),
        "the e-stop was latched {latched:?} after it was sent"
    );
    assert!(
        at_estop < bytes,
        "the flood was over before the e-stop was sent"
    );
    assert!(busy > 0, "the flood was queued, not refused");
    assert_eq!(
        states + busy + other,
        n,
        "every request of the flood is answered"
    );
    let mut c = session(&socket);
    c.clear_fault(Fault::EStop).unwrap();
}

/// `chasles` commands find the broker from the port; `chasles estop` from a second
/// terminal stops the move of the first.
fn commands_share_the_port(port: &str, name: &str) {
    let (_serve, socket, dir) = serve(port, name);
    let on = |args: &[&str]| Chasles::on(port, args).env("CHASLES_BROKER_DIR", &dir);
    let mut mv = on(&["move", "joints", "2.5", "-2.5", "2.5", "-2.5", "2.5", "2.5"]).spawn();
    let mut watch = session(&socket);
    poll_until(
        &mut watch,
        Duration::from_secs(10),
        Duration::from_millis(20),
        |s| s.mode == Mode::JointMove,
    );
    // The port is not locked by the move: another command reads the state.
    let s = on(&["state", "--json"]).run().json();
    assert_eq!(s["mode"], "JointMove", "{s}");
    // The e-stop: from the command's start to the device's zero velocity.
    let t0 = Instant::now();
    let estop = on(&["estop"]).spawn();
    let (s, _) = poll_until(
        &mut watch,
        Duration::from_secs(2),
        Duration::from_millis(2),
        |s| s.fault == Some(Fault::EStop) && s.velocities.iter().all(|v| *v == 0.0),
    );
    let latency = t0.elapsed();
    let out = { estop }.wait();
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    assert!(out.stdout.contains("e-stop latched in"), "{}", out.stdout);
    assert_eq!(s.mode, Mode::Faulted);
    println!(
        "figure: broker ({name}): `chasles estop` through the broker: {:.1} ms from starting \
         the command to zero velocity (the command's own line: {})",
        latency.as_secs_f64() * 1e3,
        out.stdout.trim()
    );
    assert!(
        latency < Duration::from_millis(250),
        "e-stop took {latency:?} from the command's start"
    );
    mv.wait().fails(1, &["ended aborted by a fault"]);
    watch.clear_fault(Fault::EStop).unwrap();
}

/// `chasles record` through `chasles serve` holds control while it records: a
/// `chasles jog` beside it is refused; with --observe it records beside the jog.
fn a_recording_holds_control(port: &str, name: &str) {
    let (_serve, socket, dir) = serve(port, name);
    let on = |args: &[&str]| Chasles::on(port, args).env("CHASLES_BROKER_DIR", &dir);
    let csv = dir.join("held.csv");
    let t0 = Instant::now();
    let mut rec = on(&["record", "--seconds", "4.5", "--csv", csv.to_str().unwrap()]).spawn();
    // Once it runs (connected, its first heartbeat sent), a jog beside it is refused.
    std::thread::sleep(Duration::from_millis(1200));
    let jog = on(&["jog", "--twist", "0.02,0,0,0,0,0", "--for", "0.3"]).run();
    jog.fails(1, &["another session controls the device", "chasles serve"]);
    // It renews its lease: still refused past the broker's 2 s lease of a first
    // heartbeat alone.
    std::thread::sleep(Duration::from_millis(3300).saturating_sub(t0.elapsed()));
    let jog = on(&["jog", "--twist", "0.02,0,0,0,0,0", "--for", "0.3"]).run();
    jog.fails(1, &["another session controls the device"]);
    let mut watch = session(&socket);
    assert_ne!(watch.state().unwrap().mode, Mode::Jog);
    let out = rec.wait();
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    assert!(out.stdout.contains("recorded"), "{}", out.stdout);

    // --observe: the jog beside it runs, and the recording sees it move.
    let csv = dir.join("observed.csv");
    let mut rec = on(&[
        "record",
        "--seconds",
        "2.5",
        "--observe",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ])
    .spawn();
    std::thread::sleep(Duration::from_millis(1000));
    let jog = on(&["jog", "--twist", "0.02,0,0,0,0,0", "--for", "0.5", "--json"])
        .run()
        .json();
    assert_eq!(jog["status"], "Stopped", "{jog}");
    let out = rec.wait();
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.contains(",Jog,"), "the recording did not see the jog");
}

#[test]
fn broker_on_the_host_simulator() {
    let _one = one_at_a_time();
    let sim = start_sim();
    observers_and_the_controller(sim.port(), "broker-sim-1");
    a_controller_that_goes_away_is_stopped(sim.port(), "broker-sim-2");
    a_retry_through_the_broker_is_still_exactly_once(sim.port(), "broker-sim-3");
    commands_share_the_port(sim.port(), "broker-sim-4");
    a_recording_holds_control(sim.port(), "broker-sim-5");
    a_program_is_its_uploaders(sim.port(), "broker-sim-6");
    sim.stop();
}

#[test]
fn an_estop_overtakes_a_flood_on_the_host_simulator() {
    let _one = one_at_a_time();
    let sim = start_sim();
    an_estop_overtakes_a_flood(sim.port(), "broker-sim-flood");
    sim.stop();
}

/// A retry within the window is forwarded (the device answers it from its reply cache);
/// a copy later than the window is refused `StaleRetry` by the broker itself and never
/// reaches the device. Against a fake device that answers no `ClearFault`, so every
/// copy is a retry of one whose reply was lost, and it logs what reached it.
#[test]
fn a_retry_past_the_window_is_refused_by_the_broker() {
    let _one = one_at_a_time();
    let dev = FakeDevice::start(wire::PROTOCOL_VERSION);
    let (_serve, socket, _dir) = serve(dev.path(), "broker-stale-retry");
    let mut s = Raw::connect(&socket);
    let clear = Command::ClearFault {
        fault: Fault::EStop,
    };
    let clears = || {
        dev.received()
            .iter()
            .filter(|c| c.as_str() == "ClearFault")
            .count()
    };
    let t0 = Instant::now();
    s.send(7, clear.clone());
    assert_eq!(s.read(Some(7), Duration::from_millis(300)), None);
    s.send(7, clear.clone());
    assert_eq!(s.read(Some(7), Duration::from_millis(300)), None);
    let window = Duration::from_millis(u64::from(wire::RETRY_WINDOW_MS));
    std::thread::sleep((window + Duration::from_millis(100)).saturating_sub(t0.elapsed()));
    let third = t0.elapsed();
    s.send(7, clear.clone());
    let late = s.read(Some(7), Duration::from_secs(2));
    let forwarded = clears();
    println!(
        "figure: broker: copies of one ClearFault at 0, 0.3 and {:.2} s: {forwarded} reached the \
         device, the last one was answered {late:?}",
        third.as_secs_f64()
    );
    assert_eq!(late, Some(Err(Refusal::StaleRetry)));
    assert_eq!(forwarded, 2, "the late copy reached the device");
    // A new request (a new seq) is forwarded as usual.
    s.send(8, clear.clone());
    s.read(Some(8), Duration::from_millis(300));
    assert_eq!(clears(), 3);
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn broker_on_qemu() {
    let _one = one_at_a_time();
    let qemu = start_qemu();
    observers_and_the_controller(qemu.port(), "broker-qemu-1");
    a_controller_that_goes_away_is_stopped(qemu.port(), "broker-qemu-2");
    a_retry_through_the_broker_is_still_exactly_once(qemu.port(), "broker-qemu-3");
    commands_share_the_port(qemu.port(), "broker-qemu-4");
    qemu.stop();
}

/// `chasles jog` that someone stops from another terminal: its next renewal is refused
/// (`JogEnded`), so the jog is not started again; the command says it ended early and
/// exits 1, and no later move exists. Before, the renewal started a new jog at once and
/// the command exited 0 reporting it "preempted".
#[test]
fn a_jog_someone_stops_is_not_started_again_by_its_renewal() {
    let _one = one_at_a_time();
    let sim = start_sim();
    let (_b, socket, _dir) = serve(sim.port(), "broker-jog");
    let device = format!("unix:{socket}");
    let mut jog = Chasles::on(
        &device,
        &["jog", "--twist", "0.02,0,0,0,0,0", "--for", "3", "--json"],
    )
    .spawn();
    std::thread::sleep(Duration::from_millis(800));
    let s = Chasles::on(&device, &["state", "--json"]).run().json();
    assert_eq!(s["mode"], "Jog", "{s}");
    let id = s["last_move"]["id"].as_u64().expect("the jog's id");
    Chasles::on(&device, &["stop"]).run().ok();
    let r = jog.wait_within(Duration::from_secs(3)).code(1);
    assert!(
        r.stderr
            .contains(&format!("jog #{id} ended before its --for 3 s")),
        "{}",
        r.stderr
    );
    assert!(r.elapsed < Duration::from_millis(2500), "{:?}", r.elapsed);
    std::thread::sleep(Duration::from_millis(300));
    let s = Chasles::on(&device, &["state", "--json"]).run().json();
    assert_eq!(s["last_move"]["id"], id, "a new move started: {s}");
    assert_eq!(s["mode"], "Hold", "{s}");
}
