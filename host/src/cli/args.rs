//! The argument groups several subcommands share (`--urdf`/`--base`/`--tip`,
//! `--speed`/`--accel`, `--xyz`/`--rpy`) and the parsing of their numbers.

use std::path::PathBuf;

use anyhow::Result;
use chasles_core::Pose;
use chasles_host::urdf::{self, CoupledArm, UrdfChain};
use clap::Args;

use super::{urdf_usage, UsageError};

/// The chain to work on: a URDF file and the links that bound the serial chain.
#[derive(Debug, Args)]
pub(super) struct ChainArgs {
    /// URDF file describing the robot.
    #[arg(long, value_name = "FILE")]
    pub(super) urdf: PathBuf,
    /// Link whose frame is the base frame of the chain.
    #[arg(long, value_name = "LINK")]
    pub(super) base: String,
    /// Link whose frame is the tool frame of the chain (a descendant of --base).
    #[arg(long, value_name = "LINK")]
    pub(super) tip: String,
}

impl ChainArgs {
    /// Loads the chain, turning every import error into a usage error with a hint.
    pub(super) fn load(&self) -> Result<UrdfChain, UsageError> {
        urdf::load_chain(&self.urdf, &self.base, &self.tip).map_err(|e| urdf_usage(&e))
    }

    /// Loads the chain with its coupled (mimic) joints, for the commands that work in
    /// its independent coordinates.
    pub(super) fn load_coupled(&self) -> Result<CoupledArm, UsageError> {
        urdf::load_coupled(&self.urdf, &self.base, &self.tip).map_err(|e| urdf_usage(&e))
    }
}

/// `--speed F` / `--accel F`: fractions of the velocity and acceleration limits.
#[derive(Debug, Args, Clone, Copy)]
pub(super) struct ScaleArgs {
    /// Fraction of the joints' (or, for a straight line, the Cartesian) velocity
    /// limits the move may use, in [0.01, 1].
    #[arg(
        long,
        value_name = "F",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub(super) speed: f64,
    /// Fraction of the acceleration limits the move may use, in [0.01, 1].
    #[arg(
        long,
        value_name = "F",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub(super) accel: f64,
}

impl ScaleArgs {
    /// The scale, checked: each fraction in `[MIN_SCALE, 1]`.
    pub(super) fn scale(&self) -> Result<chasles_wire::MotionScale, UsageError> {
        chasles_host::motion::motion_scale(self.speed, self.accel).map_err(|e| {
            UsageError::new(
                format!("--{e}"),
                format!("give a fraction of the limits, e.g. --{} 0.5", e.which),
            )
        })
    }
}

/// `--xyz X,Y,Z --rpy R,P,Y`: a target tool pose, each flag requiring the other.
#[derive(Debug, Args)]
#[group(multiple = true, requires_all = ["xyz", "rpy"])]
pub(super) struct XyzRpyArgs {
    /// Target tool position in the base frame (m), with --rpy.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub(super) xyz: Option<String>,
    /// Target tool orientation as roll, pitch, yaw (rad; R = Rz(yaw) Ry(pitch) Rx(roll)),
    /// with --xyz.
    #[arg(long, value_name = "R,P,Y", allow_hyphen_values = true)]
    pub(super) rpy: Option<String>,
}

impl XyzRpyArgs {
    /// The pose, checked, when the flags are given (clap makes them come together).
    pub(super) fn pose(&self) -> Result<Option<Pose<f64>>, UsageError> {
        match (&self.xyz, &self.rpy) {
            (Some(xyz), Some(rpy)) => xyz_rpy_pose(xyz, rpy).map(Some),
            _ => Ok(None),
        }
    }
}

