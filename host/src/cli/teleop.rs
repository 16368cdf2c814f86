//! `chasles teleop`: a leader arm's joints drive a follower, streamed.

use std::time::Duration;

use anyhow::{Context, Result};
use chasles_host::client::{Client, ClientConfig};
use chasles_host::teleop::{identity_map, teleop, TeleopEnd, TeleopOptions};
use chasles_wire::MotionScale;
use clap::Args;
use serde_json::json;

use super::device;
use super::{emit, emit_json, parse_numbers, Interrupted, UsageError};

/// Arguments of `chasles teleop`.
#[derive(Debug, Args)]
pub struct TeleopArgs {
    /// The leader's port (or broker socket, `unix:PATH`): its joint readings are the
    /// targets. It is only read (and e-stopped when the follower is).
    #[arg(long, value_name = "PORT")]
    leader: String,
    /// The follower's port (or broker socket): it follows the leader, streamed.
    #[arg(long, value_name = "PORT")]
    follower: String,
    /// Targets per second.
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    rate: f64,
    /// Fraction of the follower's velocity limits.
    #[arg(long, default_value_t = 1.0)]
    speed: f32,
    /// Fraction of the follower's acceleration limits.
    #[arg(long, default_value_t = 1.0)]
    accel: f32,
    /// Which leader joint each follower joint follows (1-based, one per follower
    /// joint) [default: joint for joint, when both have as many].
    #[arg(long, value_name = "J1,J2,...")]
    map: Option<String>,
    /// Stop after this many seconds [default: until Ctrl-C, an e-stop or a fault].
    #[arg(long = "for", value_name = "SECONDS")]
    seconds: Option<f64>,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

fn connect(port: &str, role: &str) -> Result<Client> {
    Client::connect_with(port, ClientConfig::default())
        .with_context(|| format!("connecting to the {role} at {port}"))
}

pub fn run(args: &TeleopArgs) -> Result<()> {
    if !(args.rate.is_finite() && args.rate >= 1.0 && args.rate <= 1000.0) {
        return Err(UsageError::new(
            format!("--rate {} is not a rate", args.rate),
            "give 1 to 1000 Hz, e.g. --rate 50",
        )
        .into());
    }
    for (flag, x) in [("speed", args.speed), ("accel", args.accel)] {
        if !(x > 0.0 && x <= 1.0) {
            return Err(UsageError::new(
                format!("--{flag} {x} is not a fraction in (0, 1]"),
                "give e.g. 0.5",
            )
            .into());
        }
    }
    let duration = match args.seconds {
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => {
            return Err(UsageError::new(
                format!("--for {s} is not a duration"),
                "give a number of seconds, e.g. --for 30",
            )
            .into())
        }
        None => None,
    };
    let mut leader = connect(&args.leader, "leader")?;
    let mut follower = connect(&args.follower, "follower")?;
    let (nl, nf) = (
        leader.state()?.positions.len(),
        follower.state()?.positions.len(),
    );
    let map = match &args.map {
        None => identity_map(nl, nf).map_err(|e| UsageError::new(e, "e.g. --map 1,2,3,4,5"))?,
        Some(text) => {
            let v = parse_numbers("map", text, "1,2,3,4,5,6")?;
            if v.len() != nf {
                return Err(UsageError::new(
                    format!(
                        "--map has {} entries but the follower has {nf} joints",
                        v.len()
                    ),
                    "give one leader joint (1-based) per follower joint",
                )
                .into());
            }
            let mut m = Vec::new();
            for x in v {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let j = x as usize;
                if x.fract() != 0.0 || j < 1 || j > nl {
                    return Err(UsageError::new(
                        format!("--map: {x} is not a leader joint (the leader has {nl})"),
                        "give leader joints numbered from 1",
                    )
                    .into());
                }
                m.push(j - 1);
            }
            m
        }
    };
    let opts = TeleopOptions {
        rate_hz: args.rate,
        scale: MotionScale {
            speed: args.speed,
            accel: args.accel,
        },
        map,
        duration,
    };
    let stop = device::interrupted();
    let r = teleop(&mut leader, &mut follower, &opts, &stop)?;
    let why = match &r.end {
        TeleopEnd::Done => "done".to_owned(),
        TeleopEnd::Interrupted => "stopped by Ctrl-C".to_owned(),
        TeleopEnd::LeaderEstop => "the leader was e-stopped: so is the follower".to_owned(),
        TeleopEnd::FollowerEstop => "the follower was e-stopped: so is the leader".to_owned(),
        TeleopEnd::LeaderFault(f) => format!("the leader faulted ({f:?}): the follower stopped"),
        TeleopEnd::FollowerFault(f) => format!("the follower faulted ({f:?})"),
        TeleopEnd::LeaderLost(e) => {
            format!("the leader stopped answering ({e}): the follower stops at its deadline")
        }
    };
    if args.json {
        emit_json(&json!({
            "targets": r.targets,
            "clamped": r.clamped,
            "move_id": r.move_id,
            "seconds": r.elapsed.as_secs_f64(),
            "end": format!("{:?}", r.end),
        }))?;
    } else {
        emit(&format!(
            "teleop: {} targets in {:.2} s ({} clamped to the follower's limits); {why}\n",
            r.targets,
            r.elapsed.as_secs_f64(),
            r.clamped
        ))?;
    }
    match r.end {
        TeleopEnd::Done => Ok(()),
        TeleopEnd::Interrupted => {
            Err(Interrupted::new("teleop stopped by Ctrl-C".to_owned()).into())
        }
        _ => anyhow::bail!("teleop ended: {why}"),
    }
}
