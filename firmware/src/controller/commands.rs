//! Serving one command: validation first (a refused command changes nothing), then the
//! change of mode or setting, through the part that owns it.

use chasles_core::Joints;
use chasles_wire::{
    dynamics_from_wire, inertias_to_wire, joints_from_wire, Command, Fault, Model, MotionScale,
    Param, Refusal, Reply, WireInertia, WirePose,
};

use super::config::{
    check_gains, check_jog, check_scale, check_tolerance, in_range, telemetry_period_ok,
    watchdog_ok,
};
use super::{index_u8, Controller};

impl<const N: usize> Controller<N> {
    fn joint_target(&self, target: &chasles_wire::JointVec) -> Result<Joints<f32, N>, Refusal> {
        let t: Joints<f32, N> = joints_from_wire(target)?;
        if let Some(j) = self
            .model
            .limits()
            .iter()
            .zip(t.iter())
            .position(|(l, x)| !l.contains(*x))
        {
            return Err(Refusal::JointOutOfLimits { joint: index_u8(j) });
        }
        Ok(t)
    }

    fn motion_allowed(&self) -> Result<(), Refusal> {
        self.motion.motion_allowed(self.health.started())
    }

    /// Serves one command (what a request frame gets answered with). A refused command
    /// changes nothing.
    ///
    /// # Errors
    /// The [`Refusal`] naming why the command was refused.
    #[inline(never)]
    pub fn handle(&mut self, cmd: Command) -> Result<Reply, Refusal> {
        match cmd {
            Command::Ping { nonce } => Ok(Reply::Pong { nonce }),
            Command::GetInfo => Ok(Reply::Info(self.info())),
            Command::GetModel => Ok(Reply::Model(Model::from_chain(self.model.chain()))),
            Command::GetHardLimits
            | Command::SetHardLimits { .. }
            | Command::GetJointSetup { .. }
            | Command::SetJointSetup { .. }
            | Command::SaveConfig
            | Command::FactoryReset
            | Command::Home { .. }
            | Command::CalibrateZero { .. }
            | Command::ConfirmPose { .. }
            | Command::GetRaw => Err(Refusal::UnknownCommand),
            Command::SetModel(m) => self.set_model(&m),
            Command::GetState => Ok(Reply::State(self.telemetry())),
            Command::MoveJoints { target } => {
                let t = self.joint_target(&target)?;
                self.motion_allowed()?;
                let (m, mut cx) = self.split();
                let (move_id, _) = m.move_joints(&mut cx, t, &MotionScale::FULL)?;
                Ok(Reply::MoveStarted { move_id })
            }
            Command::MoveJointsScaled { target, scale } => {
                let t = self.joint_target(&target)?;
                check_scale(&scale)?;
                self.motion_allowed()?;
                let (m, mut cx) = self.split();
                let (move_id, duration) = m.move_joints(&mut cx, t, &scale)?;
                Ok(Reply::MovePlanned { move_id, duration })
            }
            Command::MoveToPose { target, tolerance } => {
                check_tolerance(&tolerance)?;
                let g = target.to_pose::<f32>()?;
                self.motion_allowed()?;
                let (m, mut cx) = self.split();
                let (move_id, _) = m.move_line(&mut cx, g, tolerance, &MotionScale::FULL)?;
                Ok(Reply::MoveStarted { move_id })
            }
            Command::MoveLine {
                target,
                tolerance,
                scale,
            } => {
                check_tolerance(&tolerance)?;
                check_scale(&scale)?;
                let g = target.to_pose::<f32>()?;
                self.motion_allowed()?;
                let (m, mut cx) = self.split();
                let (move_id, duration) = m.move_line(&mut cx, g, tolerance, &scale)?;
                Ok(Reply::MovePlanned { move_id, duration })
            }
            Command::Jog {
                twist,
                frame,
                duration_ms,
            } => {
                let t = check_jog(&twist, duration_ms, &self.model.config().cartesian)?;
                self.motion_allowed()?;
                let frame = frame.into();
                let until = self
                    .health
                    .now()
                    .wrapping_add(self.model.ms_to_ticks(duration_ms));
                let (m, mut cx) = self.split();
                let move_id = m.jog(&mut cx, t, frame, until);
                Ok(Reply::MoveStarted { move_id })
            }
            Command::Stop => {
                let (m, mut cx) = self.split();
                m.stop(&mut cx);
                Ok(Reply::Done)
            }
            Command::EStop => {
                let (m, mut cx) = self.split();
                m.enter_fault(&mut cx, Fault::EStop);
                Ok(Reply::Done)
            }
            Command::ClearFault { fault } => self.motion.clear_fault(fault),
            // Fed by the link when the frame arrived (every control command feeds the
            // watchdog); nothing else to do.
            Command::Heartbeat => Ok(Reply::Done),
            Command::GetGains => Ok(Reply::Gains(self.model.gains())),
            Command::SetGains(g) => {
                check_gains(&g)?;
                self.motion.gains_change_allowed()?;
                self.model.set_gains(g);
                Ok(Reply::Done)
            }
            Command::SetTelemetry { period_ticks } => {
                in_range(telemetry_period_ok(period_ticks), Param::TelemetryPeriod)?;
                self.model.set_telemetry_period(period_ticks);
                self.session.restart_telemetry(period_ticks);
                Ok(Reply::Done)
            }
            Command::SetWatchdog { timeout_ms } => {
                in_range(watchdog_ok(timeout_ms), Param::WatchdogTimeout)?;
                self.model.set_watchdog(timeout_ms);
                Ok(Reply::Done)
            }
            Command::ComputeFk { joints } => {
                let q: Joints<f32, N> = joints_from_wire(&joints)?;
                Ok(Reply::Fk(WirePose::from_pose(&self.model.chain().fk(&q))))
            }
            Command::SetInertias { links } => self.set_inertias(&links),
            Command::GetInertias => Ok(Reply::Inertias {
                links: self
                    .model
                    .dynamics()
                    .map(inertias_to_wire)
                    .unwrap_or_default(),
            }),
        }
    }

    #[inline(never)]
    fn set_model(&mut self, m: &Model) -> Result<Reply, Refusal> {
        let chain = m.to_chain::<f32, N>().map_err(Refusal::InvalidModel)?;
        self.model
            .check_against_hard(&chain)
            .map_err(Refusal::InvalidModel)?;
        self.motion.take_model_upload()?;
        self.model.set_chain(chain);
        Ok(Reply::Done)
    }

    /// Validates and installs the links' inertias (none: clears them).
    #[inline(never)]
    fn set_inertias(&mut self, links: &[WireInertia]) -> Result<Reply, Refusal> {
        let dynamics = if links.is_empty() {
            None
        } else {
            Some(dynamics_from_wire(*self.model.chain(), links).map_err(Refusal::InvalidModel)?)
        };
        self.motion.model_change_allowed()?;
        self.model.set_dynamics(dynamics, self.health.positions());
        Ok(Reply::Done)
    }
}
