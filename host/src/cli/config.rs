//! `chasles config show|set|save|backup|restore|reset`: the device's configuration —
//! the hard limits, each joint's drive and homing, the model's limits, the gains — read,
//! changed one value at a time, saved, backed up to a TOML file and restored from one.
//!
//! Commissioning writes need the drives disabled (the e-stop latched, or the device
//! unconfigured): the device refuses them otherwise, and the tool says how to latch it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context, Result};
use chasles_host::client::{Client, ClientError};
use chasles_host::config_file::{
    self, drive_kind_name, parse_drive_kind, parse_homing_method, Backup, Source, Violation,
};
use chasles_host::text::JointNames;
use chasles_host::urdf;
use chasles_wire::{
    flags, ConfigStatus, DeviceConfig, DriveKind, HomingMethod, Info, JointSetup, Telemetry,
    WireJointLimits,
};
use clap::{Args, Subcommand};
use serde_json::{json, Value};

use super::device::{pose_json, DeviceArgs};
use super::{emit, emit_json, urdf_usage, UsageError};

/// How long `config save` and `config reset` wait for the device's storage.
const STORAGE_TIMEOUT: Duration = Duration::from_secs(30);

/// Arguments of `chasles config`.
#[derive(Debug, Args)]
pub struct ConfigArgs {
    #[command(subcommand)]
    command: ConfigCommand,
}

#[derive(Debug, Subcommand)]
enum ConfigCommand {
    /// Print the whole configuration: the model, the hard limits, each joint's drive,
    /// homing and calibration, the gains, and whether it is saved.
    #[command(
        after_help = "Examples:\n  chasles config show --port /dev/ttyACM0\n  chasles config show --urdf arm.urdf --base base_link --tip tool0 --json"
    )]
    Show(ShowArgs),
    /// Change values (read the parts they belong to, change them, check them, write
    /// them back); `chasles config save` keeps them across resets.
    #[command(
        long_about = SET_LONG,
        after_help = "Examples:\n  chasles config set joint.q2.seek_speed 0.05 --port /dev/ttyACM0\n  chasles config set hard.elbow_joint.upper 2.5 --urdf arm.urdf --base base_link --tip tool0\n  chasles config set joint.q1.kind absolute_encoder joint.q1.counts_per_unit 651.9 joint.q1.counts_per_turn 4096 joint.q1.homing calibration"
    )]
    Set(SetArgs),
    /// Write the configuration in force to the device's storage, and wait until it is.
    #[command(after_help = "Example:\n  chasles config save --port /dev/ttyACM0")]
    Save(PlainArgs),
    /// Write the configuration to a TOML file (readable, editable; `config restore`
    /// writes it back).
    #[command(after_help = "Example:\n  chasles config backup arm.toml --port /dev/ttyACM0")]
    Backup(BackupArgs),
    /// Check a backup file completely (listing every violation), then write it to the
    /// device: hard limits, model, inertias, joints, gains. Does not save.
    #[command(after_help = "Example:\n  chasles config restore arm.toml --port /dev/ttyACM0")]
    Restore(RestoreArgs),
    /// Erase the stored configuration: the device returns to its factory one,
    /// unconfigured, and refuses motion until commissioned again.
    #[command(after_help = "Example:\n  chasles config reset --yes --port /dev/ttyACM0")]
    Reset(ResetArgs),
}

const SET_LONG: &str = "Change values, KEY VALUE pairs: read the parts they belong to, change them, check them together, write them back; `chasles config save` keeps them across resets. The hard limits and joint setups need the drives disabled (the e-stop latched).

Keys (a joint is qN, 1-based, or its URDF name with --urdf/--base/--tip):
  joint.<J>.zero | reversed | counts_per_unit | counts_per_turn | id | kind | calibrated
  joint.<J>.homing | toward_upper | switch_position | seek_speed | slow_speed | backoff | travel_limit | timeout_ms
  hard.<J>.lower | upper | velocity | acceleration | jerk      (the device narrows the model to fit)
  limits.<J>.lower | upper | velocity | acceleration | jerk    (the model's, within the hard limits)
  gains.linear | angular | joint | damping | sigma_threshold | deceleration
kind: direct, absolute_encoder, stepper; homing: none, calibration, limit_switch, assumed_pose.";

/// `--urdf FILE --base LINK --tip LINK`: name the device's joints by a URDF chain's.
#[derive(Debug, Args)]
#[group(multiple = true, requires_all = ["urdf", "base", "tip"])]
pub(super) struct NamesArgs {
    /// URDF the device's model came from: its joints are named by their URDF names
    /// (with --base and --tip).
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// Base link of the chain in --urdf.
    #[arg(long, value_name = "LINK")]
    base: Option<String>,
    /// Tip link of the chain in --urdf.
    #[arg(long, value_name = "LINK")]
    tip: Option<String>,
}

impl NamesArgs {
    /// The joints' names: the chain's, when given and of `dof` joints; `q1 … qN` else.
    pub(super) fn names(&self, dof: usize) -> Result<JointNames, UsageError> {
        let (Some(file), Some(base), Some(tip)) = (&self.urdf, &self.base, &self.tip) else {
            return Ok(JointNames::numbered());
        };
        let arm = urdf::load_chain(file, base, tip).map_err(|e| urdf_usage(&e))?;
        if arm.joint_names.len() != dof {
            return Err(UsageError::new(
                format!(
                    "the chain {base} -> {tip} of {} has {} joints, the device {dof}",
                    file.display(),
                    arm.joint_names.len()
                ),
                "give the URDF chain the device's model came from",
            ));
        }
        Ok(JointNames::new(arm.joint_names))
    }
}

#[derive(Debug, Args)]
struct ShowArgs {
    #[command(flatten)]
    names: NamesArgs,
    #[command(flatten)]
    device: DeviceArgs,
    /// Print JSON: the backup file's fields (format, source, home, gains, joint[],
    /// each joint with ready and assumed) and status {configured, hash, saved,
    /// storage, busy, failed}.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct SetArgs {
    /// What to change and its new value, e.g. `joint.q2.zero 2048`, `hard.elbow.upper
    /// 2.5`, `gains.joint 6`; several pairs change several values at once (checked
    /// together: a drive's kind with its scale and homing).
    #[arg(
        value_name = "KEY VALUE",
        required = true,
        num_args = 2..,
        allow_negative_numbers = true
    )]
    pairs: Vec<String>,
    #[command(flatten)]
    names: NamesArgs,
    #[command(flatten)]
    device: DeviceArgs,
}

