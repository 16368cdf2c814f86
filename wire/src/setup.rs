//! The device configuration: everything that makes a board *this* arm — the model, the
//! hard limits, each joint's drive calibration and homing, the gains — as one record
//! ([`DeviceConfig`]) that the firmware keeps in flash and a host backs up and
//! restores, and as the parts the protocol reads and writes one at a time
//! ([`Command::SetHardLimits`],
//! [`Command::SetJointSetup`], and the model, inertia
//! and gains commands).
//!
//! Raw and joint units: a drive reports a raw count `r` (encoder counts, motor
//! microsteps); the joint position is `q = s · (r − zero) / counts_per_unit` with
//! `s = −1` for a reversed drive. An absolute encoder's count wraps every
//! `counts_per_turn` counts; its difference `r − zero` is taken in the one turn centred
//! on the middle of the joint's position limits, so a joint whose raw range crosses the
//! wrap (0 → 4095 on a Feetech STS) reads continuously (see the firmware's
//! `calibration` module).

use heapless::Vec;
use serde::{Deserialize, Serialize};

use crate::messages::{
    Command, Gains, Model, WireInertia, WireInertias, WireJointLimits, MAX_JOINTS,
};

/// The format of [`DeviceConfig`] (its stored record and its backups); bumped when a
/// field is added.
pub const CONFIG_FORMAT: u16 = 1;

/// How a joint is sensed and driven.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DriveKind {
    /// The drive reports joint units itself (an ideal simulated joint, a drive with its
    /// own calibration): raw counts are not used.
    Direct,
    /// An absolute encoder on the joint (a Feetech STS bus servo): the position is
    /// known at power-up once the zero is calibrated.
    AbsoluteEncoder,
    /// A stepper counted in microsteps: the position is known only after homing.
    Stepper,
}

/// One joint's drive calibration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriveCal {
    /// What the drive is.
    pub kind: DriveKind,
    /// Bus id (bus servos; 0 otherwise).
    pub id: u8,
    /// Raw counts per joint unit (rad or m): the gearing. For a stepper, microsteps per
    /// motor turn × gear ratio / 2π; for an STS servo, 4096 / 2π. > 0.
    pub counts_per_unit: f32,
    /// Counts per turn of an absolute encoder (where its reading wraps: 4096 on an
    /// STS); 0 for drives whose count does not wrap.
    pub counts_per_turn: u32,
    /// The joint moves the other way from the raw count.
    pub reversed: bool,
    /// The raw count at joint position 0 (set by calibration or homing).
    pub zero: i32,
}

impl DriveCal {
    /// A drive that reports joint units.
    pub const DIRECT: Self = Self {
        kind: DriveKind::Direct,
        id: 0,
        counts_per_unit: 1.0,
        counts_per_turn: 0,
        reversed: false,
        zero: 0,
    };
}

/// How a joint finds its zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum HomingMethod {
    /// Nothing to find (a [`DriveKind::Direct`] drive).
    None,
    /// An absolute encoder: ready once its zero is calibrated
    /// ([`Command::CalibrateZero`]), which is kept
    /// across resets.
    Calibration,
    /// Seek a limit switch at low speed, back off, re-seek slower, set the zero
    /// ([`Command::Home`]); again after every reset.
    LimitSwitch,
    /// The operator confirms the arm is at a named pose
    /// ([`Command::ConfirmPose`]), flagged as assumed;
    /// again after every reset.
    AssumedPose,
}

/// A joint's homing settings (joint units: rad or m, and per second).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Homing {
    /// How.
    pub method: HomingMethod,
    /// Seek toward the upper end (the switch is there) rather than the lower.
    pub toward_upper: bool,
    /// The joint position at which the switch triggers.
    pub switch_position: f32,
    /// Speed of the first seek (> 0, at most 10 % of the velocity limit).
    pub seek_speed: f32,
    /// Speed of the re-seek (> 0, at most the seek speed).
    pub slow_speed: f32,
    /// How far to back off the switch before the re-seek (> 0).
    pub backoff: f32,
    /// The longest travel of one seek (> 0): a switch not found within it faults.
    pub travel_limit: f32,
    /// The longest homing of the joint, all phases (ms, > 0).
    pub timeout_ms: u32,
}

impl Homing {
    /// No homing.
    pub const NONE: Self = Self {
        method: HomingMethod::None,
        toward_upper: false,
        switch_position: 0.0,
        seek_speed: 0.0,
        slow_speed: 0.0,
        backoff: 0.0,
        travel_limit: 0.0,
        timeout_ms: 0,
    };
}

/// A joint's drive and homing: what [`Command::SetJointSetup`]
/// sets.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointSetup {
    /// The drive's calibration.
    pub drive: DriveCal,
    /// How the joint finds its zero.
    pub homing: Homing,
    /// The zero was calibrated (absolute encoders): the joint is ready at boot.
    pub calibrated: bool,
}

