//! The motion: the mode and its state machine (what each mode commands this tick, the
//! ramped stop, faults), the trajectory or line being followed, and the command sent
//! to the drives, which goes through the output guard ([`guard`]).
//!
//! [`Motion`] owns this state. What it needs of the rest of the controller comes in a
//! [`Ctx`]: the model, the measured positions, the tick, and the link session its
//! events are queued on. Planning is in `plan.rs`, jogs in `jog.rs`, the states in
//! `state.rs`, the ramped stop and faults in `stop.rs`.

use chasles_core::control;
use chasles_core::trajectory::{AxisState, JointTrajectory, MoveTime};
use chasles_core::{Joints, Pose};
use chasles_wire::{
    flags, DeviceMsg, Event, Fault, JointSetup, Mode, MoveReport, MoveStatus, Refusal, Reply,
};

mod guard;
mod homing;
mod jog;
mod plan;
mod program;
mod reach;
mod state;
mod stop;
mod stream;

pub use plan::JOINT_MOVE_HEADROOM;

use super::index_u8;
use super::model::ArmModel;
use super::session::{ChannelSession, Priority};
use homing::HomingRun;
use plan::LineMove;
use program::ProgramQueue;
pub(super) use program::{Goal, Segment};
use state::{reached, AfterStop, Diag, Guarded, State, STOPPED};
use stream::StreamRun;

/// What a motion step or command works with besides the motion's own state.
pub(super) struct Ctx<'a, const N: usize> {
    /// The model and settings.
    pub model: &'a ArmModel<N>,
    /// The measured positions.
    pub q: &'a Joints<f32, N>,
    /// The position estimate joint moves feed back on (the readings, smoothed across
    /// encoder steps by the commanded velocity: `Health::observe`).
    pub estimate: &'a Joints<f32, N>,
    /// The tick of the current control period.
    pub now: u32,
    /// Where events (move finished, faulted) are queued; also what the watchdog asks
    /// how long the controlling host has been silent.
    pub out: &'a mut ChannelSession,
    /// Each joint's drive and homing settings.
    pub setups: &'a [JointSetup; N],
    /// The home switches (bit per joint) read this tick.
    pub switches: u16,
    /// The drives' raw counts read this tick.
    pub raw: &'a [i32; N],
}

/// The motion's state (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct Motion<const N: usize> {
    /// The mode with its data.
    state: State<N>,
    /// The joint trajectory of the current (or last) joint move.
    traj: JointTrajectory<f32, N>,
    /// The current (or last) straight-line move.
    line: LineMove,
    /// The commanded state per joint: reference position, commanded velocity and
    /// acceleration (what a preempting trajectory starts from).
    cmd: [AxisState<f32>; N],
    /// Velocities commanded on the last tick.
    qd: Joints<f32, N>,
    /// The acceleration of the last tick's command, `(qd − qd_before)/period` (what
    /// the guard's jerk limit starts from).
    qdd: Joints<f32, N>,
    /// What the mode asked the guard for on the last tick.
    request: Joints<f32, N>,
    /// The time since the last step (s; one period but after a late tick).
    elapsed: f32,
    /// The largest tracking error of the last tick, while following a trajectory.
    tracking: Option<f32>,
    /// The tool pose the last step computed (telemetry reuses it instead of another
    /// FK); cleared at the start of each tick.
    tool: Option<Pose<f32>>,
    /// What the last control step saw (for telemetry).
    diag: Diag,
    /// The id of the latest move.
    move_id: u32,
    /// The latest move's id and status.
    last_move: MoveReport,
    /// The homing in progress (or the last one).
    homing: HomingRun,
    /// A joint that finished homing, with the raw count at its switch (taken by the
    /// controller, which sets its zero).
    homed: Option<(usize, i32)>,
    /// The stream in progress (or the last one).
    stream: StreamRun<N>,
    /// The waypoint program uploaded (and the segment running).
    program: ProgramQueue<N>,
}

impl<const N: usize> Motion<N> {
    /// Idle, at rest at joint positions 0.
    pub(super) fn new() -> Self {
        Self {
            state: State::Idle,
            traj: JointTrajectory::at_rest(&[0.0; N]),
            line: LineMove::idle(),
            cmd: [AxisState::at_rest(0.0); N],
            qd: Joints::zeros(),
            qdd: Joints::zeros(),
            request: Joints::zeros(),
            elapsed: 0.0,
            tracking: None,
            tool: None,
            diag: Diag::default(),
            move_id: 0,
            last_move: MoveReport {
                id: 0,
                status: MoveStatus::None,
            },
            homing: HomingRun::idle(),
            homed: None,
            stream: StreamRun::idle(),
            program: ProgramQueue::empty(),
        }
    }

