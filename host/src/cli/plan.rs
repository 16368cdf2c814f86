//! `chasles plan joints`: the trajectory the controller would follow for a joint move,
//! planned offline (no device) with the core's planner: its duration, per-joint peak
//! velocity and acceleration against the limits, and the samples (t, q, q̇, q̈) as CSV.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use chasles_host::joint_limits;
use chasles_host::offline::{self, JointPlan, PlanError};
use clap::{Args, Subcommand};
use serde_json::json;

use super::model::joint_limits_usage;
use super::{check_joint_count, emit, emit_json, parse_numbers, ChainArgs, ScaleArgs, UsageError};

/// Arguments of `chasles plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    #[command(subcommand)]
    command: PlanCommand,
}

#[derive(Debug, Subcommand)]
enum PlanCommand {
    /// A jerk-limited, time-synchronised joint move from rest to rest.
    Joints(JointsArgs),
}

#[derive(Debug, Args)]
struct JointsArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Start joint positions, base to tip (rad or m), comma-separated.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    from: String,
    /// Target joint positions.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    to: String,
    #[command(flatten)]
    scale: ScaleArgs,
    /// MoveIt joint_limits.yaml with velocity, acceleration and jerk limits by joint name
    /// (as `chasles model upload --joint-limits`).
    #[arg(long, value_name = "FILE")]
    joint_limits: Option<PathBuf>,
    /// Sample period in milliseconds.
    #[arg(
        long,
        value_name = "MS",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    period_ms: f64,
    /// Write the samples as CSV: t_s, q1.., qd1.., qdd1.. (one row per period and the
    /// final state).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// Most samples a plan may write (a day at 1 ms would be 86 million).
const MAX_SAMPLES: f64 = 10_000_000.0;

pub fn run(args: &PlanArgs) -> Result<()> {
    match &args.command {
        PlanCommand::Joints(a) => joints(a),
    }
}

fn joints(a: &JointsArgs) -> Result<()> {
    let arm = a.chain.load()?;
    let example = "0,-1.2,1.4,-0.3,1.1,0.4";
    let from = parse_numbers("from", &a.from, example)?;
    let to = parse_numbers("to", &a.to, example)?;
    check_joint_count("from", &from, &arm)?;
    check_joint_count("to", &to, &arm)?;
    let scale = a.scale.scale()?;
    if !(a.period_ms.is_finite() && a.period_ms > 0.0 && a.period_ms <= 1000.0) {
        return Err(UsageError::new(
            format!("--period-ms {} is not a sample period", a.period_ms),
            "give a period in milliseconds in (0, 1000], e.g. --period-ms 1",
        )
        .into());
    }
    let mut limits = arm.chain.limits().to_vec();
    if let Some(path) = &a.joint_limits {
        let file = joint_limits::load(path).map_err(|e| joint_limits_usage(&e))?;
        limits = file
            .apply(&arm.joint_names, &limits)
            .map_err(|e| joint_limits_usage(&e))?;
    }
    let plan = offline::plan_joints(
        &arm,
        &limits,
        &from,
        &to,
        f64::from(scale.speed),
        f64::from(scale.accel),
        a.period_ms * 1e-3,
    )
    .map_err(|e| plan_usage(&e, &arm.joint_names))?;
    if plan.duration / (a.period_ms * 1e-3) > MAX_SAMPLES {
        return Err(UsageError::new(
            format!(
                "the move takes {:.1} s: more than {MAX_SAMPLES} samples at {} ms",
                plan.duration, a.period_ms
            ),
            "give a longer --period-ms",
        )
        .into());
    }
    if let Some(path) = &a.csv {
        write_csv(&plan, path).with_context(|| format!("writing {}", path.display()))?;
    }
    if a.json {
        return emit_json(&json!({
            "duration": plan.duration,
            "period": plan.period,
            "samples": plan.samples.len(),
            "joint_names": plan.joint_names,
            "from": from,
            "to": to,
            "speed": a.scale.speed,
            "accel": a.scale.accel,
            "limits": plan.limits.iter().map(|l| json!({
                "velocity": l.velocity, "acceleration": l.acceleration, "jerk": l.jerk,
            })).collect::<Vec<_>>(),
            "peak_velocity": plan.peak_velocity,
            "peak_acceleration": plan.peak_acceleration,
            "csv": a.csv.as_ref().map(|p| p.display().to_string()),
        }));
    }
    emit(&plan_text(&plan, a))
}

fn plan_usage(e: &PlanError, names: &[String]) -> UsageError {
    let todo = match e {
        PlanError::OutsideLimits { joint, .. } => format!(
            "keep {} within its limits (`chasles fk` prints them)",
            names.get(*joint).map_or("the joint", String::as_str)
        ),
        PlanError::Joints { .. } => "give one finite value per joint".to_owned(),
        _ => "check the limits (URDF and --joint-limits), --speed and --accel".to_owned(),
    };
    UsageError::new(e.to_string(), todo)
}

fn write_csv(plan: &JointPlan, path: &std::path::Path) -> std::io::Result<()> {
    let f = std::fs::File::create(path)?;
    let mut w = std::io::BufWriter::new(f);
    let n = plan.joint_names.len();
    let mut head = vec!["t_s".to_owned()];
    for p in ["q", "qd", "qdd"] {
        head.extend((1..=n).map(|i| format!("{p}{i}")));
    }
    writeln!(w, "{}", head.join(","))?;
    for s in &plan.samples {
        let mut row = vec![format!("{:?}", s.t)];
        for v in [&s.q, &s.qd, &s.qdd] {
            row.extend(v.iter().map(|x| format!("{x:?}")));
        }
        writeln!(w, "{}", row.join(","))?;
    }
    w.flush()
}

fn plan_text(plan: &JointPlan, a: &JointsArgs) -> String {
    let mut s = format!(
        "planned duration {:.4} s ({} samples every {} ms, speed {} accel {})\n",
        plan.duration,
        plan.samples.len(),
        a.period_ms,
        a.scale.speed,
        a.scale.accel
    );
    s.push_str(
        "  joint                     peak |qd|  / limit       peak |qdd|  / limit       jerk limit\n",
    );
    for (i, name) in plan.joint_names.iter().enumerate() {
        let l = &plan.limits[i];
        s.push_str(&format!(
            "  {:<24} {:>9.4} / {:<9.4}  {:>10.4} / {:<10.4}  {:>9.3}\n",
            name,
            plan.peak_velocity[i],
            l.velocity,
            plan.peak_acceleration[i],
            l.acceleration,
            l.jerk
        ));
    }
    if let Some(p) = &a.csv {
        s.push_str(&format!("wrote {}\n", p.display()));
    }
    s
}
