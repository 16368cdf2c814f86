//! What a 1 kHz telemetry recording says of the commanded motion: the worst velocity,
//! acceleration and jerk as fractions of each joint's limit, the last two from the
//! commanded velocities of consecutive ticks (frames across a gap are skipped).

use chasles_wire::{Telemetry, WireJointLimits};

/// The worst of a recording, each a fraction of its joint's limit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LimitRatios {
    /// `max |q̇| / v_max`.
    pub velocity: f32,
    /// `max |Δq̇/Δt| / a_max`.
    pub acceleration: f32,
    /// `max |Δ²q̇/Δt²| / j_max`.
    pub jerk: f32,
}

impl LimitRatios {
    /// All three at most `bound`.
    #[must_use]
    pub fn within(&self, bound: f32) -> bool {
        self.velocity <= bound && self.acceleration <= bound && self.jerk <= bound
    }
}

impl std::fmt::Display for LimitRatios {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "velocity {:.3}, acceleration {:.3}, jerk {:.3} of the limits",
            self.velocity, self.acceleration, self.jerk
        )
    }
}

/// The worst ratios of `frames` (telemetry every tick, `dt` seconds apart) against
/// `limits`.
#[must_use]
pub fn limit_ratios(frames: &[Telemetry], limits: &[WireJointLimits], dt: f32) -> LimitRatios {
    let mut r = LimitRatios::default();
    for f in frames {
        for (v, l) in f.velocities.iter().zip(limits) {
            r.velocity = r.velocity.max(v.abs() / l.velocity);
        }
    }
    for w in frames.windows(3) {
        if w[1].tick.wrapping_sub(w[0].tick) != 1 || w[2].tick.wrapping_sub(w[1].tick) != 1 {
            continue;
        }
        for (i, l) in limits.iter().enumerate() {
            let (v0, v1, v2) = (w[0].velocities[i], w[1].velocities[i], w[2].velocities[i]);
            r.acceleration = r.acceleration.max((v2 - v1).abs() / dt / l.acceleration);
            r.jerk = r
                .jerk
                .max(((v2 - v1) - (v1 - v0)).abs() / (dt * dt) / l.jerk);
        }
    }
    r
}