#[derive(Debug, Args)]
struct PlainArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

#[derive(Debug, Args)]
struct BackupArgs {
    /// The file to write (TOML).
    #[arg(value_name = "FILE")]
    file: PathBuf,
    #[command(flatten)]
    names: NamesArgs,
    #[command(flatten)]
    device: DeviceArgs,
}

#[derive(Debug, Args)]
struct RestoreArgs {
    /// A backup written by `chasles config backup`.
    #[arg(value_name = "FILE")]
    file: PathBuf,
    #[command(flatten)]
    device: DeviceArgs,
}

#[derive(Debug, Args)]
struct ResetArgs {
    /// Yes, erase the stored configuration.
    #[arg(long)]
    yes: bool,
    #[command(flatten)]
    device: DeviceArgs,
}

pub fn run(args: &ConfigArgs) -> Result<()> {
    match &args.command {
        ConfigCommand::Show(a) => show(a),
        ConfigCommand::Set(a) => set(a),
        ConfigCommand::Save(a) => save(&a.device),
        ConfigCommand::Backup(a) => backup(a),
        ConfigCommand::Restore(a) => restore(a),
        ConfigCommand::Reset(a) => reset(a),
    }
}

/// The drives are disabled: the e-stop latched, or the device unconfigured (what the
/// commissioning commands need).
pub(super) fn drives_disabled(info: &Info, t: &Telemetry) -> bool {
    t.flags & flags::ESTOP_LATCHED != 0 || !info.config.configured
}

/// The error for a commissioning step with the drives enabled: how to disable them.
pub(super) fn drives_enabled(what: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "the drives are enabled (the e-stop is not latched), and {what} needs them disabled; latch the e-stop with `chasles estop`, then run this again (`chasles clear` releases it afterwards)"
    )
}

/// A client error naming joints by `names`, with the hint `chasles` gives that error
/// (`clear the fault with chasles clear`, ...).
pub(super) fn named_error(e: ClientError, names: &JointNames) -> anyhow::Error {
    let named = chasles_host::text::client_error(&e, names);
    let plain = e.to_string();
    let hinted = format!("{:#}", super::device::with_hint(anyhow::Error::new(e)));
    anyhow::anyhow!("{}", hinted.replacen(&plain, &named, 1))
}

/// A hash as the tool prints it.
pub(super) fn hex(h: u32) -> String {
    format!("{h:08x}")
}

/// Whether the configuration in force is saved, in words.
fn saved_text(s: &ConfigStatus) -> String {
    if !s.storage {
        return "the board has no storage".into();
    }
    match s.saved {
        Some(h) if h == s.hash => "saved".into(),
        Some(h) => format!("not saved (storage holds {})", hex(h)),
        None => "not saved (storage is empty)".into(),
    }
}

/// The status line of `config show`.
fn status_text(s: &ConfigStatus) -> String {
    format!(
        "{}, hash {}, {}{}{}",
        if s.configured {
            "configured"
        } else {
            "unconfigured"
        },
        hex(s.hash),
        saved_text(s),
        if s.busy { ", storage busy" } else { "" },
        if s.failed {
            ", the last save or reset failed"
        } else {
            ""
        }
    )
}

/// The status as JSON.
fn status_json(s: &ConfigStatus) -> Value {
    json!({
        "configured": s.configured,
        "hash": hex(s.hash),
        "saved": s.saved.map(hex),
        "storage": s.storage,
        "busy": s.busy,
        "failed": s.failed,
    })
}

fn source_of(info: &Info) -> Source {
    Source {
        board: info.board.to_string(),
        firmware: format!(
            "{} {}",
            info.firmware,
            info.version.map(|v| v.to_string()).join(".")
        ),
        protocol: info.protocol_version,
        hash: hex(info.config.hash),
        written_by: format!("chasles {}", env!("CARGO_PKG_VERSION")),
    }
}

