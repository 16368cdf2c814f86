//! Jogging: the tool moves with a constant twist, and starts and stops along it.
//!
//! The jog ramps the twist, not the joints: the command is `σ·u`, where `u` is the
//! joint velocity of the full twist (the jog law's damped solve at the measured
//! position, with its joint-limit handling) and the speed fraction `σ ∈ [0, 1]` follows
//! a jerk-limited ramp ([`velocity_step`]) — to its cap while the jog runs, to zero
//! when it ends. Every joint then starts and stops in proportion, so the tool stays on
//! the commanded line through the stop too (per-joint ramps, which end at different
//! times, bent it: 6.8 cm off a 0.5 m/s jog, measured).
//!
//! The ramp's limits come from the twist: `σ` is capped by the Cartesian speed limits
//! of straight lines and by each joint's speed limit (with the joint-move headroom);
//! its rate and jerk by the Cartesian acceleration and jerk limits and by half of each
//! joint's (the other half for the Jacobian's change along the way, as for lines).
//!
//! [`velocity_step`]: chasles_core::trajectory::velocity_step

use chasles_core::control::{self, ReferenceFrame};
use chasles_core::trajectory::{braking_speed, velocity_step, AxisLimits, AxisState};
use chasles_core::{Joints, Twist};
use chasles_wire::MoveStatus;

use super::plan::JOINT_MOVE_HEADROOM;
use super::state::{Diag, State, FAULT_AT_REST, STOPPED};
use super::{Ctx, Motion};

/// A speed fraction this small, with its rate, is a jog at rest.
const AT_REST: f32 = 1e-6;
/// Bounds on the ramp's rate and jerk (1/s², 1/s³) for a twist that barely moves a
/// joint (keeps the limits finite).
const MAX_RATE: f32 = 1e4;
const MAX_JERK: f32 = 1e6;

/// The speed fraction's cap, rate and jerk limits for `twist` and its joint velocity
/// `u` (see the module docs).
fn fraction_limits<const N: usize>(
    twist: &Twist<f32>,
    u: &Joints<f32, N>,
    joints: &[chasles_core::JointLimits<f32>; N],
    cart: &chasles_core::path::CartesianLimits<f32>,
) -> (f32, AxisLimits<f32>) {
    let (mut top, mut rate, mut jerk) = (1f32, MAX_RATE, MAX_JERK);
    for (speed, v, a, j) in [
        (
            twist.linear().norm(),
            cart.linear_velocity,
            cart.linear_acceleration,
            cart.linear_jerk,
        ),
        (
            twist.angular().norm(),
            cart.angular_velocity,
            cart.angular_acceleration,
            cart.angular_jerk,
        ),
    ] {
        if speed > 0.0 {
            top = top.min(v / speed);
            rate = rate.min(a / speed);
            jerk = jerk.min(j / speed);
        }
    }
    for (x, l) in u.iter().zip(joints.iter()) {
        let r = x.abs();
        if r > 0.0 {
            top = top.min(JOINT_MOVE_HEADROOM * l.velocity / r);
            rate = rate.min(0.5 * l.acceleration / r);
            jerk = jerk.min(0.5 * l.jerk / r);
        }
    }
    (
        top.max(0.0),
        AxisLimits {
            velocity: 1.0,
            acceleration: rate.max(f32::MIN_POSITIVE),
            jerk: jerk.max(f32::MIN_POSITIVE),
        },
    )
}

/// How a renewal with `new` continues a jog of `old`: `Some(k)`, the factor on the
/// speed fraction that keeps the commanded twist, when `new` points the same way (the
/// same twist: 1); `None` for another direction (or a zero twist).
pub(super) fn renewal(old: &Twist<f32>, new: &Twist<f32>) -> Option<f32> {
    if old == new {
        return Some(1.0);
    }
    let (a, b) = (old.as_vector(), new.as_vector());
    let (na, nb) = (a.norm(), b.norm());
    if na == 0.0 || nb == 0.0 {
        return None;
    }
    let cos = a.dot(b) / (na * nb);
    (cos >= 1.0 - 1e-6).then_some(na / nb)
}

/// The speed fraction `ramp` (and its rate) times `k`: the same commanded twist for a
/// jog twist `1/k` times as long.
pub(super) fn scale(ramp: AxisState<f32>, k: f32) -> AxisState<f32> {
    AxisState {
        position: 0.0,
        velocity: ramp.velocity * k,
        acceleration: ramp.acceleration * k,
    }
}

impl<const N: usize> Motion<N> {
    /// Whether jog `move_id` is running (not ending: its deadline, a stop).
    pub(in crate::controller) fn jog_running(&self, move_id: u32) -> bool {
        matches!(self.state, State::Jog { ending: false, .. }) && self.move_id == move_id
    }

