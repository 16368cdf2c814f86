//! `chasles sim`: start an emulated controller, print its port, stop it on Ctrl-C.

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};
use clap::Args;

use super::device;
use super::UsageError;

/// Arguments of `chasles sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The firmware image under QEMU (mps2-an386); needs `qemu-system-arm` and the
    /// image (`cargo xtask firmware`, or CHASLES_QEMU_ELF).
    #[arg(long, conflicts_with = "host")]
    qemu: bool,
    /// The host simulator `chasles-sim` (the default when QEMU is not available).
    #[arg(long)]
    host: bool,
    /// Also make PATH a symbolic link to the port: a restarted emulator with the same
    /// --link is found there again (clients reconnect). Only an earlier emulator's link
    /// (one to a pseudo-terminal) is replaced; anything else at PATH is left alone and
    /// the command fails.
    #[arg(long, value_name = "PATH")]
    link: Option<PathBuf>,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long = "for", value_name = "SECONDS")]
    seconds: Option<f64>,
}

/// The emulator options of `--qemu` / `--host` / neither.
pub fn emulator_options(qemu: bool, host: bool) -> EmulatorOptions {
    let mut o = EmulatorOptions::default();
    o.kind = if qemu {
        Some(EmulatorKind::Qemu)
    } else if host {
        Some(EmulatorKind::Host)
    } else {
        None
    };
    o
}

pub fn run(args: &SimArgs) -> Result<()> {
    let limit = match args.seconds {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            return Err(UsageError::new(
                format!("--for {s} is not a duration"),
                "give a number of seconds, e.g. --for 60",
            )
            .into())
        }
        s => s.map(Duration::from_secs_f64),
    };
    let stop = device::interrupted();
    let mut opts = emulator_options(args.qemu, args.host);
    opts.link.clone_from(&args.link);
    let mut emu = Emulator::start(&opts)?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", emu.port())?;
        out.flush()?;
    }
    eprintln!(
        "chasles: {} (pid {}) serving {}{}; Ctrl-C stops it",
        emu.kind(),
        emu.pid(),
        emu.port(),
        args.link
            .as_ref()
            .map(|l| format!(" (also at {})", l.display()))
            .unwrap_or_default()
    );
    let start = Instant::now();
    loop {
        if device::was_interrupted(&stop) || limit.is_some_and(|l| start.elapsed() >= l) {
            break;
        }
        if let Some(st) = emu.exited() {
            bail!("the {} exited by itself ({st})", emu.kind());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let kind = emu.kind();
    emu.stop();
    eprintln!("chasles: {kind} stopped");
    Ok(())
}
