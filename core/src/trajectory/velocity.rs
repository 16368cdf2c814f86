//! Jerk-limited velocity tracking, one control period at a time: jogging and ramped
//! stops.

use super::profile::Ramp;
use super::{AxisLimits, AxisState};
use crate::scalar::Real;

/// One control period `dt` of the time-optimal jerk-limited move from the current
/// `(velocity, acceleration)` to `target_velocity` (clamped to `±limits.velocity`; a
/// non-finite target means 0, a stop): `|a| ≤ a_max`, `|jerk| ≤ j_max`, no overshoot
/// of the target beyond rounding. The step samples the exact continuous profile, so
/// calling it every period follows that profile; a renewed target simply starts a new
/// one from the current state (velocity and acceleration continuous). Position is
/// integrated exactly. Once reached, the target velocity is held with `a = 0`.
///
/// An `|a| > a_max` is ramped back at full jerk. With invalid limits, a non-finite
/// state or `dt` not finite and positive the state is returned unchanged (validate
/// limits once with [`AxisLimits::new`]).
#[must_use]
pub fn velocity_step<T: Real>(
    state: AxisState<T>,
    target_velocity: T,
    limits: &AxisLimits<T>,
    dt: T,
) -> AxisState<T> {
    let z = T::zero();
    if limits.validate().is_err() || !state.is_finite() || !dt.is_finite() || dt <= z {
        return state;
    }
    let vmax = limits.velocity;
    let vt = if target_velocity.is_finite() {
        target_velocity.max(-vmax).min(vmax)
    } else {
        z
    };
    let r = Ramp::new(
        state.velocity,
        state.acceleration,
        vt,
        limits.acceleration,
        limits.jerk,
    );
    let mut s = state;
    let mut left = dt;
    for (d, j) in r.dur.iter().zip(&r.jerk) {
        if *d >= left {
            return s.advance(*j, left);
        }
        s = s.advance(*j, *d);
        left -= *d;
    }
    // Target reached within the period: hold it exactly.
    AxisState::new(s.position + vt * left, vt, z)
}
