//! `chasles move joints|pose`: a move with a progress bar of the remaining error until
//! it is done; Ctrl-C stops it. Joint moves are jerk-limited and time-synchronised;
//! pose moves are straight lines unless `--joint-space`; `--speed`/`--accel` scale the
//! limits; the planned duration is printed.

use std::time::Duration;

use anyhow::{bail, Result};
use chasles_core::{Pose, Vec3};
use chasles_host::client::PosePath;
use chasles_host::motion::{check_joint_count, run_move, MoveOptions, MoveResult, Target};
use chasles_host::offline::{ik_constrained, Constraint, Solver};
use chasles_host::text;
use chasles_wire::{Tolerance, WirePose};
use clap::{Args, Subcommand};
use serde_json::json;

use super::device::{self, pose_json, DeviceArgs};
use super::{emit, emit_json, parse_numbers, xyz_rpy_pose, Interrupted, ScaleArgs, UsageError};

/// Arguments of `chasles move`.
#[derive(Debug, Args)]
pub struct MoveArgs {
    #[command(subcommand)]
    command: MoveCommand,
}

#[derive(Debug, Subcommand)]
enum MoveCommand {
    /// Move the joints to positions (jerk-limited, all joints finishing together).
    #[command(
        after_help = "Example:\n  chasles move joints 0 -1.57 1.57 0 1.57 0 --speed 0.5 --port /dev/ttyACM0"
    )]
    Joints(JointsArgs),
    /// Move the tool to a pose on a straight line (or --joint-space), done inside a
    /// tolerance.
    #[command(
        after_help = "Example:\n  chasles move pose --xyz 0.4,0.1,0.3 --rpy 3.14,0,0 --port /dev/ttyACM0"
    )]
    Pose(PoseArgs),
}

/// What every move takes.
#[derive(Debug, Args)]
struct Common {
    #[command(flatten)]
    device: DeviceArgs,
    /// Give up (and stop the arm) after this many seconds.
    #[arg(long = "timeout", value_name = "SECONDS", default_value_t = 30.0)]
    timeout: f64,
    #[command(flatten)]
    scale: ScaleArgs,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct JointsArgs {
    /// Target joint positions, base to tip (rad or m), separated by spaces or commas.
    #[arg(required = true, num_args = 1.., value_name = "Q", allow_negative_numbers = true)]
    q: Vec<String>,
    #[command(flatten)]
    common: Common,
}

#[derive(Debug, Args)]
#[command(
    after_long_help = "--position-only and --axis are solved on the host: the device's own solver takes whole poses. The IK runs from the arm's current joints on the model the device holds, and the move sent is a joint move to that solution (within the joint limits; a goal with no solution there is an error, nothing moves).\n\nExample:\n  chasles move pose --xyz 0.4,0.1,0.3 --rpy 3.14,0,0 --port /dev/ttyACM0"
)]
struct PoseArgs {
    /// Target tool position in the base frame (m).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    xyz: String,
    /// Target tool orientation as roll, pitch, yaw (rad; R = Rz(yaw) Ry(pitch) Rx(roll)).
    #[arg(
        long,
        value_name = "R,P,Y",
        allow_hyphen_values = true,
        conflicts_with_all = ["quat", "position_only", "axis"]
    )]
    rpy: Option<String>,
    /// Target tool orientation as a unit quaternion, scalar first: W,X,Y,Z.
    #[arg(
        long,
        value_name = "W,X,Y,Z",
        allow_hyphen_values = true,
        conflicts_with_all = ["position_only", "axis"]
    )]
    quat: Option<String>,
    #[command(flatten)]
    partial: super::ik::PartialGoalArgs,
    /// Done when within this position (m) and orientation (rad) error.
    #[arg(long, value_name = "POS,ORI", default_value = "0.001,0.01")]
    tol: String,
    /// Joint-interpolated move to the inverse-kinematics solution nearest the current
    /// configuration, instead of a straight line of the tool.
    #[arg(long, conflicts_with_all = ["position_only", "axis"])]
    joint_space: bool,
    #[command(flatten)]
    common: Common,
}

