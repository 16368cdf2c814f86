//! `chasles jog`: move the tool with a constant twist for a while.

use std::time::Duration;

use anyhow::Result;
use chasles_host::motion::{jog_for, jog_twist, TwistError};
use chasles_host::text;
use chasles_wire::ReferenceFrame;
use clap::{Args, ValueEnum};
use serde_json::json;

use super::device::{self, pose_json, xyz_rpy, DeviceArgs};
use super::{emit, emit_json, parse_numbers, Interrupted, UsageError};

/// The frame a jog twist is given in: [`ReferenceFrame`], value for value.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum Frame {
    /// Tool-origin velocity and angular velocity in base coordinates (alias: base).
    #[value(alias = "base")]
    WorldAligned,
    /// The body twist in tool coordinates (alias: tool).
    #[value(alias = "tool")]
    Body,
    /// The spatial twist in base coordinates (v: the velocity of the body point at the base origin).
    Space,
}

impl From<Frame> for ReferenceFrame {
    fn from(f: Frame) -> Self {
        match f {
            Frame::WorldAligned => Self::WorldAligned,
            Frame::Body => Self::Body,
            Frame::Space => Self::Space,
        }
    }
}

/// Arguments of `chasles jog`.
#[derive(Debug, Args)]
pub struct JogArgs {
    /// Twist (v, w): linear m/s then angular rad/s.
    #[arg(long, value_name = "VX,VY,VZ,WX,WY,WZ", allow_hyphen_values = true)]
    twist: String,
    /// Frame of the twist.
    #[arg(long, value_enum, default_value = "world-aligned")]
    frame: Frame,
    /// How long to jog.
    #[arg(long = "for", value_name = "SECONDS")]
    seconds: f64,
    #[command(flatten)]
    device: DeviceArgs,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &JogArgs) -> Result<()> {
    let v = parse_numbers("twist", &args.twist, "0.05,0,0,0,0,0")?;
    let twist = jog_twist(&v).map_err(|e| {
        let what = match e {
            TwistError::Count(n) => format!("--twist has {n} values"),
            _ => format!("--twist: {e}"),
        };
        UsageError::new(
            what,
            "give six: vx,vy,vz (m/s) then wx,wy,wz (rad/s), e.g. --twist 0.05,0,0,0,0,0",
        )
    })?;
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 3600.0) {
        return Err(UsageError::new(
            format!("--for {} is not a duration", args.seconds),
            "give a number of seconds, e.g. --for 1.5",
        )
        .into());
    }
    let frame = ReferenceFrame::from(args.frame);
    let mut client = args.device.connect()?;
    let stop = device::interrupted();
    let r = jog_for(
        &mut client,
        twist,
        frame,
        Duration::from_secs_f64(args.seconds),
        Some(&stop),
    )?;
    let (a, _) = xyz_rpy(&r.start_tool);
    let (b, _) = xyz_rpy(&r.state.tool);
    let moved = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    if args.json {
        emit_json(&json!({
            "move_id": r.move_id,
            "status": format!("{:?}", r.status),
            "cancelled": r.cancelled,
            "ended_early": r.ended_early,
            "seconds": r.seconds,
            "start_tool": pose_json(&r.start_tool),
            "tool": pose_json(&r.state.tool),
            "displacement": moved,
            "positions": device::nice_all(&r.state.positions),
        }))?;
    } else {
        emit(&format!(
            "jog #{} {} after {:.2} s: tool moved {:.4} {:.4} {:.4} m\n",
            r.move_id,
            text::move_status(r.status),
            r.seconds,
            moved[0],
            moved[1],
            moved[2]
        ))?;
    }
    if r.cancelled {
        return Err(Interrupted::new(format!("jog #{} stopped by Ctrl-C", r.move_id)).into());
    }
    if r.ended_early {
        anyhow::bail!(
            "jog #{} ended before its --for {} s ({}: a stop from elsewhere, a fault, or this host too late to renew it); it was not started again: run `chasles jog` again to go on",
            r.move_id,
            args.seconds,
            text::move_status(r.status)
        );
    }
    Ok(())
}
