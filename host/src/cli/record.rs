//! `chasles record`: telemetry to CSV (and a plot), optionally while a move runs.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use chasles_host::client::{ClientError, Update};
use chasles_host::motion::{run_move, MoveOptions, Target};
use chasles_host::record::Recording;
use chasles_wire::Refusal;
use clap::Args;
use serde_json::json;

use super::device::{self, DeviceArgs};
use super::r#move::{pose_target, result_json};
use super::{emit, emit_json, parse_numbers, ScaleArgs, UsageError, XyzRpyArgs};

/// Arguments of `chasles record`.
#[derive(Debug, Args)]
pub struct RecordArgs {
    #[command(flatten)]
    device: DeviceArgs,
    /// How long to record.
    #[arg(long, value_name = "S")]
    seconds: f64,
    /// Where to write the samples (CSV with a header line).
    #[arg(long, value_name = "FILE")]
    csv: PathBuf,
    /// Also plot joint positions, commanded velocities and accelerations and the
    /// tool-pose error over time (.svg or .png, with axes, labels and legends).
    #[arg(long, value_name = "FILE.svg|FILE.png")]
    plot: Option<PathBuf>,
    /// Telemetry period in control ticks for the recording (default: the device's,
    /// or 20 when it is off).
    #[arg(long, value_name = "TICKS")]
    period: Option<u16>,
    /// Start a joint move to these positions when the recording starts (or a pose move,
    /// with --xyz and --rpy).
    #[arg(
        long,
        value_name = "Q1,Q2,...",
        allow_hyphen_values = true,
        conflicts_with = "xyz"
    )]
    joints: Option<String>,
    // A pose move started when the recording starts.
    #[command(flatten)]
    pose: XyzRpyArgs,
    /// Tolerance of the pose move: position (m), orientation (rad).
    #[arg(long, value_name = "POS,ORI", default_value = "0.001,0.01")]
    tol: String,
    /// Make the pose move joint-interpolated (to the inverse-kinematics solution
    /// nearest the current configuration) instead of a straight line.
    #[arg(long, requires = "xyz")]
    joint_space: bool,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
    /// Through `chasles serve`: record as an observer, so that another session may
    /// drive the arm meanwhile (by default a recording holds control for as long as it
    /// runs, and any other command's move or jog is refused; a stop or an e-stop is
    /// anyone's).
    #[arg(long, conflicts_with_all = ["joints", "xyz"])]
    observe: bool,
}

/// How often a recording through `chasles serve` renews its control (the broker's
/// lease is [`CONTROL_LEASE`](chasles_host::broker::CONTROL_LEASE)).
const CONTROL_RENEW: Duration = Duration::from_millis(500);

