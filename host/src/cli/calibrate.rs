//! `chasles calibrate`: set the zero of absolute-encoder joints with the arm held at a
//! reference pose (`CalibrateZero` per joint), confirm the pose of assumed-pose joints
//! (`--assume-pose`, `ConfirmPose`), or sweep the joints by hand and report the raw
//! ranges and whether they cross the encoder's wrap (`--sweep`).
//!
//! Calibrating and sweeping need the drives disabled (the e-stop latched): the user
//! moves or holds the arm by hand.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use chasles_host::client::Client;
use chasles_host::text::JointNames;
use chasles_wire::{DriveKind, HomingMethod, JointSetup, Telemetry, WireJointLimits};
use clap::Args;

use super::config::{drives_disabled, drives_enabled, joint_index, named_error, NamesArgs};
use super::device::{self, DeviceArgs};
use super::{emit, parse_numbers, Interrupted, UsageError};

/// Arguments of `chasles calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The joint (qN, 1-based, or its URDF name with --urdf/--base/--tip); default:
    /// every absolute-encoder joint (with --assume-pose: every assumed-pose joint;
    /// with --sweep: every joint with a raw count).
    #[arg(long, value_name = "J")]
    joint: Option<String>,
    /// The reference pose the arm is held at: `zero` (every joint at 0, the model's
    /// home), a NAME from --poses, or one position per joint "v1,v2,..." (rad or m).
    #[arg(
        long,
        value_name = "zero|NAME|V1,V2,...",
        default_value = "zero",
        allow_hyphen_values = true
    )]
    pose: String,
    /// A TOML file with named poses: a `[poses]` table of NAME = [v1, v2, ...] (a
    /// backup file of `chasles config backup` may carry one).
    #[arg(long, value_name = "FILE")]
    poses: Option<PathBuf>,
    /// Do not ask for Enter: the arm is at the pose already (for scripts).
    #[arg(long)]
    yes: bool,
    /// Show each joint's raw reading, lowest and highest, while the arm is moved by
    /// hand through its whole range; Enter ends it, then the ranges are reported and
    /// whether they cross the encoder's wrap. Calibrates nothing.
    #[arg(long, conflicts_with = "assume_pose")]
    sweep: bool,
    /// With --sweep: end after this many seconds instead of on Enter.
    #[arg(long = "for", value_name = "SECONDS", requires = "sweep")]
    seconds: Option<f64>,
    /// Confirm that the arm is at --pose for the joints whose homing is an assumed
    /// pose (the device flags their positions as assumed), instead of calibrating
    /// encoders.
    #[arg(long)]
    assume_pose: bool,
    #[command(flatten)]
    names: NamesArgs,
    #[command(flatten)]
    device: DeviceArgs,
}

/// How often `--sweep` reads the raw counts.
const SWEEP_POLL: Duration = Duration::from_millis(50);

/// The device's joints as the command needs them.
struct Arm {
    dof: usize,
    names: JointNames,
    setups: Vec<JointSetup>,
    limits: Vec<WireJointLimits>,
    /// Per joint: revolute (rad), else prismatic (m).
    revolute: Vec<bool>,
}

fn arm(client: &mut Client, names: &NamesArgs) -> Result<Arm> {
    let dof = usize::from(client.get_info()?.dof);
    let names = names.names(dof)?;
    let setups = (0..dof)
        .map(|j| client.joint_setup(u8::try_from(j).unwrap_or(u8::MAX)))
        .collect::<Result<Vec<_>, _>>()?;
    let model = client.model()?;
    let revolute = model
        .screws
        .iter()
        .map(|s| s[3..].iter().any(|w| *w != 0.0))
        .collect();
    Ok(Arm {
        dof,
        names,
        setups,
        limits: model.limits.to_vec(),
        revolute,
    })
}

