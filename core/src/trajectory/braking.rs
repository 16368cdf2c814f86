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
