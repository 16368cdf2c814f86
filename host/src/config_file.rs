//! The device configuration backup: a [`DeviceConfig`] as a TOML file people can read
//! and edit (`chasles config backup FILE` writes one, `chasles config restore FILE`
//! reads it back), and the checks a configuration goes through before any of it is
//! written to a device ([`check`]: every violation at once, one line each).
//!
//! ```toml
//! format = 1                     # CONFIG_FORMAT
//!
//! [source]                       # where the backup came from (not restored)
//! board = "sim"
//! firmware = "chasles-firmware 0.1.0"
//! ...
//!
//! [[joint]]                      # one per joint, base to tip
//! name = "shoulder_pan_joint"
//! screw = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]     # (v, ω), base frame at home
//! calibrated = true
//! hard = { lower = -6.28, upper = 6.28, velocity = 3.15, acceleration = 10.0, jerk = 100.0 }
//! limits = { ... }               # the model's: within `hard`
//! drive = { kind = "absolute_encoder", id = 1, counts_per_unit = 651.9, ... }
//! homing = { method = "calibration", ... }
//! ```
//!
//! Numbers are written in the shortest decimal form that reads back to the same `f32`,
//! so a backup restores bit for bit.

use std::collections::BTreeMap;
use std::fmt;

use chasles_wire::{
    DeviceConfig, DriveCal, DriveKind, Gains, Homing, HomingMethod, JointSetup, Model, WireInertia,
    WireJointLimits, WirePose, CONFIG_FORMAT, MAX_JOINTS, MIN_ACCELERATION, MIN_JERK,
};
use serde::{Deserialize, Serialize};

use crate::text::JointNames;

/// A backup file, as written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Backup {
    /// The configuration format ([`CONFIG_FORMAT`]).
    pub format: u16,
    /// Where the backup came from (informative: a restore does not need it to match).
    pub source: Source,
    /// The model's home pose `g_st(0)`.
    pub home: Home,
    /// The control gains.
    pub gains: FileGains,
    /// One per joint, base to tip.
    #[serde(rename = "joint")]
    pub joints: Vec<FileJoint>,
    /// Named poses (joint positions, one per joint) for `chasles calibrate --pose NAME`;
    /// not part of the device's configuration.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub poses: BTreeMap<String, Vec<f64>>,
}

/// The device a backup came from.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// Board name (`Info::board`).
    pub board: String,
    /// Firmware name and version, `chasles-firmware 0.1.0`.
    pub firmware: String,
    /// Protocol version.
    pub protocol: u16,
    /// The configuration's hash on the device (CRC-32C, hex).
    pub hash: String,
    /// The tool that wrote the file, `chasles 0.1.0`.
    pub written_by: String,
}

/// The home pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Home {
    /// Row-major rotation.
    pub rotation: [[f64; 3]; 3],
    /// Translation (m).
    pub translation: [f64; 3],
}

/// The gains (see [`Gains`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileGains {
    pub linear: f64,
    pub angular: f64,
    pub joint: f64,
    pub damping: f64,
    pub sigma_threshold: f64,
    pub deceleration: f64,
}

/// One joint of a backup.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileJoint {
    /// The joint's name (its URDF name, or `qN`): how messages name it.
    pub name: String,
    /// Its screw `(v, ω)` in the base frame at home.
    pub screw: [f64; 6],
    /// The zero was calibrated (absolute encoders).
    pub calibrated: bool,
    /// The hard limits: the physical arm's.
    pub hard: FileLimits,
    /// The model's limits (within the hard limits).
    pub limits: FileLimits,
    /// The drive's calibration.
    pub drive: FileDrive,
    /// How the joint finds its zero.
    pub homing: FileHoming,
    /// The link's inertia (every joint has one, or none has).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia: Option<FileInertia>,
}

/// Position, velocity, acceleration and jerk limits (see [`WireJointLimits`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub acceleration: f64,
    pub jerk: f64,
}

/// [`DriveKind`] as the file spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum FileDriveKind {
    Direct,
    AbsoluteEncoder,
    Stepper,
}

/// [`HomingMethod`] as the file spells it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum FileHomingMethod {
    None,
    Calibration,
    LimitSwitch,
    AssumedPose,
}

/// A drive's calibration (see [`DriveCal`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileDrive {
    pub kind: FileDriveKind,
    pub id: u8,
    pub counts_per_unit: f64,
    pub counts_per_turn: u32,
    pub reversed: bool,
    pub zero: i32,
}

