//! The configuration in force as its stored record and back: what a save stores and a
//! boot loads. The record is the commissioning commands that recreate the
//! configuration ([`chasles_wire::encode_record`]); a boot replays them through the
//! command handler, so a stored configuration is checked exactly as one sent over the
//! link, and one that does not fit this board leaves it unconfigured.

use chasles_core::JointLimits;
use chasles_wire::frame::CRC32C;
use chasles_wire::{
    encode_record, inertias_to_wire, Command, ConfigParts, DeviceConfig, Model, RecordCommands,
    RecordError, Refusal, WireJointLimits, CONFIG_FORMAT, MAX_CONFIG_RECORD, MAX_JOINTS,
};

use super::commissioning::Persist;
use super::{index_u8, Controller};
use crate::calibration::Calibration;

/// Why a stored configuration was not installed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordFault {
    /// The record is not one this firmware reads (format, encoding).
    Record(RecordError),
    /// One of its commands was refused: the configuration does not fit this board.
    Refused(Refusal),
}

/// Hard limits from the wire, `N` of them.
pub(super) fn hard_from_wire<const N: usize>(
    limits: &[WireJointLimits],
) -> Result<[JointLimits<f32>; N], Refusal> {
    if limits.len() != N {
        return Err(Refusal::WrongJointCount {
            expected: index_u8(N),
            got: index_u8(limits.len()),
        });
    }
    Ok(core::array::from_fn(|j| {
        limits
            .get(j)
            .map_or(JointLimits::unlimited(), |l| JointLimits {
                lower: l.lower,
                upper: l.upper,
                velocity: l.velocity,
                acceleration: l.acceleration,
                jerk: l.jerk,
            })
    }))
}

impl<const N: usize> Controller<N> {
    /// The hard limits on the wire (`GetHardLimits`, the record).
    pub(super) fn hard_limits_wire(&self) -> heapless::Vec<WireJointLimits, MAX_JOINTS> {
        self.model
            .hard_limits()
            .iter()
            .map(WireJointLimits::from_limits)
            .collect()
    }

    /// The configuration in force as a record (what `SaveConfig` stores).
    #[must_use]
    pub fn config_record(&self) -> DeviceConfig {
        let hard = self.hard_limits_wire();
        let mut joints = heapless::Vec::new();
        for s in self.comm.setups() {
            let _ = joints.push(*s);
        }
        DeviceConfig {
            format: CONFIG_FORMAT,
            model: Model::from_chain(self.model.chain()),
            inertias: self
                .model
                .dynamics()
                .map(inertias_to_wire)
                .unwrap_or_default(),
            hard_limits: hard,
            joints,
            gains: self.model.gains(),
        }
    }

    /// The configuration in force as its record, in `buf` ([`chasles_wire::encode_record`]):
    /// its length.
    ///
    /// # Errors
    /// [`RecordError::TooLong`] when `buf` is too small.
    #[inline(never)]
    pub fn encode_config(&self, buf: &mut [u8]) -> Result<usize, RecordError> {
        let hard = self.hard_limits_wire();
        let inertias = self
            .model
            .dynamics()
            .map(inertias_to_wire)
            .unwrap_or_default();
        let gains = self.model.gains();
        let model = Model::from_chain(self.model.chain());
        encode_record(
            &ConfigParts {
                hard_limits: &hard,
                model: &model,
                inertias: &inertias,
                joints: self.comm.setups(),
                gains: &gains,
            },
            buf,
        )
    }

    /// The hash of the configuration in force ([`chasles_wire::ConfigStatus::hash`]):
    /// CRC-32C of its record.
    #[must_use]
    pub fn config_hash(&self) -> u32 {
        let mut buf = [0u8; MAX_CONFIG_RECORD];
        match self.encode_config(&mut buf) {
            Ok(n) => CRC32C.checksum(buf.get(..n).unwrap_or(&[])),
            Err(_) => 0,
        }
    }

