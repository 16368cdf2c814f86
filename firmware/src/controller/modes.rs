//! The modes: what each commands this tick, the ramped stop, faults, and the output
//! guard every commanded velocity goes through.

use chasles_core::control::{self, LimitReport, ReferenceFrame};
use chasles_core::trajectory::{velocity_step, AxisLimits, AxisState, MoveTime};
use chasles_core::{Joints, Pose, Twist};
use chasles_wire::{
    flags, DeviceMsg, Event, Fault, Mode, MotionScale, MoveReport, MoveStatus, Reply, Tolerance,
};

use super::link::Priority;
use super::{index_u8, Controller};

/// A straight-line move waiting for the arm to stop before it starts.
#[derive(Clone, Copy, Debug)]
pub(super) struct PendingLine {
    pub target: Pose<f32>,
    pub tolerance: Tolerance,
    pub scale: MotionScale,
}

/// What to do once a stop has finished.
#[derive(Clone, Copy, Debug)]
pub(super) enum AfterStop {
    Hold,
    Fault(Fault),
    Line(PendingLine),
    /// A move ended within its tolerance with the command still moving (the feedback
    /// on the last of a line's pose error): the ramp down into hold. Reported as hold,
    /// and a new move may start from it (planned from the state it ramps through).
    Settle,
}

/// The mode with its data.
#[derive(Clone, Copy, Debug)]
// One mode at a time, in one slot of the controller; no heap to box the big ones.
#[allow(clippy::large_enum_variant)]
pub(super) enum State<const N: usize> {
    Idle,
    Hold {
        target: Joints<f32, N>,
    },
    /// Following the controller's joint trajectory (kept outside the state, so the
    /// state stays small to copy).
    JointMove {
        /// The time into the move (compensated: no drift over hours of ticks).
        t: MoveTime<f32>,
        target: Joints<f32, N>,
    },
    /// Following the controller's straight line (kept outside the state).
    LineMove,
    Jog {
        twist: Twist<f32>,
        frame: ReferenceFrame,
        until: u32,
        /// The fraction of the twist commanded (`velocity`), with its rate and jerk
        /// limited: a jog and its stop ramp the twist, so the tool stays on the
        /// commanded direction ([`super::jog`]).
        ramp: AxisState<f32>,
        /// Stopping (deadline or `Stop`): the fraction ramps to zero, then hold.
        ending: bool,
        /// A renewal with a twist of another direction: the fraction ramps to zero
        /// on this twist's line, then the jog goes on with that one.
        next: Option<(Twist<f32>, ReferenceFrame)>,
        /// Ending in a fault (the watchdog, an overrun, a sensor): latched once the
        /// fraction is at rest, the stop on the jog's line like any other.
        fault: Option<Fault>,
    },
    Stopping {
        then: AfterStop,
        /// The stop's profile, frozen when it started.
        limits: [AxisLimits<f32>; N],
        /// Control steps the stop may still take (counted in steps, not in clock
        /// ticks: a stalled loop does not time a stop out).
        ticks_left: u32,
    },
    Faulted {
        fault: Fault,
    },
}

impl<const N: usize> State<N> {
    pub(super) fn mode(&self) -> Mode {
        match self {
            Self::Idle => Mode::Idle,
            Self::Hold { .. } => Mode::Hold,
            Self::JointMove { .. } => Mode::JointMove,
            Self::LineMove => Mode::PoseMove,
            Self::Jog { ending: true, .. } => Mode::Stopping,
            Self::Jog { .. } => Mode::Jog,
            Self::Stopping {
                then: AfterStop::Settle,
                ..
            } => Mode::Hold,
            Self::Stopping { .. } => Mode::Stopping,
            Self::Faulted { .. } => Mode::Faulted,
        }
    }

    pub(super) fn moving(&self) -> bool {
        matches!(
            self,
            Self::JointMove { .. } | Self::LineMove | Self::Jog { .. }
        )
    }

    /// Ramping down into hold after a move ended (see [`AfterStop::Settle`]).
    pub(super) fn settling(&self) -> bool {
        matches!(
            self,
            Self::Stopping {
                then: AfterStop::Settle,
                ..
            }
        )
    }

    pub(super) fn pending_fault(&self) -> Option<Fault> {
        match self {
            Self::Stopping {
                then: AfterStop::Fault(f),
                ..
            }
            | Self::Jog { fault: Some(f), .. } => Some(*f),
            _ => None,
        }
    }
}