/// A joint's homing (see [`Homing`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileHoming {
    pub method: FileHomingMethod,
    pub toward_upper: bool,
    pub switch_position: f64,
    pub seek_speed: f64,
    pub slow_speed: f64,
    pub backoff: f64,
    pub travel_limit: f64,
    pub timeout_ms: u32,
}

/// A link's inertia (see [`WireInertia`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct FileInertia {
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: [f64; 6],
}

/// An `f32` as the `f64` with the same shortest decimal form (`0.1`, not
/// `0.10000000149011612`); reads back to the same `f32`.
fn wide(x: f32) -> f64 {
    if x.is_finite() {
        x.to_string().parse().unwrap_or(f64::from(x))
    } else {
        f64::from(x)
    }
}

/// A file's `f64` as the device's `f32` (NaN stays NaN; out of range becomes infinite,
/// which [`check`] reports).
#[allow(clippy::cast_possible_truncation)]
fn narrow(x: f64) -> f32 {
    x as f32
}

fn wide_all<const N: usize>(xs: &[f32; N]) -> [f64; N] {
    xs.map(wide)
}

fn narrow_all<const N: usize>(xs: &[f64; N]) -> [f32; N] {
    xs.map(narrow)
}

impl From<&WireJointLimits> for FileLimits {
    fn from(l: &WireJointLimits) -> Self {
        Self {
            lower: wide(l.lower),
            upper: wide(l.upper),
            velocity: wide(l.velocity),
            acceleration: wide(l.acceleration),
            jerk: wide(l.jerk),
        }
    }
}

impl From<&FileLimits> for WireJointLimits {
    fn from(l: &FileLimits) -> Self {
        Self {
            lower: narrow(l.lower),
            upper: narrow(l.upper),
            velocity: narrow(l.velocity),
            acceleration: narrow(l.acceleration),
            jerk: narrow(l.jerk),
        }
    }
}

impl From<DriveKind> for FileDriveKind {
    fn from(k: DriveKind) -> Self {
        match k {
            DriveKind::Direct => Self::Direct,
            DriveKind::AbsoluteEncoder => Self::AbsoluteEncoder,
            DriveKind::Stepper => Self::Stepper,
        }
    }
}

impl From<FileDriveKind> for DriveKind {
    fn from(k: FileDriveKind) -> Self {
        match k {
            FileDriveKind::Direct => Self::Direct,
            FileDriveKind::AbsoluteEncoder => Self::AbsoluteEncoder,
            FileDriveKind::Stepper => Self::Stepper,
        }
    }
}

impl From<HomingMethod> for FileHomingMethod {
    fn from(m: HomingMethod) -> Self {
        match m {
            HomingMethod::None => Self::None,
            HomingMethod::Calibration => Self::Calibration,
            HomingMethod::LimitSwitch => Self::LimitSwitch,
            HomingMethod::AssumedPose => Self::AssumedPose,
        }
    }
}

impl From<FileHomingMethod> for HomingMethod {
    fn from(m: FileHomingMethod) -> Self {
        match m {
            FileHomingMethod::None => Self::None,
            FileHomingMethod::Calibration => Self::Calibration,
            FileHomingMethod::LimitSwitch => Self::LimitSwitch,
            FileHomingMethod::AssumedPose => Self::AssumedPose,
        }
    }
}

/// A drive kind's name as the file and `chasles config` spell it.
#[must_use]
pub fn drive_kind_name(k: DriveKind) -> &'static str {
    match k {
        DriveKind::Direct => "direct",
        DriveKind::AbsoluteEncoder => "absolute_encoder",
        DriveKind::Stepper => "stepper",
    }
}

/// A homing method's name as the file and `chasles config` spell it.
#[must_use]
pub fn homing_method_name(m: HomingMethod) -> &'static str {
    match m {
        HomingMethod::None => "none",
        HomingMethod::Calibration => "calibration",
        HomingMethod::LimitSwitch => "limit_switch",
        HomingMethod::AssumedPose => "assumed_pose",
    }
}

/// The drive kind named `s` (`absolute_encoder`, `absolute-encoder`, ...).
#[must_use]
pub fn parse_drive_kind(s: &str) -> Option<DriveKind> {
    match s.trim().to_ascii_lowercase().replace('-', "_").as_str() {
        "direct" => Some(DriveKind::Direct),
        "absolute_encoder" | "absolute" => Some(DriveKind::AbsoluteEncoder),
        "stepper" => Some(DriveKind::Stepper),
        _ => None,
    }
}

