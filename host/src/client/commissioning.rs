//! Commissioning requests: the hard limits, each joint's drive and homing setup, saving
//! and resetting the stored configuration, homing, calibration and the raw readings;
//! and the whole [`DeviceConfig`] read and written part by part (the protocol has no
//! single command for it).
//!
//! The device accepts the commissioning writes (`SetHardLimits`, `SetJointSetup`,
//! `CalibrateZero`, `SaveConfig`, `FactoryReset`) only while the drives are disabled —
//! the e-stop latched, or the device unconfigured — and refuses them with
//! [`Refusal::DrivesEnabled`](chasles_wire::Refusal::DrivesEnabled) otherwise.

use std::time::{Duration, Instant};

use chasles_wire::{
    self as wire, Command, ConfigStatus, DeviceConfig, JointSetup, Refusal, Reply, WireJointLimits,
    CONFIG_FORMAT, MAX_JOINTS,
};

use super::{Channel, Client, ClientError};

/// How often [`Client::wait_config_idle`] reads the device's [`ConfigStatus`].
const CONFIG_POLL: Duration = Duration::from_millis(40);

impl<L: Channel> Client<L> {
    /// The hard limits, one per joint.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn hard_limits(&mut self) -> Result<Vec<WireJointLimits>, ClientError> {
        match self.request(Command::GetHardLimits)? {
            Reply::HardLimits { limits } => Ok(limits.to_vec()),
            r => Err(self.unexpected("GetHardLimits", &r)),
        }
    }

    /// Replaces the hard limits (one per joint); the device narrows the active model's
    /// limits to fit inside them.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `DrivesEnabled`, `WrongJointCount` or
    /// `InvalidModel`, or see [`request`](Self::request).
    pub fn set_hard_limits(&mut self, limits: &[WireJointLimits]) -> Result<(), ClientError> {
        let limits = heapless::Vec::from_slice(limits).map_err(|_| ClientError::TooMany {
            what: "hard limit list",
            got: limits.len(),
            max: MAX_JOINTS,
        })?;
        self.expect_done(Command::SetHardLimits { limits })
    }

    /// Joint `joint`'s drive calibration and homing.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `JointOutOfLimits` for a joint the device does not
    /// have, or see [`request`](Self::request).
    pub fn joint_setup(&mut self, joint: u8) -> Result<JointSetup, ClientError> {
        match self.request(Command::GetJointSetup { joint })? {
            Reply::JointSetup(s) => Ok(s),
            r => Err(self.unexpected("GetJointSetup", &r)),
        }
    }

    /// Replaces joint `joint`'s drive calibration and homing.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `DrivesEnabled` or `InvalidSetup`, or see
    /// [`request`](Self::request).
    pub fn set_joint_setup(&mut self, joint: u8, setup: &JointSetup) -> Result<(), ClientError> {
        self.expect_done(Command::SetJointSetup {
            joint,
            setup: *setup,
        })
    }

    /// Starts writing the configuration in force to storage; see
    /// [`wait_config_idle`](Self::wait_config_idle) for its end.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `DrivesEnabled`, `NoStorage` or `Busy`, or see
    /// [`request`](Self::request).
    pub fn save_config(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::SaveConfig)
    }

    /// Starts erasing the stored configuration (the device returns to its factory one,
    /// unconfigured); see [`wait_config_idle`](Self::wait_config_idle) for its end.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `DrivesEnabled`, `NoStorage` or `Busy`, or see
    /// [`request`](Self::request).
    pub fn factory_reset(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::FactoryReset)
    }

    /// Reads the device's [`ConfigStatus`] until no save or reset is in progress (or
    /// `timeout` passes: then the last status read, still busy).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn wait_config_idle(&mut self, timeout: Duration) -> Result<ConfigStatus, ClientError> {
        let start = Instant::now();
        loop {
            let status = self.get_info()?.config;
            if !status.busy || start.elapsed() >= timeout {
                return Ok(status);
            }
            std::thread::sleep(CONFIG_POLL);
        }
    }

    /// Starts homing `joint` by its limit switch (`None`: every limit-switch joint, one
    /// after the other); the move id. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `Unconfigured`, `NoHoming` or `Faulted`, or see
    /// [`request`](Self::request).
    pub fn home(&mut self, joint: Option<u8>) -> Result<u32, ClientError> {
        self.expect_move(Command::Home { joint })
    }

    /// Makes joint `joint`'s present raw reading its position `position` (the arm held
    /// at a reference pose, the drives disabled) and marks it calibrated.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `DrivesEnabled` or `InvalidSetup`, or see
    /// [`request`](Self::request).
    pub fn calibrate_zero(&mut self, joint: u8, position: f32) -> Result<(), ClientError> {
        self.expect_done(Command::CalibrateZero { joint, position })
    }

    /// Tells the device the arm is at `positions` (one per joint): the assumed-pose
    /// joints take their position from it.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `WrongJointCount`, `NotFinite` or
    /// `JointOutOfLimits`, or see [`request`](Self::request).
    pub fn confirm_pose(&mut self, positions: &[f32]) -> Result<(), ClientError> {
        let positions = Self::joint_vec(positions)?;
        self.expect_done(Command::ConfirmPose { positions })
    }

    /// Each drive's raw count (0 for direct drives).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn raw(&mut self) -> Result<Vec<i32>, ClientError> {
        match self.request(Command::GetRaw)? {
            Reply::Raw { counts } => Ok(counts.to_vec()),
            r => Err(self.unexpected("GetRaw", &r)),
        }
    }

    /// The whole configuration in force, assembled from the model, the inertias, the
    /// gains, the hard limits and each joint's setup.
    ///
    /// # Errors
    /// See [`request`](Self::request); [`ClientError::UnexpectedReply`] when the parts
    /// disagree on the number of joints.
    pub fn read_config(&mut self) -> Result<DeviceConfig, ClientError> {
        let model = self.model()?;
        let inertias = self.inertias()?;
        let gains = self.gains()?;
        let hard = self.hard_limits()?;
        let dof = model.limits.len();
        if hard.len() != dof {
            return Err(ClientError::UnexpectedReply {
                command: "GetHardLimits",
                seq: self.seq,
                got: "HardLimits with another number of joints than the model",
            });
        }
        let mut joints = heapless::Vec::new();
        for j in 0..dof {
            let j = u8::try_from(j).unwrap_or(u8::MAX);
            // `dof` ≤ MAX_JOINTS: the model's own vector holds no more.
            let _ = joints.push(self.joint_setup(j)?);
        }
        Ok(DeviceConfig {
            format: CONFIG_FORMAT,
            model,
            inertias: wire::WireInertias::from_slice(&inertias).unwrap_or_default(),
            hard_limits: heapless::Vec::from_slice(&hard).unwrap_or_default(),
            joints,
            gains,
        })
    }

    /// Writes a whole configuration, part by part: the hard limits, the model, the
    /// inertias (when it has any), each joint's setup, the gains (a joint whose present
    /// setup does not fit the new hard limits is set up first). Nothing is saved:
    /// [`save_config`](Self::save_config) does that. A refusal stops the writing where
    /// it happened (the parts before it are written).
    ///
    /// # Errors
    /// As the requests named.
    pub fn write_config(&mut self, config: &DeviceConfig) -> Result<(), ClientError> {
        // The device checks each joint's setup against the hard limits: new limits that
        // a joint's present setup does not fit (an encoder's range past one turn) are
        // refused naming it. That joint gets its new setup first — or, when that does
        // not fit the present limits either, a direct drive (valid with any limits)
        // until the setups are written below.
        let mut tries = 0;
        loop {
            match self.set_hard_limits(&config.hard_limits) {
                Err(ClientError::Refused {
                    error: Refusal::InvalidSetup { joint },
                    ..
                }) if tries < MAX_JOINTS => {
                    tries += 1;
                    let setup = config
                        .joints
                        .get(usize::from(joint))
                        .copied()
                        .unwrap_or(JointSetup::DIRECT);
                    match self.set_joint_setup(joint, &setup) {
                        Err(ClientError::Refused {
                            error: Refusal::InvalidSetup { .. },
                            ..
                        }) => self.set_joint_setup(joint, &JointSetup::DIRECT)?,
                        r => r?,
                    }
                }
                r => break r?,
            }
        }
        self.set_model(&config.model)?;
        if !config.inertias.is_empty() {
            self.set_inertias(&config.inertias)?;
        }
        for (j, setup) in config.joints.iter().enumerate() {
            self.set_joint_setup(u8::try_from(j).unwrap_or(u8::MAX), setup)?;
        }
        self.set_gains(&config.gains)
    }
}
