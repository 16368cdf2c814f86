//! `chasles gains`: show the controller gains, or change some of them.

use anyhow::Result;
use chasles_wire::Gains;
use clap::Args;
use serde_json::json;

use super::device::{nice, DeviceArgs};
use super::{emit, emit_json, UsageError};

/// Arguments of `chasles gains`. With no value given, the gains are shown; values
/// given replace those gains (the others stay), then the gains are read back.
#[derive(Debug, Args)]
pub struct GainsArgs {
    #[command(flatten)]
    device: DeviceArgs,
    /// Resolved-rate gain on the linear error (1/s).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    linear: Option<f32>,
    /// Resolved-rate gain on the angular error (1/s).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    angular: Option<f32>,
    /// Joint-space P gain (1/s).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    joint: Option<f32>,
    /// Largest damped-least-squares damping.
    #[arg(long, value_name = "LAMBDA", allow_negative_numbers = true)]
    damping: Option<f32>,
    /// Damping starts below this smallest singular value.
    #[arg(long, value_name = "SIGMA", allow_negative_numbers = true)]
    sigma_threshold: Option<f32>,
    /// Deceleration when stopping (rad/s²).
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    deceleration: Option<f32>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &GainsArgs) -> Result<()> {
    let changes = [
        ("linear", args.linear),
        ("angular", args.angular),
        ("joint", args.joint),
        ("damping", args.damping),
        ("sigma-threshold", args.sigma_threshold),
        ("deceleration", args.deceleration),
    ];
    if let Some((name, v)) = changes
        .iter()
        .find_map(|(n, v)| v.filter(|x| !x.is_finite()).map(|x| (n, x)))
    {
        return Err(UsageError::new(
            format!("--{name} {v} is not a finite number"),
            "give a number",
        )
        .into());
    }
    let mut client = args.device.connect()?;
    let mut g = client.gains()?;
    let set = changes.iter().any(|(_, v)| v.is_some());
    if set {
        let pick = |v: Option<f32>, old: f32| v.unwrap_or(old);
        g = Gains {
            linear: pick(args.linear, g.linear),
            angular: pick(args.angular, g.angular),
            joint: pick(args.joint, g.joint),
            damping: pick(args.damping, g.damping),
            sigma_threshold: pick(args.sigma_threshold, g.sigma_threshold),
            deceleration: pick(args.deceleration, g.deceleration),
        };
        client.set_gains(&g)?;
        g = client.gains()?;
    }
    if args.json {
        return emit_json(&json!({
            "linear": nice(g.linear),
            "angular": nice(g.angular),
            "joint": nice(g.joint),
            "damping": nice(g.damping),
            "sigma_threshold": nice(g.sigma_threshold),
            "deceleration": nice(g.deceleration),
            "changed": set,
        }));
    }
    emit(&format!(
        "{}linear {}  angular {}  joint {}  damping {}  sigma_threshold {}  deceleration {}\n",
        if set { "set: " } else { "" },
        g.linear,
        g.angular,
        g.joint,
        g.damping,
        g.sigma_threshold,
        g.deceleration
    ))
}
