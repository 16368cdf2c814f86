//! `chasles plan joints|pose`: the trajectory the controller would follow, planned
//! offline (no device) with the core's planners: for a joint move its duration,
//! per-joint peak velocity and acceleration against the limits, and the samples
//! (t, q, q̇, q̈) as CSV; for a straight-line pose move the same along the line (joints
//! by inverse kinematics along it, velocities from the Jacobian).

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use chasles_core::{JointLimits, Pose};
use chasles_host::offline::{self, JointPlan, PlanError, Sampling};
use chasles_host::{joint_limits, UrdfChain};
use clap::{Args, Subcommand};
use serde_json::json;

use super::model::joint_limits_usage;
use super::{
    check_joint_count, emit, emit_json, parse_numbers, ChainArgs, ScaleArgs, UsageError, XyzRpyArgs,
};

/// Arguments of `chasles plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    #[command(subcommand)]
    command: PlanCommand,
}

#[derive(Debug, Subcommand)]
enum PlanCommand {
    /// A jerk-limited, time-synchronised joint move from rest to rest.
    #[command(
        after_help = "Example:\n  chasles plan joints --urdf ur5.urdf --base base_link --tip tool0 --from 0,0,0,0,0,0 --to 0.5,-1,1,0,1.57,0"
    )]
    Joints(JointsArgs),
    /// A straight-line move of the tool from its pose at --from to a pose (default
    /// Cartesian limits 0.25 m/s, 1 m/s², 1 rad/s, 4 rad/s², scaled by --speed/--accel).
    #[command(
        after_help = "Example:\n  chasles plan pose --urdf ur5.urdf --base base_link --tip tool0 --from 0,-1.57,1.57,0,1.57,0 --xyz 0.4,0.1,0.3 --rpy 3.14,0,0"
    )]
    Pose(PoseArgs),
    /// A waypoint program (the `chasles run` file) planned as the device runs it,
    /// against an ideal arm: its time with the blends and stop-and-go.
    #[command(
        after_help = "Example:\n  chasles plan program pick.toml --urdf ur5.urdf --base base_link --tip tool0 --from 0,-1.2,1.4,-0.3,1.1,0.4\n\nThe chain is the file's (`urdf`, `base`, `tip`) unless given here."
    )]
    Program(ProgramArgs),
}

#[derive(Debug, Args)]
struct ProgramArgs {
    /// The program (see `chasles run --help`).
    #[arg(value_name = "PROGRAM.toml")]
    file: PathBuf,
    /// URDF file describing the robot (else the program's `urdf`).
    #[arg(long, value_name = "FILE", requires_all = ["base", "tip"])]
    urdf: Option<PathBuf>,
    /// Link whose frame is the base frame of the chain.
    #[arg(long, value_name = "LINK", requires = "urdf")]
    base: Option<String>,
    /// Link whose frame is the tool frame of the chain.
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    /// Start joint positions, base to tip (rad or m), comma-separated.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    from: String,
    /// MoveIt joint_limits.yaml with velocity, acceleration and jerk limits by joint
    /// name.
    #[arg(long, value_name = "FILE")]
    joint_limits: Option<PathBuf>,
    /// The control period in milliseconds (the device's: 1).
    #[arg(long, value_name = "MS", default_value_t = 1.0)]
    period_ms: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct PoseArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Start joint positions, base to tip (rad or m), comma-separated.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    from: String,
    #[command(flatten)]
    xyz_rpy: XyzRpyArgs,
    /// Target tool pose as a 4×4 homogeneous matrix, 16 numbers row by row.
    #[arg(
        long,
        value_name = "M11,...,M44",
        allow_hyphen_values = true,
        conflicts_with_all = ["xyz", "rpy"]
    )]
    pose: Option<String>,
    #[command(flatten)]
    sampling: SamplingArgs,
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
    sampling: SamplingArgs,
}

