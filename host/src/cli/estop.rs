//! `chasles estop`: emergency stop, latched until `chasles clear`.

use anyhow::{Context, Result};
use chasles_host::client::{Client, ClientError};
use chasles_host::text::{self, JointNames};
use clap::Args;

use super::device::DeviceArgs;
use super::emit;

/// Arguments of `chasles estop`.
#[derive(Debug, Args)]
pub struct EstopArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

/// The e-stop is the first frame sent after opening the port: no handshake, no version
/// check can stand in its way. Only once it is acknowledged does the tool handshake to
/// read the state back (a device of another protocol version is e-stopped all the same).
pub fn run(args: &EstopArgs) -> Result<()> {
    let port = args.device.port()?;
    let cfg = args.device.config()?;
    let (mut client, took) = match Client::estop_first(port, cfg) {
        Ok(x) => x,
        Err(ClientError::Open { cause, .. }) if held_by_another(&cause) => {
            return blind(port);
        }
        Err(e) => return Err(e).with_context(|| format!("e-stopping {port}")),
    };
    let ms = took.as_secs_f64() * 1e3;
    match client.handshake_now().and_then(|()| client.state()) {
        Ok(t) => emit(&format!(
            "e-stop latched in {ms:.1} ms: mode: {}, fault: {} (run `chasles clear` to release)\n",
            text::mode(t.mode),
            t.fault.map_or_else(
                || "none".to_owned(),
                |f| text::fault(f, &JointNames::numbered())
            )
        )),
        Err(e @ ClientError::VersionMismatch { .. }) => emit(&format!(
            "e-stop acknowledged in {ms:.1} ms; the state cannot be read back: {e}\n"
        )),
        Err(e) => Err(e).context("e-stop acknowledged; reading the state back"),
    }
}

/// The port is locked by another program (another `chasles` holding it for a move).
fn held_by_another(e: &std::io::Error) -> bool {
    chasles_host::client::error::is_busy(e)
}

/// Writes the e-stop frame straight to a port another program holds (its lock stops
/// reads and configuration, not an e-stop): five times, 50 ms apart. The device
/// executes every copy (the e-stop is never deduplicated); the acknowledgement goes to
/// the program holding the port, which sees the fault in its telemetry.
fn blind(port: &str) -> Result<()> {
    use std::io::Write;
    let frame = chasles_wire::encode(&chasles_wire::Request {
        seq: 0,
        command: chasles_wire::Command::EStop,
    })
    .context("encoding EStop")?;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open(port)
        .with_context(|| format!("e-stopping {port}: opening it to write"))?;
    let start = std::time::Instant::now();
    for _ in 0..5 {
        f.write_all(&[0])
            .and_then(|()| f.write_all(&frame))
            .and_then(|()| f.flush())
            .with_context(|| format!("e-stopping {port}: writing"))?;
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    emit(&format!(
        "e-stop sent 5 times in {:.0} ms to {port}, which another program holds; its acknowledgement \
         goes to that program (`chasles state` shows the latched fault once the port is free)\n",
        start.elapsed().as_secs_f64() * 1e3
    ))
}