/// The named poses of a `--poses` file.
fn named_poses(file: &Path) -> Result<BTreeMap<String, Vec<f64>>, UsageError> {
    let bad = |what: String| {
        UsageError::new(
            what,
            "give --poses a TOML file with a [poses] table, e.g. `[poses]` then `rest = [0, -1.57, 1.57, 0]`",
        )
    };
    let text = chasles_host::input_file::read_text(file)
        .map_err(|e| bad(format!("cannot read --poses {}: {e}", file.display())))?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| {
        bad(format!(
            "--poses {} is not TOML: {}",
            file.display(),
            e.message().replace('\n', " ")
        ))
    })?;
    let Some(toml::Value::Table(poses)) = table.get("poses") else {
        return Err(bad(format!(
            "--poses {} has no [poses] table",
            file.display()
        )));
    };
    poses
        .iter()
        .map(|(name, v)| {
            let values = v
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                        .collect::<Option<Vec<f64>>>()
                })
                .unwrap_or(None)
                .filter(|v| v.iter().all(|x| x.is_finite()))
                .ok_or_else(|| {
                    bad(format!(
                        "pose `{name}` in --poses {} is not a list of finite numbers",
                        file.display()
                    ))
                })?;
            Ok((name.clone(), values))
        })
        .collect()
}

