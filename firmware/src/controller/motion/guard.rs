//! The output guard: the last word on every commanded velocity but the e-stop's.
//!
//! Per joint, from what the drive was sent on the last tick (velocity `v`, and the
//! acceleration `a` that step implied), the next command `v' = v + a'·h` takes the
//! acceleration `a'` closest to what the mode asks for such that
//!
//! - `|a' − a| ≤ j_max·h` and `|a'| ≤ a_max` (jerk and acceleration, one tick's change
//!   whatever the tick's lateness: `h` is one control period, never the elapsed time);
//! - `v' + a'·|a'|/(2·j_max)` stays within `±v_max` (the acceleration can be ramped off
//!   before the speed limit);
//! - from `(v', a')` a jerk-limited stop ends inside the position limits (the distance
//!   of [`stopping_distance`] plus one tick of travel; outside a limit: no further out).
//!
//! A mode whose request changes smoothly (a trajectory, a ramp) passes untouched. A
//! request that jumps (a mode change) is approached by the discrete time-optimal
//! jerk-limited approach to it, the request's own rate of change carried along: the
//! largest change of acceleration whose ramp back to zero lands on the request, not
//! beyond it. When no acceleration in the jerk
//! range satisfies a position or speed constraint (a model narrowed under a moving
//! arm), the joint brakes at full jerk. Every constraint is monotone in `a'`, so the
//! admissible accelerations form an interval, found by bisection only near a limit.
//!
//! [`stopping_distance`]: chasles_core::trajectory::stopping_distance

use chasles_core::nalgebra::ComplexField;
use chasles_core::trajectory::{stopping_distance, AxisLimits};
use chasles_core::JointLimits;

/// Bisection steps toward a constraint's boundary (to 2⁻¹⁴ of one tick's jerk range).
const BISECTIONS: usize = 14;
/// The fraction of the acceleration and jerk limits the guard's own ramp toward a
/// request that jumped uses.
const RAMP_HEADROOM: f32 = 0.98;
/// Relative slack of the speed constraint (rounding of `v + a·h`).
const SPEED_SLACK: f32 = 1e-6;

/// What the guard made of one joint's request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Step {
    /// The velocity to send.
    pub velocity: f32,
    /// The acceleration it implies over the tick, `(v' − v)/h`.
    pub acceleration: f32,
    /// A speed or position constraint held the request back.
    pub limited: bool,
    /// The position constraint is the one that did.
    pub position_limited: bool,
}

/// One joint's constraints at the measured position `q` (see the module docs).
struct Axis<'a> {
    l: &'a JointLimits<f32>,
    lim: AxisLimits<f32>,
    q: f32,
    v: f32,
    h: f32,
    /// Far enough from both position limits that no stop from any admissible state
    /// reaches them: the position constraints are skipped.
    far: bool,
}

impl Axis<'_> {
    fn upper_ok(&self, a: f32) -> bool {
        let v = self.v + a * self.h;
        if v + a * a.max(0.0) / (2.0 * self.lim.jerk) > self.lim.velocity * (1.0 + SPEED_SLACK) {
            return false;
        }
        if self.far || (v <= 0.0 && a <= 0.0) {
            return true;
        }
        let room = (self.l.upper - self.q).max(0.0);
        v.max(0.0) * self.h + stopping_distance(v, a, &self.lim) <= room
    }

    fn lower_ok(&self, a: f32) -> bool {
        let v = self.v + a * self.h;
        if v + a * a.min(0.0) / (2.0 * self.lim.jerk) < -self.lim.velocity * (1.0 + SPEED_SLACK) {
            return false;
        }
        if self.far || (v >= 0.0 && a >= 0.0) {
            return true;
        }
        let room = (self.q - self.l.lower).max(0.0);
        v.min(0.0) * self.h + stopping_distance(v, a, &self.lim) >= -room
    }
}

/// The largest `x` in `[ok, bad]` (or the smallest, for `ok > bad`) that `fits`, given
/// that `ok` fits and `bad` does not.
fn boundary(mut ok: f32, mut bad: f32, fits: impl Fn(f32) -> bool) -> f32 {
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (ok + bad);
        if fits(mid) {
            ok = mid;
        } else {
            bad = mid;
        }
    }
    ok
}