    /// Starts (or renews) a jog of `t` in `frame` until the tick `until`; the move's id.
    pub(in crate::controller) fn jog(
        &mut self,
        cx: &mut Ctx<'_, N>,
        t: Twist<f32>,
        frame: ReferenceFrame,
        until: u32,
    ) -> u32 {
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
                let (twist, ramp, next) = match renewal(&now, &t) {
                    Some(k) if was == frame => (t, scale(ramp, k), None),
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
                self.move_id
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
                let (twist, frame_now, ramp, next) = match renewal(&now, &t) {
                    Some(k) if was == frame => (t, frame, scale(ramp, k), None),
                    _ => (now, was, ramp, Some((t, frame))),
                };
                self.start_move(
                    cx,
                    State::Jog {
                        twist,
                        frame: frame_now,
                        until,
                        ramp,
                        ending: false,
                        next,
                        fault: None,
                    },
                )
            }
            _ => {
                // A new jog from any other motion: the fraction starts at zero
                // and the guard takes the joints there from what they were
                // sent.
                self.adopt_command();
                self.start_move(
                    cx,
                    State::Jog {
                        twist: t,
                        frame,
                        until,
                        ramp: AxisState::at_rest(0.0),
                        ending: false,
                        next: None,
                        fault: None,
                    },
                )
            }
        }
    }

    /// Ends the jog in progress (its deadline passed, or `Stop`): reported stopped now,
    /// its twist ramped to zero on the commanded line, then hold.
    pub(super) fn end_jog(&mut self, cx: &mut Ctx<'_, N>) {
        if let State::Jog { ending, .. } = &mut self.state {
            if !*ending {
                *ending = true;
                self.finish_move(cx, MoveStatus::Stopped);
            }
        }
    }

    /// One tick of a jog: the joint velocity `σ·u` of this tick (`None` when the jog
    /// law fails). Holds once an ending jog is at rest; a jog with a twist waiting
    /// goes on with it once at rest.
    #[inline(never)]
    pub(super) fn jog_step(&mut self, cx: &mut Ctx<'_, N>, h: f32) -> Option<Joints<f32, N>> {
        let State::Jog {
            twist,
            frame,
            ramp,
            ending,
            next,
            fault,
            ..
        } = self.state
        else {
            return None;
        };
        let c = control::jog(cx.model.chain(), cx.q, &twist, frame, cx.model.jog_config()).ok()?;
        self.diag = Diag::of(&c.diagnostics);
        let u = c.velocity;
        let (top, limits) = fraction_limits(
            &twist,
            &u,
            cx.model.guard_limits(),
            &cx.model.config().cartesian,
        );
        let goal = if ending || next.is_some() {
            0.0
        } else {
            top.min(self.room_cap(cx, &u, &limits, ramp.velocity, h))
        };
        let step = velocity_step(
            AxisState {
                position: 0.0,
                ..ramp
            },
            goal,
            &limits,
            h,
        );
        // At rest: the fraction, and what the drives were sent (the guard may still
        // be taking them from a motion this jog preempted); into a fault only from
        // (all but) zero, which the drives then get at once.
        let still = if fault.is_some() {
            FAULT_AT_REST
        } else {
            STOPPED
        };
        let at_rest = step.velocity <= AT_REST
            && step.acceleration.abs() <= AT_REST
            && self.qd.amax() <= still
            && self.qdd.amax() <= 1e-2;
        if at_rest && ending {
            match fault {
                Some(f) => self.enter_fault(cx, f),
                None => self.hold_here(cx),
            }
            return Some(Joints::zeros());
        }
        if let State::Jog {
            twist: t,
            frame: f,
            ramp: r,
            next: n,
            ..
        } = &mut self.state
        {
            match n.take() {
                // At rest on the old line: the waiting twist takes over.
                Some((nt, nf)) if at_rest => (*t, *f, *r) = (nt, nf, AxisState::at_rest(0.0)),
                waiting => (*n, *r) = (waiting, step),
            }
        }
        Some(u * step.velocity.max(0.0))
    }

    /// The largest speed fraction from which the fraction's own stop (its limits
    /// halved, for the Jacobian's change on the way and an acceleration still under
    /// way) keeps every joint moving toward a position limit short of it by two ticks
    /// of travel and a milliradian: the whole jog slows for a limit, so the tool stays
    /// on its line instead of one joint being held back by the guard.
    fn room_cap(
        &self,
        cx: &Ctx<'_, N>,
        u: &Joints<f32, N>,
        limits: &AxisLimits<f32>,
        fraction: f32,
        h: f32,
    ) -> f32 {
        let half = AxisLimits {
            velocity: limits.velocity,
            acceleration: 0.5 * limits.acceleration,
            jerk: 0.5 * limits.jerk,
        };
        let mut cap = f32::INFINITY;
        for ((x, q), l) in u
            .iter()
            .zip(cx.q.iter())
            .zip(cx.model.guard_limits().iter())
        {
            let room = if *x > 0.0 {
                l.upper - q
            } else if *x < 0.0 {
                q - l.lower
            } else {
                continue;
            };
            let r = x.abs();
            let margin = 2.0 * r * fraction * h + 1e-3;
            cap = cap.min(braking_speed((room - margin).max(0.0) / r, &half));
        }
        cap
    }
}