/// The pose `--pose` names: one position per joint.
fn pose(args: &CalibrateArgs, arm: &Arm) -> Result<Vec<f64>, UsageError> {
    let spec = args.pose.trim();
    let numeric = spec
        .chars()
        .all(|c| c.is_ascii_digit() || ".,-+eE ".contains(c));
    let q = if spec == "zero" {
        vec![0.0; arm.dof]
    } else if numeric {
        parse_numbers("pose", spec, "0,-1.57,1.57,0")?
    } else {
        let Some(file) = &args.poses else {
            return Err(UsageError::new(
                format!("--pose {spec} names a pose, and no --poses file is given"),
                "give --pose zero, the positions (--pose 0,-1.57,...), or --poses FILE with a [poses] table naming it",
            ));
        };
        let poses = named_poses(file)?;
        poses.get(spec).cloned().ok_or_else(|| {
            UsageError::new(
                format!("--poses {} has no pose `{spec}`", file.display()),
                format!(
                    "name one of its poses: {}",
                    poses.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            )
        })?
    };
    if q.len() != arm.dof {
        return Err(UsageError::new(
            format!(
                "--pose {spec} has {} positions, the device {} joints ({})",
                q.len(),
                arm.dof,
                arm.names.first(arm.dof).join(", ")
            ),
            "give one position per joint, base to tip",
        ));
    }
    for (j, x) in q.iter().enumerate() {
        let Some(l) = arm.limits.get(j) else { continue };
        #[allow(clippy::cast_possible_truncation)]
        let xf = *x as f32;
        if xf < l.lower || xf > l.upper {
            return Err(UsageError::new(
                format!(
                    "--pose puts {} at {x}, outside its limits {} .. {}",
                    arm.names.name(j),
                    l.lower,
                    l.upper
                ),
                "give the pose the arm is really held at, within the limits",
            ));
        }
    }
    Ok(q)
}

/// The joints to work on: `--joint`, or those `default` picks.
fn joints(
    args: &CalibrateArgs,
    arm: &Arm,
    default: impl Fn(&JointSetup) -> bool,
    what: &str,
) -> Result<Vec<usize>> {
    if let Some(spec) = &args.joint {
        let j = joint_index(spec, &arm.names, arm.dof)?;
        if !default(&arm.setups[j]) {
            return Err(UsageError::new(
                format!(
                    "{} does not have {what} (its drive is {}, its homing {})",
                    arm.names.name(j),
                    chasles_host::config_file::drive_kind_name(arm.setups[j].drive.kind),
                    chasles_host::config_file::homing_method_name(arm.setups[j].homing.method)
                ),
                "choose another --joint (`chasles config show` lists the drives), or change its setup with `chasles config set`",
            )
            .into());
        }
        return Ok(vec![j]);
    }
    let v: Vec<usize> = (0..arm.dof).filter(|j| default(&arm.setups[*j])).collect();
    if v.is_empty() {
        bail!(
            "no joint has {what}; `chasles config show` lists the drives and their homing (limit-switch joints home with `chasles home`)"
        );
    }
    Ok(v)
}

/// Waits for Enter (or `--yes`).
fn confirm(args: &CalibrateArgs, prompt: &str) -> Result<()> {
    if args.yes {
        return Ok(());
    }
    eprint!("{prompt} Press Enter when it is (Ctrl-C aborts, nothing is sent): ");
    let _ = std::io::stderr().flush();
    let mut line = String::new();
    let n = std::io::stdin().lock().read_line(&mut line)?;
    if n == 0 {
        eprintln!();
        return Err(UsageError::new(
            "no confirmation: standard input ended before Enter was pressed",
            "run it in a terminal and press Enter at the prompt, or pass --yes when the arm is at the pose",
        )
        .into());
    }
    Ok(())
}

fn pose_words(names: &JointNames, joints: &[usize], q: &[f64]) -> String {
    joints
        .iter()
        .map(|&j| format!("{} {}", names.name(j), q[j]))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn run(args: &CalibrateArgs) -> Result<()> {
    if let Some(s) = args.seconds.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(UsageError::new(
            format!("--for {s} is not a duration"),
            "give a number of seconds, e.g. --for 30",
        )
        .into());
    }
    let mut client = args.device.connect()?;
    let arm = arm(&mut client, &args.names)?;
    if args.sweep {
        return sweep(args, &mut client, &arm);
    }
    let q = pose(args, &arm)?;
    if args.assume_pose {
        return assume(args, &mut client, &arm, &q);
    }
    let js = joints(
        args,
        &arm,
        |s| s.drive.kind == DriveKind::AbsoluteEncoder,
        "an absolute encoder",
    )?;
    let info = client.get_info()?;
    if !drives_disabled(&info, &client.state()?) {
        return Err(drives_enabled("calibration"));
    }
    confirm(
        args,
        &format!(
            "Hold the arm at the reference pose ({}).",
            pose_words(&arm.names, &js, &q)
        ),
    )?;
    let raw = client.raw()?;
    let mut out = String::new();
    for &j in &js {
        let joint = u8::try_from(j).unwrap_or(u8::MAX);
        #[allow(clippy::cast_possible_truncation)]
        let position = q[j] as f32;
        client
            .calibrate_zero(joint, position)
            .map_err(|e| named_error(e, &arm.names))?;
        let after = client.joint_setup(joint)?;
        let _ = writeln!(
            out,
            "{}: zero {} -> {} (raw {} at {position}), {}",
            arm.names.name(j),
            arm.setups[j].drive.zero,
            after.drive.zero,
            raw.get(j).copied().unwrap_or_default(),
            if after.calibrated {
                "calibrated"
            } else {
                "NOT marked calibrated"
            }
        );
    }
    let t = state_after_ticks(&mut client)?;
    let reads: Vec<String> = js
        .iter()
        .map(|&j| {
            format!(
                "{} {}",
                arm.names.name(j),
                t.positions.get(j).copied().unwrap_or(f32::NAN)
            )
        })
        .collect();
    let _ = writeln!(
        out,
        "the joints now read {}; not saved yet: `chasles config save` keeps the calibration, `chasles clear` releases the e-stop",
        reads.join(", ")
    );
    emit(&out)
}

/// The state two control ticks from now: the drives take a new zero at the next tick.
fn state_after_ticks(client: &mut Client) -> Result<Telemetry> {
    let t0 = client.state()?.tick;
    let mut t = client.state()?;
    for _ in 0..100 {
        if t.tick.wrapping_sub(t0) >= 2 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
        t = client.state()?;
    }
    Ok(t)
}

fn assume(args: &CalibrateArgs, client: &mut Client, arm: &Arm, q: &[f64]) -> Result<()> {
    let assumed = |s: &JointSetup| s.homing.method == HomingMethod::AssumedPose;
    let js = joints(args, arm, assumed, "an assumed-pose homing")?;
    // The device takes the pose for every assumed-pose joint at once: --joint cannot
    // confirm one of them alone.
    let all: Vec<usize> = (0..arm.dof).filter(|j| assumed(&arm.setups[*j])).collect();
    if args.joint.is_some() && all.len() > 1 {
        return Err(UsageError::new(
            format!(
                "--joint {} with --assume-pose: the device takes --pose for every assumed-pose joint at once ({})",
                arm.names.name(js[0]),
                all.iter().map(|j| arm.names.name(*j)).collect::<Vec<_>>().join(", ")
            ),
            "leave --joint out, put all of them at the pose and give their positions in --pose",
        )
        .into());
    }
    confirm(
        args,
        &format!(
            "Put the arm at the pose ({}).",
            pose_words(&arm.names, &js, q)
        ),
    )?;
    #[allow(clippy::cast_possible_truncation)]
    let positions: Vec<f32> = q.iter().map(|x| *x as f32).collect();
    client
        .confirm_pose(&positions)
        .map_err(|e| named_error(e, &arm.names))?;
    let t = state_after_ticks(client)?;
    let mut out = String::new();
    for &j in &js {
        let assumed = j < 16 && t.assumed & (1 << j) != 0;
        let _ = writeln!(
            out,
            "{}: {} at {}",
            arm.names.name(j),
            if assumed {
                "assumed"
            } else {
                "NOT flagged assumed"
            },
            t.positions.get(j).copied().unwrap_or(f32::NAN)
        );
    }
    out.push_str(
        "the positions are assumed, not measured: move carefully until the joints are homed\n",
    );
    emit(&out)
}

/// One joint's raw readings during a sweep, unwrapped across the encoder's wrap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Range {
    /// Counts per turn (0: the count does not wrap).
    turn: i64,
    /// The last reading.
    last: Option<i64>,
    /// The unwrapped position of the last reading.
    at: i64,
    lo: i64,
    hi: i64,
}