/// The homing method named `s` (`limit_switch`, `limit-switch`, ...).
#[must_use]
pub fn parse_homing_method(s: &str) -> Option<HomingMethod> {
    match s.trim().to_ascii_lowercase().replace('-', "_").as_str() {
        "none" => Some(HomingMethod::None),
        "calibration" => Some(HomingMethod::Calibration),
        "limit_switch" | "switch" => Some(HomingMethod::LimitSwitch),
        "assumed_pose" | "assumed" => Some(HomingMethod::AssumedPose),
        _ => None,
    }
}

impl Backup {
    /// The backup of `config`, its joints named by `names`, from `source`.
    #[must_use]
    pub fn new(config: &DeviceConfig, names: &JointNames, source: Source) -> Self {
        let m = &config.model;
        let joints = (0..m.screws.len())
            .map(|i| {
                let setup = config.joints.get(i).copied().unwrap_or(JointSetup::DIRECT);
                let d = setup.drive;
                let h = setup.homing;
                let hard = config.hard_limits.get(i).or(m.limits.get(i));
                let limits = m.limits.get(i).or(hard);
                let none = FileLimits {
                    lower: f64::NAN,
                    upper: f64::NAN,
                    velocity: f64::NAN,
                    acceleration: f64::NAN,
                    jerk: f64::NAN,
                };
                FileJoint {
                    name: names.name(i),
                    screw: wide_all(&m.screws[i]),
                    calibrated: setup.calibrated,
                    hard: hard.map_or(none, FileLimits::from),
                    limits: limits.map_or(none, FileLimits::from),
                    drive: FileDrive {
                        kind: d.kind.into(),
                        id: d.id,
                        counts_per_unit: wide(d.counts_per_unit),
                        counts_per_turn: d.counts_per_turn,
                        reversed: d.reversed,
                        zero: d.zero,
                    },
                    homing: FileHoming {
                        method: h.method.into(),
                        toward_upper: h.toward_upper,
                        switch_position: wide(h.switch_position),
                        seek_speed: wide(h.seek_speed),
                        slow_speed: wide(h.slow_speed),
                        backoff: wide(h.backoff),
                        travel_limit: wide(h.travel_limit),
                        timeout_ms: h.timeout_ms,
                    },
                    inertia: config.inertias.get(i).map(|l| FileInertia {
                        mass: wide(l.mass),
                        com: wide_all(&l.com),
                        inertia: wide_all(&l.inertia),
                    }),
                }
            })
            .collect();
        let g = &config.gains;
        Self {
            format: config.format,
            source,
            home: Home {
                rotation: m.home.rotation.map(|r| wide_all(&r)),
                translation: wide_all(&m.home.translation),
            },
            gains: FileGains {
                linear: wide(g.linear),
                angular: wide(g.angular),
                joint: wide(g.joint),
                damping: wide(g.damping),
                sigma_threshold: wide(g.sigma_threshold),
                deceleration: wide(g.deceleration),
            },
            joints,
            poses: BTreeMap::new(),
        }
    }