pub fn run(args: &RecordArgs) -> Result<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 86_400.0) {
        return Err(UsageError::new(
            format!("--seconds {} is not a duration", args.seconds),
            "give a number of seconds, e.g. --seconds 5",
        )
        .into());
    }
    if let Some(p) = &args.plot {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !ext.eq_ignore_ascii_case("svg") && !ext.eq_ignore_ascii_case("png") {
            return Err(UsageError::new(
                format!("--plot {} is neither .svg nor .png", p.display()),
                "name the plot file FILE.svg or FILE.png",
            )
            .into());
        }
    }
    let target = match (&args.joints, args.pose.pose()?) {
        (Some(q), _) => Some(Target::Joints(
            parse_numbers("joints", q, "0,-1.2,1.4,-0.3,1.1,0.4")?
                .iter()
                .map(|x| *x as f32)
                .collect(),
        )),
        (None, Some(pose)) => Some(pose_target(&pose, &args.tol, args.joint_space)?),
        (None, None) => None,
    };
    let scale = args.scale.scale()?;
    let mut client = args.device.connect()?;
    // Through `chasles serve`, a recording holds control (a heartbeat is a control
    // command): nobody else moves the arm unnoticed while it records. Without a
    // broker the port is this program's alone anyway.
    let hold = client.channel().is_brokered() && !args.observe;
    if hold {
        client.heartbeat().map_err(|e| match e {
            ClientError::Refused {
                error: Refusal::NotController,
                ..
            } => anyhow::anyhow!(
                "another session controls the arm on {} through `chasles serve`, so this recording cannot hold it; record beside it with --observe, or wait for that command to end",
                client.port()
            ),
            e => e.into(),
        })?;
    }
    match args.period {
        Some(p) => client.set_telemetry(p)?,
        None if client.info().telemetry_period == 0 => {
            eprintln!("chasles: telemetry was off; recording at every 20 ticks");
            client.set_telemetry(20)?;
        }
        None => {}
    }
    let stop = device::interrupted();
    let mut rec = Recording::new(client.info().tick_hz);
    client.clear_updates();
    let start = Instant::now();
    let total = Duration::from_secs_f64(args.seconds);
    let mut moved = None;
    let mut failure = None;
    if let Some(t) = &target {
        let opts = MoveOptions {
            timeout: total,
            progress: !args.json,
            cancel: Some(&stop),
            label: "recording",
            scale,
        };
        match run_move(&mut client, t, &opts, Some(&mut rec)) {
            Ok(r) => moved = Some(result_json(t, &r)),
            Err(e) => failure = Some(anyhow::Error::new(e)),
        }
    }
    let mut reconnects = 0;
    let mut renewed = Instant::now();
    while failure.is_none() && !device::was_interrupted(&stop) {
        let left = total.saturating_sub(start.elapsed());
        if left.is_zero() {
            break;
        }
        if hold && renewed.elapsed() >= CONTROL_RENEW {
            renewed = Instant::now();
            if let Err(e) = client.heartbeat() {
                if !e.is_disconnect() {
                    failure = Some(anyhow::Error::new(e).context("holding control of the arm"));
                    break;
                }
            }
        }
        match client.next_update(left.min(Duration::from_millis(100))) {
            Ok(Some(Update::Telemetry(t))) => rec.push(&t),
            Ok(Some(Update::Gap(g))) => rec.missed += g.missed,
            Ok(Some(Update::Restarted { from, to })) => {
                eprintln!("chasles: the device restarted (tick {from} -> {to})");
            }
            Ok(_) => {}
            Err(e) => match device::recover(&mut client, e, args.device.reconnect_window()) {
                Ok(()) => {
                    reconnects += 1;
                    if let Some(p) = args.period {
                        client.set_telemetry(p)?;
                    }
                }
                Err(e) => failure = Some(e),
            },
        }
    }
    rec.save_csv(&args.csv)
        .with_context(|| format!("writing {}", args.csv.display()))?;
    if let Some(p) = &args.plot {
        rec.plot(p)?;
    }
    // Frames lost: as the stream saw them, or from the recorded ticks, whichever says
    // more (a frame the stream never saw leaves a gap in the ticks all the same).
    let gaps = rec.tick_gaps();
    let lost = u64::from(rec.missed).max(gaps.missing_frames);
    if args.json {
        emit_json(&json!({
            "frames": rec.samples.len(),
            "seconds": rec.duration(),
            "missed": lost,
            "gaps": gaps.gaps,
            "longest_gap_s": gaps.longest_s,
            "telemetry_period_ticks": gaps.period_ticks,
            "reconnects": reconnects,
            "csv": args.csv.display().to_string(),
            "plot": args.plot.as_ref().map(|p| p.display().to_string()),
            "move": moved,
        }))?;
    } else {
        let mut s = format!(
            "recorded {} telemetry frames over {:.2} s to {}; {}",
            rec.samples.len(),
            rec.duration(),
            args.csv.display(),
            rec.gap_summary()
        );
        if let Some(p) = &args.plot {
            s.push_str(&format!("; plot {}", p.display()));
        }
        s.push('\n');
        emit(&s)?;
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