/// What `config show` and `config backup` read.
struct Snapshot {
    info: Info,
    config: DeviceConfig,
    state: Telemetry,
    names: JointNames,
}

fn snapshot(device: &DeviceArgs, names: &NamesArgs) -> Result<(Client, Snapshot)> {
    let mut client = device.connect()?;
    let info = client.get_info()?;
    let config = client.read_config().context("reading the configuration")?;
    let state = client.state()?;
    let names = names.names(config.model.screws.len())?;
    Ok((
        client,
        Snapshot {
            info,
            config,
            state,
            names,
        },
    ))
}

fn show(a: &ShowArgs) -> Result<()> {
    let (_, s) = snapshot(&a.device, &a.names)?;
    if a.json {
        return emit_json(&show_json(&s));
    }
    emit(&show_text(&s))
}

fn bit(mask: u16, i: usize) -> bool {
    i < 16 && mask & (1 << i) != 0
}

fn show_json(s: &Snapshot) -> Value {
    let b = Backup::new(&s.config, &s.names, source_of(&s.info));
    let mut v = serde_json::to_value(&b).unwrap_or(Value::Null);
    if let Some(joints) = v.get_mut("joint").and_then(Value::as_array_mut) {
        for (i, j) in joints.iter_mut().enumerate() {
            j["ready"] = json!(bit(s.state.ready, i));
            j["assumed"] = json!(bit(s.state.assumed, i));
        }
    }
    v["status"] = status_json(&s.info.config);
    v["home_pose"] = pose_json(&s.config.model.home);
    v
}

fn limits_text(l: &WireJointLimits) -> String {
    format!(
        "{:>9} .. {:<9} v {:<7} a {:<7} j {}",
        l.lower, l.upper, l.velocity, l.acceleration, l.jerk
    )
}

fn drive_text(s: &JointSetup) -> String {
    let d = &s.drive;
    match d.kind {
        DriveKind::Direct => "direct (the drive reports joint units)".into(),
        kind => format!(
            "{} id {}, {} counts/unit{}, zero {}{}",
            drive_kind_name(kind),
            d.id,
            d.counts_per_unit,
            if d.counts_per_turn > 0 {
                format!(", {} counts/turn", d.counts_per_turn)
            } else {
                String::new()
            },
            d.zero,
            if d.reversed { ", reversed" } else { "" }
        ),
    }
}

fn homing_text(s: &JointSetup) -> String {
    let h = &s.homing;
    match h.method {
        HomingMethod::None => "none".into(),
        HomingMethod::Calibration => format!(
            "calibration ({})",
            if s.calibrated {
                "calibrated"
            } else {
                "not calibrated: `chasles calibrate`"
            }
        ),
        HomingMethod::AssumedPose => "assumed pose (`chasles calibrate --assume-pose`)".into(),
        HomingMethod::LimitSwitch => format!(
            "limit switch toward {} at {}, seek {} slow {} backoff {} travel {}, timeout {} ms",
            if h.toward_upper { "upper" } else { "lower" },
            h.switch_position,
            h.seek_speed,
            h.slow_speed,
            h.backoff,
            h.travel_limit,
            h.timeout_ms
        ),
    }
}

fn show_text(s: &Snapshot) -> String {
    let c = &s.config;
    let i = &s.info;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} {} on {}  ({} joints)",
        i.firmware,
        i.version.map(|v| v.to_string()).join("."),
        i.board,
        c.model.screws.len()
    );
    let _ = writeln!(out, "configuration  {}", status_text(&i.config));
    let (xyz, rpy) = super::device::xyz_rpy(&c.model.home);
    let _ = writeln!(
        out,
        "model          home xyz {:.6} {:.6} {:.6} m, rpy {:.6} {:.6} {:.6} rad; inertias {}",
        xyz[0],
        xyz[1],
        xyz[2],
        rpy[0],
        rpy[1],
        rpy[2],
        if c.inertias.is_empty() { "none" } else { "set" }
    );
    for (j, setup) in c.joints.iter().enumerate() {
        let ready = if bit(s.state.assumed, j) {
            "ready (assumed pose)"
        } else if bit(s.state.ready, j) {
            "ready"
        } else {
            "not ready (home or calibrate it)"
        };
        let _ = writeln!(out, "\n{}  {ready}", s.names.name(j));
        if let Some(h) = c.hard_limits.get(j) {
            let _ = writeln!(out, "  hard limits   {}", limits_text(h));
        }
        if let Some(l) = c.model.limits.get(j) {
            let _ = writeln!(out, "  model limits  {}", limits_text(l));
        }
        let _ = writeln!(out, "  drive         {}", drive_text(setup));
        let _ = writeln!(out, "  homing        {}", homing_text(setup));
    }
    let g = &c.gains;
    let _ = writeln!(
        out,
        "\ngains  linear {}  angular {}  joint {}  damping {}  sigma_threshold {}  deceleration {}",
        g.linear, g.angular, g.joint, g.damping, g.sigma_threshold, g.deceleration
    );
    out
}

