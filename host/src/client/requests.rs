//! Typed requests: one method per protocol command, each checking that the reply is
//! the one its command gets, plus the host-side inverse kinematics behind pose moves
//! in joint space.

use std::time::{Duration, Instant};

use chasles_wire::{
    self as wire, Command, Fault, Gains, Info, JointVec, Model, MotionScale, ReferenceFrame,
    Refusal, Reply, Telemetry, Tolerance, WirePose,
};

use super::{chain_from_model, Channel, Client, ClientError};
use crate::urdf::UrdfChain;

/// Position (m) and orientation (rad) residuals under which an inverse-kinematics
/// answer for a pose that came through `f32` counts as reaching it.
const F32_POSE_TOLERANCE: (f64, f64) = (1e-6, 1e-5);

/// How long [`Client::set_model`] retries a `Busy` refusal.
const BUSY_RETRY: Duration = Duration::from_secs(3);

/// A move the device started, and how long it planned it to take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedMove {
    /// The move's id.
    pub move_id: u32,
    /// The planned duration ([`Reply::MovePlanned`]); `None` when the device answered
    /// only [`Reply::MoveStarted`] (firmware that does not plan its moves).
    pub duration: Option<Duration>,
}

/// How a pose move gets to its pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PosePath {
    /// Straight line of the tool (the device's `MoveLine`).
    #[default]
    Line,
    /// Joint-interpolated move to the inverse-kinematics solution nearest the current
    /// configuration (`MoveJointsScaled`).
    JointSpace,
}

/// A pose move the device started ([`Client::move_pose`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseMove {
    /// The move and its planned duration.
    pub planned: PlannedMove,
    /// For [`PosePath::JointSpace`]: the joint target sent.
    pub joints: Option<Vec<f32>>,
}

impl<L: Channel> Client<L> {
    pub(super) fn unexpected(&self, command: &'static str, r: &Reply) -> ClientError {
        ClientError::UnexpectedReply {
            command,
            seq: self.seq,
            got: r.name(),
        }
    }

    pub(super) fn expect_done(&mut self, command: Command) -> Result<(), ClientError> {
        let name = command.name();
        match self.request(command)? {
            Reply::Done => Ok(()),
            r => Err(self.unexpected(name, &r)),
        }
    }

    fn expect_planned(&mut self, command: Command) -> Result<PlannedMove, ClientError> {
        let name = command.name();
        match self.request(command)? {
            Reply::MovePlanned { move_id, duration } => match Duration::try_from_secs_f32(duration)
            {
                Ok(d) => Ok(PlannedMove {
                    move_id,
                    duration: Some(d),
                }),
                Err(_) => Err(ClientError::UnexpectedReply {
                    command: name,
                    seq: self.seq,
                    got: "MovePlanned with a duration that is not a duration",
                }),
            },
            Reply::MoveStarted { move_id } => Ok(PlannedMove {
                move_id,
                duration: None,
            }),
            r => Err(self.unexpected(name, &r)),
        }
    }

    pub(super) fn expect_move(&mut self, command: Command) -> Result<u32, ClientError> {
        let name = command.name();
        match self.request(command)? {
            Reply::MoveStarted { move_id } => Ok(move_id),
            r => Err(self.unexpected(name, &r)),
        }
    }

