//! Serving one command: validation first (a refused command changes nothing), then the
//! change of mode or setting.

use chasles_core::control::ReferenceFrame;
use chasles_core::trajectory::AxisState;
use chasles_core::{JointKind, Joints};
use chasles_wire::{
    dynamics_from_wire, inertias_to_wire, joints_from_wire, Command, JogFrame, Model, ModelError,
    MotionScale, MoveStatus, Param, Refusal, Reply, WireInertia, WirePose, MIN_ACCELERATION,
    MIN_JERK,
};

use super::config::{
    check_gains, check_jog, check_scale, check_tolerance, in_range, telemetry_period_ok,
    watchdog_ok,
};
use super::modes::{AfterStop, State, STOPPED};
use super::{index_u8, Controller};

impl<const N: usize> Controller<N> {
    fn motion_allowed(&self) -> Result<(), Refusal> {
        if !self.started {
            // No joint reading yet: nothing to plan from.
            return Err(Refusal::Busy);
        }
        match self.state {
            State::Faulted { fault } => Err(Refusal::Faulted { fault }),
            State::Stopping {
                then: AfterStop::Settle,
                ..
            } => Ok(()),
            State::Stopping { .. } | State::Jog { fault: Some(_), .. } => Err(Refusal::Busy),
            _ => Ok(()),
        }
    }