/// What both plans take after their target: the scaling, the limits, the period and
/// the output.
#[derive(Debug, Args)]
struct SamplingArgs {
    #[command(flatten)]
    scale: ScaleArgs,
    /// MoveIt joint_limits.yaml with velocity, acceleration and jerk limits by joint name
    /// (as `chasles model upload --joint-limits`): a joint move is planned within them, a
    /// straight line's peaks are compared with them.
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
    /// Write the samples as CSV, one row per period and the final state: t_s, (for a
    /// straight line s, x, y, z,) q1.., qd1.., qdd1...
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

impl SamplingArgs {
    /// The checked scale and period, and the joints' limits (the chain's, with
    /// --joint-limits applied).
    fn check(&self, arm: &UrdfChain) -> Result<(Sampling, Vec<JointLimits<f64>>), UsageError> {
        let scale = self.scale.scale()?;
        check_period(self.period_ms)?;
        let limits = limits_with_file(arm, self.joint_limits.as_ref())?;
        let sampling = Sampling {
            speed: f64::from(scale.speed),
            accel: f64::from(scale.accel),
            period: self.period_ms * 1e-3,
        };
        Ok((sampling, limits))
    }
}

pub fn run(args: &PlanArgs) -> Result<()> {
    match &args.command {
        PlanCommand::Joints(a) => joints(a),
        PlanCommand::Pose(a) => pose(a),
        PlanCommand::Program(a) => program(a),
    }
}

/// `chasles plan program`.
fn program(a: &ProgramArgs) -> Result<()> {
    check_period(a.period_ms)?;
    let given = match (&a.urdf, &a.base, &a.tip) {
        (Some(u), Some(b), Some(t)) => Some(
            ChainArgs {
                urdf: u.clone(),
                base: b.clone(),
                tip: t.clone(),
            }
            .load()?,
        ),
        _ => None,
    };
    let file = super::run::read_program(&a.file, given.as_ref().map(|g| &g.joint_names[..]))?;
    let Some(arm) = given.or(file.arm) else {
        return Err(UsageError::new(
            "no chain to plan the program on",
            "give --urdf, --base and --tip, or name them in the program (`urdf`, `base`, `tip`)",
        )
        .into());
    };
    let from = parse_numbers("from", &a.from, "0,-1.2,1.4,-0.3,1.1,0.4")?;
    check_joint_count("from", &from, &arm)?;
    let limits = limits_with_file(&arm, a.joint_limits.as_ref())?;
    let waypoints = super::run::resolve(&file.steps, &arm, &from)?;
    let p = offline::plan_program(&arm, &limits, &from, &waypoints, a.period_ms * 1e-3)
        .map_err(|e| plan_usage(&e, &arm.joint_names))?;
    let blended = p.segments.iter().filter(|s| s.blended).count();
    let faster = 100.0 * (1.0 - p.total / p.stop_and_go);
    if a.json {
        return emit_json(&json!({
            "waypoints": waypoints.len(),
            "blended": blended,
            "total_seconds": p.total,
            "stop_and_go_seconds": p.stop_and_go,
            "faster_percent": faster,
            "segment_ends": p.segments.iter().enumerate().map(|(k, s)| json!({
                "segment": k + 1,
                "blended": s.blended,
                "t": s.t,
            })).collect::<Vec<_>>(),
        }));
    }
    let mut out = String::new();
    for (k, s) in p.segments.iter().enumerate() {
        // A blend asked for before a line is not taken: a line starts at rest.
        let before_line = waypoints.get(k).is_some_and(|w| w.blend > 0.0)
            && matches!(
                waypoints.get(k + 1).map(|w| &w.goal),
                Some(offline::WaypointGoal::Line(_))
            );
        out.push_str(&format!(
            "segment {} {} at {:.3} s\n",
            k + 1,
            if s.blended {
                "blended into the next"
            } else if before_line {
                "reached, stopped there (a line starts at rest: its blend is not taken)"
            } else {
                "reached"
            },
            s.t
        ));
    }
    out.push_str(&format!(
        "program: {} waypoints, {blended} blended: {:.3} s; stop-and-go {:.3} s ({faster:.1} % faster)\n",
        waypoints.len(),
        p.total,
        p.stop_and_go
    ));
    emit(&out)
}

fn check_period(period_ms: f64) -> Result<(), UsageError> {
    if period_ms.is_finite() && period_ms > 0.0 && period_ms <= 1000.0 {
        return Ok(());
    }
    Err(UsageError::new(
        format!("--period-ms {period_ms} is not a sample period"),
        "give a period in milliseconds in (0, 1000], e.g. --period-ms 1",
    ))
}

fn limits_with_file(
    arm: &UrdfChain,
    file: Option<&PathBuf>,
) -> Result<Vec<JointLimits<f64>>, UsageError> {
    let limits = arm.chain.limits().to_vec();
    let Some(path) = file else {
        return Ok(limits);
    };
    let file = joint_limits::load(path).map_err(|e| joint_limits_usage(&e))?;
    file.apply(&arm.joint_names, &limits)
        .map_err(|e| joint_limits_usage(&e))
}

/// The target of `plan pose`: --xyz/--rpy or --pose.
fn pose_target(a: &PoseArgs) -> Result<Pose<f64>, UsageError> {
    let n = |flag: &str, text: &str, count: usize, ex: &str| -> Result<Vec<f64>, UsageError> {
        let v = parse_numbers(flag, text, ex)?;
        if v.len() != count {
            return Err(UsageError::new(
                format!("--{flag} has {} values", v.len()),
                format!("give {count}, e.g. --{flag} {ex}"),
            ));
        }
        Ok(v)
    };
    match (a.xyz_rpy.pose()?, &a.pose) {
        (Some(pose), None) => Ok(pose),
        (None, Some(m)) => {
            let ex = "1,0,0,0.4,0,1,0,0.1,0,0,1,0.3,0,0,0,1";
            let v = n("pose", m, 16, ex)?;
            let r = chasles_core::Mat3::from_fn(|i, j| v[4 * i + j]);
            let bottom = [v[12], v[13], v[14], v[15]];
            let rigid = (r.transpose() * r - chasles_core::Mat3::identity()).amax() < 1e-6
                && r.determinant() > 0.0
                && bottom == [0.0, 0.0, 0.0, 1.0];
            if !rigid {
                return Err(UsageError::new(
                    "--pose is not a rigid transform",
                    "give a rotation (orthonormal, det +1) with translation and a last row 0,0,0,1",
                ));
            }
            Ok(Pose::new(
                chasles_core::pose::orthonormalize(&r),
                chasles_core::Vec3::new(v[3], v[7], v[11]),
            ))
        }
        _ => Err(UsageError::new(
            "no target pose given",
            "give --xyz X,Y,Z --rpy R,P,Y or --pose with 16 numbers",
        )),
    }
}

fn pose(a: &PoseArgs) -> Result<()> {
    let arm = a.chain.load()?;
    let from = parse_numbers("from", &a.from, "0,-1.2,1.4,-0.3,1.1,0.4")?;
    check_joint_count("from", &from, &arm)?;
    let target = pose_target(a)?;
    let (sampling, limits) = a.sampling.check(&arm)?;
    let plan = offline::plan_line(&arm, &limits, &from, &target, &sampling)
        .map_err(|e| plan_usage(&e, &arm.joint_names))?;
    if let Some(path) = &a.sampling.csv {
        let lead = |i: usize| {
            plan.points
                .get(i)
                .map(|p| vec![p.s, p.xyz[0], p.xyz[1], p.xyz[2]])
                .unwrap_or_default()
        };
        write_csv(&plan.joints, &["s", "x", "y", "z"], &lead, path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    let joints = &plan.joints;
    let last = joints
        .samples
        .last()
        .map(|s| s.q.clone())
        .unwrap_or_default();
    if a.sampling.json {
        return emit_json(&with_keys(
            plan_json(joints, &from, &last, &a.sampling),
            json!({
                "length": plan.length,
                "angle": plan.angle,
                "path_limits": {
                    "velocity": plan.path_limits.velocity,
                    "acceleration": plan.path_limits.acceleration,
                    "jerk": plan.path_limits.jerk,
                },
                "joint_limit_ratio": plan.joint_limit_ratio,
                "within_joint_limits": plan.joint_limit_ratio <= 1.0,
            }),
        ));
    }
    let line = format!(
        " for a straight line of {:.4} m and {:.4} rad",
        plan.length, plan.angle
    );
    let mut s = plan_text(joints, &line, &a.sampling, false);
    if plan.joint_limit_ratio > 1.0 {
        s.push_str(&format!(
            "the joints would exceed their limits by a factor {:.2}: the controller slows the line down there\n",
            plan.joint_limit_ratio
        ));
    }
    s.push_str(&format!(
        "end joints {}\n",
        last.iter()
            .map(|x| format!("{x:.6}"))
            .collect::<Vec<_>>()
            .join(" ")
    ));
    if let Some(p) = &a.sampling.csv {
        s.push_str(&format!("wrote {}\n", p.display()));
    }
    emit(&s)
}

fn joints(a: &JointsArgs) -> Result<()> {
    let arm = a.chain.load()?;
    let example = "0,-1.2,1.4,-0.3,1.1,0.4";
    let from = parse_numbers("from", &a.from, example)?;
    let to = parse_numbers("to", &a.to, example)?;
    check_joint_count("from", &from, &arm)?;
    check_joint_count("to", &to, &arm)?;
    let (sampling, limits) = a.sampling.check(&arm)?;
    let plan = offline::plan_joints(&arm, &limits, &from, &to, &sampling)
        .map_err(|e| plan_usage(&e, &arm.joint_names))?;
    if let Some(path) = &a.sampling.csv {
        write_csv(&plan, &[], &|_| Vec::new(), path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if a.sampling.json {
        return emit_json(&plan_json(&plan, &from, &to, &a.sampling));
    }
    let mut s = plan_text(&plan, "", &a.sampling, true);
    if let Some(p) = &a.sampling.csv {
        s.push_str(&format!("wrote {}\n", p.display()));
    }
    emit(&s)
}

fn plan_usage(e: &PlanError, names: &[String]) -> UsageError {
    let todo = match e {
        PlanError::OutsideLimits { joint, .. } => format!(
            "keep {} within its limits (`chasles fk` prints them)",
            names.get(*joint).map_or("the joint", String::as_str)
        ),
        PlanError::Joints { .. } => "give one finite value per joint".to_owned(),
        PlanError::TooManySamples { .. } => "give a longer --period-ms".to_owned(),
        PlanError::LeavesWorkspace { .. } | PlanError::LeavesLimits { .. } => {
            "choose a target the tool can reach on a straight line, or move in joint space (`chasles plan joints`)".to_owned()
        }
        _ => "check the limits (URDF and --joint-limits), --speed and --accel".to_owned(),
    };
    UsageError::new(e.to_string(), todo)
}

/// The JSON keys both plans print.
fn plan_json(
    plan: &JointPlan,
    from: &[f64],
    to: &[f64],
    sampling: &SamplingArgs,
) -> serde_json::Value {
    json!({
        "duration": plan.duration,
        "period": plan.period,
        "samples": plan.samples.len(),
        "joint_names": plan.joint_names,
        "from": from,
        "to": to,
        "speed": sampling.scale.speed,
        "accel": sampling.scale.accel,
        "limits": plan.limits.iter().map(|l| json!({
            "velocity": l.velocity, "acceleration": l.acceleration, "jerk": l.jerk,
        })).collect::<Vec<_>>(),
        "peak_velocity": plan.peak_velocity,
        "peak_acceleration": plan.peak_acceleration,
        "csv": sampling.csv.as_ref().map(|p| p.display().to_string()),
    })
}

/// `base` with the keys of `extra` added (both JSON objects).
fn with_keys(mut base: serde_json::Value, extra: serde_json::Value) -> serde_json::Value {
    if let (Some(b), serde_json::Value::Object(e)) = (base.as_object_mut(), extra) {
        b.extend(e);
    }
    base
}

/// Writes the samples of `plan` as CSV: `t_s`, the columns `lead` (the values of sample
/// `i` from `lead_values(i)`), then `q1..`, `qd1..`, `qdd1..`.
fn write_csv(
    plan: &JointPlan,
    lead: &[&str],
    lead_values: &dyn Fn(usize) -> Vec<f64>,
    path: &std::path::Path,
) -> std::io::Result<()> {
    let f = std::fs::File::create(path)?;
    let mut w = std::io::BufWriter::new(f);
    let n = plan.joint_names.len();
    let mut head = vec!["t_s".to_owned()];
    head.extend(lead.iter().map(|&c| c.to_owned()));
    for p in ["q", "qd", "qdd"] {
        head.extend((1..=n).map(|i| format!("{p}{i}")));
    }
    writeln!(w, "{}", head.join(","))?;
    for (i, s) in plan.samples.iter().enumerate() {
        let mut row = vec![format!("{:?}", s.t)];
        row.extend(lead_values(i).iter().map(|x| format!("{x:?}")));
        for v in [&s.q, &s.qd, &s.qdd] {
            row.extend(v.iter().map(|x| format!("{x:?}")));
        }
        writeln!(w, "{}", row.join(","))?;
    }
    w.flush()
}

/// The text summary of a plan: the duration (`what` after it, e.g. the line's length),
/// then per joint the peaks against the limits, and with `jerk` the jerk limit.
fn plan_text(plan: &JointPlan, what: &str, sampling: &SamplingArgs, jerk: bool) -> String {
    let mut s = format!(
        "planned duration {:.4} s{what} ({} samples every {} ms, speed {} accel {})\n",
        plan.duration,
        plan.samples.len(),
        sampling.period_ms,
        sampling.scale.speed,
        sampling.scale.accel
    );
    s.push_str("  joint                     peak |qd|  / limit       peak |qdd|  / limit");
    s.push_str(if jerk { "       jerk limit\n" } else { "\n" });
    for (i, name) in plan.joint_names.iter().enumerate() {
        let l = &plan.limits[i];
        s.push_str(&format!(
            "  {:<24} {:>9.4} / {:<9.4}  {:>10.4} / {:<10.4}",
            name, plan.peak_velocity[i], l.velocity, plan.peak_acceleration[i], l.acceleration
        ));
        if jerk {
            s.push_str(&format!("  {:>9.3}", l.jerk));
        }
        s.push('\n');
    }
    s
}