/// What the last control step saw (for telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Diag {
    pub position_error: Option<f32>,
    pub orientation_error: Option<f32>,
    pub joint_error: Option<f32>,
    pub sigma_min: Option<f32>,
    pub flags: u16,
}

impl Diag {
    pub(super) fn of(d: &control::Diagnostics<f32>) -> Self {
        Self {
            position_error: d.position_error,
            orientation_error: d.orientation_error,
            joint_error: d.joint_error,
            sigma_min: d.sigma_min,
            flags: limit_flags(&d.limits) | if d.damping > 0.0 { flags::DAMPED } else { 0 },
        }
    }
}

fn limit_flags(r: &LimitReport<f32>) -> u16 {
    let mut f = 0;
    if r.scale < 1.0 {
        f |= flags::VELOCITY_LIMITED;
    }
    if r.position_limited_count > 0 {
        f |= flags::POSITION_LIMITED;
    }
    f
}

/// `now` is at or past `t` (wrapping tick arithmetic).
pub(super) fn reached(now: u32, t: u32) -> bool {
    now.wrapping_sub(t) < (1 << 31)
}

/// The fraction of each joint's acceleration and jerk limits a ramped stop uses.
const STOP_HEADROOM: f32 = 0.98;

/// A stop into a fault ends (the drives get zero) once every command is below this.
pub(super) const FAULT_AT_REST: f32 = 1e-7;

/// Velocities below this count as stopped (rad/s or m/s).
pub(super) const STOPPED: f32 = 1e-4;

/// What the output guard did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Guarded<const N: usize> {
    pub velocity: Joints<f32, N>,
    /// The acceleration each joint's step implies over the tick.
    pub acceleration: Joints<f32, N>,
    /// The fraction of the requested change that was applied (1: none withheld).
    pub scale: f32,
    pub flags: u16,
}

impl<const N: usize> Controller<N> {
    /// Each joint's limits as a trajectory's, velocity and acceleration scaled.
    pub(super) fn axis_limits(&self, scale: &MotionScale) -> [AxisLimits<f32>; N] {
        self.chain.limits().map(|l| AxisLimits {
            velocity: l.velocity * scale.speed,
            acceleration: l.acceleration * scale.accel,
            jerk: l.jerk,
        })
    }

