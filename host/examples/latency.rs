//! Channel benchmark: request → reply round trips and telemetry throughput over the
//! pseudo-terminal of an emulated controller (or any port).
//!
//! ```text
//! cargo run --release -p chasles-host --example latency -- [--host | --qemu | --port PATH]
//!     [--pings N] [--seconds S] [--rate HZ] [--json]
//! ```
//! Run by `cargo xtask bench-link`, which builds the simulator (and the QEMU image).
//! Reports the median, 90th and 99th percentile and worst round trip of `Ping` and
//! `GetState`, then streams telemetry at `--rate` (1 kHz: every control tick) for
//! `--seconds` and counts frames received against frames the device sent (from its
//! ticks and loop-overrun counter), and what it could not send (`tx_dropped`).

use chasles_testkit::rng;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use chasles_host::client::{Channel, Client, ClientConfig, ClientError, Update};
use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};
use rng::Rng;

struct Args {
    port: Option<String>,
    kind: Option<EmulatorKind>,
    pings: usize,
    seconds: f64,
    rate: f64,
    json: bool,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        port: None,
        kind: None,
        pings: 2000,
        seconds: 10.0,
        rate: 1000.0,
        json: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(s) = it.next() {
        let mut val = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match s.as_str() {
            "--port" => a.port = Some(val("--port")?),
            "--host" => a.kind = Some(EmulatorKind::Host),
            "--qemu" => a.kind = Some(EmulatorKind::Qemu),
            "--pings" => {
                a.pings = val("--pings")?
                    .parse()
                    .map_err(|e| format!("--pings: {e}"))?
            }
            "--seconds" => {
                a.seconds = val("--seconds")?
                    .parse()
                    .map_err(|e| format!("--seconds: {e}"))?
            }
            "--rate" => a.rate = val("--rate")?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--json" => a.json = true,
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if a.pings == 0 || !positive(a.seconds) || !positive(a.rate) {
        return Err("--pings, --seconds and --rate must be positive".into());
    }
    Ok(a)
}

/// Median, p90, p99, max of `d` in microseconds.
fn percentiles(d: &mut [Duration]) -> [f64; 4] {
    d.sort();
    let at = |q: f64| {
        let i = ((d.len() as f64 - 1.0) * q).round() as usize;
        d[i.min(d.len() - 1)].as_secs_f64() * 1e6
    };
    [at(0.5), at(0.9), at(0.99), at(1.0)]
}

fn round_trips<L: Channel>(
    c: &mut Client<L>,
    n: usize,
    mut f: impl FnMut(&mut Client<L>) -> Result<(), ClientError>,
) -> Result<[f64; 4], ClientError> {
    let mut d = Vec::with_capacity(n);
    for _ in 0..n {
        let t = Instant::now();
        f(c)?;
        d.push(t.elapsed());
    }
    Ok(percentiles(&mut d))
}

struct Stream {
    period: u16,
    rate: f64,
    received: u64,
    expected: u64,
    gaps: u64,
    tx_dropped: u32,
    bad_frames: u32,
    seconds: f64,
}

fn stream<L: Channel>(c: &mut Client<L>, rate: f64, seconds: f64) -> Result<Stream, ClientError> {
    let hz = f64::from(c.info().tick_hz.max(1));
    let period = (hz / rate).round().clamp(1.0, f64::from(u16::MAX)) as u16;
    c.set_telemetry(period)?;
    let before = c.state()?.counters;
    let bad_before = c.stats();
    c.clear_updates();
    let (mut first, mut last) = (None, None);
    let (mut received, mut gaps) = (0u64, 0u64);
    let t0 = Instant::now();
    for u in c.updates(Duration::from_secs_f64(seconds)) {
        match u? {
            Update::Telemetry(t) => {
                received += 1;
                first.get_or_insert((t.tick, t.counters.loop_overruns));
                last = Some((t.tick, t.counters.loop_overruns));
            }
            Update::Gap(_) => gaps += 1,
            _ => {}
        }
    }
    let seconds = t0.elapsed().as_secs_f64();
    c.set_telemetry(0)?;
    let after = c.state()?.counters;
    let bad = c.stats();
    let expected = match (first, last) {
        (Some((t0, o0)), Some((t1, o1))) => {
            let steps = u64::from(t1.wrapping_sub(t0).saturating_sub(o1.wrapping_sub(o0)));
            steps / u64::from(period) + 1
        }
        _ => 0,
    };
    Ok(Stream {
        period,
        rate: hz / f64::from(period),
        received,
        expected,
        gaps,
        tx_dropped: after.tx_dropped.wrapping_sub(before.tx_dropped),
        bad_frames: (bad.bad_crc + bad.truncated + bad.undecodable)
            .wrapping_sub(bad_before.bad_crc + bad_before.truncated + bad_before.undecodable),
        seconds,
    })
}

fn run(a: &Args) -> Result<(), String> {
    let mut emu = None;
    let port = match &a.port {
        Some(p) => p.clone(),
        None => {
            let mut o = EmulatorOptions::default();
            o.kind = a.kind;
            let e = Emulator::start(&o).map_err(|e| e.to_string())?;
            let p = e.port().to_owned();
            emu = Some(e);
            p
        }
    };
    let mut cfg = ClientConfig::default();
    cfg.connect_timeout = Duration::from_secs(10);
    let mut c =
        Client::connect_with(&port, cfg).map_err(|e| format!("connecting to {port}: {e}"))?;
    let board = c.info().board.to_string();
    let err = |e: ClientError| e.to_string();
    // Warm up (page faults, the emulator's first frames).
    round_trips(&mut c, 50, |c| c.ping().map(|_| ())).map_err(err)?;
    // Back to back, each request follows the previous reply, which the device sent at
    // the end of a control tick: the next one is served a tick later, so these are
    // phase-locked to one tick period. Requests at a random moment (what a host
    // doing other work sees) wait half a tick on average.
    let ping = round_trips(&mut c, a.pings, |c| c.ping().map(|_| ())).map_err(err)?;
    let tick = Duration::from_secs_f64(1.0 / f64::from(c.info().tick_hz.max(1)));
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut phase = Vec::with_capacity(a.pings);
    for _ in 0..a.pings {
        std::thread::sleep(tick.mul_f64((rng.next_u64() % 1000) as f64 / 1000.0));
        let t = Instant::now();
        c.ping().map_err(err)?;
        phase.push(t.elapsed());
    }
    let random = percentiles(&mut phase);
    let state = round_trips(&mut c, a.pings / 4 + 1, |c| c.state().map(|_| ())).map_err(err)?;
    let s = stream(&mut c, a.rate, a.seconds).map_err(err)?;
    let _ = c.set_telemetry(20);
    drop(c);
    if let Some(e) = emu {
        e.stop();
    }
    let lost = s.expected.saturating_sub(s.received);
    if a.json {
        println!(
            "{{\"board\":\"{board}\",\"pings\":{},\"ping_random_phase_us\":{{\"median\":{:.1},\"p90\":{:.1},\"p99\":{:.1},\"max\":{:.1}}},\"ping_us\":{{\"median\":{:.1},\"p90\":{:.1},\"p99\":{:.1},\"max\":{:.1}}},\"get_state_us\":{{\"median\":{:.1},\"p90\":{:.1},\"p99\":{:.1},\"max\":{:.1}}},\"telemetry\":{{\"hz\":{},\"period_ticks\":{},\"seconds\":{:.2},\"received\":{},\"expected\":{},\"lost\":{lost},\"gaps\":{},\"device_tx_dropped\":{},\"bad_frames\":{}}}}}",
            a.pings, random[0], random[1], random[2], random[3], ping[0], ping[1], ping[2], ping[3], state[0], state[1], state[2], state[3],
            s.rate, s.period, s.seconds, s.received, s.expected, s.gaps, s.tx_dropped, s.bad_frames
        );
    } else {
        println!("link benchmark on {board} ({port})");
        println!(
            "  Ping      x{:<5} median {:>7.1} us   p90 {:>7.1}   p99 {:>7.1}   max {:>8.1}   (at random moments)",
            a.pings, random[0], random[1], random[2], random[3]
        );
        println!(
            "  Ping      x{:<5} median {:>7.1} us   p90 {:>7.1}   p99 {:>7.1}   max {:>8.1}   (back to back)",
            a.pings, ping[0], ping[1], ping[2], ping[3]
        );
        println!(
            "  GetState  x{:<5} median {:>7.1} us   p90 {:>7.1}   p99 {:>7.1}   max {:>8.1}",
            a.pings / 4 + 1,
            state[0],
            state[1],
            state[2],
            state[3]
        );
        println!(
            "  telemetry {:.0} Hz (every {} ticks) for {:.1} s: {} received of {} sent, {lost} lost ({} gaps), device tx_dropped {}, bad frames {}",
            s.rate, s.period, s.seconds, s.received, s.expected, s.gaps, s.tx_dropped, s.bad_frames
        );
        println!(
            "  goals: median round trip < 1 ms: {}; {:.0} Hz telemetry without loss: {}",
            if random[0] < 1000.0 { "met" } else { "NOT met" },
            s.rate,
            if lost == 0 && s.tx_dropped == 0 && s.gaps == 0 {
                "met"
            } else {
                "NOT met"
            }
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match parse().and_then(|a| run(&a)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("latency: error: {e}");
            ExitCode::FAILURE
        }
    }
}