impl Range {
    fn new(turn: u32) -> Self {
        Self {
            turn: i64::from(turn),
            ..Self::default()
        }
    }

    fn add(&mut self, raw: i32) {
        let r = i64::from(raw);
        match self.last {
            None => {
                self.at = r;
                self.lo = r;
                self.hi = r;
            }
            Some(prev) => {
                let mut d = r - prev;
                if self.turn > 0 {
                    // The step is the shortest way round: a hand moves the arm far less
                    // than half a turn between two readings 50 ms apart.
                    d = (d + self.turn / 2).rem_euclid(self.turn) - self.turn / 2;
                }
                self.at += d;
                self.lo = self.lo.min(self.at);
                self.hi = self.hi.max(self.at);
            }
        }
        self.last = Some(r);
    }

    /// The lowest and highest reading as the drive reports them.
    fn raw_bounds(&self) -> (i64, i64) {
        if self.turn > 0 {
            (self.lo.rem_euclid(self.turn), self.hi.rem_euclid(self.turn))
        } else {
            (self.lo, self.hi)
        }
    }

    /// The range passes the encoder's wrap (… turn − 1, 0 …).
    fn crosses_wrap(&self) -> bool {
        self.turn > 0 && self.lo.div_euclid(self.turn) != self.hi.div_euclid(self.turn)
    }

    fn span(&self) -> i64 {
        self.hi - self.lo
    }
}

