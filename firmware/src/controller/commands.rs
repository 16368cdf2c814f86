//! Serving one command: validation first (a refused command changes nothing, but for a
//! refused stream target, which still counts as seen), then the change of mode or
//! setting, through the part that owns it.

use chasles_core::Joints;
use chasles_wire::{
    dynamics_from_wire, inertias_to_wire, joints_from_wire, Command, Fault, Model, MotionScale,
    Param, Refusal, Reply, WireInertia, WirePose,
};

use super::commissioning::{check_setup, Persist};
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

    /// A stream target: finite, one per joint, clamped to the position limits (bit per
    /// joint clamped).
    fn clamped_target(
        &self,
        target: &chasles_wire::JointVec,
    ) -> Result<(Joints<f32, N>, u16), Refusal> {
        let mut t: Joints<f32, N> = joints_from_wire(target)?;
        let mut clamped = 0u16;
        for (j, (x, l)) in t.iter_mut().zip(self.model.limits().iter()).enumerate() {
            let c = x.max(l.lower).min(l.upper);
            if c != *x {
                clamped |= 1 << j;
                *x = c;
            }
        }
        Ok((t, clamped))
    }

    /// A program segment, checked as the move it makes would be, with its blend
    /// tolerance in `[0, MAX_BLEND]`.
    fn program_segment(
        &self,
        s: &chasles_wire::ProgramSegment,
    ) -> Result<super::motion::Segment<N>, Refusal> {
        check_scale(&s.scale)?;
        if !s.blend.is_finite() {
            return Err(Refusal::NotFinite);
        }
        in_range(
            (0.0..=chasles_wire::MAX_BLEND).contains(&s.blend),
            Param::BlendTolerance,
        )?;
        let goal = match &s.target {
            chasles_wire::SegmentTarget::Joints(t) => {
                super::motion::Goal::Joints(self.joint_target(t)?)
            }
            chasles_wire::SegmentTarget::Line { target, tolerance } => {
                check_tolerance(tolerance)?;
                super::motion::Goal::Line {
                    target: target.to_pose::<f32>()?,
                    tolerance: *tolerance,
                }
            }
        };
        Ok(super::motion::Segment {
            goal,
            scale: s.scale,
            blend: s.blend,
        })
    }

    /// A stream's scale and deadline, checked; the deadline in ticks.
    fn stream_deadline(&self, scale: &MotionScale, deadline_ms: u16) -> Result<u32, Refusal> {
        check_scale(scale)?;
        in_range(
            (chasles_wire::MIN_STREAM_DEADLINE_MS..=chasles_wire::MAX_JOG_MS)
                .contains(&deadline_ms),
            Param::StreamDeadline,
        )?;
        Ok(self.model.ms_to_ticks(deadline_ms))
    }

    /// Whether target `stream_seq` of a stream may be taken: a move may start and the
    /// target is admitted (a fault is named first; a target of a stream that ended is
    /// told so rather than `Busy` while the stop ramps).
    fn stream_allowed(&mut self, stream_seq: u32) -> Result<(), Refusal> {
        let admitted = self.motion.stream_admit(stream_seq);
        match self.motion_allowed() {
            Err(Refusal::Busy) => admitted.and(Err(Refusal::Busy)),
            other => other.and(admitted),
        }
    }

    /// Whether a move may start: configured, every joint ready, not faulted or busy.
    fn motion_allowed(&self) -> Result<(), Refusal> {
        self.jog_allowed()?;
        match self.comm.not_ready() {
            0 => Ok(()),
            joints => Err(Refusal::NotHomed { joints }),
        }
    }

    /// Whether a jog (or a homing) may start: configured, not faulted or busy. Joints
    /// not ready run at reduced speed (the guard's limits).
    fn jog_allowed(&self) -> Result<(), Refusal> {
        if !self.comm.configured() {
            return Err(Refusal::Unconfigured);
        }
        self.motion.motion_allowed(self.health.started())
    }

    /// Commissioning needs the drives disabled: the e-stop latched, or unconfigured.
    pub(super) fn drives_disabled(&self) -> Result<(), Refusal> {
        if self.fault() == Some(Fault::EStop) || !self.comm.configured() {
            Ok(())
        } else {
            Err(Refusal::DrivesEnabled)
        }
    }

    fn joint_index(&self, joint: u8) -> Result<usize, Refusal> {
        let j = usize::from(joint);
        if j < N {
            Ok(j)
        } else {
            Err(Refusal::JointOutOfLimits { joint })
        }
    }

    /// Serves one command (what a request frame gets answered with). A refused command
    /// changes nothing.
    ///
    /// # Errors
    /// The [`Refusal`] naming why the command was refused.
    #[inline(never)]
    pub fn handle(&mut self, cmd: Command) -> Result<Reply, Refusal> {
        // Two functions of their own, so that the stack a motion command takes (the
        // deepest: a re-plan) does not hold the frames of the other commands' replies
        // and checks too.
        match cmd {
            Command::MoveJoints { .. }
            | Command::MoveJointsScaled { .. }
            | Command::MoveToPose { .. }
            | Command::MoveLine { .. }
            | Command::Jog { .. }
            | Command::JogRenew { .. }
            | Command::StreamJoints { .. }
            | Command::StreamPose { .. }
            | Command::ProgramRun { .. } => self.handle_motion(cmd),
            _ => self.handle_other(cmd),
        }
    }

    /// The commands that start or change a motion.
    #[inline(never)]
    fn handle_motion(&mut self, cmd: Command) -> Result<Reply, Refusal> {
        match cmd {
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
            }
            | Command::JogRenew {
                twist,
                frame,
                duration_ms,
                ..
            } => {
                let t = check_jog(&twist, duration_ms, &self.model.config().cartesian)?;
                if let Command::JogRenew { move_id, .. } = cmd {
                    // Only the jog it names, still running: a stop (anyone's), a
                    // fault, the deadline or another move ended it for good.
                    if !self.motion.jog_running(move_id) {
                        return Err(Refusal::JogEnded);
                    }
                }
                self.jog_allowed()?;
                let frame = frame.into();
                let until = self
                    .health
                    .now()
                    .wrapping_add(self.model.ms_to_ticks(duration_ms));
                let (m, mut cx) = self.split();
                let move_id = m.jog(&mut cx, t, frame, until);
                Ok(Reply::MoveStarted { move_id })
            }
            Command::StreamJoints {
                stream_seq,
                target,
                scale,
                deadline_ms,
            } => {
                let deadline = self.stream_deadline(&scale, deadline_ms)?;
                let (t, clamped) = self.clamped_target(&target)?;
                self.stream_allowed(stream_seq)?;
                let (m, mut cx) = self.split();
                let (move_id, duration) = m.stream_joints(&mut cx, t, &scale, deadline)?;
                Ok(Reply::StreamTarget {
                    move_id,
                    duration,
                    clamped,
                })
            }
            Command::StreamPose {
                stream_seq,
                target,
                scale,
                deadline_ms,
            } => {
                let deadline = self.stream_deadline(&scale, deadline_ms)?;
                let g = target.to_pose::<f32>()?;
                self.stream_allowed(stream_seq)?;
                let (m, mut cx) = self.split();
                let Some(t) = m.stream_pose_solution(&cx, &g) else {
                    m.renew_stream(&cx, deadline);
                    return Err(Refusal::PoseUnreachable);
                };
                let (move_id, duration) = m.stream_joints(&mut cx, t, &scale, deadline)?;
                Ok(Reply::StreamTarget {
                    move_id,
                    duration,
                    clamped: 0,
                })
            }
            Command::ProgramRun { program } => {
                self.motion_allowed()?;
                let (m, mut cx) = self.split();
                let (move_id, segments, duration) = m.program_run(&mut cx, program)?;
                Ok(Reply::ProgramStarted {
                    move_id,
                    segments,
                    duration,
                })
            }
            // Not a motion command (`handle` sends it to `handle_other`).
            _ => self.handle_other(cmd),
        }
    }

    /// Every other command.
    #[inline(never)]
    fn handle_other(&mut self, cmd: Command) -> Result<Reply, Refusal> {
        match cmd {
            // `handle` sends these to `handle_motion`; they never come here (and are
            // not passed back, so the two functions cannot call each other in turn).
            Command::MoveJoints { .. }
            | Command::MoveJointsScaled { .. }
            | Command::MoveToPose { .. }
            | Command::MoveLine { .. }
            | Command::Jog { .. }
            | Command::JogRenew { .. }
            | Command::StreamJoints { .. }
            | Command::StreamPose { .. }
            | Command::ProgramRun { .. } => Err(Refusal::UnknownCommand),
            Command::Ping { nonce } => Ok(Reply::Pong { nonce }),
            Command::GetInfo => Ok(Reply::Info(self.info())),
            Command::GetModel => Ok(Reply::Model(Model::from_chain(self.model.chain()))),
            Command::GetHardLimits => Ok(Reply::HardLimits {
                limits: self.hard_limits_wire(),
            }),
            Command::SetHardLimits { limits } => {
                let hard = super::persist::hard_from_wire::<N>(&limits)?;
                self.drives_disabled()?;
                self.model
                    .check_hard(&hard)
                    .map_err(Refusal::InvalidModel)?;
                if let Some(j) = self
                    .comm
                    .setups()
                    .iter()
                    .zip(hard.iter())
                    .position(|(s, h)| !check_setup(s, h))
                {
                    return Err(Refusal::InvalidSetup { joint: index_u8(j) });
                }
                self.model.set_hard_limits(hard);
                // The calibration windows are centred on the hard limits.
                self.comm.mark_dirty();
                Ok(Reply::Done)
            }
            Command::GetJointSetup { joint } => {
                let j = self.joint_index(joint)?;
                self.comm
                    .setup(j)
                    .map(|s| Reply::JointSetup(*s))
                    .ok_or(Refusal::JointOutOfLimits { joint })
            }
            Command::SetJointSetup { joint, setup } => {
                let j = self.joint_index(joint)?;
                let fits = self
                    .model
                    .hard_limits()
                    .get(j)
                    .is_some_and(|h| check_setup(&setup, h));
                if !fits {
                    return Err(Refusal::InvalidSetup { joint });
                }
                self.drives_disabled()?;
                self.comm.set_setup(j, setup);
                self.model.set_ready(self.comm.ready());
                Ok(Reply::Done)
            }
            Command::SaveConfig => {
                self.request_persist(Persist::Save)?;
                Ok(Reply::Done)
            }
            Command::FactoryReset => {
                self.request_persist(Persist::Erase)?;
                Ok(Reply::Done)
            }
            Command::Home { joint } => {
                let switch = |s: &chasles_wire::JointSetup| {
                    s.homing.method == chasles_wire::HomingMethod::LimitSwitch
                };
                let mask = match joint {
                    Some(joint) => {
                        let j = self.joint_index(joint)?;
                        if !self.comm.setup(j).is_some_and(switch) {
                            return Err(Refusal::NoHoming { joint });
                        }
                        1u16 << j
                    }
                    None => self
                        .comm
                        .setups()
                        .iter()
                        .enumerate()
                        .filter(|(_, s)| switch(s))
                        .fold(0u16, |m, (j, _)| m | (1 << j)),
                };
                if mask == 0 {
                    return Err(Refusal::NoHoming { joint: u8::MAX });
                }
                self.jog_allowed()?;
                if self.motion.moving() {
                    return Err(Refusal::Busy);
                }
                let (m, mut cx) = self.split();
                let move_id = m.home(&mut cx, mask);
                Ok(Reply::MoveStarted { move_id })
            }
            Command::CalibrateZero { joint, position } => {
                let j = self.joint_index(joint)?;
                if !position.is_finite() {
                    return Err(Refusal::NotFinite);
                }
                let Some(s) = self.comm.setup(j).copied() else {
                    return Err(Refusal::JointOutOfLimits { joint });
                };
                let in_range = self
                    .model
                    .hard_limits()
                    .get(j)
                    .is_some_and(|h| h.contains(position));
                if !in_range {
                    return Err(Refusal::JointOutOfLimits { joint });
                }
                if s.drive.kind == chasles_wire::DriveKind::Direct {
                    return Err(Refusal::InvalidSetup { joint });
                }
                self.drives_disabled()?;
                let raw = self.raw.get(j).copied().unwrap_or(0);
                let zero = crate::calibration::Calibration::zero_for(&s.drive, raw, position);
                self.comm.set_zero(j, zero, false);
                self.model.set_ready(self.comm.ready());
                Ok(Reply::Done)
            }
            Command::ConfirmPose { positions } => {
                let p: Joints<f32, N> = joints_from_wire(&positions)?;
                let assumed = |s: &chasles_wire::JointSetup| {
                    s.homing.method == chasles_wire::HomingMethod::AssumedPose
                };
                let hard = *self.model.hard_limits();
                for (j, (s, h)) in self.comm.setups().iter().zip(hard.iter()).enumerate() {
                    if assumed(s) && !p.get(j).is_some_and(|x| h.contains(*x)) {
                        return Err(Refusal::JointOutOfLimits { joint: index_u8(j) });
                    }
                }
                if !self.comm.configured() {
                    return Err(Refusal::Unconfigured);
                }
                if self.motion.moving() {
                    return Err(Refusal::Busy);
                }
                for j in 0..N {
                    let Some(s) = self.comm.setup(j).copied().filter(assumed) else {
                        continue;
                    };
                    let raw = self.raw.get(j).copied().unwrap_or(0);
                    let q = p.get(j).copied().unwrap_or(0.0);
                    let zero = crate::calibration::Calibration::zero_for(&s.drive, raw, q);
                    self.comm.set_zero(j, zero, true);
                }
                self.model.set_ready(self.comm.ready());
                Ok(Reply::Done)
            }
            Command::GetRaw => {
                let mut counts = heapless::Vec::new();
                for r in &self.raw {
                    let _ = counts.push(*r);
                }
                Ok(Reply::Raw { counts })
            }
            Command::SetModel(m) => self.set_model(&m),
            Command::GetState => Ok(Reply::State(self.telemetry())),
            Command::ProgramClear => Ok(Reply::ProgramOpened {
                program: self.motion.program_clear(self.health.now())?,
            }),
            Command::ProgramAppend {
                program,
                index,
                segment,
            } => {
                let s = self.program_segment(&segment)?;
                let count = self.motion.program_append(program, index, s)?;
                Ok(Reply::ProgramAppended { count })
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