/// The velocity a ramp of the acceleration from `b` down to zero at `dj` per tick adds
/// (signed, `h·Σ (b − i·dj)` over the ticks it takes): what a tick's acceleration still
/// carries the velocity on by.
fn ramp_off(b: f32, dj: f32, h: f32) -> f32 {
    let m = ComplexField::floor(b.abs() / dj);
    let gain = h * (m * b.abs() - dj * m * (m + 1.0) * 0.5);
    gain.max(0.0).copysign(b)
}

/// The discrete time-optimal approach to a velocity `gap` ahead: the next relative
/// acceleration, within `dj` of the last one `b`, that closes the gap fastest without
/// overshooting it (the velocity after this tick plus [`ramp_off`] of it lands on the
/// gap or short of it). Found by bisection between the two ends of the jerk range.
fn approach(gap: f32, b: f32, dj: f32, h: f32) -> f32 {
    let landing = |x: f32| h * x + ramp_off(x, dj, h) - gap;
    let (lo, hi) = (b - dj, b + dj);
    if landing(hi) <= 0.0 {
        return hi;
    }
    if landing(lo) >= 0.0 {
        return lo;
    }
    boundary(lo, hi, |x| landing(x) <= 0.0)
}

/// What the guard knows of one joint: its measured position, the command sent on the
/// last tick (velocity and the acceleration of that step), and the request of the
/// last tick with the time since.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Sent {
    pub q: f32,
    pub v: f32,
    pub a: f32,
    pub last_request: f32,
    pub elapsed: f32,
}