    /// Round trip of one `Ping`.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn ping(&mut self) -> Result<Duration, ClientError> {
        let t = Instant::now();
        let nonce = self.seq.wrapping_mul(2_654_435_761);
        match self.request(Command::Ping { nonce })? {
            Reply::Pong { nonce: n } if n == nonce => Ok(t.elapsed()),
            r => Err(self.unexpected("Ping", &r)),
        }
    }

    pub(super) fn get_info_unchecked(&mut self) -> Result<Info, ClientError> {
        match self.request(Command::GetInfo)? {
            Reply::Info(i) => Ok(i),
            r => Err(self.unexpected("GetInfo", &r)),
        }
    }

    /// Reads the device's [`Info`] again (and keeps it for [`info`](Self::info)).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn get_info(&mut self) -> Result<Info, ClientError> {
        let i = self.get_info_unchecked()?;
        self.gaps.set_period(i.telemetry_period);
        self.info = i.clone();
        Ok(i)
    }

    /// The active robot model.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn model(&mut self) -> Result<Model, ClientError> {
        match self.request(Command::GetModel)? {
            Reply::Model(m) => Ok(m),
            r => Err(self.unexpected("GetModel", &r)),
        }
    }

    /// Replaces the robot model (the device validates it; idle, faulted, or holding
    /// at rest only). A `Busy` refusal (a stop still ramping, or hold pushing back
    /// against a disturbance) is retried for up to 3 s: the device says "retry", and
    /// the arm comes to rest within it.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `InvalidModel(..)`, `WrongMode`, or `Busy` after
    /// 3 s, or see [`request`](Self::request).
    pub fn set_model(&mut self, model: &Model) -> Result<(), ClientError> {
        let start = Instant::now();
        loop {
            match self.expect_done(Command::SetModel(model.clone())) {
                Err(ClientError::Refused {
                    error: Refusal::Busy,
                    ..
                }) if start.elapsed() < BUSY_RETRY => {
                    std::thread::sleep(Duration::from_millis(20));
                }
                r => return r,
            }
        }
    }

    /// Replace the links' inertias (one per joint, base frame at home; an empty slice
    /// clears them). A model upload clears them on the device, so send them after
    /// [`set_model`](Self::set_model).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `InvalidModel` (wrong count, an unphysical
    /// inertia), `WrongMode`/`Busy` while moving, or see [`request`](Self::request).
    pub fn set_inertias(&mut self, links: &[chasles_wire::WireInertia]) -> Result<(), ClientError> {
        let links = wire::WireInertias::from_slice(links).map_err(|_| ClientError::TooMany {
            what: "inertia list",
            got: links.len(),
            max: wire::MAX_JOINTS,
        })?;
        self.expect_done(Command::SetInertias { links })
    }

    /// The links' inertias the device uses (empty when none are set).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn inertias(&mut self) -> Result<Vec<chasles_wire::WireInertia>, ClientError> {
        match self.request(Command::GetInertias)? {
            Reply::Inertias { links } => Ok(links.to_vec()),
            r => Err(self.unexpected("GetInertias", &r)),
        }
    }

    /// The current state.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn state(&mut self) -> Result<Telemetry, ClientError> {
        match self.request(Command::GetState)? {
            Reply::State(t) => Ok(t),
            r => Err(self.unexpected("GetState", &r)),
        }
    }

    pub(super) fn joint_vec(q: &[f32]) -> Result<JointVec, ClientError> {
        JointVec::from_slice(q).map_err(|_| ClientError::TooMany {
            what: "joint vector",
            got: q.len(),
            max: wire::MAX_JOINTS,
        })
    }

    /// Starts a joint-space move to `target`; its move id. Sent once (never retried).
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`JointOutOfLimits`, `WrongJointCount`, `Faulted`, ..),
    /// or see [`request`](Self::request).
    pub fn move_joints(&mut self, target: &[f32]) -> Result<u32, ClientError> {
        let target = Self::joint_vec(target)?;
        self.expect_move(Command::MoveJoints { target })
    }

    /// Starts a straight-line move of the tool to `target` at the full Cartesian limits
    /// (`MoveToPose`; see [`move_line`](Self::move_line) for scaled limits and the
    /// planned duration); its move id. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`InvalidPose`, `OutOfRange` tolerance, `Faulted`, ..),
    /// or see [`request`](Self::request).
    pub fn move_to_pose(
        &mut self,
        target: WirePose,
        tolerance: Tolerance,
    ) -> Result<u32, ClientError> {
        self.expect_move(Command::MoveToPose { target, tolerance })
    }

    /// Starts a jerk-limited, time-synchronised joint move to `target` with the
    /// velocity and acceleration limits scaled by `scale` (fractions in `[MIN_SCALE, 1]`); the
    /// move id and planned duration. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`JointOutOfLimits`, `OutOfRange` scale, `Faulted`,
    /// ..), or see [`request`](Self::request).
    pub fn move_joints_scaled(
        &mut self,
        target: &[f32],
        scale: MotionScale,
    ) -> Result<PlannedMove, ClientError> {
        let target = Self::joint_vec(target)?;
        self.expect_planned(Command::MoveJointsScaled { target, scale })
    }

    /// Starts a straight-line move of the tool to `target` (`MoveL`: the tool origin on
    /// the segment, the orientation by slerp) within the Cartesian limits scaled by
    /// `scale`; the move id and planned duration. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`PathUnreachable` when the line leaves the workspace
    /// or the joint limits, `InvalidPose`, `OutOfRange`, `Faulted`, ..), or see
    /// [`request`](Self::request).
    pub fn move_line(
        &mut self,
        target: WirePose,
        tolerance: Tolerance,
        scale: MotionScale,
    ) -> Result<PlannedMove, ClientError> {
        self.expect_planned(Command::MoveLine {
            target,
            tolerance,
            scale,
        })
    }

    /// The device's model as a chain to solve on the host (joints named `q1`…), and
    /// the arm's joint positions now.
    ///
    /// # Errors
    /// [`ClientError::BadModel`] for a model that is not a chain, or see
    /// [`request`](Self::request).
    pub fn device_arm(&mut self) -> Result<(UrdfChain, Vec<f64>), ClientError> {
        let model = self.model()?;
        let chain = chain_from_model(&model).map_err(|error| ClientError::BadModel { error })?;
        let q = self
            .state()?
            .positions
            .iter()
            .map(|x| f64::from(*x))
            .collect();
        let arm = UrdfChain {
            joint_names: (1..=chain.dof()).map(|i| format!("q{i}")).collect(),
            chain,
            base: "base".into(),
            tip: "tool".into(),
            robot: "device".into(),
        };
        Ok((arm, q))
    }

    /// The joint configuration of the device's model that reaches the tool pose
    /// `target` nearest the current configuration: closed-form inverse kinematics when
    /// the model has it (all branches, each turned toward the current joints within
    /// their limits), numeric seeded from the current joints otherwise; computed on the
    /// host from the model and state read from the device.
    ///
    /// # Errors
    /// [`ClientError::Unreachable`] when no configuration within the limits reaches
    /// `target`, [`ClientError::BadModel`] / [`ClientError::Ik`] when the model cannot
    /// be solved, or see [`request`](Self::request).
    pub fn ik_nearest(&mut self, target: &WirePose) -> Result<Vec<f32>, ClientError> {
        let (arm, q) = self.device_arm()?;
        // The pose came through f32: the nearest rotation to its rotation, and a
        // tolerance for what f32 rounding leaves (the device works in f32 anyway).
        let mut g = target.to_pose_unchecked::<f64>();
        g.rotation = chasles_core::pose::orthonormalize(&g.rotation);
        let r = crate::offline::ik_nearest(&arm, &g, &q).map_err(|e| ClientError::Ik {
            message: e.to_string(),
        })?;
        let close_enough =
            r.position_error <= F32_POSE_TOLERANCE.0 && r.orientation_error <= F32_POSE_TOLERANCE.1;
        let q = match (r.solutions.first(), &r.closest) {
            (Some(s), _) if r.converged => s,
            (_, Some(c)) if close_enough => c,
            _ => {
                return Err(ClientError::Unreachable {
                    position_error: r.position_error,
                    orientation_error: r.orientation_error,
                })
            }
        };
        #[allow(clippy::cast_possible_truncation)]
        Ok(q.iter().map(|x| *x as f32).collect())
    }

    /// Starts a pose move of the tool to `target`: a straight line
    /// ([`move_line`](Self::move_line)) for [`PosePath::Line`], or for
    /// [`PosePath::JointSpace`] a joint move ([`move_joints_scaled`](Self::move_joints_scaled))
    /// to the configuration [`ik_nearest`](Self::ik_nearest) finds (`tolerance` is then
    /// not sent: the joint move ends at that configuration). Sent once.
    ///
    /// # Errors
    /// As the methods named.
    pub fn move_pose(
        &mut self,
        target: WirePose,
        tolerance: Tolerance,
        scale: MotionScale,
        path: PosePath,
    ) -> Result<PoseMove, ClientError> {
        match path {
            PosePath::Line => Ok(PoseMove {
                planned: self.move_line(target, tolerance, scale)?,
                joints: None,
            }),
            PosePath::JointSpace => {
                let q = self.ik_nearest(&target)?;
                Ok(PoseMove {
                    planned: self.move_joints_scaled(&q, scale)?,
                    joints: Some(q),
                })
            }
        }
    }

    /// Jogs the tool with `twist` `(v, ω)` in `frame` for `duration` (renewing a
    /// running jog); the move id. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`OutOfRange` speed or duration, ..), or see
    /// [`request`](Self::request).
    pub fn jog(
        &mut self,
        twist: [f32; 6],
        frame: ReferenceFrame,
        duration: Duration,
    ) -> Result<u32, ClientError> {
        let duration_ms = u16::try_from(duration.as_millis()).unwrap_or(u16::MAX);
        self.expect_move(Command::Jog {
            twist,
            frame,
            duration_ms,
        })
    }

    /// Renews the running jog `move_id` (from [`jog`](Self::jog)) with `twist` and a
    /// new deadline, and only it: once it has ended (anyone's stop, its deadline, a
    /// fault, another move) the device refuses, and nothing moves.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with [`Refusal::JogEnded`](chasles_wire::Refusal) once
    /// the jog is over, else as [`jog`](Self::jog).
    pub fn jog_renew(
        &mut self,
        move_id: u32,
        twist: [f32; 6],
        frame: ReferenceFrame,
        duration: Duration,
    ) -> Result<(), ClientError> {
        let duration_ms = u16::try_from(duration.as_millis()).unwrap_or(u16::MAX);
        self.expect_move(Command::JogRenew {
            move_id,
            twist,
            frame,
            duration_ms,
        })
        .map(|_| ())
    }

    /// Decelerates to a stop and holds.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn stop(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::Stop)
    }

    /// Emergency stop: zero velocity now, latched until [`clear_fault`](Self::clear_fault).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn estop(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::EStop)
    }

    /// Clears the active fault `fault` (a latched e-stop included), as the device
    /// reported it: the device refuses when another fault is active, so a fault that
    /// latched after the caller looked is never cleared unseen.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `FaultMismatch` (another fault, or none, is
    /// active) or `Busy` while a fault's stop is still decelerating, or see
    /// [`request`](Self::request).
    pub fn clear_fault(&mut self, fault: Fault) -> Result<(), ClientError> {
        self.expect_done(Command::ClearFault { fault })
    }

    /// Reads the state and clears the fault it shows, if any; the fault cleared.
    /// (A fault that latches between the read and the clear is not cleared: the
    /// device refuses with `FaultMismatch`.)
    ///
    /// # Errors
    /// See [`clear_fault`](Self::clear_fault).
    pub fn clear_active_fault(&mut self) -> Result<Option<Fault>, ClientError> {
        let Some(fault) = self.state()?.fault else {
            return Ok(None);
        };
        self.clear_fault(fault)?;
        Ok(Some(fault))
    }

    /// Tells the device the controlling host is alive: feeds the motion watchdog
    /// (queries such as [`state`](Self::state) do not).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn heartbeat(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::Heartbeat)
    }

    /// The controller gains.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn gains(&mut self) -> Result<Gains, ClientError> {
        match self.request(Command::GetGains)? {
            Reply::Gains(g) => Ok(g),
            r => Err(self.unexpected("GetGains", &r)),
        }
    }

    /// Replaces the controller gains (validated by the device).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `NotFinite` or `OutOfRange`, or see
    /// [`request`](Self::request).
    pub fn set_gains(&mut self, gains: &Gains) -> Result<(), ClientError> {
        self.expect_done(Command::SetGains(*gains))
    }

    /// Telemetry every `period_ticks` control ticks (0 = off).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `OutOfRange`, or see [`request`](Self::request).
    pub fn set_telemetry(&mut self, period_ticks: u16) -> Result<(), ClientError> {
        self.expect_done(Command::SetTelemetry { period_ticks })?;
        self.gaps.set_period(period_ticks);
        self.info.telemetry_period = period_ticks;
        Ok(())
    }

    /// The command watchdog's timeout while moving.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `OutOfRange`, or see [`request`](Self::request).
    pub fn set_watchdog(&mut self, timeout: Duration) -> Result<(), ClientError> {
        let timeout_ms = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
        self.expect_done(Command::SetWatchdog { timeout_ms })?;
        self.info.watchdog_ms = timeout_ms;
        Ok(())
    }

    /// Forward kinematics of the active model at `joints`, computed on the device.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn compute_fk(&mut self, joints: &[f32]) -> Result<WirePose, ClientError> {
        let joints = Self::joint_vec(joints)?;
        match self.request(Command::ComputeFk { joints })? {
            Reply::Fk(p) => Ok(p),
            r => Err(self.unexpected("ComputeFk", &r)),
        }
    }
}
