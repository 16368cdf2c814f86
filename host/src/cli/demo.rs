//! `chasles demo`: start an emulated controller (or use --port), upload the bundled UR5
//! model (or the SO-101's), move through joint and pose targets, print a summary with
//! the tracking error and the commanded jerk, write a plot. `--plant servo` runs the
//! SO-101 on the simulator's STS3215 servo plant (the firmware's Feetech driver on the
//! emulated bus), `--plant torque` the arm on the torque plant.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context, Result};
use chasles_host::client::{Client, ClientConfig};
use chasles_host::demo::{self, DemoOptions, DemoReport};
use chasles_host::emulator::{Emulator, PlantKind, SimDrives, SimPlant, SpeedUp};
use chasles_host::text;
use clap::Args;
use serde_json::json;

use super::device;
use super::r#move::result_json;
use super::sim::{arm_file, check_plant, emulator_options, PlantArg};
use super::{emit, emit_json, ChainArgs, Interrupted, UsageError};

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
    /// The arm whose plan runs: `ur5` (the default) or `so101` (the default with
    /// --plant servo or stepper); --urdf replaces its model file.
    #[arg(long, value_name = "ARM", value_enum)]
    arm: Option<ArmArg>,
    /// The host simulator's plant (see `chasles sim --plant`): `servo` runs the arm on
    /// STS3215 bus servos behind the firmware's Feetech driver, `stepper` on geared
    /// steppers behind its step generator (open loop), `torque` on torque drives; the
    /// plot is then the commanded positions against the measured ones and
    /// the tracking error.
    #[arg(long, value_name = "PLANT", value_enum, conflicts_with_all = ["port", "qemu"])]
    plant: Option<PlantArg>,
    /// With --plant torque or servo: a payload point mass at the tool (kg).
    #[arg(long, value_name = "KG", requires = "plant")]
    payload: Option<f64>,
    /// Run the simulator's time K times real time, or `max` (every control tick runs).
    #[arg(long, value_name = "K|max", conflicts_with_all = ["port", "qemu"])]
    speed_up: Option<String>,
}

/// `--arm`'s values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ArmArg {
    Ur5,
    So101,
}

/// The plant options of the demo, checked.
fn plant_of(args: &DemoArgs) -> Result<SimPlant> {
    let mut p = SimPlant {
        kind: args.plant.map_or(PlantKind::Ideal, PlantArg::kind),
        ..SimPlant::default()
    };
    if let Some(m) = args.payload {
        if !(m.is_finite() && m >= 0.0) {
            return Err(UsageError::new(
                format!("--payload {m} is not a mass"),
                "give kilograms >= 0, e.g. --payload 0.2",
            )
            .into());
        }
        p.payload_kg = Some(m);
    }
    p.speed_up = match args.speed_up.as_deref() {
        None => None,
        Some("max") => Some(SpeedUp::Max),
        Some(k) => match k.parse::<f64>() {
            Ok(k) if k.is_finite() && k > 0.0 => Some(SpeedUp::Factor(k)),
            _ => {
                return Err(UsageError::new(
                    format!("--speed-up {k} is not a positive factor"),
                    "give e.g. --speed-up 10, or --speed-up max",
                )
                .into())
            }
        },
    };
    check_plant(&p)?;
    Ok(p)
}

pub fn run(args: &DemoArgs) -> Result<()> {
    let stop = device::interrupted();
    let plant = plant_of(args)?;
    let arm = args.arm.unwrap_or(
        if matches!(plant.kind, PlantKind::Servo | PlantKind::Stepper) {
            ArmArg::So101
        } else {
            ArmArg::Ur5
        },
    );
    let mut opts = match arm {
        ArmArg::Ur5 => DemoOptions::ur5(&args.out),
        ArmArg::So101 => DemoOptions::so101(&args.out),
    };
    if let Some(u) = &args.urdf {
        opts.urdf.clone_from(u);
        opts.base.clone_from(&args.base);
        opts.tip.clone_from(&args.tip);
    }
    if plant.kind != PlantKind::Ideal {
        opts.tracking_plot = true;
        // The arm sags onto its drives at switch-on: the moves start from its rest.
        opts.settle = Duration::from_millis(500);
    }
    let mut emulator = None;
    let port = match &args.port {
        Some(p) => p.clone(),
        None => {
            // Another arm than the built-in UR5 is the host simulator's, from its URDF.
            let arm_file = (arm != ArmArg::Ur5)
                .then(|| {
                    arm_file(
                        &ChainArgs {
                            urdf: opts.urdf.clone(),
                            base: opts.base.clone(),
                            tip: opts.tip.clone(),
                        },
                        &SimDrives::default(),
                    )
                })
                .transpose()?;
            if arm_file.is_some() && args.qemu {
                return Err(UsageError::new(
                    "--arm so101 runs on the host simulator only (the QEMU image is the UR5-class arm)",
                    "drop --qemu",
                )
                .into());
            }
            let host = args.host || arm_file.is_some() || !plant.is_default();
            let mut eo = emulator_options(args.qemu, host);
            if let Some(f) = &arm_file {
                eo.sim_args.push("--arm".into());
                eo.sim_args.push(f.0.clone().into_os_string());
            }
            eo.plant = plant.clone();
            let emu = Emulator::start(&eo)?;
            drop(arm_file);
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
            "plant": plant.kind.to_string(),
            "payload_kg": plant.payload_kg.unwrap_or(0.0),
            "tracking_error_max": report.figures.tracking_max,
            "tracking_error_rms": report.figures.tracking_rms,
            "tracking_frames": report.figures.tracking_frames,
            "commanded_jerk_peak": report.figures.jerk_peak,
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
    let f = &r.figures;
    let _ = writeln!(
        s,
        "tracking error |θ_ref − θ|: max {:.2} mrad, RMS {:.2} mrad over {} frames; commanded jerk peak {:.0} rad/s³ (over {:.0} ms)",
        f.tracking_max * 1e3,
        f.tracking_rms * 1e3,
        f.tracking_frames,
        f.jerk_peak,
        demo::JERK_WINDOW * 1e3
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