    /// The file's text: a heading comment, then the TOML.
    ///
    /// # Errors
    /// When the TOML serializer fails (it does not for a [`Backup`]).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        let body = toml::to_string(self)?;
        Ok(format!(
            "# chasles device configuration backup: `chasles config restore FILE` writes it back\n\
             # (after checking all of it). Units: rad and m, per second; drive counts.\n\n{body}"
        ))
    }

    /// The joints' names, in order.
    #[must_use]
    pub fn names(&self) -> JointNames {
        JointNames::new(self.joints.iter().map(|j| j.name.clone()).collect())
    }

    /// The device configuration the file holds (not checked: see [`check`]).
    ///
    /// # Errors
    /// [`FileError::Joints`] when it has no joint or more than [`MAX_JOINTS`].
    pub fn to_config(&self) -> Result<DeviceConfig, FileError> {
        let n = self.joints.len();
        if n == 0 || n > MAX_JOINTS {
            return Err(FileError::Joints { got: n });
        }
        let mut screws = heapless::Vec::new();
        let mut limits = heapless::Vec::new();
        let mut hard = heapless::Vec::new();
        let mut setups = heapless::Vec::new();
        let mut inertias = heapless::Vec::new();
        let every_inertia = self.joints.iter().all(|j| j.inertia.is_some());
        for j in &self.joints {
            // At most MAX_JOINTS, checked above: every push fits.
            let _ = screws.push(narrow_all(&j.screw));
            let _ = limits.push(WireJointLimits::from(&j.limits));
            let _ = hard.push(WireJointLimits::from(&j.hard));
            let d = &j.drive;
            let h = &j.homing;
            let _ = setups.push(JointSetup {
                drive: DriveCal {
                    kind: d.kind.into(),
                    id: d.id,
                    counts_per_unit: narrow(d.counts_per_unit),
                    counts_per_turn: d.counts_per_turn,
                    reversed: d.reversed,
                    zero: d.zero,
                },
                homing: Homing {
                    method: h.method.into(),
                    toward_upper: h.toward_upper,
                    switch_position: narrow(h.switch_position),
                    seek_speed: narrow(h.seek_speed),
                    slow_speed: narrow(h.slow_speed),
                    backoff: narrow(h.backoff),
                    travel_limit: narrow(h.travel_limit),
                    timeout_ms: h.timeout_ms,
                },
                calibrated: j.calibrated,
            });
            if let (true, Some(l)) = (every_inertia, &j.inertia) {
                let _ = inertias.push(WireInertia {
                    mass: narrow(l.mass),
                    com: narrow_all(&l.com),
                    inertia: narrow_all(&l.inertia),
                });
            }
        }
        let g = &self.gains;
        Ok(DeviceConfig {
            format: self.format,
            model: Model {
                screws,
                home: WirePose {
                    rotation: self.home.rotation.map(|r| narrow_all(&r)),
                    translation: narrow_all(&self.home.translation),
                },
                limits,
            },
            inertias,
            hard_limits: hard,
            joints: setups,
            gains: Gains {
                linear: narrow(g.linear),
                angular: narrow(g.angular),
                joint: narrow(g.joint),
                damping: narrow(g.damping),
                sigma_threshold: narrow(g.sigma_threshold),
                deceleration: narrow(g.deceleration),
            },
        })
    }

    /// The configuration the file holds, checked ([`check`], and every joint with an
    /// inertia or none): every violation at once, joints by the file's names; `dof`
    /// is the device's number of joints when known.
    ///
    /// # Errors
    /// The violations, one per line of a message.
    pub fn checked(&self, dof: Option<usize>) -> Result<DeviceConfig, Vec<Violation>> {
        let names = self.names();
        let config = self.to_config().map_err(|e| {
            vec![Violation {
                joint: None,
                message: e.to_string(),
            }]
        })?;
        let mut v = check(&config, &names, dof);
        v.extend(
            self.joints_without_inertia()
                .into_iter()
                .map(|j| Violation {
                    joint: Some(j),
                    message:
                        "has no inertia while other joints have one (give one per joint, or none)"
                            .into(),
                }),
        );
        if v.is_empty() {
            Ok(config)
        } else {
            Err(v)
        }
    }

    /// The joints that have an inertia and those that have none, when they are mixed
    /// (a configuration has one per joint or none): the names of those without.
    #[must_use]
    pub fn joints_without_inertia(&self) -> Vec<String> {
        if self.joints.iter().all(|j| j.inertia.is_none()) {
            return Vec::new();
        }
        self.joints
            .iter()
            .filter(|j| j.inertia.is_none())
            .map(|j| j.name.clone())
            .collect()
    }
}

/// Why a backup file cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FileError {
    /// Not TOML, or not the backup's fields.
    #[error("line {line}: {message}")]
    Syntax {
        /// 1-based line of the error.
        line: usize,
        /// What the parser said (one line).
        message: String,
    },
    /// No `format` field.
    #[error("it has no `format` field (a chasles configuration backup starts with `format = {CONFIG_FORMAT}`)")]
    NoFormat,
    /// Another format.
    #[error("it is configuration format {found}; this chasles reads format {CONFIG_FORMAT}")]
    Format {
        /// The file's format.
        found: i64,
    },
    /// No joint, or more than the wire can carry.
    #[error("it has {got} joints; a configuration has 1 to {MAX_JOINTS}")]
    Joints {
        /// The file's joints.
        got: usize,
    },
}

/// Reads a backup file's text: its format first (a file of another format is not read
/// further), then the fields.
///
/// # Errors
/// A [`FileError`], naming the line for a syntax error.
pub fn parse(text: &str) -> Result<Backup, FileError> {
    let syntax = |e: &toml::de::Error| FileError::Syntax {
        line: e.span().map_or(0, |s| {
            text[..s.start.min(text.len())].lines().count().max(1)
        }),
        message: e.message().replace('\n', " ").trim().to_owned(),
    };
    let table: toml::Table = toml::from_str(text).map_err(|e| syntax(&e))?;
    match table.get("format") {
        None => return Err(FileError::NoFormat),
        Some(toml::Value::Integer(f)) if *f == i64::from(CONFIG_FORMAT) => {}
        Some(toml::Value::Integer(f)) => return Err(FileError::Format { found: *f }),
        Some(_) => return Err(FileError::NoFormat),
    }
    toml::from_str(text).map_err(|e| syntax(&e))
}