    /// Installs a stored configuration: replays its commands through the command
    /// handler, unconfigured meanwhile (so the commissioning commands are taken), and
    /// is configured when every one was taken.
    ///
    /// # Errors
    /// The record's own error, or the refusal of its first command that does not fit
    /// this board; the device then stays unconfigured.
    pub fn apply_record(&mut self, record: &[u8]) -> Result<(), RecordFault> {
        self.comm.set_configured(false);
        // Every part once, and a setup for each joint in order: a record missing one
        // is not a configuration.
        let (mut parts, mut joints) = (0u8, 0usize);
        for c in RecordCommands::new(record).map_err(RecordFault::Record)? {
            let c = c.map_err(RecordFault::Record)?;
            let part = match &c {
                Command::SetHardLimits { .. } => 1,
                Command::SetModel(_) => 2,
                Command::SetInertias { .. } => 4,
                Command::SetGains(_) => 8,
                Command::SetJointSetup { joint, .. } if usize::from(*joint) == joints => {
                    joints += 1;
                    0
                }
                _ => return Err(RecordFault::Record(RecordError::Undecodable)),
            };
            parts |= part;
            self.handle(c).map_err(RecordFault::Refused)?;
        }
        if parts != 0b1111 || joints != N {
            return Err(RecordFault::Record(RecordError::Undecodable));
        }
        self.comm.set_configured(true);
        Ok(())
    }

    /// Installs a whole configuration (its record, [`Controller::apply_record`]).
    ///
    /// # Errors
    /// As [`Controller::apply_record`].
    pub fn apply_config(&mut self, c: &DeviceConfig) -> Result<(), RecordFault> {
        let mut buf = [0u8; MAX_CONFIG_RECORD];
        let bytes = c.encode(&mut buf).map_err(RecordFault::Record)?;
        self.apply_record(bytes)
    }

    /// Starts unconfigured (a board with storage that holds no valid configuration):
    /// every motion is refused until the device is commissioned and saved.
    pub fn set_unconfigured(&mut self) {
        self.comm.set_configured(false);
    }

    /// Whether a configuration is in force.
    #[must_use]
    pub fn configured(&self) -> bool {
        self.comm.configured()
    }

    /// Tells the controller the board has storage, holding a record of hash `saved`.
    pub fn set_storage(&mut self, saved: Option<u32>) {
        self.comm.set_storage(true, saved);
    }

    /// The storage operation asked for (by `SaveConfig` or `FactoryReset`), once: the
    /// run loop carries it out and reports it with [`Controller::persist_done`].
    pub fn take_persist(&mut self) -> Option<Persist> {
        self.comm.take_pending()
    }

    /// The outcome of `op`: `Ok(hash)` of the stored record after a save (`None` after an
    /// erase). After a successful erase the device is unconfigured at once (every motion
    /// refused) and boots with the board's built-in configuration at its next reset;
    /// the configuration in RAM stays, so a save commissions it again.
    pub fn persist_done(&mut self, op: Persist, result: Result<Option<u32>, ()>) {
        self.comm.done(op, result);
        if op == Persist::Erase && result.is_ok() {
            self.comm.set_configured(false);
        }
    }

    /// The loop resumes at `tick` after blocking (a flash erase with the drives
    /// disabled): the ticks in between are not counted as missed.
    pub fn resume_at(&mut self, tick: u32) {
        self.health.resume_at(tick);
    }

    /// Which joints are ready (bit per joint).
    #[must_use]
    pub fn ready(&self) -> u16 {
        self.comm.ready()
    }

    /// Joint `j` finished homing with raw count `raw` at its switch: its zero makes that
    /// count read the switch position.
    pub(super) fn apply_homed(&mut self, j: usize, raw: i32) {
        let Some(s) = self.comm.setup(j).copied() else {
            return;
        };
        let zero = Calibration::zero_for(&s.drive, raw, s.homing.switch_position);
        self.comm.set_zero(j, zero, false);
        self.model.set_ready(self.comm.ready());
    }

    /// A storage operation may start: drives disabled, storage present, none running.
    pub(super) fn request_persist(&mut self, op: Persist) -> Result<(), Refusal> {
        self.drives_disabled()?;
        self.comm.request(op)
    }
}