impl JointSetup {
    /// A direct drive, nothing to home.
    pub const DIRECT: Self = Self {
        drive: DriveCal::DIRECT,
        homing: Homing::NONE,
        calibrated: true,
    };
}

/// Everything that makes a board this arm, as stored in flash and backed up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceConfig {
    /// [`CONFIG_FORMAT`].
    pub format: u16,
    /// The robot model (its limits within the hard limits).
    pub model: Model,
    /// The links' inertias (none, or one per joint).
    pub inertias: WireInertias,
    /// The hard limits: the physical arm's; a model may narrow them, never widen them.
    pub hard_limits: Vec<WireJointLimits, MAX_JOINTS>,
    /// One per joint.
    pub joints: Vec<JointSetup, MAX_JOINTS>,
    /// The control gains.
    pub gains: Gains,
}

/// Where the configuration in force came from, and what storage holds
/// ([`Info::config`](crate::Info::config)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConfigStatus {
    /// A configuration is in force: loaded from storage, saved since boot, or built
    /// into a board without storage. An unconfigured device refuses every motion.
    pub configured: bool,
    /// CRC-32C of the configuration in force (its [`DeviceConfig`] encoding).
    pub hash: u32,
    /// CRC-32C of the configuration in storage (`None`: no storage, or nothing saved).
    pub saved: Option<u32>,
    /// The board has storage.
    pub storage: bool,
    /// A save or factory reset is in progress.
    pub busy: bool,
    /// The last save or factory reset failed (cleared by the next one).
    pub failed: bool,
}

/// The largest encoded [`DeviceConfig`] (bytes): what a board's storage must hold.
pub const MAX_CONFIG_RECORD: usize = 2048;

/// Why a stored or restored configuration record could not be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordError {
    /// The record does not fit in [`MAX_CONFIG_RECORD`] bytes (encoding side).
    TooLong,
    /// The bytes are not a [`DeviceConfig`].
    Undecodable,
    /// The record's [`DeviceConfig::format`] is not [`CONFIG_FORMAT`].
    Format {
        /// The record's format.
        found: u16,
    },
}

impl core::fmt::Display for RecordError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::TooLong => write!(f, "the configuration is over {MAX_CONFIG_RECORD} bytes"),
            Self::Undecodable => f.write_str("the bytes are not a device configuration"),
            Self::Format { found } => write!(
                f,
                "configuration format {found}, this firmware reads format {CONFIG_FORMAT}"
            ),
        }
    }
}

impl core::error::Error for RecordError {}

/// The parts of a configuration, borrowed: what [`encode_record`] writes (the firmware
/// encodes its own state without copying it into a [`DeviceConfig`]).
#[derive(Clone, Copy, Debug)]
pub struct ConfigParts<'a> {
    /// The hard limits, one per joint.
    pub hard_limits: &'a [WireJointLimits],
    /// The model.
    pub model: &'a Model,
    /// The links' inertias (none, or one per joint).
    pub inertias: &'a [WireInertia],
    /// One per joint.
    pub joints: &'a [JointSetup],
    /// The gains.
    pub gains: &'a Gains,
}

/// Variant indices of the commands a record holds (the protocol's, pinned by the
/// golden-byte tests).
mod index {
    pub const SET_MODEL: u8 = 3;
    pub const SET_GAINS: u8 = 12;
    pub const SET_INERTIAS: u8 = 18;
    pub const SET_HARD_LIMITS: u8 = 22;
    pub const SET_JOINT_SETUP: u8 = 24;
}

/// Writes the configuration as its stored record: the format ([`CONFIG_FORMAT`], a
/// little-endian `u16`), then the commissioning commands that recreate it, each in its
/// protocol encoding — `SetHardLimits`, `SetModel`, `SetInertias`, one `SetJointSetup`
/// per joint, `SetGains` — in the order a boot replays them ([`RecordCommands`]).
/// A stored configuration is therefore checked at boot by the very handlers that check
/// it when it arrives over the link. Returns the record's length.
///
/// # Errors
/// [`RecordError::TooLong`] when `buf` is too small.
pub fn encode_record(c: &ConfigParts<'_>, buf: &mut [u8]) -> Result<usize, RecordError> {
    let mut w = RecordWriter { buf, at: 0 };
    w.bytes(&CONFIG_FORMAT.to_le_bytes())?;
    w.command(index::SET_HARD_LIMITS, &[], c.hard_limits)?;
    w.command(index::SET_MODEL, &[], c.model)?;
    w.command(index::SET_INERTIAS, &[], c.inertias)?;
    for (j, s) in c.joints.iter().enumerate() {
        let joint = u8::try_from(j).map_err(|_| RecordError::TooLong)?;
        w.command(index::SET_JOINT_SETUP, &[joint], s)?;
    }
    w.command(index::SET_GAINS, &[], c.gains)?;
    Ok(w.at)
}

struct RecordWriter<'b> {
    buf: &'b mut [u8],
    at: usize,
}

