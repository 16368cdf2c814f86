//! Braking distance and the speed cap toward a position limit.

use core::cmp::Ordering;

use super::profile::Ramp;
use super::AxisLimits;
use crate::scalar::{lit, Real};

/// The highest speed from which an axis at zero acceleration can still stop within
/// `distance`, with the jerk-limited ramp of [`super::velocity_step`] (exact, jerk
/// aware; the jerk-free `√(2·a·d)` is larger by up to the ramp time's share):
///
/// - `d ≤ a³/j²` (the acceleration limit is not reached): `v = ∛(j·d²)`;
/// - otherwise: `v = (−a²/j + √(a⁴/j² + 8·a·d)) / 2`, from `d = v/2 · (v/a + a/j)`.
///
/// Not capped at `limits.velocity`. Zero for `distance ≤ 0`, NaN, or invalid limits.
/// A joint that is still accelerating needs more room: compare
/// [`stopping_distance`] of its full state with the distance instead.
#[must_use]
pub fn braking_speed<T: Real>(distance: T, limits: &AxisLimits<T>) -> T {
    let z = T::zero();
    if limits.validate().is_err() || distance.partial_cmp(&z) != Some(Ordering::Greater) {
        return z;
    }
    let (a, j) = (limits.acceleration, limits.jerk);
    if !distance.is_finite() {
        return distance;
    }
    let ramp = a / j;
    if distance <= a * ramp * ramp {
        (j * distance * distance).cbrt_fast()
    } else {
        let b = a * ramp;
        (-b + (b * b + lit::<T>(8.0) * a * distance).sqrt()) * lit::<T>(0.5)
    }
}

/// [`braking_speed`] crediting a deceleration already under way: the highest speed
/// from which an axis with `acceleration` along its motion (negative: decelerating)
/// can still stop within `distance` with the jerk-limited ramp of
/// [`super::velocity_step`] (so an axis following its own stop toward a limit is not
/// capped below it). Like [`braking_speed`], not capped at `limits.velocity`, but not
/// searched above it either: from [`braking_speed`] up to the speed limit, by 20
/// bisection steps between
/// [`braking_speed`] (the stop from zero acceleration, always feasible when
/// decelerating) and `min(√(2·a·d), v_max)` (no stop within the acceleration limit is
/// shorter than `v²/(2a)`): to `2⁻²⁰` of that interval, from below. A zero or positive
/// acceleration gives [`braking_speed`] itself: it does not count the room an
/// acceleration needs to be ramped off.
#[must_use]
pub fn braking_speed_decelerating<T: Real>(
    distance: T,
    acceleration: T,
    limits: &AxisLimits<T>,
) -> T {
    let lo = braking_speed(distance, limits);
    let z = T::zero();
    if acceleration.partial_cmp(&z) != Some(Ordering::Less) || !lo.is_finite() || lo <= z {
        return lo;
    }
    let a = acceleration.max(-limits.acceleration);
    let fits = |v: T| {
        let r = Ramp::new(v, a, z, limits.acceleration, limits.jerk);
        r.displacement_time(v, a).0 <= distance
    };
    if lo >= limits.velocity {
        return lo;
    }
    let mut lo = lo;
    let mut hi = (lit::<T>(2.0) * limits.acceleration * distance)
        .sqrt()
        .min(limits.velocity);
    if hi <= lo {
        return lo;
    }
    if fits(hi) {
        return hi;
    }
    for _ in 0..20 {
        let mid = (lo + hi) * lit::<T>(0.5);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// The signed distance a jerk-limited stop from `(velocity, acceleration)` travels
/// (what [`super::velocity_step`] toward zero covers). Zero with invalid limits or a
/// non-finite state.
#[must_use]
pub fn stopping_distance<T: Real>(velocity: T, acceleration: T, limits: &AxisLimits<T>) -> T {
    let z = T::zero();
    if limits.validate().is_err() || !velocity.is_finite() || !acceleration.is_finite() {
        return z;
    }
    let r = Ramp::new(velocity, acceleration, z, limits.acceleration, limits.jerk);
    let d = r.displacement_time(velocity, acceleration).0;
    if d.is_finite() {
        d
    } else {
        z
    }
}
