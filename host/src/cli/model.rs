//! `chasles model upload|show`: the robot model on the device.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Result};
use chasles_host::client::{model_difference, model_from_chain, ClientError};
use chasles_host::joint_limits::{self, JointLimitsError};
use chasles_host::text::{self, JointNames};
use chasles_host::urdf::{self, UrdfDynamics, UrdfError};
use chasles_wire::WireChainError;
use chasles_wire::{Model, ModelError, WireInertia};
use clap::{Args, Subcommand};
use serde_json::json;

use super::device::{nice, nice_all, xyz_rpy, DeviceArgs};
use super::{emit, emit_json, ChainArgs, UsageError};

/// Arguments of `chasles model`.
#[derive(Debug, Args)]
pub struct ModelArgs {
    #[command(subcommand)]
    command: ModelCommand,
}

#[derive(Debug, Subcommand)]
enum ModelCommand {
    /// Import a URDF chain (as product-of-exponentials screws), with velocity,
    /// acceleration and jerk limits from a MoveIt joint_limits.yaml if given, validate
    /// it, upload it, read it back and compare; when the URDF has <inertial>s, upload
    /// the links' inertias too (the device then reports gravity torques).
    #[command(
        after_help = "Example:\n  chasles model upload --urdf ur5.urdf --base base_link --tip tool0 --joint-limits joint_limits.yaml --port /dev/ttyACM0"
    )]
    Upload(UploadArgs),
    /// Print the device's active model: screws, home pose, limits.
    #[command(after_help = "Example:\n  chasles model show --port /dev/ttyACM0")]
    Show(ShowArgs),
}

#[derive(Debug, Args)]
struct UploadArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// MoveIt joint_limits.yaml: max_velocity / max_acceleration / max_jerk per joint
    /// name (each used when its has_*_limits is true); the URDF's velocity and the
    /// defaults (10 rad/s², 100 rad/s³) otherwise. min_position / max_position (with
    /// has_position_limits: true) narrow the URDF's position limits; a widening one is
    /// refused.
    #[arg(long, value_name = "FILE")]
    joint_limits: Option<PathBuf>,
    #[command(flatten)]
    device: DeviceArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct ShowArgs {
    #[command(flatten)]
    device: DeviceArgs,
    /// Print JSON: {screws: [[vx,vy,vz,wx,wy,wz] per joint], home: {rotation, translation}, limits: [{lower, upper, velocity, acceleration, jerk}]}.
    #[arg(long)]
    json: bool,
}

/// Largest read-back difference accepted (the device keeps f32 as sent).
const READBACK_TOLERANCE: f32 = 1e-6;

pub fn run(args: &ModelArgs) -> Result<()> {
    match &args.command {
        ModelCommand::Upload(a) => upload(a),
        ModelCommand::Show(a) => show(a),
    }
}

pub(super) fn model_usage(e: ModelError, chain: &ChainArgs, joints: &[String]) -> UsageError {
    let what = format!(
        "the chain {} -> {} of {} cannot be used by the device: {}",
        chain.base,
        chain.tip,
        chain.urdf.display(),
        text::model_error(e, &JointNames::new(joints.to_vec()))
    );
    let todo = match e {
        ModelError::Chain(
            WireChainError::NonFinite { .. } | WireChainError::VelocityLimit { .. },
        ) => "give every movable joint a positive <limit velocity=...> in the URDF",
        ModelError::Chain(
            WireChainError::AccelerationLimit { .. } | WireChainError::JerkLimit { .. },
        ) => "give positive, finite max_acceleration and max_jerk in --joint-limits",
        ModelError::PositionLimitInfinite { .. } => {
            "give the joint finite <limit lower=... upper=...> in the URDF"
        }
        ModelError::Chain(WireChainError::LimitsOrder { .. }) => {
            "fix the joint's lower/upper limits in the URDF"
        }
        _ => "fix the URDF's joint axes and origins",
    };
    UsageError::new(what, todo)
}