/// The next command of one joint (see the module docs): `desired` is what the mode
/// asks, `h` one control period.
pub(super) fn step(l: &JointLimits<f32>, sent: &Sent, desired: f32, h: f32) -> Step {
    let Sent { q, v, a, .. } = *sent;
    let lim = AxisLimits::from(l);
    let jh = l.jerk * h;
    let (mut lo, mut hi) = ((a - jh).max(-l.acceleration), (a + jh).min(l.acceleration));
    if lo > hi {
        // Beyond a_max (a model narrowed meanwhile): back at full jerk.
        let back = if a > 0.0 { a - jh } else { a + jh };
        (lo, hi) = (back, back);
    }
    let desired = if desired.is_finite() { desired } else { 0.0 };
    let wanted = (desired - v) / h;
    // A request that follows a ramp at exactly the jerk or acceleration limit lands on
    // the range's edge up to rounding (of the velocities, divided by h): it passes. A
    // request that falls off a ramp at the limits could not be caught up with until
    // the ramp relaxes.
    let edge = 1e-3 * jh + 4.0 * f32::EPSILON * (v.abs() + desired.abs().min(1e30)) / h;
    let mut x = if (lo - edge..=hi + edge).contains(&wanted) {
        wanted.max(lo).min(hi)
    } else {
        // A jump: close the difference to the request, with the request's own rate
        // carried along (a change faster than a_max is a jump, not a rate).
        let rate = (desired - sent.last_request) / sent.elapsed.max(h);
        let rate = if rate.is_finite() && rate.abs() <= l.acceleration {
            rate
        } else {
            0.0
        };
        let b = approach(desired - v - rate * h, a - rate, RAMP_HEADROOM * jh, h);
        (rate + b).max(lo).min(hi)
    };
    if !x.is_finite() {
        x = lo.max(hi.min(0.0));
    }
    // The distance a stop from full speed at full acceleration needs, and a tick more.
    let reach = l.velocity * (h + l.velocity / l.acceleration + 2.0 * l.acceleration / l.jerk);
    let axis = Axis {
        l,
        lim,
        q,
        v,
        h,
        far: l.upper - q > reach && q - l.lower > reach,
    };
    let mut limited = false;
    if !axis.upper_ok(x) {
        limited = true;
        x = if axis.upper_ok(lo) {
            boundary(lo, x, |y| axis.upper_ok(y))
        } else {
            lo
        };
    } else if !axis.lower_ok(x) {
        limited = true;
        x = if axis.lower_ok(hi) {
            boundary(hi, x, |y| axis.lower_ok(y))
        } else {
            hi
        };
    }
    let mut next = v + x * h;
    if !next.is_finite() {
        next = 0.0;
    }
    // The speed limit is kept whatever rounding did.
    next = next.max(-l.velocity).min(l.velocity);
    let position_limited = limited && !axis.far;
    Step {
        velocity: next,
        acceleration: (next - v) / h,
        limited,
        position_limited,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> JointLimits<f32> {
        JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        }
    }

    fn sent(q: f32, v: f32, a: f32, last_request: f32) -> Sent {
        Sent {
            q,
            v,
            a,
            last_request,
            elapsed: 1e-3,
        }
    }

    /// A request that accelerates at 8 rad/s² jumps ahead by 4 ticks (the move clock
    /// after a late tick): the command catches up within the jerk limit and neither
    /// lags for long nor overshoots.
    #[test]
    fn a_moving_request_that_jumps_is_caught_up_with() {
        let l = limits();
        let h = 1e-3;
        let (mut v, mut a, mut last) = (0.2f32, 8.0f32, 0.2f32);
        let mut jerk = 0f32;
        let mut t = 0.0f32;
        let mut gap = 0f32;
        for k in 0..200 {
            t += if k == 10 { 5.0 * h } else { h };
            let want = 0.2 + 8.0 * t;
            let s = step(&l, &sent(0.0, v, a, last), want, h);
            jerk = jerk.max((s.acceleration - a).abs() / h / l.jerk);
            v = s.velocity;
            a = s.acceleration;
            last = want;
            if (140..175).contains(&k) {
                gap = gap.max((want - v).abs());
            }
        }
        assert!(jerk <= 1.001, "{jerk}");
        assert!(gap < 1e-4, "{gap}");
    }

    /// Runs the guard on a request for `ticks` ticks from rest at `q0`, integrating
    /// the position; returns the worst jerk ratio and the largest position reached.
    fn run(q0: f32, request: impl Fn(u32, f32) -> f32, ticks: u32) -> (f32, f32, f32) {
        let l = limits();
        let h = 1e-3;
        let (mut q, mut v, mut a) = (q0, 0.0f32, 0.0f32);
        let (mut jerk, mut top, mut speed) = (0f32, f32::MIN, 0f32);
        let mut last = 0.0;
        for k in 0..ticks {
            let want = request(k, q);
            let s = step(&l, &sent(q, v, a, last), want, h);
            last = want;
            jerk = jerk.max((s.acceleration - a).abs() / h / l.jerk);
            speed = speed.max(s.velocity.abs() / l.velocity);
            assert!(s.acceleration.abs() <= l.acceleration * 1.0001);
            v = s.velocity;
            a = s.acceleration;
            q += v * h;
            top = top.max(q);
        }
        (jerk, top, speed)
    }

    #[test]
    fn a_step_request_is_ramped_within_the_jerk_limit() {
        let (jerk, _, speed) = run(-0.9, |_, _| 1.5, 400);
        assert!(jerk <= 1.001, "{jerk}");
        assert!(speed <= 1.0 + 1e-5);
    }

    #[test]
    fn a_full_speed_request_into_a_limit_stops_inside_it() {
        let (jerk, top, speed) = run(-0.9, |_, _| 5.0, 3000);
        assert!(jerk <= 1.001, "{jerk}");
        assert!(speed <= 1.0 + 1e-5);
        assert!(top <= 1.0 + 1e-4, "{top}");
    }

    #[test]
    fn a_smooth_request_passes_untouched() {
        let l = limits();
        let h = 1e-3;
        // A sinusoid well inside the limits: v = 0.5 sin(2t).
        let (mut v, mut a) = (0.0f32, 0.0f32);
        for k in 1..2000 {
            let t = k as f32 * h;
            let want = 0.25 * (1.0 - (2.0 * t).cos());
            let s = step(&l, &sent(0.0, v, a, v), want, h);
            assert_eq!(s.velocity, want, "tick {k}");
            assert!(!s.limited);
            v = s.velocity;
            a = s.acceleration;
        }
    }

    #[test]
    fn outside_a_limit_the_joint_is_never_driven_further_out() {
        let l = limits();
        let h = 1e-3;
        // Moving up at 1 rad/s, 0.02 rad past the upper limit (a narrowed model).
        let (mut q, mut v, mut a) = (1.02f32, 1.0f32, 0.0f32);
        let mut jerk = 0f32;
        for _ in 0..2000 {
            let s = step(&l, &sent(q, v, a, 1.0), 1.0, h);
            jerk = jerk.max((s.acceleration - a).abs() / h / l.jerk);
            v = s.velocity;
            a = s.acceleration;
            q += v * h;
        }
        assert!(jerk <= 1.001, "{jerk}");
        assert!(v.abs() < 1e-3, "{v}");
    }
}
