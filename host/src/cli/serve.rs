//! `chasles serve`: hold the port and share it between `chasles` commands (the port
//! broker, see `chasles_host::broker`).

use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, Result};
use chasles_host::broker::{Broker, CONTROL_LEASE};
use clap::Args;

use super::device;
use super::UsageError;

/// Arguments of `chasles serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Serial port or pseudo-terminal of the controller.
    #[arg(long, env = "CHASLES_PORT", value_name = "PATH")]
    port: Option<String>,
    /// Socket to listen on (default: one per port, which `chasles` commands given the
    /// same --port find by themselves).
    #[arg(long, value_name = "PATH")]
    socket: Option<PathBuf>,
    /// Baud rate of the serial port.
    #[arg(long, default_value_t = chasles_host::client::DEFAULT_BAUD)]
    baud: u32,
}

pub fn run(args: &ServeArgs) -> Result<()> {
    let port = match args.port.as_deref() {
        Some(p) if !p.trim().is_empty() => p,
        _ => {
            return Err(UsageError::new(
                "no device port given",
                "pass --port PATH or set CHASLES_PORT (`chasles ports` lists serial ports)",
            )
            .into())
        }
    };
    let stop = device::interrupted();
    let mut broker = Broker::bind(port, args.socket.clone(), args.baud)
        .with_context(|| format!("serving {port}"))?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", broker.socket().display())?;
        out.flush()?;
    }
    eprintln!(
        "chasles: serving {port} at {}; `chasles ... --port {port}` goes through it. One \
         command controls the arm at a time (until it ends, or {} s without commands or \
         heartbeats); the others may watch and e-stop. Ctrl-C stops serving",
        broker.socket().display(),
        CONTROL_LEASE.as_secs()
    );
    broker
        .run(&stop)
        .with_context(|| format!("serving {port}"))?;
    eprintln!("chasles: stopped serving {port}");
    Ok(())
}