/// A `--joint-limits` file that cannot be used, as a usage error with a hint.
pub fn joint_limits_usage(e: &JointLimitsError) -> UsageError {
    let todo = match e {
        JointLimitsError::Read { .. } => "check the --joint-limits path",
        JointLimitsError::UnknownJoint { .. } => {
            "name only joints of the chain between --base and --tip in --joint-limits"
        }
        JointLimitsError::NotANumber { .. } | JointLimitsError::NotPositive { .. } => {
            "give each limit as a positive number (rad/s, rad/s², rad/s³; m for prismatic joints)"
        }
        JointLimitsError::Widens { .. }
        | JointLimitsError::PositionOrder { .. }
        | JointLimitsError::NotFinite { .. } => {
            "give min_position <= max_position within the URDF's <limit lower=... upper=...>, or widen the URDF itself"
        }
        _ => "give --joint-limits a MoveIt joint_limits.yaml (joint_limits: <joint>: has_velocity_limits/max_velocity, has_acceleration_limits/max_acceleration, has_jerk_limits/max_jerk)",
    };
    UsageError::new(e.to_string(), todo)
}

/// The wire form of the bodies' inertias: each moved into base coordinates at home.
pub(super) fn wire_inertias(d: &UrdfDynamics) -> Vec<WireInertia> {
    d.bodies
        .iter()
        .zip(d.frames.iter())
        .map(|(b, f)| WireInertia::from_inertia(&b.expressed_in(f)))
        .collect()
}

/// Largest read-back difference of an inertia entry accepted.
fn inertia_difference(a: &[WireInertia], b: &[WireInertia]) -> f32 {
    if a.len() != b.len() {
        return f32::INFINITY;
    }
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| {
            let xs = [x.mass].into_iter().chain(x.com).chain(x.inertia);
            let ys = [y.mass].into_iter().chain(y.com).chain(y.inertia);
            xs.zip(ys).map(|(p, q)| (p - q).abs())
        })
        .fold(0.0, f32::max)
}

fn upload(a: &UploadArgs) -> Result<()> {
    let arm = a.chain.load()?;
    // The links' inertias when the URDF has <inertial>s (none at all: the model alone).
    let dynamics = match urdf::load_dynamics(&a.chain.urdf, &a.chain.base, &a.chain.tip) {
        Ok(d) => Some(d),
        Err(UrdfError::NoInertia { .. }) => None,
        Err(e) => return Err(super::urdf_usage(&e).into()),
    };
    for w in dynamics.iter().flat_map(|d| &d.warnings) {
        eprintln!("chasles: warning: {w}");
    }
    let inertias = dynamics.as_ref().map(wire_inertias);
    let mut model =
        model_from_chain(&arm.chain).map_err(|e| model_usage(e, &a.chain, &arm.joint_names))?;
    if let Some(path) = &a.joint_limits {
        let file = joint_limits::load(path).map_err(|e| joint_limits_usage(&e))?;
        file.apply_to_model(&arm.joint_names, &mut model)
            .map_err(|e| joint_limits_usage(&e))?;
        // Validated again, as the device will, with the new limits.
        chasles_host::client::chain_from_model(&model)
            .map_err(|e| model_usage(e, &a.chain, &arm.joint_names))?;
    }
    let mut client = a.device.connect()?;
    let dof = usize::from(client.info().dof);
    if dof != arm.dof() {
        return Err(UsageError::new(
            format!(
                "the chain {} -> {} has {} joints but the device on {} has {dof}",
                arm.base,
                arm.tip,
                arm.dof(),
                client.port()
            ),
            "choose --base and --tip spanning as many joints as the device drives",
        )
        .into());
    }
    client.set_model(&model).map_err(|e| {
        // The device numbers joints; the URDF names them.
        let names = JointNames::new(arm.joint_names.clone());
        match e {
            ClientError::Refused { .. } => anyhow::anyhow!(
                "{}; fix the URDF or its --joint-limits",
                text::client_error(&e, &names)
            ),
            e => e.into(),
        }
    })?;
    let back = client.model()?;
    let diff = model_difference(&model, &back);
    if diff > READBACK_TOLERANCE {
        bail!(
            "the model read back from {} differs from the one uploaded by {diff:e} (more than {READBACK_TOLERANCE:e})",
            client.port()
        );
    }
    if let Some(links) = &inertias {
        client.set_inertias(links)?;
        let back = client.inertias()?;
        let d = inertia_difference(links, &back);
        if d > READBACK_TOLERANCE {
            bail!(
                "the inertias read back from {} differ from the ones uploaded by {d:e} (more than {READBACK_TOLERANCE:e})",
                client.port()
            );
        }
    }
    let total_mass = dynamics.as_ref().map(UrdfDynamics::total_mass);
    if a.json {
        return emit_json(&json!({
            "uploaded": true,
            "port": client.port(),
            "urdf": a.chain.urdf.display().to_string(),
            "robot": arm.robot,
            "base": arm.base,
            "tip": arm.tip,
            "dof": arm.dof(),
            "joint_names": arm.joint_names,
            "joint_limits": a.joint_limits.as_ref().map(|p| p.display().to_string()),
            "limits": limits_json(&back),
            "readback_max_difference": diff,
            "inertias_sent": inertias.is_some(),
            "total_mass": total_mass,
        }));
    }
    let inertia_note = match total_mass {
        Some(m) => format!(
            "; sent the links' inertias (URDF <inertial>s, {m:.3} kg in all): the device reports gravity torques"
        ),
        None => "; the URDF has no <inertial>s: no inertias sent".to_string(),
    };
    emit(&format!(
        "uploaded {} ({} -> {}, {} joints: {}) to {}; read back and compared: max difference {diff:e}{inertia_note}\n",
        arm.robot,
        arm.base,
        arm.tip,
        arm.dof(),
        arm.joint_names.join(", "),
        client.port()
    ))
}

