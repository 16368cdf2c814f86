//! `chasles home [--joint J]`: home the limit-switch joints (seek the switch, back off,
//! re-seek slower, set the zero), following the device until it leaves homing; a
//! line per joint, homed or the fault; exit 1 on a fault.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use chasles_host::text::{self, JointNames};
use chasles_wire::{HomingMethod, JointSetup, Mode, MoveStatus};
use clap::Args;
use serde_json::json;

use super::config::{joint_index, named_error, NamesArgs};
use super::device::{self, nice, DeviceArgs};
use super::{emit, emit_json, Interrupted, UsageError};

/// Arguments of `chasles home`.
#[derive(Debug, Args)]
pub struct HomeArgs {
    /// The joint to home (qN, 1-based, or its URDF name with --urdf/--base/--tip);
    /// default: every joint whose homing is a limit switch, one after the other.
    #[arg(long, value_name = "J")]
    joint: Option<String>,
    /// Give up (and stop the arm) after this many seconds.
    #[arg(long = "timeout", value_name = "SECONDS", default_value_t = 120.0)]
    timeout: f64,
    #[command(flatten)]
    names: NamesArgs,
    #[command(flatten)]
    device: DeviceArgs,
    /// Print the result as JSON: {joints: [{name, homed, position}], fault}.
    #[arg(long)]
    json: bool,
}

/// How often the state is read while homing.
const POLL: Duration = Duration::from_millis(50);

/// A homing the device did not enter within this long has ended already.
const START_GRACE: Duration = Duration::from_secs(1);

fn method_words(m: HomingMethod) -> &'static str {
    match m {
        HomingMethod::None => "it has nothing to home (a direct drive)",
        HomingMethod::Calibration => {
            "its absolute encoder is calibrated instead: `chasles calibrate`"
        }
        HomingMethod::AssumedPose => {
            "its pose is confirmed instead: `chasles calibrate --assume-pose`"
        }
        HomingMethod::LimitSwitch => "it homes by a limit switch",
    }
}

pub fn run(args: &HomeArgs) -> Result<()> {
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        return Err(UsageError::new(
            format!("--timeout {} is not a duration", args.timeout),
            "give a number of seconds, e.g. --timeout 120",
        )
        .into());
    }
    let mut client = args.device.connect()?;
    let dof = usize::from(client.get_info()?.dof);
    let names = args.names.names(dof)?;
    let setups: Vec<JointSetup> = (0..dof)
        .map(|j| client.joint_setup(u8::try_from(j).unwrap_or(u8::MAX)))
        .collect::<Result<_, _>>()?;
    let switch = |j: &usize| setups[*j].homing.method == HomingMethod::LimitSwitch;
    let (joints, which): (Vec<usize>, Option<u8>) = match &args.joint {
        Some(spec) => {
            let j = joint_index(spec, &names, dof)?;
            if !switch(&j) {
                return Err(UsageError::new(
                    format!(
                        "{} does not home by a limit switch: {}",
                        names.name(j),
                        method_words(setups[j].homing.method)
                    ),
                    format!(
                        "home a limit-switch joint ({}), or set one up with `chasles config set joint.{}.homing limit_switch`",
                        list(&names, (0..dof).filter(|j| switch(j))),
                        names.name(j)
                    ),
                )
                .into());
            }
            (vec![j], u8::try_from(j).ok())
        }
        None => ((0..dof).filter(|j| switch(j)).collect(), None),
    };
    if joints.is_empty() {
        bail!(
            "no joint homes by a limit switch ({}); nothing to home: absolute encoders are calibrated with `chasles calibrate`",
            (0..dof)
                .map(|j| format!("{}: {}", names.name(j), config_homing(&setups[j])))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let stop = device::interrupted();
    let move_id = client.home(which).map_err(|e| named_error(e, &names))?;
    eprintln!(
        "chasles: homing {} (move #{move_id}); Ctrl-C stops the arm",
        list(&names, joints.iter().copied())
    );
    let start = Instant::now();
    let limit = Duration::from_secs_f64(args.timeout.min(86_400.0));
    let mut seen_homing = false;
    let last = loop {
        std::thread::sleep(POLL);
        if device::was_interrupted(&stop) {
            let _ = client.stop();
            return Err(
                Interrupted::new("homing interrupted by Ctrl-C; the arm was stopped").into(),
            );
        }
        // Homing moves the arm: keep the device's motion watchdog fed.
        client.heartbeat()?;
        let t = client.state()?;
        if t.mode == Mode::Homing {
            seen_homing = true;
        } else if t.mode == Mode::Stopping {
            // A failed homing stops with a ramp before it faults: wait for the fault.
        } else if seen_homing || start.elapsed() > START_GRACE {
            break t;
        }
        if start.elapsed() > limit {
            let _ = client.stop();
            bail!(
                "homing took longer than --timeout {} s; the arm was stopped (give a longer --timeout, or check the joints' homing settings with `chasles config show`)",
                args.timeout
            );
        }
    };
    let homed = |j: usize| j < 16 && last.ready & (1 << j) != 0;
    // Readiness alone does not say this homing ran to its end: a joint homed before
    // keeps its ready bit (and its old zero) through a homing someone stopped.
    let status = if last.last_move.id == move_id {
        last.last_move.status
    } else {
        MoveStatus::Preempted
    };
    let completed = status == MoveStatus::Reached;
    let failed_joint = match last.fault {
        Some(chasles_wire::Fault::HomingFailed { joint }) => Some(usize::from(joint)),
        _ => None,
    };
    if args.json {
        emit_json(&json!({
            "joints": joints.iter().map(|&j| json!({
                "name": names.name(j),
                "homed": homed(j),
                "position": last.positions.get(j).copied().map(nice),
            })).collect::<Vec<_>>(),
            "fault": last.fault.map(|f| text::fault_short(f, &names)),
            "completed": completed,
            "status": format!("{status:?}"),
        }))?;
    } else {
        let mut out = String::new();
        for &j in &joints {
            let state = if homed(j) {
                format!(
                    "homed, at {}",
                    last.positions.get(j).copied().unwrap_or(f32::NAN)
                )
            } else if failed_joint == Some(j) {
                "homing failed".to_owned()
            } else {
                "not homed".to_owned()
            };
            let _ = writeln!(out, "{}: {state}", names.name(j));
        }
        emit(&out)?;
    }
    if let Some(f) = last.fault {
        bail!(
            "{}; check the switch and the homing settings (`chasles config show`), clear the fault (`chasles clear`) and home again",
            text::fault(f, &names)
        );
    }
    if !completed {
        bail!(
            "the homing (move #{move_id}) ended {} before it finished: the joints were not homed again (those homed before keep their earlier zero); run `chasles home` again",
            text::move_status(status)
        );
    }
    let missing: Vec<usize> = joints.iter().copied().filter(|j| !homed(*j)).collect();
    if !missing.is_empty() {
        bail!(
            "the homing ended ({}) without {} homed; run `chasles home` again, or look at `chasles state`",
            text::mode(last.mode),
            list(&names, missing.into_iter())
        );
    }
    Ok(())
}

fn config_homing(s: &JointSetup) -> &'static str {
    chasles_host::config_file::homing_method_name(s.homing.method)
}

fn list(names: &JointNames, joints: impl Iterator<Item = usize>) -> String {
    let v: Vec<String> = joints.map(|j| names.name(j)).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}
