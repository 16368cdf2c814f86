//! Commissioning: what makes the board this arm beyond the model — each joint's drive
//! calibration and homing ([`JointSetup`]), which joints are ready (homed, calibrated
//! or confirmed), whether a configuration is in force at all, and the storage's state
//! (a save or factory reset asked for, done, failed).
//!
//! The rules it answers for the command handler:
//! - an unconfigured device refuses every motion ([`Refusal::Unconfigured`]);
//! - until every joint is ready, moves are refused ([`Refusal::NotHomed`]) and jogs run
//!   at [`REDUCED_SPEED`] of the limits, with the unready joints' position limits off
//!   (their positions are not known yet);
//! - commissioning commands need the drives disabled (the e-stop latched, or the device
//!   unconfigured).

use chasles_core::JointLimits;
use chasles_wire::{DriveKind, HomingMethod, JointSetup, Refusal};

use super::all_joints_mask;
use crate::calibration::Calibration;

/// The fraction of the limits jogs run at until every joint is ready.
pub const REDUCED_SPEED: f32 = 0.1;

/// A storage operation the run loop carries out for the controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Persist {
    /// Write the configuration in force ([`Controller::config_record`](super::Controller::config_record)).
    Save,
    /// Erase the stored configuration (factory reset).
    Erase,
}

/// See the module docs.
#[derive(Clone, Debug)]
pub(super) struct Commissioning<const N: usize> {
    setups: [JointSetup; N],
    /// Bit `i`: joint `i`'s position is known.
    ready: u16,
    /// Bit `i`: joint `i`'s position was confirmed by the operator, not measured.
    assumed: u16,
    configured: bool,
    storage: bool,
    saved: Option<u32>,
    pending: Option<Persist>,
    busy: bool,
    failed: bool,
    /// The drives must be given the calibration again (see [`Commissioning::take_dirty`]).
    dirty: bool,
}

impl<const N: usize> Commissioning<N> {
    /// Direct drives, every joint ready, configured (a board without storage whose
    /// configuration is built in), no storage.
    pub(super) fn new() -> Self {
        Self {
            setups: [JointSetup::DIRECT; N],
            ready: all_joints_mask(N),
            assumed: 0,
            configured: true,
            storage: false,
            saved: None,
            pending: None,
            busy: false,
            failed: false,
            dirty: true,
        }
    }

    pub(super) fn setups(&self) -> &[JointSetup; N] {
        &self.setups
    }

    pub(super) fn setup(&self, joint: usize) -> Option<&JointSetup> {
        self.setups.get(joint)
    }

    /// Installs `setup` for `joint` (checked by [`check_setup`]): ready only when its
    /// position is known without homing.
    pub(super) fn set_setup(&mut self, joint: usize, setup: JointSetup) {
        if let Some(s) = self.setups.get_mut(joint) {
            *s = setup;
            let bit = 1u16 << joint;
            self.assumed &= !bit;
            if known_at_boot(&setup) {
                self.ready |= bit;
            } else {
                self.ready &= !bit;
            }
            self.dirty = true;
        }
    }

    /// Joint `joint`'s zero is now `zero`: it reads true positions (homed or
    /// calibrated; `assumed` for an operator's confirmation).
    pub(super) fn set_zero(&mut self, joint: usize, zero: i32, assumed: bool) {
        if let Some(s) = self.setups.get_mut(joint) {
            s.drive.zero = zero;
            if s.homing.method == HomingMethod::Calibration {
                s.calibrated = true;
            }
            let bit = 1u16 << joint;
            self.ready |= bit;
            if assumed {
                self.assumed |= bit;
            } else {
                self.assumed &= !bit;
            }
            self.dirty = true;
        }
    }

    pub(super) fn ready(&self) -> u16 {
        self.ready
    }

    pub(super) fn assumed(&self) -> u16 {
        self.assumed
    }

    /// The joints not ready yet (bit per joint).
    pub(super) fn not_ready(&self) -> u16 {
        all_joints_mask(N) & !self.ready
    }

    pub(super) fn configured(&self) -> bool {
        self.configured
    }