/// The text of `--xyz` and `--rpy` (three numbers each) as a pose.
pub(super) fn xyz_rpy_pose(xyz: &str, rpy: &str) -> Result<Pose<f64>, UsageError> {
    let three = |flag: &str, text: &str, ex: &str| -> Result<[f64; 3], UsageError> {
        let v = parse_numbers(flag, text, ex)?;
        <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
            UsageError::new(
                format!("--{flag} has {} values", v.len()),
                format!("give three, e.g. --{flag} {ex}"),
            )
        })
    };
    let p = three("xyz", xyz, "0.4,0.1,0.3")?;
    let r = three("rpy", rpy, "3.14,0,0")?;
    Ok(Pose::from_xyz_rpy(p, r))
}

/// Parses a comma-separated list of finite numbers given to `--flag`.
pub(super) fn parse_numbers(flag: &str, text: &str, example: &str) -> Result<Vec<f64>, UsageError> {
    let todo = || format!("give comma-separated numbers, e.g. --{flag} {example}");
    if text.trim().is_empty() {
        return Err(UsageError::new(format!("--{flag} is empty"), todo()));
    }
    text.split(',')
        .enumerate()
        .map(|(i, item)| {
            let item = item.trim();
            match item.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                Ok(_) => Err(UsageError::new(
                    format!(
                        "value {} of --{flag} is `{item}`, not a finite number",
                        i + 1
                    ),
                    todo(),
                )),
                Err(_) if item.is_empty() => Err(UsageError::new(
                    format!("value {} of --{flag} is empty", i + 1),
                    todo(),
                )),
                Err(_) => Err(UsageError::new(
                    format!("value {} of --{flag} is `{item}`, not a number", i + 1),
                    todo(),
                )),
            }
        })
        .collect()
}

/// The heading of the offline tables: `chain  BASE -> TIP (ROBOT, N joints)`.
pub(super) fn chain_heading(arm: &UrdfChain) -> String {
    let n = arm.dof();
    format!(
        "chain  {} -> {} ({}, {n} joint{})",
        arm.base,
        arm.tip,
        arm.robot,
        if n == 1 { "" } else { "s" }
    )
}

/// The heading of the offline tables for a coupled chain:
/// `chain  BASE -> TIP (ROBOT, N coordinates of M joints)` and a line per mimic joint.
pub(super) fn coupled_heading(arm: &CoupledArm) -> String {
    let j = &arm.joints;
    let mut s = format!(
        "chain  {} -> {} ({}, {} coordinate{} of {} joints)",
        j.base,
        j.tip,
        j.robot,
        arm.dof(),
        if arm.dof() == 1 { "" } else { "s" },
        j.dof()
    );
    for m in arm.mimics() {
        s.push_str(&format!(
            "
  coupled  {} = {} * {} + {}",
            m.joint, m.multiplier, m.coordinate, m.offset
        ));
    }
    s
}

/// Checks that `--flag` has one value per coordinate of the coupled `arm`.
pub(super) fn check_coordinate_count(
    flag: &str,
    q: &[f64],
    arm: &CoupledArm,
) -> Result<(), UsageError> {
    if q.len() == arm.dof() {
        return Ok(());
    }
    let j = &arm.joints;
    Err(UsageError::new(
        format!(
            "--{flag} has {} value{} but the chain {} -> {} has {} independent joint{} ({}); its other joints follow them",
            q.len(),
            if q.len() == 1 { "" } else { "s" },
            j.base,
            j.tip,
            arm.dof(),
            if arm.dof() == 1 { "" } else { "s" },
            arm.coordinate_names.join(", ")
        ),
        "give one value per independent joint, in that order",
    ))
}

/// Checks that `--flag` has one value per joint of `arm`.
pub(super) fn check_joint_count(flag: &str, q: &[f64], arm: &UrdfChain) -> Result<(), UsageError> {
    if q.len() == arm.dof() {
        return Ok(());
    }
    Err(UsageError::new(
        format!(
            "--{flag} has {} value{} but the chain {} -> {} has {} joint{} ({})",
            q.len(),
            if q.len() == 1 { "" } else { "s" },
            arm.base,
            arm.tip,
            arm.dof(),
            if arm.dof() == 1 { "" } else { "s" },
            arm.joint_names.join(", ")
        ),
        "give one value per joint, in that order",
    ))
}