    /// The output guard ([`super::guard`]): each joint's next command, within its
    /// velocity, acceleration and jerk limits over one control period `h` and able to
    /// stop inside its position limits, as close to `desired` as that allows. `scale`
    /// is the smallest fraction of a joint's requested change that a speed or position
    /// constraint let through.
    #[inline(never)]
    pub(super) fn guard(&mut self, desired: &Joints<f32, N>, h: f32) -> Guarded<N> {
        let mut out = Joints::<f32, N>::zeros();
        let mut accel = Joints::<f32, N>::zeros();
        let mut s = 1f32;
        let mut f = 0;
        let elapsed = self.elapsed;
        let joints = self
            .chain
            .limits()
            .iter()
            .zip(self.q.iter())
            .zip(self.qd.iter().zip(self.qdd.iter()))
            .zip(desired.iter().zip(self.request.iter_mut()));
        for ((o, acc), (((l, q), (v, a)), (w, last))) in
            out.iter_mut().zip(accel.iter_mut()).zip(joints)
        {
            let sent = super::guard::Sent {
                q: *q,
                v: *v,
                a: *a,
                last_request: *last,
                elapsed,
            };
            let g = super::guard::step(l, &sent, *w, h);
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
    pub(super) fn record_free(&mut self, v: &Joints<f32, N>, dt: f32) {
        for (((c, prev), q), x) in self
            .cmd
            .iter_mut()
            .zip(self.qd.iter())
            .zip(self.q.iter())
            .zip(v.iter())
        {
            c.position = *q;
            c.velocity = *x;
            c.acceleration = if dt > 0.0 { (x - prev) / dt } else { 0.0 };
        }
    }

    pub(super) fn finish_move(&mut self, status: MoveStatus) {
        if self.last_move.status == MoveStatus::Active {
            self.last_move.status = status;
            let e = DeviceMsg::Event(Event::MoveFinished {
                move_id: self.last_move.id,
                status,
            });
            self.send(&e, Priority::Reply);
        }
    }

    /// Faults at once: zero velocity now. Only the e-stop and a stop that has ended
    /// come here; every other fault ramps first ([`Controller::fault_with_ramp`]).
    pub(super) fn enter_fault(&mut self, fault: Fault) {
        self.finish_move(MoveStatus::Aborted);
        self.state = State::Faulted { fault };
        self.qd = Joints::zeros();
        self.reset_reference();
        self.diag = Diag::default();
        self.tracking = None;
        self.send(&DeviceMsg::Event(Event::Faulted { fault }), Priority::Reply);
    }

    /// A fault that stops with a ramp, then latches. A latched fault (above all an
    /// e-stop) is never replaced, and a stop already ending in a fault keeps the first.
    pub(super) fn fault_with_ramp(&mut self, fault: Fault) {
        match self.state {
            State::Faulted { .. }
            | State::Stopping {
                then: AfterStop::Fault(_),
                ..
            }
            | State::Jog { fault: Some(_), .. } => {}
            // A jog stops on its line (not when its own law failed: that one cannot
            // be followed to a stop).
            State::Jog {
                fault: None,
                ending,
                ..
            } if fault != Fault::ControlFailure => {
                // An ending jog was reported stopped already; the fault latches at rest.
                if !ending {
                    self.finish_move(MoveStatus::Aborted);
                }
                if let State::Jog {
                    ending: e,
                    fault: f,
                    next,
                    ..
                } = &mut self.state
                {
                    *e = true;
                    *f = Some(fault);
                    *next = None;
                }
            }
            State::Stopping {
                limits, ticks_left, ..
            } => {
                self.finish_move(MoveStatus::Aborted);
                self.state = State::Stopping {
                    then: AfterStop::Fault(fault),
                    limits,
                    ticks_left,
                };
            }
            _ => self.begin_stop(AfterStop::Fault(fault), MoveStatus::Aborted),
        }
    }

    /// Starts a ramped stop from the commanded state, its profile frozen now: each
    /// joint decelerates with `min(a_max, deceleration)` and its jerk limit.
    pub(super) fn begin_stop(&mut self, then: AfterStop, status: MoveStatus) {
        self.finish_move(status);
        self.adopt_command();
        self.state = self.stopping(then);
    }

    /// A stop or a preempting motion continues from what the drives were sent: its
    /// velocity and the acceleration of its last step. In a joint move the commanded
    /// state is the trajectory's reference, which differs from the command by the
    /// feedback term: a ramp from the reference would step the velocity by it on its
    /// first tick (24x to 46x the jerk limit, measured; 48x for a jog preempting a
    /// move).
    pub(super) fn adopt_command(&mut self) {
        for ((c, v), a) in self.cmd.iter_mut().zip(self.qd.iter()).zip(self.qdd.iter()) {
            c.velocity = *v;
            c.acceleration = *a;
        }
    }

    /// The stopping state for a stop starting now (see [`Controller::begin_stop`]).
    #[inline(never)]
    pub(super) fn stopping(&self, then: AfterStop) -> State<N> {
        let decel = self.cfg.gains.deceleration;
        let mut limits = self.axis_limits(&MotionScale::FULL);
        let mut longest = 0f32;
        for (l, c) in limits.iter_mut().zip(self.cmd.iter()) {
            // A ramp at exactly the guard's limits sits on the edge of its range up to
            // rounding; one that fell off could not be caught up with.
            l.acceleration = l.acceleration.min(decel) * STOP_HEADROOM;
            l.jerk *= STOP_HEADROOM;
            let t = c.velocity.abs() / l.acceleration
                + (l.acceleration + c.acceleration.abs()) / l.jerk;
            longest = longest.max(t);
        }
        // Profile time plus half again and 100 ms (a float-to-int cast saturates; the
        // model's floors on acceleration and jerk keep this far below u32::MAX).
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let ticks = ((longest * 1.5 + 0.1) * f32::from(self.cfg.tick_hz)) as u32;
        State::Stopping {
            then,
            limits,
            ticks_left: ticks.max(1),
        }
    }

    pub(super) fn hold_here(&mut self) {
        self.state = State::Hold { target: self.q };
    }

    pub(super) fn start_move(&mut self, state: State<N>) -> u32 {
        self.finish_move(MoveStatus::Preempted);
        self.move_id = self.move_id.wrapping_add(1);
        self.last_move = MoveReport {
            id: self.move_id,
            status: MoveStatus::Active,
        };
        self.state = state;
        self.move_id
    }

    pub(super) fn move_started(&self, id: u32) -> Reply {
        Reply::MoveStarted { move_id: id }
    }

    /// A joint outside its limits by more than the margin whose command points further
    /// out (a joint outside its limits may always be driven back in).
    fn limit_violation(&self) -> Option<u8> {
        let m = self.cfg.limit_margin;
        self.chain
            .limits()
            .iter()
            .zip(self.q.iter().zip(self.qd.iter()))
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
    pub(super) fn step(&mut self, elapsed: f32) -> Joints<f32, N> {
        let h = self.dt();
        // A jog that is ending is a stop already: the watchdog does not stop it again.
        if self.state.moving() && !matches!(self.state, State::Jog { ending: true, .. }) {
            let timeout = self.ms_to_ticks(self.cfg.watchdog_ms);
            if self.now.wrapping_sub(self.last_rx) > timeout {
                self.fault_with_ramp(Fault::LinkLost);
            } else if let Some(j) = self.limit_violation() {
                self.fault_with_ramp(Fault::LimitViolation { joint: j });
            }
        }
        if let State::Jog {
            until,
            ending: false,
            ..
        } = self.state
        {
            if reached(self.now, until) {
                self.end_jog();
            }
        }
        if !matches!(self.state, State::JointMove { .. } | State::LineMove) {
            self.tracking = None;
        }
        let desired = match self.state {
            State::Faulted { .. } => {
                self.diag = Diag::default();
                self.reset_reference();
                return Joints::zeros();
            }
            State::Idle => {
                // At rest this is zero; after a model change from a hold that pushed
                // back, the guard ramps the last command down.
                self.diag = Diag::default();
                Joints::zeros()
            }
            State::Hold { target } => {
                match control::joint_p(&self.chain, &self.q, &target, &self.joint) {
                    Ok(c) => {
                        self.diag = Diag::of(&c.diagnostics);
                        c.velocity
                    }
                    Err(_) => return self.control_failed(h),
                }
            }
            State::JointMove { t, target } => self.joint_move_step(t, target, h),
            State::LineMove => match self.line_move_step(h, elapsed) {
                Some(v) => v,
                None => return self.control_failed(h),
            },
            State::Jog { .. } => match self.jog_step(h) {
                Some(v) => v,
                None => return self.control_failed(h),
            },
            State::Stopping {
                then,
                limits,
                ticks_left,
            } => return self.stop_step(then, &limits, ticks_left, h),
        };
        if matches!(self.state, State::Faulted { .. }) {
            // A jog that ended in its fault at rest: zero, latched.
            return Joints::zeros();
        }
        let g = self.guard(&desired, h);
        self.diag.flags |= g.flags;
        if matches!(self.state, State::LineMove) {
            self.line.observe_guard(g.scale, elapsed);
        }
        if matches!(self.state, State::Idle) {
            self.reset_reference();
        } else if !matches!(self.state, State::JointMove { .. }) {
            self.record_free(&g.velocity, h);
        }
        g.velocity
    }

    /// A control law failed: ramp down and fault.
    fn control_failed(&mut self, h: f32) -> Joints<f32, N> {
        if let State::Jog { fault, .. } = self.state {
            // The jog law failed: its line cannot be followed to a stop; each joint
            // ramps down on its own.
            let f = fault.unwrap_or(Fault::ControlFailure);
            self.begin_stop(AfterStop::Fault(f), MoveStatus::Aborted);
        } else {
            self.fault_with_ramp(Fault::ControlFailure);
        }
        match self.state {
            State::Stopping {
                then,
                limits,
                ticks_left,
            } => self.stop_step(then, &limits, ticks_left, h),
            _ => self.guard(&Joints::zeros(), h).velocity,
        }
    }

    /// Each joint's jerk-limited approach from its commanded velocity and acceleration
    /// to `target` (a jog's joint velocity, or zero for a stop).
    #[inline(never)]
    fn ramp_toward(
        &mut self,
        target: &Joints<f32, N>,
        limits: &[AxisLimits<f32>; N],
        dt: f32,
    ) -> Joints<f32, N> {
        let mut out = Joints::<f32, N>::zeros();
        for ((((o, c), l), q), x) in out
            .iter_mut()
            .zip(self.cmd.iter_mut())
            .zip(limits.iter())
            .zip(self.q.iter())
            .zip(target.iter())
        {
            let next = velocity_step(AxisState { position: *q, ..*c }, *x, l, dt);
            *o = next.velocity;
            *c = AxisState {
                position: *q,
                ..next
            };
        }
        out
    }

    /// One tick of a ramped stop; at rest, holds, faults or starts the pending line.
    #[inline(never)]
    fn stop_step(
        &mut self,
        then: AfterStop,
        limits: &[AxisLimits<f32>; N],
        ticks_left: u32,
        h: f32,
    ) -> Joints<f32, N> {
        self.diag = Diag::default();
        if ticks_left == 0 {
            self.enter_fault(Fault::StopTimeout);
            return Joints::zeros();
        }
        if let State::Stopping { ticks_left: t, .. } = &mut self.state {
            *t = ticks_left - 1;
        }
        let v = self.ramp_toward(&Joints::zeros(), limits, h);
        let g = self.guard(&v, h);
        self.diag.flags |= g.flags;
        // Into a fault the drives get zero at once: only from (all but) zero, so the
        // last step is no jerk; into hold the guard goes on from what was sent.
        let still = if matches!(then, AfterStop::Fault(_)) {
            FAULT_AT_REST
        } else {
            STOPPED
        };
        let at_rest = g.velocity.amax() <= still
            && g.acceleration.amax() <= 1e-2
            && self.cmd.iter().all(|c| c.acceleration.abs() <= 1e-2);
        if at_rest {
            match then {
                AfterStop::Hold | AfterStop::Settle => self.hold_here(),
                AfterStop::Fault(f) => self.enter_fault(f),
                AfterStop::Line(p) => self.start_pending_line(&p),
            }
            self.reset_reference();
            if matches!(self.state, State::Faulted { .. }) {
                return Joints::zeros();
            }
        }
        g.velocity
    }

    /// One tick of a joint move: the trajectory's velocity plus P on the tracking
    /// error; done (holding) once the trajectory has ended inside the tolerance.
    #[inline(never)]
    fn joint_move_step(
        &mut self,
        mut time: MoveTime<f32>,
        target: Joints<f32, N>,
        h: f32,
    ) -> Joints<f32, N> {
        time.advance(h);
        let t = time.seconds();
        let sample = self.traj.sample_at(&time);
        let mut desired = Joints::<f32, N>::zeros();
        let (mut worst, mut worst_joint) = (0f32, 0usize);
        let ff = self.traj.mean_velocities(&time, h);
        for (i, ((((d, s), q), l), ff)) in desired
            .iter_mut()
            .zip(sample.iter())
            .zip(self.q.iter())
            .zip(self.chain.limits().iter())
            .zip(ff)
            .enumerate()
        {
            let e = s.position - q;
            if e.abs() > worst {
                worst = e.abs();
                worst_joint = i;
            }
            // The feed-forward is the reference's mean velocity from this sample to
            // the next: held for the tick, it arrives where the next sample is. The
            // sample's own velocity put the arm ahead of the reference by a·dt/(2K)
            // while it decelerated (0.7 mrad at 9.5 rad/s²), into a limit a move ends
            // at. Clamped per joint: a reference cruising at the speed limit plus the
            // feedback term would ask the guard for more, and the guard scales every
            // joint's change by one factor (zero there), freezing all the others.
            *d = (ff + self.cfg.gains.joint * e)
                .max(-l.velocity)
                .min(l.velocity);
        }
        self.cmd = sample;
        self.tracking = Some(worst);
        let to_go = (target - self.q).amax();
        self.diag = Diag {
            joint_error: Some((target - self.q).norm()),
            ..Diag::default()
        };
        if worst > self.cfg.tracking_limit {
            self.fault_with_ramp(Fault::TrackingError {
                joint: index_u8(worst_joint),
            });
            return desired;
        }
        let end = self.traj.duration();
        if t >= end && to_go <= self.cfg.joint_tolerance {
            self.finish_move(MoveStatus::Reached);
            self.state = State::Hold { target };
        } else if t >= end + self.settle_time() {
            self.finish_move(MoveStatus::Stalled);
            self.state = State::Hold { target };
        } else {
            self.state = State::JointMove { t: time, target };
        }
        desired
    }

    /// How long a move may take to settle inside its tolerance after its trajectory
    /// ended (the stall window).
    pub(super) fn settle_time(&self) -> f32 {
        f32::from(self.cfg.stall_window_ms) / 1000.0
    }
}
