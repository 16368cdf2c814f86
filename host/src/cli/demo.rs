//! `chasles demo`: start an emulated controller (or use --port), upload the bundled UR5
//! model, move through joint and pose targets, print a summary, write a plot.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use chasles_host::client::{Client, ClientConfig};
use chasles_host::demo::{self, DemoOptions, DemoReport};
use chasles_host::emulator::Emulator;
use chasles_host::text;
use clap::Args;
use serde_json::json;

use super::device;
use super::r#move::result_json;
use super::sim::emulator_options;
use super::{emit, emit_json, Interrupted};

/// Arguments of `chasles demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Use the controller on this port instead of starting an emulator.
    #[arg(long, env = "CHASLES_PORT", value_name = "PATH")]
    port: Option<String>,
    /// Start the QEMU firmware image.
    #[arg(long, conflicts_with_all = ["host", "port"])]
    qemu: bool,
    /// Start the host simulator.
    #[arg(long, conflicts_with = "port")]
    host: bool,
    /// Robot description to upload (default: the bundled UR5).
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Base link of --urdf.
    #[arg(long, value_name = "LINK", default_value = "base_link")]
    base: String,
    /// Tool link of --urdf.
    #[arg(long, value_name = "LINK", default_value = "tool0")]
    tip: String,
    /// Directory for run.csv and run.svg.
    #[arg(long, value_name = "DIR", default_value = "target/demo")]
    out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &DemoArgs) -> Result<()> {
    let stop = device::interrupted();
    let mut emulator = None;
    let port = match &args.port {
        Some(p) => p.clone(),
        None => {
            let emu = Emulator::start(&emulator_options(args.qemu, args.host))?;
            eprintln!("chasles: started the {} on {}", emu.kind(), emu.port());
            let p = emu.port().to_owned();
            emulator = Some(emu);
            p
        }
    };
    let mut cfg = ClientConfig::default();
    cfg.connect_timeout = Duration::from_secs(10);
    let mut client =
        Client::connect_with(&port, cfg).with_context(|| format!("connecting to {port}"))?;
    let mut opts = DemoOptions::ur5(&args.out);
    if let Some(u) = &args.urdf {
        opts.urdf.clone_from(u);
    }
    opts.base.clone_from(&args.base);
    opts.tip.clone_from(&args.tip);
    opts.progress = !args.json;
    opts.cancel = Some(&stop);
    let report = demo::run(&mut client, &opts);
    drop(client);
    if let Some(emu) = emulator {
        let kind = emu.kind();
        emu.stop();
        eprintln!("chasles: stopped the {kind}");
    }
    let report = report?;
    if args.json {
        emit_json(&json!({
            "device": report.device,
            "model_readback_difference": report.model_difference,
            "all_reached": report.all_reached(),
            "steps": report.steps.iter().map(|s| {
                let mut v = result_json(&s.target, &s.result);
                v["name"] = json!(s.name);
                v["speed"] = json!(s.scale.speed);
                v["accel"] = json!(s.scale.accel);
                v
            }).collect::<Vec<_>>(),
            "frames": report.frames,
            "missed": report.missed,
            "seconds": report.seconds,
            "csv": report.csv.display().to_string(),
            "plot": report.plot.display().to_string(),
        }))?;
    } else {
        emit(&summary(&report))?;
    }
    if device::was_interrupted(&stop) {
        return Err(Interrupted::new("demo stopped by Ctrl-C").into());
    }
    if !report.all_reached() {
        bail!("not every move of the demo reached its target (see the summary)");
    }
    Ok(())
}

fn summary(r: &DemoReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\nchasles demo on {}", r.device);
    let _ = writeln!(
        s,
        "model uploaded and read back (max difference {:e})\n",
        r.model_difference
    );
    let _ = writeln!(
        s,
        "  #  move                                                                 result     pos err   ori err  planned   time"
    );
    for (i, st) in r.steps.iter().enumerate() {
        let m = &st.result;
        let _ = writeln!(
            s,
            "  {}  {:<67}  {:<9} {:>7.3} mm {:>7.4} rad {:>7} {:>5.2} s",
            i + 1,
            st.name,
            text::move_status(m.status),
            m.position_error * 1e3,
            m.orientation_error,
            m.planned_duration
                .map_or_else(|| "-".to_owned(), |d| format!("{d:.2} s")),
            m.seconds
        );
    }
    let reached = r.steps.iter().filter(|s| s.result.reached).count();
    let _ = writeln!(
        s,
        "\n{reached}/{} moves reached their targets in {:.1} s; {} telemetry frames recorded ({} lost)",
        r.steps.len(),
        r.seconds,
        r.frames,
        r.missed
    );
    let _ = writeln!(
        s,
        "wrote {}, {} and {}",
        r.csv.display(),
        r.plot.display(),
        r.plot.with_extension("png").display()
    );
    s
}
