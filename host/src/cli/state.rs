//! `chasles state`: the controller's state once, or a live refreshing view.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use anyhow::Result;
use clap::Args;

use super::device::{self, DeviceArgs};
use super::{emit, emit_json, UsageError};

/// Arguments of `chasles state`.
#[derive(Debug, Args)]
pub struct StateArgs {
    #[command(flatten)]
    device: DeviceArgs,
    /// Keep refreshing the view until Ctrl-C (reconnects if the device goes away).
    #[arg(long)]
    watch: bool,
    /// Print the state once as JSON.
    #[arg(long, conflicts_with = "watch")]
    json: bool,
    /// Refresh period of --watch, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 100, requires = "watch")]
    interval: u64,
    /// Stop --watch after this many refreshes (0: until Ctrl-C).
    #[arg(long, value_name = "N", default_value_t = 0, requires = "watch")]
    count: u64,
}

pub fn run(args: &StateArgs) -> Result<()> {
    if args.watch && args.interval == 0 {
        return Err(UsageError::new(
            "--interval is 0",
            "give a refresh period in milliseconds, e.g. --interval 100",
        )
        .into());
    }
    let mut client = args.device.connect()?;
    if !args.watch {
        let t = client.state()?;
        let info = client.info().clone();
        return if args.json {
            emit_json(&device::state_json(&info, &t))
        } else {
            emit(&device::state_text(&info, &t))
        };
    }
    let stop = device::interrupted();
    let tty = std::io::stdout().is_terminal();
    let period = Duration::from_millis(args.interval);
    let mut next = Instant::now();
    let mut shown = 0u64;
    while !device::was_interrupted(&stop) && (args.count == 0 || shown < args.count) {
        match client.state() {
            Ok(t) => {
                let info = client.info().clone();
                let text = device::state_text(&info, &t);
                let s = client.stats();
                let footer = format!(
                    "host link since connect: frames {}  bad crc {}  truncated {}  stale replies {}  retries {}   (Ctrl-C to quit)\n",
                    s.frames_ok, s.bad_crc, s.truncated, s.stale_replies, s.retries
                );
                if tty {
                    emit(&format!("\x1b[H\x1b[2J{text}{footer}"))?;
                } else {
                    emit(&format!("{text}\n"))?;
                }
                shown += 1;
            }
            Err(e) => device::recover(&mut client, e, args.device.reconnect_window())?,
        }
        // Drift-free refresh; telemetry nobody shows is read and dropped meanwhile
        // (a lost link shows up in the next state request).
        next += period;
        loop {
            let now = Instant::now();
            if now >= next {
                break;
            }
            if !matches!(client.next_update(next - now), Ok(Some(_))) {
                break;
            }
        }
        if next < Instant::now() {
            next = Instant::now();
        }
        client.clear_updates();
    }
    Ok(())
}