/// The 0-based index of the joint `spec` names: `qN` (1-based) or a name of `names`.
pub(super) fn joint_index(spec: &str, names: &JointNames, dof: usize) -> Result<usize, UsageError> {
    if let Some(n) = spec
        .strip_prefix('q')
        .and_then(|n| n.parse::<usize>().ok())
        .filter(|n| (1..=dof).contains(n))
    {
        return Ok(n - 1);
    }
    if let Some(i) = (0..dof).find(|i| names.name(*i) == spec) {
        return Ok(i);
    }
    Err(UsageError::new(
        format!("the device has no joint `{spec}`"),
        format!(
            "name one of {} (URDF names need --urdf/--base/--tip)",
            names.first(dof).join(", ")
        ),
    ))
}

/// What `config set` changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Joint(usize),
    Hard,
    Limits,
    Gains,
}

fn key_usage(key: &str, why: &str) -> UsageError {
    UsageError::new(
        format!("`{key}` {why}"),
        "give a key such as joint.q1.zero, hard.q1.upper, limits.q1.velocity or gains.joint (`chasles config set --help` lists them)",
    )
}

fn number(key: &str, value: &str) -> Result<f32, UsageError> {
    match value.trim().parse::<f32>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(UsageError::new(
            format!("{key} {value} is not a finite number"),
            format!("give a number, e.g. {key} 0.5"),
        )),
    }
}

/// A position limit may be unbounded (`inf`, `-inf`) for a revolute joint.
fn bound(key: &str, value: &str) -> Result<f32, UsageError> {
    match value.trim().parse::<f32>() {
        Ok(x) if !x.is_nan() => Ok(x),
        _ => Err(UsageError::new(
            format!("{key} {value} is not a number"),
            format!("give a number (inf or -inf for no bound), e.g. {key} 1.57"),
        )),
    }
}

fn integer<T: std::str::FromStr>(key: &str, value: &str, what: &str) -> Result<T, UsageError> {
    value.trim().parse::<T>().map_err(|_| {
        UsageError::new(
            format!("{key} {value} is not {what}"),
            format!("give {what}"),
        )
    })
}

fn boolean(key: &str, value: &str) -> Result<bool, UsageError> {
    match value.trim().to_ascii_lowercase().as_str() {
        "true" | "yes" | "1" | "on" => Ok(true),
        "false" | "no" | "0" | "off" => Ok(false),
        _ => Err(UsageError::new(
            format!("{key} {value} is not true or false"),
            format!("give true or false, e.g. {key} true"),
        )),
    }
}

/// Applies `key = value` to `c`; the part changed.
fn apply(
    c: &mut DeviceConfig,
    key: &str,
    value: &str,
    names: &JointNames,
) -> Result<Part, UsageError> {
    let dof = c.model.screws.len();
    let parts: Vec<&str> = key.split('.').collect();
    match parts.as_slice() {
        ["gains", field] => {
            let g = &mut c.gains;
            let slot = match *field {
                "linear" => &mut g.linear,
                "angular" => &mut g.angular,
                "joint" => &mut g.joint,
                "damping" => &mut g.damping,
                "sigma_threshold" => &mut g.sigma_threshold,
                "deceleration" => &mut g.deceleration,
                _ => return Err(key_usage(key, "is not a gain")),
            };
            *slot = number(key, value)?;
            Ok(Part::Gains)
        }
        [which @ ("hard" | "limits"), joint, field] => {
            let j = joint_index(joint, names, dof)?;
            let list = if *which == "hard" {
                &mut c.hard_limits
            } else {
                &mut c.model.limits
            };
            let l = list
                .get_mut(j)
                .ok_or_else(|| key_usage(key, "names a joint the device has no limits for"))?;
            match *field {
                "lower" => l.lower = bound(key, value)?,
                "upper" => l.upper = bound(key, value)?,
                "velocity" => l.velocity = number(key, value)?,
                "acceleration" => l.acceleration = number(key, value)?,
                "jerk" => l.jerk = number(key, value)?,
                _ => {
                    return Err(key_usage(
                        key,
                        "is not a limit (lower, upper, velocity, acceleration, jerk)",
                    ))
                }
            }
            Ok(if *which == "hard" {
                Part::Hard
            } else {
                Part::Limits
            })
        }
        ["joint", joint, field] => {
            let j = joint_index(joint, names, dof)?;
            let s = c
                .joints
                .get_mut(j)
                .ok_or_else(|| key_usage(key, "names a joint the device has no setup for"))?;
            let d = &mut s.drive;
            let h = &mut s.homing;
            match *field {
                "zero" => d.zero = integer(key, value, "a whole number of counts")?,
                "reversed" => d.reversed = boolean(key, value)?,
                "counts_per_unit" => d.counts_per_unit = number(key, value)?,
                "counts_per_turn" => {
                    d.counts_per_turn = integer(
                        key,
                        value,
                        "a whole number of counts (0 when the count does not wrap)",
                    )?
                }
                "id" => d.id = integer(key, value, "a bus id from 0 to 255")?,
                "kind" => {
                    d.kind = parse_drive_kind(value).ok_or_else(|| {
                        UsageError::new(
                            format!("{key} {value} is not a drive kind"),
                            "give direct, absolute_encoder or stepper",
                        )
                    })?;
                }
                "calibrated" => s.calibrated = boolean(key, value)?,
                "homing" => {
                    h.method = parse_homing_method(value).ok_or_else(|| {
                        UsageError::new(
                            format!("{key} {value} is not a homing method"),
                            "give none, calibration, limit_switch or assumed_pose",
                        )
                    })?;
                }
                "toward_upper" => h.toward_upper = boolean(key, value)?,
                "switch_position" => h.switch_position = number(key, value)?,
                "seek_speed" => h.seek_speed = number(key, value)?,
                "slow_speed" => h.slow_speed = number(key, value)?,
                "backoff" => h.backoff = number(key, value)?,
                "travel_limit" => h.travel_limit = number(key, value)?,
                "timeout_ms" => {
                    h.timeout_ms = integer(key, value, "a whole number of milliseconds")?
                }
                _ => return Err(key_usage(key, "is not a joint setting")),
            }
            Ok(Part::Joint(j))
        }
        _ => Err(key_usage(key, "is not a configuration key")),
    }
}