/// The joint target of a partial goal: IK on the host, on the device's model, from the
/// arm's current joints; solved to 1e-7 m and 1e-6 rad, or the closest configuration
/// when that is within `within` (`--tol`).
fn partial_target(
    c: &Common,
    p: [f64; 3],
    constraint: &Constraint,
    within: [f64; 2],
) -> Result<Vec<f32>> {
    let mut client = c.device.connect()?;
    let (arm, now) = device::device_arm(&mut client, None)?;
    drop(client);
    let n = arm.dof();
    let target = Pose::from_translation(Vec3::from(p));
    let seed = (now.len() == n && now.iter().all(|x| x.is_finite())).then_some(now.as_slice());
    // The device's model is f32: a tolerance above its rounding.
    let tol = [1e-7, 1e-6];
    let r = ik_constrained(&arm, &target, constraint, seed, Solver::Numeric, tol)?;
    let close = r.position_error <= within[0] && r.orientation_error <= within[1];
    let Some(q) = r.solutions.first().or(r.closest.as_ref().filter(|_| close)) else {
        bail!(
            "no joint configuration within the limits reaches --xyz {},{},{} as {} within --tol (closest: position error {:.3e} m, orientation error {:.3e} rad); give a target the arm reaches",
            p[0],
            p[1],
            p[2],
            constraint.name(),
            r.position_error,
            r.orientation_error
        );
    };
    Ok(q.iter().map(|x| *x as f32).collect())
}

pub fn run(args: &MoveArgs) -> Result<()> {
    match &args.command {
        MoveCommand::Joints(a) => {
            let q = parse_numbers("q", &a.q.join(","), "0,-1.2,1.4,-0.3,1.1,0.4")?;
            let q: Vec<f32> = q.iter().map(|x| *x as f32).collect();
            go(&a.common, Target::Joints(q))
        }
        MoveCommand::Pose(a) => {
            let constraint = a.partial.constraint()?;
            if let Some(constraint) = constraint {
                let p = super::ik::fixed::<3>("xyz", &a.xyz, "0.4,0.1,0.3")?;
                let q = partial_target(&a.common, p, &constraint, parse_tol(&a.tol)?)?;
                return go(&a.common, Target::Joints(q));
            }
            let pose =
                match (&a.rpy, &a.quat) {
                    (Some(rpy), _) => xyz_rpy_pose(&a.xyz, rpy)?,
                    (None, Some(q)) => Pose::new(
                        super::ik::parse_quat(q)?,
                        Vec3::from(super::ik::fixed::<3>("xyz", &a.xyz, "0.4,0.1,0.3")?),
                    ),
                    (None, None) => return Err(UsageError::new(
                        "--xyz without an orientation",
                        "add --rpy R,P,Y or --quat W,X,Y,Z, or --position-only or --axis AX,AY,AZ",
                    )
                    .into()),
                };
            let target = pose_target(&pose, &a.tol, a.joint_space)?;
            go(&a.common, target)
        }
    }
}

/// The first joint of `q` outside its position limits, in words: the joint, its value
/// and the limits, in rad (m for a prismatic joint: a screw without rotation); `None`
/// when every joint is inside.
fn outside_limits(q: &[f32], model: &chasles_wire::Model) -> Option<String> {
    let j = q
        .iter()
        .zip(model.limits.iter())
        .position(|(x, l)| !(l.lower..=l.upper).contains(x))?;
    let (x, l) = (q.get(j)?, model.limits.get(j)?);
    let prismatic = model
        .screws
        .get(j)
        .is_some_and(|s| s.get(3..).is_some_and(|w| w.iter().all(|c| *c == 0.0)));
    let unit = if prismatic { "m" } else { "rad" };
    Some(format!(
        "the target of {}, {x} {unit}, is outside its limits {:.4} … {:.4} {unit}",
        text::JointNames::numbered().name(j),
        l.lower,
        l.upper
    ))
}

/// A pose (from `--xyz`, `--rpy`), `--tol` and `--joint-space` as a pose target.
pub fn pose_target(pose: &Pose<f64>, tol: &str, joint_space: bool) -> Result<Target, UsageError> {
    let [pos, ori] = parse_tol(tol)?;
    Ok(Target::Pose {
        pose: WirePose::from_pose(pose),
        tolerance: Tolerance {
            position: pos as f32,
            orientation: ori as f32,
        },
        path: if joint_space {
            PosePath::JointSpace
        } else {
            PosePath::Line
        },
    })
}