    /// The positions now read differently (a calibration changed): the reference and a
    /// hold restart from them.
    pub(super) fn rebase(&mut self, q: &Joints<f32, N>) {
        self.reset_reference(q);
        if let State::Hold { .. } = self.state {
            self.state = State::Hold { target: *q };
        }
    }

    // ----- observation -----

    /// The current mode.
    pub(super) fn mode(&self) -> Mode {
        self.state.mode()
    }

    /// The latched fault, when faulted.
    pub(super) fn fault(&self) -> Option<Fault> {
        match self.state {
            State::Faulted { fault } => Some(fault),
            _ => None,
        }
    }

    /// The fault a ramped stop in progress will end in, if any.
    pub(super) fn pending_fault(&self) -> Option<Fault> {
        self.state.pending_fault()
    }

    /// A move (joint move, line, jog) is running.
    pub(super) fn moving(&self) -> bool {
        self.state.moving()
    }

    /// The watchdog and the limit check are armed: a move runs (not a jog already
    /// ending: that is a stop), or the arm is stopping to start a line or a program's
    /// line (a motion is pending: the link lost meanwhile must not let it start).
    pub(super) fn watchdog_armed(&self) -> bool {
        match self.state {
            State::Jog { ending: true, .. } => false,
            State::Stopping {
                then: AfterStop::Line(_) | AfterStop::Program,
                ..
            } => true,
            ref s => s.moving(),
        }
    }

    /// The latest move's id and status.
    pub(super) fn last_move(&self) -> MoveReport {
        self.last_move
    }

    /// The velocities commanded on the last tick.
    pub(super) fn commanded(&self) -> &Joints<f32, N> {
        &self.qd
    }

    /// The commanded state per joint.
    pub(super) fn commanded_state(&self) -> &[AxisState<f32>; N] {
        &self.cmd
    }

    /// The largest tracking error of the last tick, while following a trajectory.
    pub(super) fn tracking(&self) -> Option<f32> {
        self.tracking
    }

    /// The tool pose the last step computed, if it did.
    pub(super) fn tool(&self) -> Option<Pose<f32>> {
        self.tool
    }

    /// What the last step saw.
    pub(super) fn diag(&self) -> &Diag {
        &self.diag
    }

    // ----- the tick -----

    /// The commanded state at rest at the measured positions `q`.
    pub(super) fn reset_reference(&mut self, q: &Joints<f32, N>) {
        for (c, q) in self.cmd.iter_mut().zip(q.iter()) {
            *c = AxisState::at_rest(*q);
        }
    }

    /// A new control period: the tool pose of the last one is stale.
    pub(super) fn begin_tick(&mut self) {
        self.tool = None;
    }

    /// The control step of a period `elapsed` seconds after the last one: the safety
    /// checks, the active mode and the guard ([`Motion::step`]); a non-finite result
    /// commands zero. The command is kept with the acceleration it implies.
    pub(super) fn tick(&mut self, cx: &mut Ctx<'_, N>, elapsed: f32) {
        self.elapsed = elapsed;
        let qd = self.step(cx, elapsed);
        let qd = if super::config::all_finite(qd.as_slice()) {
            qd
        } else {
            Joints::zeros()
        };
        self.qdd = (qd - self.qd) / cx.model.dt();
        self.qd = qd;
    }

    // ----- what commands may do -----