fn show(a: &ShowArgs) -> Result<()> {
    let mut client = a.device.connect()?;
    let m = client.model()?;
    if a.json {
        let home: Vec<Vec<f64>> = m.home.rotation.iter().map(|r| nice_all(r)).collect();
        return emit_json(&json!({
            "screws": m.screws.iter().map(|x| nice_all(x)).collect::<Vec<_>>(),
            "home": { "rotation": home, "translation": nice_all(&m.home.translation) },
            "limits": limits_json(&m),
            "twist_order": "v_w",
        }));
    }
    emit(&model_text(&m))
}

fn limits_json(m: &Model) -> Vec<serde_json::Value> {
    m.limits
        .iter()
        .map(|l| {
            json!({
                "lower": nice(l.lower), "upper": nice(l.upper), "velocity": nice(l.velocity),
                "acceleration": nice(l.acceleration), "jerk": nice(l.jerk),
            })
        })
        .collect()
}

fn model_text(m: &Model) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} joints; space screws xi = (v, w) at the home configuration:",
        m.screws.len()
    );
    let _ = writeln!(
        s,
        "  joint {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}   limits [lower, upper] rad, velocity rad/s, acceleration rad/s², jerk rad/s³",
        "v_x", "v_y", "v_z", "w_x", "w_y", "w_z"
    );
    for (i, (x, l)) in m.screws.iter().zip(m.limits.iter()).enumerate() {
        let _ = write!(s, "  q{:<4}", i + 1);
        for v in x {
            let _ = write!(s, " {v:>9.5}");
        }
        let _ = writeln!(
            s,
            "   [{:.4}, {:.4}], {:.3}, {:.3}, {:.3}",
            l.lower, l.upper, l.velocity, l.acceleration, l.jerk
        );
    }
    let (xyz, rpy) = xyz_rpy(&m.home);
    let _ = writeln!(
        s,
        "home pose g_st(0): xyz {:.6} {:.6} {:.6} m, rpy {:.6} {:.6} {:.6} rad",
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]
    );
    s
}
