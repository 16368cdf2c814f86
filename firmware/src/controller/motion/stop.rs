//! Stops and faults: the ramped stop (jerk-limited per joint, its profile frozen when
//! it starts), the fault that ramps first and then latches, and the e-stop's
//! immediate one.

use chasles_core::trajectory::{velocity_step, AxisLimits, AxisState};
use chasles_core::Joints;
use chasles_wire::{DeviceMsg, Event, Fault, MotionScale, MoveStatus};

use super::state::{AfterStop, Diag, State, FAULT_AT_REST, STOPPED, STOP_HEADROOM};
use super::{Ctx, Motion, Priority};

impl<const N: usize> Motion<N> {
    /// Faults at once: zero velocity now. Only the e-stop and a stop that has ended
    /// come here; every other fault ramps first ([`Motion::fault_with_ramp`]).
    pub(in crate::controller) fn enter_fault(&mut self, cx: &mut Ctx<'_, N>, fault: Fault) {
        self.finish_move(cx, MoveStatus::Aborted);
        self.state = State::Faulted { fault };
        self.qd = Joints::zeros();
        self.reset_reference(cx.q);
        self.diag = Diag::default();
        self.tracking = None;
        cx.out
            .send(&DeviceMsg::Event(Event::Faulted { fault }), Priority::Reply);
    }

    /// A fault that stops with a ramp, then latches. A latched fault (above all an
    /// e-stop) is never replaced, and a stop already ending in a fault keeps the first.
    pub(in crate::controller) fn fault_with_ramp(&mut self, cx: &mut Ctx<'_, N>, fault: Fault) {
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
                    self.finish_move(cx, MoveStatus::Aborted);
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
                self.finish_move(cx, MoveStatus::Aborted);
                self.state = State::Stopping {
                    then: AfterStop::Fault(fault),
                    limits,
                    ticks_left,
                };
            }
            _ => self.begin_stop(cx, AfterStop::Fault(fault), MoveStatus::Aborted),
        }
    }

    /// Starts a ramped stop from the commanded state, its profile frozen now: each
    /// joint decelerates with `min(a_max, deceleration)` and its jerk limit.
    pub(super) fn begin_stop(&mut self, cx: &mut Ctx<'_, N>, then: AfterStop, status: MoveStatus) {
        self.finish_move(cx, status);
        self.adopt_command();
        self.state = self.stopping(cx, then);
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

    /// The stopping state for a stop starting now (see [`Motion::begin_stop`]).
    #[inline(never)]
    pub(super) fn stopping(&self, cx: &Ctx<'_, N>, then: AfterStop) -> State<N> {
        let decel = cx.model.config().gains.deceleration;
        let mut limits = cx.model.axis_limits(&MotionScale::FULL);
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
        let ticks = ((longest * 1.5 + 0.1) * f32::from(cx.model.config().tick_hz)) as u32;
        State::Stopping {
            then,
            limits,
            ticks_left: ticks.max(1),
        }
    }

    /// A control law failed: ramp down and fault.
    pub(super) fn control_failed(&mut self, cx: &mut Ctx<'_, N>, h: f32) -> Joints<f32, N> {
        if let State::Jog { fault, .. } = self.state {
            // The jog law failed: its line cannot be followed to a stop; each joint
            // ramps down on its own.
            let f = fault.unwrap_or(Fault::ControlFailure);
            self.begin_stop(cx, AfterStop::Fault(f), MoveStatus::Aborted);
        } else {
            self.fault_with_ramp(cx, Fault::ControlFailure);
        }
        match self.state {
            State::Stopping {
                then,
                limits,
                ticks_left,
            } => self.stop_step(cx, then, &limits, ticks_left, h),
            _ => self.guard(cx, &Joints::zeros(), h).velocity,
        }
    }

    /// Each joint's jerk-limited approach from its commanded velocity and acceleration
    /// to `target` (a jog's joint velocity, or zero for a stop).
    #[inline(never)]
    fn ramp_toward(
        &mut self,
        cx: &mut Ctx<'_, N>,
        target: &Joints<f32, N>,
        limits: &[AxisLimits<f32>; N],
        dt: f32,
    ) -> Joints<f32, N> {
        let mut out = Joints::<f32, N>::zeros();
        for ((((o, c), l), q), x) in out
            .iter_mut()
            .zip(self.cmd.iter_mut())
            .zip(limits.iter())
            .zip(cx.q.iter())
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
    pub(super) fn stop_step(
        &mut self,
        cx: &mut Ctx<'_, N>,
        then: AfterStop,
        limits: &[AxisLimits<f32>; N],
        ticks_left: u32,
        h: f32,
    ) -> Joints<f32, N> {
        self.diag = Diag::default();
        if ticks_left == 0 {
            self.enter_fault(cx, Fault::StopTimeout);
            return Joints::zeros();
        }
        if let State::Stopping { ticks_left: t, .. } = &mut self.state {
            *t = ticks_left - 1;
        }
        let v = self.ramp_toward(cx, &Joints::zeros(), limits, h);
        let g = self.guard(cx, &v, h);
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
                AfterStop::Hold | AfterStop::Settle => self.hold_here(cx),
                AfterStop::Fault(f) => self.enter_fault(cx, f),
                AfterStop::Line(p) => self.start_pending_line(cx, &p),
                AfterStop::Program => self.start_pending_program(cx),
            }
            self.reset_reference(cx.q);
            if matches!(self.state, State::Faulted { .. }) {
                return Joints::zeros();
            }
        }
        g.velocity
    }
}