    /// Whether a move may start now (`started`: the first joint reading was taken).
    pub(super) fn motion_allowed(&self, started: bool) -> Result<(), Refusal> {
        if !started {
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

    /// `Stop`: a jog ends on its line, a move ramps into hold, a line waiting for the
    /// arm to stop is cancelled, and a stream that lapsed is marked stopped.
    pub(super) fn stop(&mut self, cx: &mut Ctx<'_, N>) {
        if self.last_move.status == MoveStatus::StreamEnded
            && matches!(
                self.state,
                State::Hold { .. }
                    | State::Stopping {
                        then: AfterStop::Hold,
                        ..
                    }
            )
        {
            // A stream whose deadline passed may be followed by a new one from its
            // streamer (a late teleop host resumes): a stop during the lapse's ramp or
            // hold is the operator's, and says so, so that nobody resumes past it.
            self.last_move.status = MoveStatus::Stopped;
            let e = DeviceMsg::Event(Event::MoveFinished {
                move_id: self.last_move.id,
                status: MoveStatus::Stopped,
            });
            cx.out.send(&e, Priority::Reply);
        }
        if matches!(self.state, State::Jog { .. }) {
            // Along the jog's line.
            self.end_jog(cx);
        } else if self.state.moving() {
            self.begin_stop(cx, AfterStop::Hold, MoveStatus::Stopped);
        } else if let State::Stopping {
            then: AfterStop::Line(_) | AfterStop::Program,
            limits,
            ticks_left,
        } = self.state
        {
            // A line (or a program's first line) waiting for the arm to stop is
            // cancelled: the stop goes on (same ramp and deadline) and ends in hold.
            self.finish_move(cx, MoveStatus::Stopped);
            self.state = State::Stopping {
                then: AfterStop::Hold,
                limits,
                ticks_left,
            };
        }
    }

    /// `ClearFault { fault }`: idle again when `fault` is the latched one.
    pub(super) fn clear_fault(&mut self, fault: Fault) -> Result<Reply, Refusal> {
        match self.state {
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
        }
    }

    /// Gains may change unless a move runs or a stop (other than the settle into
    /// hold) is under way.
    pub(super) fn gains_change_allowed(&self) -> Result<(), Refusal> {
        if self.state.moving()
            || (matches!(self.state, State::Stopping { .. }) && !self.state.settling())
        {
            Err(Refusal::WrongMode { mode: self.mode() })
        } else {
            Ok(())
        }
    }

    /// A model upload is taken idle, faulted, or holding still (a hold goes idle).
    pub(super) fn take_model_upload(&mut self) -> Result<(), Refusal> {
        match self.state {
            // Holding against a disturbance (commanding a velocity): the new limits
            // could be narrower than what the drives are doing (a narrowed speed cut
            // at once, 984x a_max·dt measured). Taken once hold has settled.
            State::Hold { .. } if self.qd.amax() > STOPPED => Err(Refusal::Busy),
            State::Idle | State::Hold { .. } => {
                self.state = State::Idle;
                Ok(())
            }
            State::Faulted { .. } => Ok(()),
            State::Stopping { .. } => Err(Refusal::Busy),
            State::JointMove { .. }
            | State::LineMove
            | State::Jog { .. }
            | State::Homing
            | State::Stream { .. }
            | State::Program { .. }
            | State::ProgramLine => Err(Refusal::WrongMode { mode: self.mode() }),
        }
    }

    /// Model-changing commands (the inertias) are taken only idle, holding (or
    /// settling into hold) or faulted.
    pub(super) fn model_change_allowed(&self) -> Result<(), Refusal> {
        match self.state {
            State::Idle | State::Hold { .. } | State::Faulted { .. } => Ok(()),
            State::Stopping {
                then: AfterStop::Settle,
                ..
            } => Ok(()),
            State::Stopping { .. } => Err(Refusal::Busy),
            State::JointMove { .. }
            | State::LineMove
            | State::Jog { .. }
            | State::Homing
            | State::Stream { .. }
            | State::Program { .. }
            | State::ProgramLine => Err(Refusal::WrongMode { mode: self.mode() }),
        }
    }

    // ----- the modes -----
    /// The output guard ([`guard`]): each joint's next command, within its
    /// velocity, acceleration and jerk limits over one control period `h` and able to
    /// stop inside its position limits, as close to `desired` as that allows. `scale`
    /// is the smallest fraction of a joint's requested change that a speed or position
    /// constraint let through.
    #[inline(never)]
    fn guard(&mut self, cx: &mut Ctx<'_, N>, desired: &Joints<f32, N>, h: f32) -> Guarded<N> {
        let mut out = Joints::<f32, N>::zeros();
        let mut accel = Joints::<f32, N>::zeros();
        let mut s = 1f32;
        let mut f = 0;
        let elapsed = self.elapsed;
        let joints = cx
            .model
            .guard_limits()
            .iter()
            .zip(cx.q.iter())
            .zip(self.qd.iter().zip(self.qdd.iter()))
            .zip(desired.iter().zip(self.request.iter_mut()));
        for ((o, acc), (((l, q), (v, a)), (w, last))) in
            out.iter_mut().zip(accel.iter_mut()).zip(joints)
        {
            let sent = guard::Sent {
                q: *q,
                v: *v,
                a: *a,
                last_request: *last,
                elapsed,
            };
            let g = guard::step(l, &sent, *w, h);
            *last = if w.is_finite() { *w } else { 0.0 };
            *o = g.velocity;
            *acc = g.acceleration;
            // What a speed or position constraint withheld (not the jerk-limited
            // smoothing of a jump, which catches up by itself): a line slows its path.
            let asked = w - v;
            if g.limited && asked.abs() > 1e-6 {
                s = s.min(((g.velocity - v) / asked).clamp(0.0, 1.0));
            }
            if g.limited {
                f |= flags::VELOCITY_LIMITED;
            }
            if g.position_limited {
                f |= flags::POSITION_LIMITED;
            }
        }
        Guarded {
            velocity: out,
            acceleration: accel,
            scale: s,
            flags: f,
        }
    }

    /// Records what was commanded: the velocity and the acceleration it implies; the
    /// reference position follows the measured one (modes without a joint reference).
    fn record_free(&mut self, cx: &mut Ctx<'_, N>, v: &Joints<f32, N>, dt: f32) {
        for (((c, prev), q), x) in self
            .cmd
            .iter_mut()
            .zip(self.qd.iter())
            .zip(cx.estimate.iter())
            .zip(v.iter())
        {
            c.position = *q;
            c.velocity = *x;
            c.acceleration = if dt > 0.0 { (x - prev) / dt } else { 0.0 };
        }
    }

    fn finish_move(&mut self, cx: &mut Ctx<'_, N>, status: MoveStatus) {
        if self.last_move.status == MoveStatus::Active {
            self.last_move.status = status;
            let e = DeviceMsg::Event(Event::MoveFinished {
                move_id: self.last_move.id,
                status,
            });
            cx.out.send(&e, Priority::Reply);
        }
    }

    fn hold_here(&mut self, cx: &mut Ctx<'_, N>) {
        self.state = State::Hold { target: *cx.q };
    }

    fn start_move(&mut self, cx: &mut Ctx<'_, N>, state: State<N>) -> u32 {
        self.finish_move(cx, MoveStatus::Preempted);
        self.move_id = self.move_id.wrapping_add(1);
        self.last_move = MoveReport {
            id: self.move_id,
            status: MoveStatus::Active,
        };
        self.state = state;
        self.move_id
    }

    /// A joint outside its limits by more than the margin whose command points further
    /// out (a joint outside its limits may always be driven back in).
    fn limit_violation(&self, cx: &Ctx<'_, N>) -> Option<u8> {
        let m = cx.model.config().limit_margin;
        cx.model
            .guard_limits()
            .iter()
            .zip(cx.q.iter().zip(self.qd.iter()))
            .position(|(l, (q, v))| {
                (*q > l.upper + m && *v > 0.0) || (*q < l.lower - m && *v < 0.0)
            })
            .map(index_u8)
    }

    /// The safety checks and the active mode: the velocity command of this tick.
    /// `elapsed` is the time since the last step (more than one period after a late
    /// tick): it times the stall and settle windows, the sensor check and the
    /// watchdog. Everything that shapes the command works in control periods: the
    /// guard, the ramps, the stop and the move clocks of joint moves and lines. A late
    /// tick therefore never steps the command by more than one period's change, and
    /// a move it interrupts is stretched by the ticks missed instead of jumping its
    /// reference ahead (the drives held the last command meanwhile; the feedback takes
    /// up the difference, a tick's travel per tick missed). A reference that jumped
    /// could not be caught up with within the limits: the move keeps 5 % of them as
    /// headroom, and a loop that loses 3 ticks in 50 lagged its reference into a
    /// tracking fault (measured).
    #[inline(never)]
    fn step(&mut self, cx: &mut Ctx<'_, N>, elapsed: f32) -> Joints<f32, N> {
        let h = cx.model.dt();
        if self.watchdog_armed() {
            let timeout = cx.model.ms_to_ticks(cx.model.config().watchdog_ms);
            if cx.out.silent_for(cx.now) > timeout {
                self.fault_with_ramp(cx, Fault::LinkLost);
            } else if let Some(j) = self.limit_violation(cx) {
                self.fault_with_ramp(cx, Fault::LimitViolation { joint: j });
            }
        }
        self.check_stream_deadline(cx);
        if let State::Jog {
            until,
            ending: false,
            ..
        } = self.state
        {
            if reached(cx.now, until) {
                self.end_jog(cx);
            }
        }
        if !matches!(
            self.state,
            State::JointMove { .. }
                | State::LineMove
                | State::Stream { .. }
                | State::Program { .. }
                | State::ProgramLine
        ) {
            self.tracking = None;
        }
        let desired = match self.state {
            State::Faulted { .. } => {
                self.diag = Diag::default();
                self.reset_reference(cx.q);
                return Joints::zeros();
            }
            State::Idle => {
                // At rest this is zero; after a model change from a hold that pushed
                // back, the guard ramps the last command down.
                self.diag = Diag::default();
                Joints::zeros()
            }
            State::Hold { target } => {
                // On the estimate, as joint moves: a hold on the raw reading jitters by
                // a count's worth of feedback every time the count flips, and the move
                // that starts from the hold inherits that acceleration.
                let q = cx.estimate;
                match control::joint_p(cx.model.chain(), q, &target, cx.model.joint_config()) {
                    Ok(c) => {
                        self.diag = Diag::of(&c.diagnostics);
                        c.velocity
                    }
                    Err(_) => return self.control_failed(cx, h),
                }
            }
            State::JointMove { t, target } => self.joint_move_step(cx, t, target, h),
            State::Stream { t, target } => self.stream_step(cx, t, target, h),
            State::Program { target, .. } => self.program_step(cx, target, h),
            State::ProgramLine => match self.program_line_step(cx, h, elapsed) {
                Some(v) => v,
                None => return self.control_failed(cx, h),
            },
            State::LineMove => match self.line_move_step(cx, h, elapsed) {
                Some(v) => v,
                None => return self.control_failed(cx, h),
            },
            State::Jog { .. } => match self.jog_step(cx, h) {
                Some(v) => v,
                None => return self.control_failed(cx, h),
            },
            State::Stopping {
                then,
                limits,
                ticks_left,
            } => return self.stop_step(cx, then, &limits, ticks_left, h),
            State::Homing => self.homing_step(cx, h),
        };
        if matches!(self.state, State::Faulted { .. }) {
            // A jog that ended in its fault at rest: zero, latched.
            return Joints::zeros();
        }
        let g = self.guard(cx, &desired, h);
        self.diag.flags |= g.flags;
        if matches!(self.state, State::LineMove | State::ProgramLine) {
            self.line.observe_guard(g.scale, elapsed);
        }
        if matches!(self.state, State::Idle) {
            self.reset_reference(cx.q);
        } else if !matches!(
            self.state,
            State::JointMove { .. } | State::Stream { .. } | State::Program { .. }
        ) {
            self.record_free(cx, &g.velocity, h);
        }
        g.velocity
    }

    /// One tick of a joint move: the trajectory's velocity plus P on the tracking
    /// error; done (holding) once the trajectory has ended inside the tolerance.
    #[inline(never)]
    fn joint_move_step(
        &mut self,
        cx: &mut Ctx<'_, N>,
        mut time: MoveTime<f32>,
        target: Joints<f32, N>,
        h: f32,
    ) -> Joints<f32, N> {
        time.advance(h);
        let (desired, faulted) = self.follow(cx, time, &target, h);
        if faulted {
            return desired;
        }
        let t = time.seconds();
        let to_go = (target - cx.q).amax();
        let end = self.traj.duration();
        if t >= end && to_go <= cx.model.config().joint_tolerance {
            self.finish_move(cx, MoveStatus::Reached);
            self.state = State::Hold { target };
        } else if t >= end + self.settle_time(cx) {
            self.finish_move(cx, MoveStatus::Stalled);
            self.state = State::Hold { target };
        } else {
            self.state = State::JointMove { t: time, target };
        }
        desired
    }

    /// One tick of a stream: its latest target's trajectory followed as a joint move;
    /// at the target the arm stays there, streaming, until the next one or the
    /// deadline.
    #[inline(never)]
    fn stream_step(
        &mut self,
        cx: &mut Ctx<'_, N>,
        mut time: MoveTime<f32>,
        target: Joints<f32, N>,
        h: f32,
    ) -> Joints<f32, N> {
        time.advance(h);
        let (desired, faulted) = self.follow(cx, time, &target, h);
        if !faulted {
            self.state = State::Stream { t: time, target };
        }
        desired
    }

    /// The command that follows the joint trajectory at `time` (its velocity plus P on
    /// the tracking error), with the commanded state and the tracking error recorded;
    /// and whether the tracking error faulted (the ramped stop has started).
    #[inline(never)]
    fn follow(
        &mut self,
        cx: &mut Ctx<'_, N>,
        time: MoveTime<f32>,
        target: &Joints<f32, N>,
        h: f32,
    ) -> (Joints<f32, N>, bool) {
        let sample = self.traj.sample(time);
        let mut desired = Joints::<f32, N>::zeros();
        let (mut worst, mut worst_joint) = (0f32, 0usize);
        let ff = self.traj.mean_velocities(time, h);
        let dt = cx.model.dt();
        for (i, ((((((d, s), q), est), l), ff), prev)) in desired
            .iter_mut()
            .zip(sample.iter())
            .zip(cx.q.iter())
            .zip(cx.estimate.iter())
            .zip(cx.model.limits().iter())
            .zip(ff)
            .zip(self.qd.iter())
            .enumerate()
        {
            // The tracking bound is on the reading; the feedback on the estimate.
            let lag = (s.position - q).abs();
            if lag > worst {
                worst = lag;
                worst_joint = i;
            }
            let e = s.position - est;
            // The feed-forward is the reference's mean velocity from this sample to
            // the next: held for the tick, it arrives where the next sample is. The
            // sample's own velocity put the arm ahead of the reference by a·dt/(2K)
            // while it decelerated (0.7 mrad at 9.5 rad/s²), into a limit a move ends
            // at. Clamped per joint: a reference cruising at the speed limit plus the
            // feedback term would ask the guard for more, and the guard scales every
            // joint's change by one factor (zero there), freezing all the others.
            let (lo, hi) = approach_limits(l.velocity, l.jerk, *prev, dt);
            *d = (ff + cx.model.config().gains.joint * e).max(lo).min(hi);
        }
        for (c, s) in self.cmd.iter_mut().zip(&sample) {
            *c = s.state();
        }
        self.tracking = Some(worst);
        self.diag = Diag {
            joint_error: Some((target - cx.q).norm()),
            ..Diag::default()
        };
        if worst > cx.model.config().tracking_limit {
            self.fault_with_ramp(
                cx,
                Fault::TrackingError {
                    joint: index_u8(worst_joint),
                },
            );
            return (desired, true);
        }
        (desired, false)
    }

    /// How long a move may take to settle inside its tolerance after its trajectory
    /// ended (the stall window).
    fn settle_time(&self, cx: &Ctx<'_, N>) -> f32 {
        f32::from(cx.model.config().stall_window_ms) / 1000.0
    }
}

#[cfg(test)]
mod tests;

/// The band a followed command may take this tick, `[-v_max, v_max]` narrowed so that
/// the command comes into the velocity limit along a jerk-limited approach: from the
/// last command `prev`, a rise `x` this tick (an acceleration `x/dt`) is allowed while
/// that acceleration can still be ramped down at `jerk` before the limit,
/// `prev + x + (x/dt)²/(2·jerk) ≤ v_max`. (A reference within the headroom never comes
/// near it; a feedback term after a disturbance, or a late tick, would otherwise meet
/// the clamp at full acceleration: a jerk of `a/dt`.) Once the command satisfies the
/// condition it does every tick after, and the band's edge then falls by at most
/// `jerk·dt` of acceleration per tick.
fn approach_limits(v_max: f32, jerk: f32, prev: f32, dt: f32) -> (f32, f32) {
    let rise = |room: f32| {
        let room = room.max(0.0);
        let k = jerk * dt * dt;
        if k.is_nan() || k <= 0.0 {
            return room;
        }
        // The positive root of x²/(2k) + x − room = 0, in a form without cancellation.
        let x = 2.0 * room / (1.0 + libm::sqrtf(1.0 + 2.0 * room / k));
        x.min(room)
    };
    let hi = (prev + rise(v_max - prev)).min(v_max);
    let lo = (prev - rise(v_max + prev)).max(-v_max);
    (lo.min(hi), hi)
}