/// The device's own narrowing of the model when the hard limits change.
fn narrow_model(c: &mut DeviceConfig) {
    for (m, h) in c.model.limits.iter_mut().zip(c.hard_limits.iter()) {
        m.lower = m.lower.max(h.lower);
        m.upper = m.upper.min(h.upper);
        m.velocity = m.velocity.min(h.velocity);
        m.acceleration = m.acceleration.min(h.acceleration);
        m.jerk = m.jerk.min(h.jerk);
    }
}

/// The value at `key` in `c`, as text (for `was X, now Y`).
fn value_at(c: &DeviceConfig, key: &str, names: &JointNames) -> String {
    let b = Backup::new(c, names, Source::default());
    let v = serde_json::to_value(&b).unwrap_or(Value::Null);
    let parts: Vec<&str> = key.split('.').collect();
    let dof = c.model.screws.len();
    let field = match parts.as_slice() {
        ["gains", f] => v["gains"][*f].clone(),
        [which, joint, f] => {
            let Ok(j) = joint_index(joint, names, dof) else {
                return "?".into();
            };
            let jv = &v["joint"][j];
            match *which {
                "hard" => jv["hard"][*f].clone(),
                "limits" => jv["limits"][*f].clone(),
                _ => match *f {
                    "calibrated" => jv["calibrated"].clone(),
                    "homing" => jv["homing"]["method"].clone(),
                    f if jv["drive"].get(f).is_some() => jv["drive"][f].clone(),
                    f => jv["homing"][f].clone(),
                },
            }
        }
        _ => Value::Null,
    };
    match field {
        Value::String(s) => s,
        Value::Null => "?".into(),
        other => other.to_string(),
    }
}

/// The violations in `after` that `before` did not have.
fn new_violations(before: &[Violation], after: Vec<Violation>) -> Vec<Violation> {
    after.into_iter().filter(|v| !before.contains(v)).collect()
}

/// The `KEY VALUE` pairs of `config set`.
fn pairs(words: &[String]) -> Result<Vec<(&str, &str)>, UsageError> {
    if !words.len().is_multiple_of(2) {
        return Err(UsageError::new(
            format!(
                "`{}` has no value",
                words.last().map_or("", String::as_str)
            ),
            "give KEY VALUE pairs, e.g. joint.q1.kind absolute_encoder joint.q1.counts_per_turn 4096",
        ));
    }
    Ok(words
        .chunks(2)
        .map(|p| (p[0].as_str(), p[1].as_str()))
        .collect())
}