/// One thing wrong with a configuration: the joint it is about (by name) and what.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Violation {
    /// The joint's name, or `None` for the whole configuration.
    pub joint: Option<String>,
    /// What is wrong, with the values.
    pub message: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.joint {
            Some(j) => write!(f, "{j}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// The revolute joints: their screw has a rotation axis (`ω ≠ 0`).
fn is_revolute(screw: &[f32; 6]) -> bool {
    screw[3..].iter().any(|w| *w != 0.0)
}

/// Checks one set of limits (`which`: `hard` or `model`); pushes what is wrong.
fn check_limits(l: &WireJointLimits, which: &str, revolute: bool, out: &mut Vec<String>) {
    for (name, x) in [("lower", l.lower), ("upper", l.upper)] {
        if x.is_nan() || (!revolute && x.is_infinite()) {
            out.push(format!(
                "{which} {name} limit is {x}; give a finite position{}",
                if revolute { "" } else { " (a prismatic joint)" }
            ));
        }
    }
    if l.lower > l.upper {
        out.push(format!(
            "{which} lower limit {} is above its upper limit {}",
            l.lower, l.upper
        ));
    }
    for (name, x, floor) in [
        ("velocity", l.velocity, 0.0),
        ("acceleration", l.acceleration, MIN_ACCELERATION),
        ("jerk", l.jerk, MIN_JERK),
    ] {
        if !x.is_finite() || x <= 0.0 {
            out.push(format!(
                "{which} {name} limit is {x}; give a positive, finite number"
            ));
        } else if x < floor {
            out.push(format!(
                "{which} {name} limit {x} is below the floor {floor}"
            ));
        }
    }
}

/// Checks that the model's limits `m` are within the hard limits `h`.
fn check_within(m: &WireJointLimits, h: &WireJointLimits, out: &mut Vec<String>) {
    if m.lower < h.lower {
        out.push(format!(
            "model lower limit {} is below the hard lower limit {}",
            m.lower, h.lower
        ));
    }
    if m.upper > h.upper {
        out.push(format!(
            "model upper limit {} is above the hard upper limit {}",
            m.upper, h.upper
        ));
    }
    for (name, x, hx) in [
        ("velocity", m.velocity, h.velocity),
        ("acceleration", m.acceleration, h.acceleration),
        ("jerk", m.jerk, h.jerk),
    ] {
        if x > hx {
            out.push(format!(
                "model {name} limit {x} is above the hard {name} limit {hx}"
            ));
        }
    }
}

/// Checks one joint's setup against its hard limits (as the device does).
fn check_setup(s: &JointSetup, hard: &WireJointLimits, out: &mut Vec<String>) {
    let d = &s.drive;
    let h = &s.homing;
    if !d.counts_per_unit.is_finite() || d.counts_per_unit <= 0.0 {
        out.push(format!(
            "drive counts_per_unit is {}; give a positive number of counts per rad (or m)",
            d.counts_per_unit
        ));
    }
    match d.kind {
        DriveKind::AbsoluteEncoder => {
            if d.counts_per_turn < 2 {
                out.push(format!(
                    "drive counts_per_turn is {} for an absolute encoder; give where its count wraps (4096 on a Feetech STS)",
                    d.counts_per_turn
                ));
            } else if d.counts_per_unit.is_finite() && d.counts_per_unit > 0.0 {
                #[allow(clippy::cast_precision_loss)]
                let turn = d.counts_per_turn as f32;
                let span = (hard.upper - hard.lower) * d.counts_per_unit;
                if !span.is_finite() || span >= turn {
                    out.push(format!(
                        "the hard limits' range {}..{} is {span} counts, not within one encoder turn of {} counts; narrow the hard limits",
                        hard.lower, hard.upper, d.counts_per_turn
                    ));
                }
            }
        }
        DriveKind::Direct | DriveKind::Stepper => {}
    }
    let allowed: &[HomingMethod] = match d.kind {
        DriveKind::Direct => &[HomingMethod::None],
        DriveKind::AbsoluteEncoder => &[HomingMethod::Calibration, HomingMethod::AssumedPose],
        DriveKind::Stepper => &[HomingMethod::LimitSwitch, HomingMethod::AssumedPose],
    };
    if !allowed.contains(&h.method) {
        out.push(format!(
            "homing method {} does not suit the drive kind {}; give {}",
            homing_method_name(h.method),
            drive_kind_name(d.kind),
            allowed
                .iter()
                .map(|m| homing_method_name(*m))
                .collect::<Vec<_>>()
                .join(" or ")
        ));
    }
    if h.method == HomingMethod::LimitSwitch {
        let most = 0.1 * hard.velocity;
        if !h.seek_speed.is_finite() || h.seek_speed <= 0.0 || h.seek_speed > most {
            out.push(format!(
                "homing seek_speed is {}; give a speed above 0 and at most 10 % of the velocity limit ({most})",
                h.seek_speed
            ));
        }
        if !h.slow_speed.is_finite() || h.slow_speed <= 0.0 || h.slow_speed > h.seek_speed {
            out.push(format!(
                "homing slow_speed is {}; give a speed above 0 and at most the seek_speed ({})",
                h.slow_speed, h.seek_speed
            ));
        }
        for (name, x) in [("backoff", h.backoff), ("travel_limit", h.travel_limit)] {
            if !x.is_finite() || x <= 0.0 {
                out.push(format!("homing {name} is {x}; give a positive distance"));
            }
        }
        if h.timeout_ms == 0 {
            out.push("homing timeout_ms is 0; give the longest homing in milliseconds".into());
        }
        if !h.switch_position.is_finite() {
            out.push(format!(
                "homing switch_position is {}; give the joint position where the switch triggers",
                h.switch_position
            ));
        }
    }
}

/// Everything wrong with `config` (every violation, in joint order; empty when it may
/// be written): its format and joint count (`dof`: the device's, when known), every
/// limit finite and ordered, the model's limits within the hard limits, the model's
/// chain, every joint's setup, the inertias, the gains. Joints are named by `names`.
#[must_use]
pub fn check(config: &DeviceConfig, names: &JointNames, dof: Option<usize>) -> Vec<Violation> {
    let mut out = Vec::new();
    let whole = |message: String| Violation {
        joint: None,
        message,
    };
    if config.format != CONFIG_FORMAT {
        out.push(whole(format!(
            "configuration format {} (this chasles reads format {CONFIG_FORMAT})",
            config.format
        )));
    }
    let m = &config.model;
    let n = m.screws.len();
    if let Some(dof) = dof.filter(|d| *d != n) {
        out.push(whole(format!(
            "the configuration has {n} joints, the device {dof}"
        )));
    }
    for (what, len) in [
        ("model limits", m.limits.len()),
        ("hard limits", config.hard_limits.len()),
        ("joint setups", config.joints.len()),
    ] {
        if len != n {
            out.push(whole(format!("{len} {what} for {n} joints")));
        }
    }
    if !config.inertias.is_empty() && config.inertias.len() != n {
        out.push(whole(format!(
            "{} link inertias for {n} joints (give one per joint, or none)",
            config.inertias.len()
        )));
    }
    for i in 0..n {
        let mut msgs = Vec::new();
        let screw = &m.screws[i];
        if screw.iter().any(|x| !x.is_finite()) {
            msgs.push(format!("screw {screw:?} is not finite"));
        }
        let revolute = is_revolute(screw);
        let model = m.limits.get(i);
        let hard = config.hard_limits.get(i);
        if let Some(h) = hard {
            check_limits(h, "hard", revolute, &mut msgs);
        }
        if let Some(l) = model {
            check_limits(l, "model", revolute, &mut msgs);
        }
        if let (Some(l), Some(h)) = (model, hard) {
            check_within(l, h, &mut msgs);
            if let Some(s) = config.joints.get(i) {
                check_setup(s, h, &mut msgs);
            }
        }
        if let Some(l) = config.inertias.get(i) {
            let all = [l.mass].into_iter().chain(l.com).chain(l.inertia);
            if all.into_iter().any(|x| !x.is_finite()) {
                msgs.push("inertia has a value that is not finite".into());
            } else if l.mass < 0.0 {
                msgs.push(format!("inertia mass {} is negative", l.mass));
            }
        }
        out.extend(msgs.into_iter().map(|message| Violation {
            joint: Some(names.name(i)),
            message,
        }));
    }
    let home = &m.home;
    if home
        .rotation
        .iter()
        .flatten()
        .chain(&home.translation)
        .any(|x| !x.is_finite())
    {
        out.push(whole("the home pose has a value that is not finite".into()));
    }
    // The core's own checks of the chain (unit axes, a rigid home pose, ...), when the
    // limits passed (they would be reported twice otherwise).
    if out.is_empty() {
        if let Err(e) = crate::client::chain_from_model(m) {
            let message = crate::text::model_error(e, names);
            out.push(whole(format!("the model: {message}")));
        }
    }
    let g = &config.gains;
    for (name, x) in [
        ("linear", g.linear),
        ("angular", g.angular),
        ("joint", g.joint),
        ("damping", g.damping),
        ("sigma_threshold", g.sigma_threshold),
        ("deceleration", g.deceleration),
    ] {
        if !x.is_finite() || x < 0.0 {
            out.push(whole(format!(
                "gain {name} is {x}; give a non-negative, finite number"
            )));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(lower: f32, upper: f32) -> WireJointLimits {
        WireJointLimits {
            lower,
            upper,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        }
    }

    /// A two-joint arm: a Feetech-style absolute encoder, then a stepper homed by a
    /// switch; with inertias.
    fn config() -> DeviceConfig {
        let sts = JointSetup {
            drive: DriveCal {
                kind: DriveKind::AbsoluteEncoder,
                id: 1,
                counts_per_unit: 4096.0 / core::f32::consts::TAU,
                counts_per_turn: 4096,
                reversed: true,
                zero: 3900,
            },
            homing: Homing {
                method: HomingMethod::Calibration,
                ..Homing::NONE
            },
            calibrated: true,
        };
        let stepper = JointSetup {
            drive: DriveCal {
                kind: DriveKind::Stepper,
                id: 0,
                counts_per_unit: 3200.0 * 5.0 / core::f32::consts::TAU,
                counts_per_turn: 0,
                reversed: false,
                zero: -120,
            },
            homing: Homing {
                method: HomingMethod::LimitSwitch,
                toward_upper: true,
                switch_position: 1.5,
                seek_speed: 0.1,
                slow_speed: 0.02,
                backoff: 0.05,
                travel_limit: 3.5,
                timeout_ms: 30_000,
            },
            calibrated: false,
        };
        DeviceConfig {
            format: CONFIG_FORMAT,
            model: Model {
                screws: heapless::Vec::from_slice(&[
                    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                    [0.0, -0.1, 0.0, 1.0, 0.0, 0.0],
                ])
                .unwrap(),
                home: WirePose {
                    rotation: WirePose::IDENTITY.rotation,
                    translation: [0.3, 0.0, 0.1],
                },
                limits: heapless::Vec::from_slice(&[limits(-1.0, 1.0), limits(-1.5, 1.4)]).unwrap(),
            },
            inertias: heapless::Vec::from_slice(&[
                WireInertia {
                    mass: 1.2,
                    com: [0.0, 0.0, 0.05],
                    inertia: [0.01, 0.0, 0.0, 0.01, 0.0, 0.005],
                },
                WireInertia {
                    mass: 0.7,
                    com: [0.15, 0.0, 0.1],
                    inertia: [0.002, 0.0, 0.0, 0.004, 0.0, 0.004],
                },
            ])
            .unwrap(),
            hard_limits: heapless::Vec::from_slice(&[limits(-1.2, 1.2), limits(-1.5, 1.5)])
                .unwrap(),
            joints: heapless::Vec::from_slice(&[sts, stepper]).unwrap(),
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

    fn names() -> JointNames {
        JointNames::new(vec!["base_yaw".into(), "shoulder".into()])
    }

    fn source() -> Source {
        Source {
            board: "sim".into(),
            firmware: "chasles-firmware 0.1.0".into(),
            protocol: 6,
            hash: "1234abcd".into(),
            written_by: "chasles 0.1.0".into(),
        }
    }

    #[test]
    fn a_configuration_round_trips_through_its_file_bit_for_bit() {
        let c = config();
        assert!(
            check(&c, &names(), Some(2)).is_empty(),
            "{:?}",
            check(&c, &names(), Some(2))
        );
        let text = Backup::new(&c, &names(), source()).to_toml().unwrap();
        // Readable: the names, the kinds in words, f32s in their short form.
        assert!(text.contains("format = 1"), "{text}");
        assert!(text.contains("name = \"shoulder\""), "{text}");
        assert!(text.contains("kind = \"absolute_encoder\""), "{text}");
        assert!(text.contains("method = \"limit_switch\""), "{text}");
        assert!(text.contains("board = \"sim\""), "{text}");
        assert!(text.contains("damping = 0.05"), "{text}");
        assert!(!text.contains("0.0500000"), "{text}");
        let back = parse(&text).unwrap();
        assert_eq!(back.source, source());
        assert_eq!(back.names(), names());
        let restored = back.to_config().unwrap();
        assert_eq!(restored, c);
        assert_eq!(restored.hash(), c.hash());
    }

    #[test]
    fn a_configuration_without_inertias_and_with_open_limits_round_trips() {
        let mut c = config();
        c.inertias.clear();
        // A continuous revolute joint: unbounded position, as a URDF gives it.
        c.model.limits[0].lower = f32::NEG_INFINITY;
        c.model.limits[0].upper = f32::INFINITY;
        c.hard_limits[0].lower = f32::NEG_INFINITY;
        c.hard_limits[0].upper = f32::INFINITY;
        c.joints[0] = JointSetup::DIRECT;
        assert!(
            check(&c, &names(), None).is_empty(),
            "{:?}",
            check(&c, &names(), None)
        );
        let text = Backup::new(&c, &names(), source()).to_toml().unwrap();
        assert!(!text.contains("inertia"), "{text}");
        assert_eq!(parse(&text).unwrap().to_config().unwrap(), c);
    }

    #[test]
    fn a_bad_file_lists_every_violation_at_once_naming_joints_limits_and_values() {
        let c = config();
        let text = Backup::new(&c, &names(), source()).to_toml().unwrap();
        let mut b = parse(&text).unwrap();
        // Model above the hard limit; lower above upper; a negative scale; a slow speed
        // above the seek speed; a zero velocity; a homing a stepper cannot do.
        b.joints[0].limits.upper = 1.3;
        b.joints[0].drive.counts_per_unit = -2.0;
        b.joints[1].hard.lower = 2.0;
        b.joints[1].homing.slow_speed = 0.5;
        b.joints[1].limits.velocity = 0.0;
        let v = check(&b.to_config().unwrap(), &b.names(), Some(3));
        let lines: Vec<String> = v.iter().map(ToString::to_string).collect();
        let want = [
            "the configuration has 2 joints, the device 3",
            "base_yaw: model upper limit 1.3 is above the hard upper limit 1.2",
            "base_yaw: drive counts_per_unit is -2",
            "shoulder: hard lower limit 2 is above its upper limit 1.5",
            "shoulder: model lower limit -1.5 is below the hard lower limit 2",
            "shoulder: model velocity limit is 0",
            "shoulder: homing slow_speed is 0.5",
        ];
        for w in want {
            assert!(
                lines.iter().any(|l| l.starts_with(w)),
                "`{w}` not in {lines:#?}"
            );
        }
        assert!(lines.iter().all(|l| !l.contains('\n')), "{lines:#?}");

        let mut b2 = parse(&text).unwrap();
        b2.joints[1].homing.method = FileHomingMethod::Calibration;
        b2.joints[1].drive.kind = FileDriveKind::Stepper;
        b2.joints[0].drive.counts_per_turn = 0;
        let lines: Vec<String> = check(&b2.to_config().unwrap(), &b2.names(), None)
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(lines.len(), 2, "{lines:#?}");
        assert!(
            lines[0].starts_with("base_yaw: drive counts_per_turn is 0"),
            "{lines:#?}"
        );
        assert!(
            lines[1].starts_with(
                "shoulder: homing method calibration does not suit the drive kind stepper; give limit_switch or assumed_pose"
            ),
            "{lines:#?}"
        );
    }

    #[test]
    fn a_wrong_format_is_refused_before_the_rest_is_read() {
        let text = Backup::new(&config(), &names(), source())
            .to_toml()
            .unwrap();
        let other = text.replace("format = 1", "format = 2\nnew_field = true");
        assert_eq!(parse(&other), Err(FileError::Format { found: 2 }));
        let e = parse(&other).unwrap_err().to_string();
        assert_eq!(
            e,
            "it is configuration format 2; this chasles reads format 1"
        );
        let none = text.replace("format = 1\n", "");
        assert_eq!(parse(&none), Err(FileError::NoFormat));
    }

    #[test]
    fn syntax_errors_name_their_line_in_one_line() {
        let text = Backup::new(&config(), &names(), source())
            .to_toml()
            .unwrap();
        let broken = text.replacen("zero = 3900", "zero = \"x\"", 1);
        let line = broken
            .lines()
            .position(|l| l.contains("zero = \"x\""))
            .unwrap()
            + 1;
        match parse(&broken) {
            Err(FileError::Syntax { line: l, message }) => {
                assert_eq!(l, line, "{message}");
                assert!(!message.contains('\n'), "{message}");
            }
            other => panic!("{other:?}"),
        }
        let unknown = text.replacen("calibrated = true", "calibrated = true\ncolour = 1", 1);
        let e = parse(&unknown).unwrap_err().to_string();
        assert!(e.contains("colour"), "{e}");
        let mixed = {
            let mut b = parse(&text).unwrap();
            b.joints[1].inertia = None;
            b
        };
        assert_eq!(mixed.joints_without_inertia(), ["shoulder"]);
        let v = mixed.checked(Some(2)).unwrap_err();
        assert_eq!(v.len(), 1, "{v:?}");
        assert!(
            v[0].to_string().starts_with("shoulder: has no inertia"),
            "{v:?}"
        );
        assert!(parse(&text).unwrap().checked(Some(2)).is_ok());
    }
}