impl RecordWriter<'_> {
    fn bytes(&mut self, b: &[u8]) -> Result<(), RecordError> {
        let end = self.at.checked_add(b.len()).ok_or(RecordError::TooLong)?;
        self.buf
            .get_mut(self.at..end)
            .ok_or(RecordError::TooLong)?
            .copy_from_slice(b);
        self.at = end;
        Ok(())
    }

    /// One command: its variant index, `head` (fields before the value), the value.
    fn command<T: Serialize + ?Sized>(
        &mut self,
        variant: u8,
        head: &[u8],
        value: &T,
    ) -> Result<(), RecordError> {
        self.bytes(&[variant])?;
        self.bytes(head)?;
        let rest = self.buf.get_mut(self.at..).ok_or(RecordError::TooLong)?;
        let n = postcard::to_slice(value, rest)
            .map_err(|_| RecordError::TooLong)?
            .len();
        self.at += n;
        Ok(())
    }
}

/// The commands of a stored record, in order (see [`encode_record`]), after its
/// format was checked.
#[derive(Clone, Debug)]
pub struct RecordCommands<'b> {
    rest: &'b [u8],
}

impl<'b> RecordCommands<'b> {
    /// The commands of `record`.
    ///
    /// # Errors
    /// [`RecordError::Format`] for a record of another format,
    /// [`RecordError::Undecodable`] for one too short to have one.
    pub fn new(record: &'b [u8]) -> Result<Self, RecordError> {
        let (f, rest) = record.split_at_checked(2).ok_or(RecordError::Undecodable)?;
        let format = u16::from_le_bytes([
            f.first().copied().unwrap_or(0),
            f.get(1).copied().unwrap_or(0),
        ]);
        if format != CONFIG_FORMAT {
            return Err(RecordError::Format { found: format });
        }
        Ok(Self { rest })
    }
}

impl Iterator for RecordCommands<'_> {
    type Item = Result<Command, RecordError>;

    /// The next command; an undecodable one (or one a record does not hold) ends the
    /// iteration with [`RecordError::Undecodable`].
    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        match postcard::take_from_bytes::<Command>(self.rest) {
            Ok((c, rest)) if is_record_command(&c) => {
                self.rest = rest;
                Some(Ok(c))
            }
            _ => {
                self.rest = &[];
                Some(Err(RecordError::Undecodable))
            }
        }
    }
}

/// The commands a record may hold: the configuration's setters, nothing that moves.
fn is_record_command(c: &Command) -> bool {
    matches!(
        c,
        Command::SetHardLimits { .. }
            | Command::SetModel(_)
            | Command::SetInertias { .. }
            | Command::SetJointSetup { .. }
            | Command::SetGains(_)
    )
}

impl DeviceConfig {
    /// The configuration's parts.
    #[must_use]
    pub fn parts(&self) -> ConfigParts<'_> {
        ConfigParts {
            hard_limits: &self.hard_limits,
            model: &self.model,
            inertias: &self.inertias,
            joints: &self.joints,
            gains: &self.gains,
        }
    }

    /// The record's bytes ([`encode_record`]) in `buf`.
    ///
    /// # Errors
    /// [`RecordError::TooLong`] when `buf` is too small.
    pub fn encode<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], RecordError> {
        let n = encode_record(&self.parts(), buf)?;
        buf.get_mut(..n).ok_or(RecordError::TooLong)
    }

    /// The configuration in a record.
    ///
    /// # Errors
    /// [`RecordError::Undecodable`] for bytes that are not a record of this format
    /// (or one missing a part, or with a joint setup out of order), or
    /// [`RecordError::Format`] for another format.
    pub fn decode(bytes: &[u8]) -> Result<Self, RecordError> {
        let mut hard = None;
        let mut model = None;
        let mut inertias = None;
        let mut joints = Vec::new();
        let mut gains = None;
        for c in RecordCommands::new(bytes)? {
            match c? {
                Command::SetHardLimits { limits } => hard = Some(limits),
                Command::SetModel(m) => model = Some(m),
                Command::SetInertias { links } => inertias = Some(links),
                Command::SetJointSetup { joint, setup } => {
                    if usize::from(joint) != joints.len() {
                        return Err(RecordError::Undecodable);
                    }
                    joints.push(setup).map_err(|_| RecordError::Undecodable)?;
                }
                Command::SetGains(g) => gains = Some(g),
                _ => return Err(RecordError::Undecodable),
            }
        }
        match (hard, model, inertias, gains) {
            (Some(hard_limits), Some(model), Some(inertias), Some(gains)) => Ok(Self {
                format: CONFIG_FORMAT,
                model,
                inertias,
                hard_limits,
                joints,
                gains,
            }),
            _ => Err(RecordError::Undecodable),
        }
    }

    /// The configuration's hash ([`ConfigStatus::hash`]): CRC-32C of its record
    /// (0 for one that does not encode).
    #[must_use]
    pub fn hash(&self) -> u32 {
        let mut buf = [0u8; MAX_CONFIG_RECORD];
        self.encode(&mut buf)
            .map_or(0, |b| crate::frame::CRC32C.checksum(b))
    }
}
