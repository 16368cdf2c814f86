//! The configuration in force as one record ([`DeviceConfig`]) and back: what a save
//! stores and a boot loads. Loading checks the whole
//! record before it installs any of it: a record that does not fit this board leaves
//! the controller as it was.

use chasles_core::JointLimits;
use chasles_wire::{
    dynamics_from_wire, inertias_to_wire, DeviceConfig, JointSetup, Model, Refusal,
    WireJointLimits, CONFIG_FORMAT,
};

use super::commissioning::{check_setup, Persist};
use super::config::check_gains;
use super::{index_u8, Controller};
use crate::calibration::Calibration;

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

fn hard_to_wire(l: &JointLimits<f32>) -> WireJointLimits {
    WireJointLimits {
        lower: l.lower,
        upper: l.upper,
        velocity: l.velocity,
        acceleration: l.acceleration,
        jerk: l.jerk,
    }
}

impl<const N: usize> Controller<N> {
    /// The configuration in force as a record (what `SaveConfig` stores).
    #[must_use]
    pub fn config_record(&self) -> DeviceConfig {
        let mut hard = heapless::Vec::new();
        for l in self.model.hard_limits() {
            let _ = hard.push(hard_to_wire(l));
        }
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

    /// Installs a whole configuration (a record loaded at boot, or the factory one),
    /// after checking all of it: the hard limits, the model within them, the inertias,
    /// every joint's setup, the gains. The device is configured afterwards.
    ///
    /// # Errors
    /// The first part that does not fit this board; nothing is changed.
    pub fn apply_config(&mut self, c: &DeviceConfig) -> Result<(), Refusal> {
        let hard = hard_from_wire::<N>(&c.hard_limits)?;
        self.model
            .check_hard(&hard)
            .map_err(Refusal::InvalidModel)?;
        let chain = c
            .model
            .to_chain::<f32, N>()
            .map_err(Refusal::InvalidModel)?;
        let mut model = self.model.clone();
        model.set_hard_limits(hard);
        model
            .check_against_hard(&chain)
            .map_err(Refusal::InvalidModel)?;
        let dynamics = if c.inertias.is_empty() {
            None
        } else {
            Some(dynamics_from_wire(chain, &c.inertias).map_err(Refusal::InvalidModel)?)
        };
        if c.joints.len() != N {
            return Err(Refusal::WrongJointCount {
                expected: index_u8(N),
                got: index_u8(c.joints.len()),
            });
        }
        let setups: [JointSetup; N] =
            core::array::from_fn(|j| c.joints.get(j).copied().unwrap_or(JointSetup::DIRECT));
        for (j, (s, h)) in setups.iter().zip(hard.iter()).enumerate() {
            if !check_setup(s, h) {
                return Err(Refusal::InvalidSetup { joint: index_u8(j) });
            }
        }
        check_gains(&c.gains)?;
        self.motion.model_change_allowed()?;
        model.set_chain(chain);
        model.set_gains(c.gains);
        model.set_dynamics(dynamics, self.health.positions());
        self.model = model;
        self.comm.set_setups(&setups);
        self.model.set_ready(self.comm.ready());
        self.comm.set_configured(true);
        Ok(())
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