fn sweep(args: &CalibrateArgs, client: &mut Client, arm: &Arm) -> Result<()> {
    let js = joints(
        args,
        arm,
        |s| s.drive.kind != DriveKind::Direct,
        "a raw count (an encoder or a stepper)",
    )?;
    let info = client.get_info()?;
    if !drives_disabled(&info, &client.state()?) {
        return Err(drives_enabled("a sweep by hand"));
    }
    let stop = device::interrupted();
    let (tx, enter) = mpsc::channel::<()>();
    if args.seconds.is_none() {
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = std::io::stdin().lock().read_line(&mut line);
            let _ = tx.send(());
        });
        eprintln!(
            "chasles: move {} by hand through the whole range; press Enter when done",
            arm.names.first(arm.dof).join(", ")
        );
    }
    let limit = args.seconds.map(Duration::from_secs_f64);
    let mut ranges: Vec<Range> = arm
        .setups
        .iter()
        .map(|s| Range::new(s.drive.counts_per_turn))
        .collect();
    let start = Instant::now();
    let live = std::io::IsTerminal::is_terminal(&std::io::stderr());
    loop {
        // Hands are on the arm: an e-stop released from elsewhere (another terminal,
        // the dashboard) ends the sweep.
        if !drives_disabled(&info, &client.state()?) {
            if live {
                eprintln!();
            }
            bail!(
                "the drives were enabled during the sweep (someone released the e-stop): the ranges are not valid and the arm may move; take your hands off, e-stop it (`chasles estop`) and sweep again"
            );
        }
        let raw = client.raw()?;
        for (r, x) in ranges.iter_mut().zip(&raw) {
            r.add(*x);
        }
        if live {
            let line: Vec<String> = js
                .iter()
                .map(|&j| {
                    let (lo, hi) = ranges[j].raw_bounds();
                    format!(
                        "{} {} [{lo}..{hi}]",
                        arm.names.name(j),
                        raw.get(j).copied().unwrap_or_default()
                    )
                })
                .collect();
            eprint!("\r\x1b[2K{}", line.join("  "));
            let _ = std::io::stderr().flush();
        }
        let done = limit.map_or_else(|| enter.try_recv().is_ok(), |l| start.elapsed() >= l);
        if done {
            break;
        }
        if device::was_interrupted(&stop) {
            if live {
                eprintln!();
            }
            return Err(Interrupted::new("sweep interrupted by Ctrl-C").into());
        }
        std::thread::sleep(SWEEP_POLL);
    }
    if live {
        eprintln!();
    }
    let mut out = String::new();
    for &j in &js {
        let r = &ranges[j];
        let s = &arm.setups[j];
        let (lo, hi) = r.raw_bounds();
        #[allow(clippy::cast_precision_loss)]
        let units = r.span() as f64 / f64::from(s.drive.counts_per_unit);
        let wrap = if r.crosses_wrap() {
            format!(", crosses the wrap ({} -> 0)", r.turn - 1)
        } else if r.turn > 0 {
            ", does not cross the wrap".to_owned()
        } else {
            String::new()
        };
        let fits = if r.turn > 0 && r.span() >= r.turn {
            "; MORE than one encoder turn: the joint cannot be read unambiguously"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "{}: raw {lo} .. {hi}, {} counts = {units:.4} {}{wrap}{fits}",
            arm.names.name(j),
            r.span(),
            if arm.revolute.get(j).copied().unwrap_or(true) {
                "rad"
            } else {
                "m"
            }
        );
    }
    emit(&out)
}

#[cfg(test)]
mod tests {
    use super::Range;

    #[test]
    fn a_sweep_across_the_wrap_is_one_range() {
        let mut r = Range::new(4096);
        for x in [4000, 4090, 10, 120, 60, 4095, 3990] {
            r.add(x);
        }
        assert_eq!(r.raw_bounds(), (3990, 120));
        assert_eq!(r.span(), 226);
        assert!(r.crosses_wrap());
        let mut r = Range::new(4096);
        for x in [100, 900, 2000, 1500] {
            r.add(x);
        }
        assert_eq!(r.raw_bounds(), (100, 2000));
        assert!(!r.crosses_wrap());
        // A stepper's count does not wrap.
        let mut r = Range::new(0);
        for x in [-500, 3000, -700] {
            r.add(x);
        }
        assert_eq!(r.raw_bounds(), (-700, 3000));
        assert!(!r.crosses_wrap());
    }
}