fn set(a: &SetArgs) -> Result<()> {
    let pairs = pairs(&a.pairs)?;
    let mut client = a.device.connect()?;
    let info = client.get_info()?;
    let old = client.read_config().context("reading the configuration")?;
    let names = a.names.names(old.model.screws.len())?;
    let mut new = old.clone();
    let mut parts = Vec::new();
    for (key, value) in &pairs {
        let part = apply(&mut new, key, value, &names)?;
        if !parts.contains(&part) {
            parts.push(part);
        }
    }
    if parts.contains(&Part::Hard) {
        narrow_model(&mut new);
    }
    let dof = Some(usize::from(info.dof));
    let before = config_file::check(&old, &names, dof);
    let wrong = new_violations(&before, config_file::check(&new, &names, dof));
    if !wrong.is_empty() {
        let asked: Vec<String> = pairs.iter().map(|(k, v)| format!("{k} {v}")).collect();
        return Err(UsageError::new(
            format!(
                "{} is not accepted: {}",
                asked.join(", "),
                wrong
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
            "choose other values, or change the related keys in the same command (`chasles config show` shows the configuration)",
        )
        .into());
    }
    // The order the device needs: the hard limits before the model, the joints after.
    parts.sort_by_key(|p| match p {
        Part::Hard => 0,
        Part::Limits => 1,
        Part::Joint(j) => 2 + j,
        Part::Gains => usize::MAX,
    });
    for part in &parts {
        match *part {
            Part::Joint(j) => {
                let setup = new.joints[j];
                client.set_joint_setup(u8::try_from(j).unwrap_or(u8::MAX), &setup)?;
            }
            Part::Hard => client.set_hard_limits(&new.hard_limits)?,
            Part::Limits => {
                // A model upload clears the inertias: they are sent again.
                client.set_model(&new.model)?;
                if !old.inertias.is_empty() {
                    client.set_inertias(&old.inertias)?;
                }
            }
            Part::Gains => client.set_gains(&new.gains)?,
        }
    }
    let back = client
        .read_config()
        .context("reading the configuration back")?;
    let mut out = String::new();
    for (key, _) in &pairs {
        let _ = writeln!(
            out,
            "{key} = {} (was {})",
            value_at(&back, key, &names),
            value_at(&old, key, &names)
        );
    }
    if parts.contains(&Part::Hard)
        && !parts.contains(&Part::Limits)
        && back.model.limits != old.model.limits
    {
        out.push_str("the model's limits were narrowed to fit the hard limits\n");
    }
    if back.model.limits != old.model.limits {
        out.push_str(&outside_notes(&back, &client.state()?.positions, &names));
    }
    let status = client.get_info()?.config;
    let _ = writeln!(
        out,
        "configuration {}{}",
        hex(status.hash),
        if status.saved == Some(status.hash) {
            ", saved".to_owned()
        } else if status.storage {
            ", not saved: `chasles config save` keeps it across resets".to_owned()
        } else {
            " (the board has no storage: `chasles config backup FILE` keeps a copy)".to_owned()
        }
    );
    emit(&out)
}

/// A line for each joint the new limits leave outside its range, where it is now: the
/// arm is not pulled back, but moves only toward the range from there.
fn outside_notes(c: &DeviceConfig, q: &[f32], names: &JointNames) -> String {
    let mut out = String::new();
    for (j, (l, q)) in c.model.limits.iter().zip(q).enumerate() {
        let (side, limit) = if *q > l.upper {
            ("above its upper", l.upper)
        } else if *q < l.lower {
            ("below its lower", l.lower)
        } else {
            continue;
        };
        let _ = writeln!(
            out,
            "note: {} is at {q:.4}, {side} limit {limit:.4}: it stays where it is and moves only toward its range (move it inside with `chasles move joints` or `jog`)",
            names.name(j)
        );
    }
    out
}

/// Waits for a save or reset to end: its status, or why it failed.
fn wait_storage(client: &mut Client, what: &str) -> Result<ConfigStatus> {
    let status = client.wait_config_idle(STORAGE_TIMEOUT)?;
    if status.busy {
        bail!(
            "the {what} did not finish within {} s; check with `chasles config show` and try again",
            STORAGE_TIMEOUT.as_secs()
        );
    }
    if status.failed {
        bail!(
            "the {what} failed: the device's storage reported an error; try `chasles config {}` again, and if it fails again the board's storage may be worn or broken",
            if what == "save" { "save" } else { "reset --yes" }
        );
    }
    Ok(status)
}

fn save(device: &DeviceArgs) -> Result<()> {
    let mut client = device.connect()?;
    let info = client.get_info()?;
    if !info.config.storage {
        bail!(
            "the board {} has no configuration storage; its configuration is built into the firmware (`chasles config backup FILE` keeps a copy on this computer)",
            info.board
        );
    }
    let t = client.state()?;
    if !drives_disabled(&info, &t) {
        return Err(drives_enabled("saving the configuration"));
    }
    client.save_config()?;
    let status = wait_storage(&mut client, "save")?;
    match status.saved {
        Some(h) if h == status.hash => emit(&format!(
            "saved the configuration (hash {}): the device loads it at every reset\n",
            hex(h)
        )),
        saved => bail!(
            "the save ended but the storage holds {} while the configuration in force is {}; run `chasles config save` again",
            saved.map_or_else(|| "nothing".to_owned(), hex),
            hex(status.hash)
        ),
    }
}

/// Writes `text` to `path` through a temporary file beside it (a crash leaves the old
/// file or the new one, never half of one).
fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            UsageError::new(
                format!("cannot write {}: {e}", path.display()),
                "give a path in a directory you can write to",
            )
        })?;
    Ok(())
}

fn backup(a: &BackupArgs) -> Result<()> {
    if a.file.is_dir() {
        return Err(UsageError::new(
            format!("{} is a directory", a.file.display()),
            "give the path of the file to write, e.g. arm.toml",
        )
        .into());
    }
    let (_, s) = snapshot(&a.device, &a.names)?;
    let b = Backup::new(&s.config, &s.names, source_of(&s.info));
    let text = b.to_toml().context("writing the configuration as TOML")?;
    write_atomic(&a.file, &text)?;
    let st = &s.info.config;
    emit(&format!(
        "wrote {}: {} joints ({}), configuration {} ({})\n",
        a.file.display(),
        b.joints.len(),
        s.names.first(b.joints.len()).join(", "),
        hex(st.hash),
        saved_text(st)
    ))
}