/// `--tol POS,ORI`, both positive.
fn parse_tol(tol: &str) -> Result<[f64; 2], UsageError> {
    let t = parse_numbers("tol", tol, "0.001,0.01")?;
    let [pos, ori] = <[f64; 2]>::try_from(t.as_slice()).map_err(|_| {
        UsageError::new(
            format!("--tol has {} values", t.len()),
            "give a position (m) and an orientation (rad) tolerance, e.g. --tol 0.001,0.01",
        )
    })?;
    if pos <= 0.0 || ori <= 0.0 {
        return Err(UsageError::new(
            "--tol must be positive",
            "give e.g. --tol 0.001,0.01",
        ));
    }
    Ok([pos, ori])
}

fn go(c: &Common, target: Target) -> Result<()> {
    if !(c.timeout.is_finite() && c.timeout > 0.0) {
        return Err(UsageError::new(
            format!("--timeout {} is not a duration", c.timeout),
            "give a number of seconds, e.g. --timeout 30",
        )
        .into());
    }
    let scale = c.scale.scale()?;
    let mut client = c.device.connect()?;
    if let Target::Joints(q) = &target {
        check_joint_count(q, usize::from(client.info().dof))
            .map_err(|e| UsageError::new(e.to_string(), "give one value per joint, base to tip"))?;
        // The device refuses a target outside its model's limits by naming the joint
        // only; the limit and the value are said here, from the model it holds.
        let model = client.model()?;
        if let Some(e) = outside_limits(q, &model) {
            bail!("{e}; give a target inside the limits (`chasles model show` lists them)");
        }
    }
    let stop = device::interrupted();
    let opts = MoveOptions {
        timeout: Duration::from_secs_f64(c.timeout),
        progress: !c.json,
        cancel: Some(&stop),
        scale,
        ..MoveOptions::default()
    };
    let r = run_move(&mut client, &target, &opts, None)?;
    if c.json {
        emit_json(&result_json(&target, &r))?;
    } else {
        emit(&result_text(&r))?;
    }
    if r.cancelled {
        return Err(Interrupted::new(format!(
            "move #{} stopped by Ctrl-C ({})",
            r.move_id,
            text::move_status(r.status)
        ))
        .into());
    }
    if !r.reached {
        bail!(
            "move #{} ended {} without reaching its target (position error {:.2} mm, orientation error {:.4} rad)",
            r.move_id,
            text::move_status(r.status),
            r.position_error * 1e3,
            r.orientation_error
        );
    }
    Ok(())
}

/// A move result as JSON.
pub fn result_json(target: &Target, r: &MoveResult) -> serde_json::Value {
    json!({
        "move_id": r.move_id,
        "kind": target.kind(),
        "path": target.path(),
        "planned_duration": r.planned_duration,
        "joint_target": r.joint_target.as_deref().map(device::nice_all),
        "status": format!("{:?}", r.status),
        "reached": r.reached,
        "cancelled": r.cancelled,
        "position_error": r.position_error,
        "orientation_error": r.orientation_error,
        "joint_error": r.joint_error,
        "seconds": r.seconds,
        "positions": device::nice_all(&r.state.positions),
        "tool": pose_json(&r.state.tool),
        "target_tool": pose_json(&r.target_pose),
    })
}

fn result_text(r: &MoveResult) -> String {
    let q: Vec<String> = r
        .state
        .positions
        .iter()
        .map(|x| format!("{x:.4}"))
        .collect();
    let planned = r.planned_duration.map_or_else(
        || "no planned duration".to_owned(),
        |d| format!("planned {d:.3} s"),
    );
    let mut s = format!(
        "move #{} ({planned}) {} in {:.2} s: position error {:.3} mm, orientation error {:.5} rad",
        r.move_id,
        text::move_status(r.status),
        r.seconds,
        r.position_error * 1e3,
        r.orientation_error
    );
    if let Some(j) = r.joint_error {
        s.push_str(&format!(", joint error {j:.5} rad"));
    }
    s.push_str(&format!("\njoints {}\n", q.join(" ")));
    s
}