    fn joint_target(&self, target: &chasles_wire::JointVec) -> Result<Joints<f32, N>, Refusal> {
        let t: Joints<f32, N> = joints_from_wire(target)?;
        if let Some(j) = self
            .chain
            .limits()
            .iter()
            .zip(t.iter())
            .position(|(l, x)| !l.contains(*x))
        {
            return Err(Refusal::JointOutOfLimits { joint: index_u8(j) });
        }
        Ok(t)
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
            Command::GetModel => Ok(Reply::Model(Model::from_chain(&self.chain))),
            Command::SetModel(m) => self.set_model(&m),
            Command::GetState => Ok(Reply::State(self.telemetry())),
            Command::MoveJoints { target } => {
                let t = self.joint_target(&target)?;
                self.motion_allowed()?;
                let (id, _) = self.move_joints(t, &MotionScale::FULL)?;
                Ok(self.move_started(id))
            }
            Command::MoveJointsScaled { target, scale } => {
                let t = self.joint_target(&target)?;
                check_scale(&scale)?;
                self.motion_allowed()?;
                let (move_id, duration) = self.move_joints(t, &scale)?;
                Ok(Reply::MovePlanned { move_id, duration })
            }
            Command::MoveToPose { target, tolerance } => {
                check_tolerance(&tolerance)?;
                let g = target.to_pose::<f32>()?;
                self.motion_allowed()?;
                let (id, _) = self.move_line(g, tolerance, &MotionScale::FULL)?;
                Ok(self.move_started(id))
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
                let (move_id, duration) = self.move_line(g, tolerance, &scale)?;
                Ok(Reply::MovePlanned { move_id, duration })
            }
            Command::Jog {
                twist,
                frame,
                duration_ms,
            } => {
                let t = check_jog(&twist, duration_ms, &self.cfg.cartesian)?;
                self.motion_allowed()?;
                let frame = match frame {
                    JogFrame::WorldAligned => ReferenceFrame::WorldAligned,
                    JogFrame::Body => ReferenceFrame::Body,
                };
                let until = self.now.wrapping_add(self.ms_to_ticks(duration_ms));
                match self.state {
                    State::Jog {
                        twist: now,
                        frame: was,
                        ramp,
                        ending: false,
                        ..
                    } => {
                        // Renewal: same move, new deadline. The same twist goes on;
                        // one along the same direction rescales the speed fraction
                        // (the commanded twist is continuous); another direction is
                        // taken after this one has ramped to zero on its line.
                        let (twist, ramp, next) = match super::jog::renewal(&now, &t) {
                            Some(k) if was == frame => (t, super::jog::scale(ramp, k), None),
                            _ => (now, ramp, Some((t, frame))),
                        };
                        self.state = State::Jog {
                            twist,
                            frame: was,
                            until,
                            ramp,
                            ending: false,
                            next,
                            fault: None,
                        };
                        Ok(self.move_started(self.move_id))
                    }
                    State::Jog {
                        ramp,
                        twist: now,
                        frame: was,
                        fault: None,
                        ..
                    } if ramp.velocity > 0.0 => {
                        // A new jog while one ends: on the ending one's line to zero
                        // first, unless it goes the same way.
                        let (twist, frame_now, ramp, next) = match super::jog::renewal(&now, &t) {
                            Some(k) if was == frame => (t, frame, super::jog::scale(ramp, k), None),
                            _ => (now, was, ramp, Some((t, frame))),
                        };
                        let id = self.start_move(State::Jog {
                            twist,
                            frame: frame_now,
                            until,
                            ramp,
                            ending: false,
                            next,
                            fault: None,
                        });
                        Ok(self.move_started(id))
                    }
                    _ => {
                        // A new jog from any other motion: the fraction starts at zero
                        // and the guard takes the joints there from what they were
                        // sent.
                        self.adopt_command();
                        let id = self.start_move(State::Jog {
                            twist: t,
                            frame,
                            until,
                            ramp: AxisState::at_rest(0.0),
                            ending: false,
                            next: None,
                            fault: None,
                        });
                        Ok(self.move_started(id))
                    }
                }
            }
            Command::Stop => {
                if matches!(self.state, State::Jog { .. }) {
                    // Along the jog's line.
                    self.end_jog();
                } else if self.state.moving() {
                    self.begin_stop(AfterStop::Hold, MoveStatus::Stopped);
                } else if let State::Stopping {
                    then: AfterStop::Line(_),
                    limits,
                    ticks_left,
                } = self.state
                {
                    // A line waiting for the arm to stop is cancelled: the stop goes
                    // on (same ramp and deadline) and ends in hold.
                    self.finish_move(MoveStatus::Stopped);
                    self.state = State::Stopping {
                        then: AfterStop::Hold,
                        limits,
                        ticks_left,
                    };
                }
                Ok(Reply::Done)
            }
            Command::EStop => {
                self.enter_fault(chasles_wire::Fault::EStop);
                Ok(Reply::Done)
            }
            Command::ClearFault { fault } => match self.state {
                State::Faulted { fault: active } if active == fault => {
                    self.state = State::Idle;
                    Ok(Reply::Done)
                }
                State::Faulted { fault: active } => Err(Refusal::FaultMismatch {
                    active: Some(active),
                }),
                State::Stopping {
                    then: AfterStop::Fault(_),
                    ..
                }
                | State::Jog { fault: Some(_), .. } => Err(Refusal::Busy),
                _ => Err(Refusal::FaultMismatch { active: None }),
            },
            // Fed by the link when the frame arrived (every control command feeds the
            // watchdog); nothing else to do.
            Command::Heartbeat => Ok(Reply::Done),
            Command::GetGains => Ok(Reply::Gains(self.cfg.gains)),
            Command::SetGains(g) => {
                check_gains(&g)?;
                if self.state.moving()
                    || (matches!(self.state, State::Stopping { .. }) && !self.state.settling())
                {
                    return Err(Refusal::WrongMode { mode: self.mode() });
                }
                self.apply_gains(g);
                Ok(Reply::Done)
            }
            Command::SetTelemetry { period_ticks } => {
                in_range(telemetry_period_ok(period_ticks), Param::TelemetryPeriod)?;
                self.cfg.telemetry_period = period_ticks;
                self.telemetry_countdown = period_ticks;
                Ok(Reply::Done)
            }
            Command::SetWatchdog { timeout_ms } => {
                in_range(watchdog_ok(timeout_ms), Param::WatchdogTimeout)?;
                self.cfg.watchdog_ms = timeout_ms;
                Ok(Reply::Done)
            }
            Command::ComputeFk { joints } => {
                let q: Joints<f32, N> = joints_from_wire(&joints)?;
                Ok(Reply::Fk(WirePose::from_pose(&self.chain.fk(&q))))
            }
            Command::SetInertias { links } => self.set_inertias(&links),
            Command::GetInertias => Ok(Reply::Inertias {
                links: self
                    .dynamics
                    .as_ref()
                    .map(inertias_to_wire)
                    .unwrap_or_default(),
            }),
        }
    }

    /// The first joint whose uploaded limits are not allowed: infinite position limits
    /// on a prismatic joint, or any limit wider than the firmware's hard limit.
    fn check_against_hard(&self, chain: &chasles_core::Chain<f32, N>) -> Result<(), ModelError> {
        for (i, ((l, h), k)) in chain
            .limits()
            .iter()
            .zip(self.hard.iter())
            .zip(chain.kinds())
            .enumerate()
        {
            let joint = index_u8(i);
            if *k == JointKind::Prismatic && !(l.lower.is_finite() && l.upper.is_finite()) {
                return Err(ModelError::PositionLimitInfinite { joint });
            }
            if !(l.acceleration >= MIN_ACCELERATION && l.jerk >= MIN_JERK) {
                return Err(ModelError::LimitBelowFloor { joint });
            }
            let wider = l.lower < h.lower
                || l.upper > h.upper
                || l.velocity > h.velocity
                || l.acceleration > h.acceleration
                || l.jerk > h.jerk;
            if wider {
                return Err(ModelError::WiderThanHardLimits { joint });
            }
        }
        Ok(())
    }

    #[inline(never)]
    fn set_model(&mut self, m: &Model) -> Result<Reply, Refusal> {
        let chain = m.to_chain::<f32, N>().map_err(Refusal::InvalidModel)?;
        self.check_against_hard(&chain)
            .map_err(Refusal::InvalidModel)?;
        match self.state {
            // Holding against a disturbance (commanding a velocity): the new limits
            // could be narrower than what the drives are doing (a narrowed speed cut
            // at once, 984x a_max·dt measured). Taken once hold has settled.
            State::Hold { .. } if self.qd.amax() > STOPPED => return Err(Refusal::Busy),
            State::Idle | State::Hold { .. } => self.state = State::Idle,
            State::Faulted { .. } => {}
            State::Stopping { .. } => return Err(Refusal::Busy),
            State::JointMove { .. } | State::LineMove | State::Jog { .. } => {
                return Err(Refusal::WrongMode { mode: self.mode() })
            }
        }
        self.chain = chain;
        // The chain changed: inertias given for the old one no longer apply.
        self.dynamics = None;
        self.gravity = None;
        Ok(Reply::Done)
    }

    /// Model-changing commands are taken only idle, holding (or settling into hold)
    /// or faulted.
    fn model_change_allowed(&self) -> Result<(), Refusal> {
        match self.state {
            State::Idle | State::Hold { .. } | State::Faulted { .. } => Ok(()),
            State::Stopping {
                then: AfterStop::Settle,
                ..
            } => Ok(()),
            State::Stopping { .. } => Err(Refusal::Busy),
            State::JointMove { .. } | State::LineMove | State::Jog { .. } => {
                Err(Refusal::WrongMode { mode: self.mode() })
            }
        }
    }

    /// Validates and installs the links' inertias (none: clears them).
    #[inline(never)]
    fn set_inertias(&mut self, links: &[WireInertia]) -> Result<Reply, Refusal> {
        let dynamics = if links.is_empty() {
            None
        } else {
            Some(dynamics_from_wire(self.chain, links).map_err(Refusal::InvalidModel)?)
        };
        self.model_change_allowed()?;
        self.dynamics = dynamics;
        self.update_gravity();
        Ok(Reply::Done)
    }
}