/// The violations of a backup, one line each on stderr, and the error that ends the
/// run (exit 2).
fn violations_error(file: &Path, v: &[Violation]) -> anyhow::Error {
    for x in v {
        eprintln!("chasles: {}: {x}", file.display());
    }
    UsageError::new(
        format!(
            "{} cannot be restored: {} violation{} (listed above); nothing was written",
            file.display(),
            v.len(),
            if v.len() == 1 { "" } else { "s" }
        ),
        "fix the file (or make a new one with `chasles config backup`) and restore again",
    )
    .into()
}

/// The parts of two configurations that differ, in words.
fn differences(a: &DeviceConfig, b: &DeviceConfig, names: &JointNames) -> Vec<String> {
    let mut d = Vec::new();
    if a.hard_limits != b.hard_limits {
        d.push("the hard limits".to_owned());
    }
    if a.model != b.model {
        d.push("the model".to_owned());
    }
    if a.inertias != b.inertias {
        d.push("the inertias".to_owned());
    }
    for (j, (x, y)) in a.joints.iter().zip(&b.joints).enumerate() {
        if x != y {
            d.push(format!("the setup of {}", names.name(j)));
        }
    }
    if a.gains != b.gains {
        d.push("the gains".to_owned());
    }
    d
}

fn restore(a: &RestoreArgs) -> Result<()> {
    let text = chasles_host::input_file::read_text(&a.file).map_err(|e| {
        UsageError::new(
            format!("cannot read {}: {e}", a.file.display()),
            "check the path of the backup file",
        )
    })?;
    let b = config_file::parse(&text).map_err(|e| {
        UsageError::new(
            format!(
                "{} is not a configuration backup chasles can read: {e}",
                a.file.display()
            ),
            "fix the file, or make a new one with `chasles config backup FILE`",
        )
    })?;
    // Everything the file says by itself, before the device is asked anything.
    if let Err(v) = b.checked(None) {
        return Err(violations_error(&a.file, &v));
    }
    let mut client = a.device.connect()?;
    let info = client.get_info()?;
    let config = b
        .checked(Some(usize::from(info.dof)))
        .map_err(|v| violations_error(&a.file, &v))?;
    let t = client.state()?;
    if !drives_disabled(&info, &t) {
        return Err(drives_enabled("restoring a configuration"));
    }
    let names = b.names();
    client.write_config(&config).map_err(|e| {
        anyhow::anyhow!(
            "{}; restoring {} stopped part way (the device holds part of it): fix what the device refused and restore again",
            named_error(e, &names),
            a.file.display()
        )
    })?;
    let back = client
        .read_config()
        .context("reading the configuration back")?;
    let diff = differences(&config, &back, &names);
    if !diff.is_empty() {
        bail!(
            "restored {}, but the device reads back other values in {}; `chasles config show` shows what it holds",
            a.file.display(),
            diff.join(", ")
        );
    }
    let status = client.get_info()?.config;
    emit(&format!(
        "restored {}: {} joints ({}), from {} on {}; configuration {}, {}\n",
        a.file.display(),
        b.joints.len(),
        names.first(b.joints.len()).join(", "),
        b.source.firmware,
        b.source.board,
        hex(status.hash),
        if status.storage {
            "not saved yet: `chasles config save` keeps it across resets"
        } else {
            "in force until the board restarts (it has no storage)"
        }
    ))
}

