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
    let rows: Vec<(u32, Vec<f32>)> = frames
        .iter()
        .map(|f| (f.tick, f.velocities.to_vec()))
        .collect();
    ratios_of(&rows, limits, dt)
}

/// The worst ratios of `(tick, commanded velocities)` rows.
#[must_use]
pub fn ratios_of(rows: &[(u32, Vec<f32>)], limits: &[WireJointLimits], dt: f32) -> LimitRatios {
    let mut r = LimitRatios::default();
    for (_, v) in rows {
        for (v, l) in v.iter().zip(limits) {
            r.velocity = r.velocity.max(v.abs() / l.velocity);
        }
    }
    for w in rows.windows(3) {
        if w[1].0.wrapping_sub(w[0].0) != 1 || w[2].0.wrapping_sub(w[1].0) != 1 {
            continue;
        }
        for (i, l) in limits.iter().enumerate() {
            let (v0, v1, v2) = (w[0].1[i], w[1].1[i], w[2].1[i]);
            r.acceleration = r.acceleration.max((v2 - v1).abs() / dt / l.acceleration);
            r.jerk = r
                .jerk
                .max(((v2 - v1) - (v1 - v0)).abs() / (dt * dt) / l.jerk);
        }
    }
    r
}

/// The `(tick, commanded velocities)` rows of a recording CSV as `chasles record` and
/// `chasles stream --csv` write it (columns `tick` and `qd1..qdN`).
///
/// # Panics
/// When the file does not read or is not such a CSV.
#[must_use]
pub fn csv_velocities(path: &std::path::Path) -> Vec<(u32, Vec<f32>)> {
    let text = std::fs::read_to_string(path).expect("the recording reads");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name);
    let tick = col("tick").expect("a tick column");
    let qd: Vec<usize> = (1..).map_while(|i| col(&format!("qd{i}"))).collect();
    assert!(!qd.is_empty(), "qd columns in {head:?}");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[tick].parse().expect("a tick"),
                qd.iter()
                    .map(|&c| f[c].parse().expect("a velocity"))
                    .collect(),
            )
        })
        .collect()
}
