//! `chasles teleop`: a leader arm's joints drive a follower, streamed.

use std::time::Duration;

use anyhow::{Context, Result};
use chasles_host::client::{Client, ClientConfig};
use std::path::{Path, PathBuf};

use chasles_host::teleop::{identity_map, name_map, teleop, TeleopEnd, TeleopOptions};
use chasles_host::urdf;
use chasles_wire::MotionScale;
use clap::Args;
use serde_json::json;

use super::device;
use super::errors::urdf_usage;
use super::{emit, emit_json, Interrupted, UsageError};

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
    /// Which leader joint each follower joint follows, one per follower joint: leader
    /// joint numbers (from 1) or, with --leader-urdf, names [default: by name when
    /// both URDFs are given, else joint for joint when both have as many].
    #[arg(long, value_name = "J1,J2,...")]
    map: Option<String>,
    /// The URDF the leader's model came from: its joints' names (its one chain of as
    /// many joints as the leader has, or --leader-chain).
    #[arg(long, value_name = "FILE")]
    leader_urdf: Option<PathBuf>,
    /// The leader's chain in --leader-urdf, when it has several of its size.
    #[arg(long, value_name = "BASE,TIP", requires = "leader_urdf")]
    leader_chain: Option<String>,
    /// The URDF the follower's model came from (see --leader-urdf).
    #[arg(long, value_name = "FILE")]
    follower_urdf: Option<PathBuf>,
    /// The follower's chain in --follower-urdf.
    #[arg(long, value_name = "BASE,TIP", requires = "follower_urdf")]
    follower_chain: Option<String>,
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
        if let Err(e) = chasles_host::motion::fraction(flag, f64::from(x)) {
            return Err(
                UsageError::new(format!("--{e}"), format!("give e.g. --{flag} 0.5")).into(),
            );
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
    let leader_names = match &args.leader_urdf {
        Some(f) => Some(chain_names(f, args.leader_chain.as_deref(), nl, "leader")?),
        None => None,
    };
    let follower_names = match &args.follower_urdf {
        Some(f) => Some(chain_names(
            f,
            args.follower_chain.as_deref(),
            nf,
            "follower",
        )?),
        None => None,
    };
    let map = match (&args.map, &leader_names, &follower_names) {
        (Some(text), l, _) => parse_map(text, l.as_deref(), nl, nf)?,
        (None, Some(l), Some(f)) => {
            name_map(l, f).map_err(|e| UsageError::new(e, "or name both arms' joints alike"))?
        }
        (None, _, _) => {
            identity_map(nl, nf).map_err(|e| UsageError::new(e, "e.g. --map 1,2,3,4,5"))?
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
        TeleopEnd::FollowerStopped => {
            "the follower was stopped (or another move took over): its stream is over".to_owned()
        }
    };
    if args.json {
        emit_json(&json!({
            "targets": r.targets,
            "clamped": r.clamped,
            "move_id": r.move_id,
            "resumed": r.resumed,
            "seconds": r.elapsed.as_secs_f64(),
            "end": format!("{:?}", r.end),
        }))?;
    } else {
        let resumed = match r.resumed {
            0 => String::new(),
            n => format!("; the stream lapsed {n} time(s) (this host late past its deadline: the follower stopped, then followed again)"),
        };
        emit(&format!(
            "teleop: {} targets in {:.2} s ({} clamped to the follower's limits{resumed}); {why}\n",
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

/// The joint names of the chain of `dof` joints in `file` (`BASE,TIP`, or its only
/// importable chain of that size).
fn chain_names(
    file: &Path,
    chain: Option<&str>,
    dof: usize,
    role: &str,
) -> Result<Vec<String>, UsageError> {
    let names = if let Some(spec) = chain {
        let Some((base, tip)) = spec.split_once(',') else {
            return Err(UsageError::new(
                format!("--{role}-chain {spec} is not BASE,TIP"),
                "give the chain's base and tip links, e.g. base_link,gripper",
            ));
        };
        urdf::load_chain(file, base.trim(), tip.trim())
            .map_err(|e| urdf_usage(&e))?
            .joint_names
    } else {
        let summary = urdf::summary(file).map_err(|e| urdf_usage(&e))?;
        let mut lists: Vec<Vec<String>> = summary
            .chains
            .into_iter()
            .filter(|c| c.problem.is_none() && c.joints.len() == dof)
            .map(|c| c.joints)
            .collect();
        lists.dedup();
        match lists.len() {
            1 => lists.remove(0),
            0 => {
                return Err(UsageError::new(
                    format!(
                        "--{role}-urdf {} has no chain of {dof} joints, and the {role} has {dof}",
                        file.display()
                    ),
                    format!("give the URDF the {role}'s model came from"),
                ))
            }
            k => {
                return Err(UsageError::new(
                    format!(
                        "--{role}-urdf {} has {k} chains of {dof} joints",
                        file.display()
                    ),
                    format!("choose one with --{role}-chain BASE,TIP"),
                ))
            }
        }
    };
    if names.len() == dof {
        Ok(names)
    } else {
        Err(UsageError::new(
            format!(
                "the --{role}-urdf chain has {} joints, the {role} {dof}",
                names.len()
            ),
            format!("give the chain the {role}'s model came from"),
        ))
    }
}

/// `--map`: one leader joint per follower joint, by number (from 1) or by name.
fn parse_map(
    text: &str,
    leader: Option<&[String]>,
    nl: usize,
    nf: usize,
) -> Result<Vec<usize>, UsageError> {
    let entries: Vec<&str> = text.split(',').map(str::trim).collect();
    if entries.len() != nf {
        return Err(UsageError::new(
            format!(
                "--map has {} entries but the follower has {nf} joints",
                entries.len()
            ),
            "give one leader joint per follower joint",
        ));
    }
    entries
        .iter()
        .map(|e| {
            if let Ok(j) = e.parse::<usize>() {
                return if (1..=nl).contains(&j) {
                    Ok(j - 1)
                } else {
                    Err(UsageError::new(
                        format!("--map: {e} is not a leader joint (the leader has {nl})"),
                        "give leader joints numbered from 1",
                    ))
                };
            }
            match leader.and_then(|names| names.iter().position(|n| n == e)) {
                Some(j) => Ok(j),
                None if leader.is_some() => Err(UsageError::new(
                    format!("--map: the leader has no joint {e}"),
                    format!(
                        "give one of {} or a number from 1",
                        leader.unwrap_or_default().join(", ")
                    ),
                )),
                None => Err(UsageError::new(
                    format!("--map: {e} is not a leader joint number"),
                    "give numbers from 1, or names with --leader-urdf",
                )),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::parse_map;

    #[test]
    fn a_map_names_or_numbers_leader_joints() {
        let names: Vec<String> = ["pan", "lift", "elbow"].map(str::to_owned).to_vec();
        assert_eq!(parse_map("2,pan", Some(&names), 3, 2).unwrap(), vec![1, 0]);
        assert_eq!(parse_map("3, 1", None, 3, 2).unwrap(), vec![2, 0]);
        for (text, want) in [
            ("4,1", "not a leader joint (the leader has 3)"),
            ("1", "1 entries but the follower has 2"),
            ("1,twist", "no joint twist"),
            ("1,0", "0 is not a leader joint"),
        ] {
            let e = parse_map(text, Some(&names), 3, 2).unwrap_err().to_string();
            assert!(e.contains(want), "{text}: {e}");
        }
        let e = parse_map("1,pan", None, 3, 2).unwrap_err().to_string();
        assert!(e.contains("--leader-urdf"), "{e}");
    }
}