fn reset(a: &ResetArgs) -> Result<()> {
    if !a.yes {
        return Err(UsageError::new(
            "a factory reset erases the device's stored configuration (model, hard limits, calibration, gains) and leaves it unconfigured",
            "keep a copy first with `chasles config backup FILE`, then run `chasles config reset --yes`",
        )
        .into());
    }
    let mut client = a.device.connect()?;
    let info = client.get_info()?;
    if !info.config.storage {
        bail!(
            "the board {} has no configuration storage, so nothing to erase; its configuration is built into the firmware (restarting it returns to that one)",
            info.board
        );
    }
    let t = client.state()?;
    if !drives_disabled(&info, &t) {
        return Err(drives_enabled("a factory reset"));
    }
    client.factory_reset()?;
    let status = wait_storage(&mut client, "factory reset")?;
    emit(&format!(
        "factory reset: the device is {} (configuration {}); commission it (`chasles config set`, `chasles calibrate`) and save, or `chasles config restore FILE`\n",
        if status.configured {
            "configured with its factory configuration"
        } else {
            "unconfigured"
        },
        hex(status.hash)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_wire::{DriveCal, Gains, Homing, Model, WirePose, CONFIG_FORMAT};

    fn config() -> DeviceConfig {
        let l = WireJointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        };
        let stepper = JointSetup {
            drive: DriveCal {
                kind: DriveKind::Stepper,
                counts_per_unit: 500.0,
                ..DriveCal::DIRECT
            },
            homing: Homing {
                method: HomingMethod::LimitSwitch,
                toward_upper: true,
                switch_position: 1.0,
                seek_speed: 0.1,
                slow_speed: 0.05,
                backoff: 0.05,
                travel_limit: 2.5,
                timeout_ms: 20_000,
            },
            calibrated: false,
        };
        DeviceConfig {
            format: CONFIG_FORMAT,
            model: Model {
                screws: heapless::Vec::from_slice(&[[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]; 2]).unwrap(),
                home: WirePose::IDENTITY,
                limits: heapless::Vec::from_slice(&[l; 2]).unwrap(),
            },
            inertias: heapless::Vec::new(),
            hard_limits: heapless::Vec::from_slice(&[l; 2]).unwrap(),
            joints: heapless::Vec::from_slice(&[JointSetup::DIRECT, stepper]).unwrap(),
            gains: Gains {
                linear: 4.0,
                angular: 4.0,
                joint: 5.0,
                damping: 0.05,
                sigma_threshold: 0.05,
                deceleration: 10.0,
            },
        }
    }

    #[test]
    fn device_errors_name_joints_by_their_names_and_keep_their_hint() {
        let names = JointNames::new(vec!["pan".into(), "lift".into()]);
        let e = ClientError::Refused {
            command: "Home",
            seq: 9,
            error: chasles_wire::Refusal::Faulted {
                fault: chasles_wire::Fault::HomingFailed { joint: 1 },
            },
        };
        assert_eq!(
            named_error(e, &names).to_string(),
            "the device refused the homing (request #9): the controller is faulted: homing failed on lift; clear the fault with `chasles clear`"
        );
        let e = ClientError::Refused {
            command: "SetJointSetup",
            seq: 3,
            error: chasles_wire::Refusal::InvalidSetup { joint: 0 },
        };
        assert_eq!(
            named_error(e, &names).to_string(),
            "the device refused the joint setup (request #3): the setup of pan is invalid"
        );
    }

    #[test]
    fn keys_change_their_part_only_and_bad_values_are_usage_errors() {
        let names = JointNames::new(vec!["pan".into(), "lift".into()]);
        let mut c = config();
        assert_eq!(
            apply(&mut c, "joint.lift.zero", "-42", &names).unwrap(),
            Part::Joint(1)
        );
        assert_eq!(c.joints[1].drive.zero, -42);
        assert_eq!(
            apply(&mut c, "joint.q2.homing", "assumed-pose", &names).unwrap(),
            Part::Joint(1)
        );
        assert_eq!(c.joints[1].homing.method, HomingMethod::AssumedPose);
        assert_eq!(
            apply(&mut c, "hard.q1.upper", "0.5", &names).unwrap(),
            Part::Hard
        );
        assert_eq!(c.hard_limits[0].upper, 0.5);
        assert_eq!(
            apply(&mut c, "gains.joint", "7", &names).unwrap(),
            Part::Gains
        );
        assert_eq!(c.gains.joint, 7.0);
        assert_eq!(
            apply(&mut c, "limits.pan.velocity", "1.5", &names).unwrap(),
            Part::Limits
        );
        assert_eq!(c.model.limits[0].velocity, 1.5);
        assert_eq!(value_at(&c, "joint.lift.zero", &names), "-42");
        assert_eq!(value_at(&c, "joint.q2.homing", &names), "assumed_pose");
        assert_eq!(value_at(&c, "hard.pan.upper", &names), "0.5");

        let e = apply(&mut c, "joint.elbow.zero", "1", &names).unwrap_err();
        assert!(
            e.what.contains("no joint `elbow`") && e.todo.contains("pan, lift"),
            "{e}"
        );
        let e = apply(&mut c, "joint.q3.zero", "1", &names).unwrap_err();
        assert!(e.what.contains("`q3`"), "{e}");
        let e = apply(&mut c, "joint.q1.zero", "1.5", &names).unwrap_err();
        assert!(e.what.contains("joint.q1.zero 1.5"), "{e}");
        let e = apply(&mut c, "gains.speed", "1", &names).unwrap_err();
        assert!(e.what.contains("gains.speed"), "{e}");
        let e = apply(&mut c, "joint.q1.kind", "servo", &names).unwrap_err();
        assert!(e.todo.contains("absolute_encoder"), "{e}");
    }

    #[test]
    fn a_change_that_breaks_the_configuration_names_the_joint_limit_and_values() {
        let names = JointNames::new(vec!["pan".into(), "lift".into()]);
        let old = config();
        let before = config_file::check(&old, &names, Some(2));
        assert!(before.is_empty(), "{before:?}");
        let mut new = old.clone();
        apply(&mut new, "joint.lift.slow_speed", "0.2", &names).unwrap();
        let v = new_violations(&before, config_file::check(&new, &names, Some(2)));
        assert_eq!(v.len(), 1, "{v:?}");
        assert!(
            v[0].to_string().starts_with("lift: homing slow_speed is 0.2; give a speed above 0 and at most the seek_speed (0.1)"),
            "{v:?}"
        );
        // Narrower hard limits narrow the model, as the device does: no violation.
        let mut new = old.clone();
        apply(&mut new, "hard.pan.upper", "0.5", &names).unwrap();
        narrow_model(&mut new);
        assert_eq!(new.model.limits[0].upper, 0.5);
        assert!(config_file::check(&new, &names, Some(2)).is_empty());
        // A model limit above the hard one is refused before anything is sent.
        let mut new = old.clone();
        apply(&mut new, "limits.q1.upper", "1.5", &names).unwrap();
        let v = config_file::check(&new, &names, Some(2));
        assert_eq!(
            v[0].to_string(),
            "pan: model upper limit 1.5 is above the hard upper limit 1"
        );
    }
}
