//! The client library in a few lines: connect, read the state, follow the telemetry
//! stream, move and wait for the move to end.
//!
//! ```text
//! cargo run -p chasles-host --example client -- [PORT]
//! ```
//! Without a port it starts the host simulator (`chasles-sim`, built with
//! `cargo build -p chasles-firmware --features sim --bin chasles-sim`) and stops it at
//! the end.

use std::time::Duration;

use chasles_host::client::{Client, Seen, Update, WaitOptions};
use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A port from the command line, or an emulated controller of our own.
    let mut emulator = None;
    let port = match std::env::args().nth(1) {
        Some(p) => p,
        None => {
            let mut o = EmulatorOptions::default();
            o.kind = Some(EmulatorKind::Host);
            let e = Emulator::start(&o)?;
            let p = e.port().to_owned();
            emulator = Some(e);
            p
        }
    };

    // Opens the port, pings until the firmware answers, checks the protocol version.
    let mut arm = Client::connect(&port)?;
    let info = arm.info();
    println!(
        "{} {:?} on {} ({} joints at {} Hz), port {port}",
        info.firmware, info.version, info.board, info.dof, info.tick_hz
    );
    println!("ping {:?}", arm.ping()?);

    // The telemetry stream: every 10 ticks (100 Hz) for half a second.
    arm.set_telemetry(10)?;
    let (mut frames, mut lost) = (0, 0);
    for u in arm.updates(Duration::from_millis(500)) {
        match u? {
            Update::Telemetry(_) => frames += 1,
            Update::Gap(g) => lost += g.missed,
            _ => {}
        }
    }
    println!("telemetry: {frames} frames in 0.5 s, {lost} lost");

    // A joint move, followed to its end (the wait's polls feed the device's watchdog).
    let mut q: Vec<f32> = arm.state()?.positions.iter().copied().collect();
    q[0] += 0.3;
    let id = arm.move_joints(&q)?;
    let mut seen = 0;
    let done = arm.wait_move(id, &WaitOptions::default(), |s| {
        if let Seen::Update(Update::Telemetry(t)) = s {
            seen += 1;
            if seen % 20 == 0 {
                println!("  q1 = {:.3} rad", t.positions[0]);
            }
        }
    })?;
    println!(
        "move #{id}: {:?} after {:.2} s, q1 = {:.4} rad",
        done.status,
        done.elapsed.as_secs_f64(),
        done.state.positions[0]
    );
    println!("link: {:?}", arm.stats());

    drop(arm);
    if let Some(e) = emulator {
        e.stop();
    }
    Ok(())
}