    pub(super) fn set_configured(&mut self, on: bool) {
        self.configured = on;
    }

    /// Every joint's calibration, read in the window of `limits`.
    pub(super) fn calibrations(&self, limits: &[JointLimits<f32>; N]) -> [Calibration; N] {
        core::array::from_fn(|j| {
            let (s, l) = (self.setups.get(j), limits.get(j));
            match (s, l) {
                (Some(s), Some(l)) => Calibration::new(s.drive, l.lower, l.upper),
                _ => Calibration::default(),
            }
        })
    }

    /// True once after the setups changed: the drives get the calibration again.
    pub(super) fn take_dirty(&mut self) -> bool {
        core::mem::take(&mut self.dirty)
    }

    /// Asks for the calibration to be given to the drives again.
    pub(super) fn mark_dirty(&mut self) {
        self.dirty = true;
    }

    // ----- storage -----

    pub(super) fn set_storage(&mut self, present: bool, saved: Option<u32>) {
        self.storage = present;
        self.saved = saved;
    }

    /// Queues a storage operation (checked by the caller: drives disabled).
    pub(super) fn request(&mut self, op: Persist) -> Result<(), Refusal> {
        if !self.storage {
            return Err(Refusal::NoStorage);
        }
        if self.busy {
            return Err(Refusal::Busy);
        }
        self.pending = Some(op);
        self.busy = true;
        Ok(())
    }

    pub(super) fn take_pending(&mut self) -> Option<Persist> {
        self.pending.take()
    }

    /// The outcome of the operation the run loop carried out: `Ok(hash)` of what is
    /// stored now (`None` after an erase).
    pub(super) fn done(&mut self, op: Persist, result: Result<Option<u32>, ()>) {
        self.busy = false;
        match result {
            Ok(saved) => {
                self.failed = false;
                self.saved = saved;
                if op == Persist::Save {
                    self.configured = true;
                }
            }
            Err(()) => self.failed = true,
        }
    }

    pub(super) fn status(&self, hash: u32) -> chasles_wire::ConfigStatus {
        chasles_wire::ConfigStatus {
            configured: self.configured,
            hash,
            saved: self.saved,
            storage: self.storage,
            busy: self.busy,
            failed: self.failed,
        }
    }
}

/// A joint whose position is known at boot: a direct drive, or a calibrated absolute
/// encoder.
fn known_at_boot(s: &JointSetup) -> bool {
    match s.homing.method {
        HomingMethod::None => s.drive.kind == DriveKind::Direct,
        HomingMethod::Calibration => s.calibrated,
        HomingMethod::LimitSwitch | HomingMethod::AssumedPose => false,
    }
}

fn positive(x: f32) -> bool {
    x.is_finite() && x > 0.0
}

/// Whether `s` is a valid setup for a joint with hard limits `hard`: the drive can read
/// the joint's range ([`Calibration::fits`]), the homing suits the drive, and a switch
/// homing's speeds and bounds are positive, its seek at most [`REDUCED_SPEED`] of the
/// velocity limit and its re-seek no faster than its seek.
pub(super) fn check_setup(s: &JointSetup, hard: &JointLimits<f32>) -> bool {
    let h = &s.homing;
    let drive_ok = Calibration::fits(&s.drive, hard.lower, hard.upper);
    let method_ok = matches!(
        (s.drive.kind, h.method),
        (DriveKind::Direct, HomingMethod::None)
            | (
                DriveKind::AbsoluteEncoder,
                HomingMethod::Calibration | HomingMethod::AssumedPose
            )
            | (
                DriveKind::Stepper,
                HomingMethod::LimitSwitch | HomingMethod::AssumedPose
            )
    );
    let switch_ok = h.method != HomingMethod::LimitSwitch
        || (positive(h.seek_speed)
            && positive(h.slow_speed)
            && h.slow_speed <= h.seek_speed
            && h.seek_speed <= REDUCED_SPEED * hard.velocity * 1.000_001
            && positive(h.backoff)
            && positive(h.travel_limit)
            && h.switch_position.is_finite()
            && h.timeout_ms > 0);
    drive_ok && method_ok && switch_ok
}
