//! Where a planned joint trajectory goes: whether it stays inside the position limits
//! on its way, not only at its end.
//!
//! A plan from a moving state overshoots when it cannot brake before its target within
//! its (scaled) acceleration: a target near a limit, taken at speed under a small
//! acceleration scale, is then planned past the limit, where the guard would hold the
//! joint and the tracking check fault. Each profile is bang-bang in jerk, so between
//! phase boundaries the velocity is a quadratic in time: the position's extremes are
//! at the phase boundaries or at the velocity's roots inside a phase, found in closed
//! form, and the positions there are the profile's own samples.

use chasles_core::trajectory::{JointTrajectory, Profile};
use chasles_core::JointLimits;

/// How far past a position limit a plan may go (rad or m): rounding, not motion.
const SLACK: f32 = 1e-5;

/// Whether any joint's trajectory goes past a position limit on the way: further out
/// than the limit, or than its start where it starts outside (a joint held at a limit
/// may read a hair past it).
pub(super) fn leaves_limits<const N: usize>(
    traj: &JointTrajectory<f32, N>,
    limits: &[JointLimits<f32>; N],
) -> bool {
    traj.profiles().iter().zip(limits).any(|(p, l)| {
        let x0 = p.start().position;
        let (lo, hi) = position_range(p);
        lo < l.lower.min(x0) - SLACK || hi > l.upper.max(x0) + SLACK
    })
}

/// The lowest and highest positions `p` passes through. Each phase's start state is
/// the profile's own sample (no integration here to drift over a long cruise); within
/// it the velocity is `v + a·t + j·t²/2`, whose roots are the extremes.
fn position_range(p: &Profile<f32>) -> (f32, f32) {
    let (mut lo, mut hi) = {
        let (a, b) = (p.start().position, p.target());
        (a.min(b), a.max(b))
    };
    let mut t0 = 0f32;
    for (d, j) in p.phases() {
        if d <= 0.0 {
            continue;
        }
        let s = p.sample(t0).state();
        let (v, a) = (s.velocity, s.acceleration);
        for t in velocity_roots(v, a, j) {
            if t > 0.0 && t < d {
                let y = p.sample(t0 + t).position;
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        t0 += d;
        let y = p.sample(t0).position;
        lo = lo.min(y);
        hi = hi.max(y);
    }
    (lo, hi)
}

/// The real roots of `v + a·t + j·t²/2` (NaN where there are fewer).
fn velocity_roots(v: f32, a: f32, j: f32) -> [f32; 2] {
    if j == 0.0 {
        return [if a == 0.0 { f32::NAN } else { -v / a }, f32::NAN];
    }
    let disc = a * a - 2.0 * j * v;
    if disc < 0.0 {
        return [f32::NAN; 2];
    }
    // The root without cancellation first, the other from the product of the roots.
    let q = -(a + libm::copysignf(libm::sqrtf(disc), a));
    let r1 = q / j;
    let r2 = if q == 0.0 { f32::NAN } else { 2.0 * v / q };
    [r1, r2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_core::trajectory::{AxisLimits, AxisState};

    /// The range by dense sampling (the reference).
    fn sampled(p: &Profile<f32>) -> (f32, f32) {
        let n = 20_000;
        (0..=n).fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), k| {
            let x = p.sample(p.duration() * k as f32 / n as f32).position;
            (lo.min(x), hi.max(x))
        })
    }

    #[test]
    fn the_range_is_that_of_the_sampled_profile() {
        let l = AxisLimits::new(2.0, 1.0, 5.0).unwrap();
        // At rest (no overshoot), moving toward the target, moving away from it (it
        // turns back), and arriving too fast to stop at it (it overshoots).
        for (v0, a0, target) in [
            (0.0, 0.0, 1.0),
            (1.5, 0.5, 2.0),
            (-1.5, -0.8, 1.0),
            (1.9, 0.9, 0.3),
        ] {
            let p = Profile::plan(
                AxisState {
                    position: 0.0,
                    velocity: v0,
                    acceleration: a0,
                },
                target,
                &l,
            )
            .unwrap();
            let (lo, hi) = position_range(&p);
            let (slo, shi) = sampled(&p);
            assert!(
                (lo - slo).abs() < 1e-4 && (hi - shi).abs() < 1e-4,
                "{v0} {a0}: {lo} {hi} vs {slo} {shi}"
            );
        }
    }

    #[test]
    fn an_overshoot_past_a_limit_is_seen() {
        let l = AxisLimits::new(2.0, 1.0, 5.0).unwrap();
        let start = AxisState {
            position: 0.0,
            velocity: 1.9,
            acceleration: 0.0,
        };
        let traj = JointTrajectory::plan(&[start], &[0.3], &[l]).unwrap();
        let (_, hi) = position_range(&traj.profiles()[0]);
        assert!(hi > 1.5, "it overshoots to {hi}");
        assert!(leaves_limits(&traj, &[JointLimits::new(-1.0, 1.0, 2.0)]));
        assert!(!leaves_limits(
            &traj,
            &[JointLimits::new(-1.0, hi + 0.01, 2.0)]
        ));
    }

    #[test]
    fn a_start_a_hair_outside_a_limit_is_not_leaving_it() {
        let l = AxisLimits::new(2.0, 1.0, 5.0).unwrap();
        // Held at the upper limit 1.0, read 1e-4 past it; the plan goes back in.
        let start = AxisState::at_rest(1.0001);
        let traj = JointTrajectory::plan(&[start], &[0.5], &[l]).unwrap();
        assert!(!leaves_limits(&traj, &[JointLimits::new(-1.0, 1.0, 2.0)]));
        // Moving out from there, it does.
        let out = AxisState {
            position: 1.0001,
            velocity: 0.5,
            acceleration: 0.0,
        };
        let traj = JointTrajectory::plan(&[out], &[0.5], &[l]).unwrap();
        assert!(leaves_limits(&traj, &[JointLimits::new(-1.0, 1.0, 2.0)]));
    }

    #[test]
    fn a_long_cruise_does_not_drift_the_range() {
        // 20 s at 0.1 rad/s from rest to rest: the range is exactly start to target.
        let l = AxisLimits::new(0.1, 0.5, 5.0).unwrap();
        let p = Profile::plan(AxisState::at_rest(-1.0), 1.0, &l).unwrap();
        assert!(p.duration() > 19.0);
        let (lo, hi) = position_range(&p);
        assert!(lo >= -1.0 - 1e-6 && hi <= 1.0 + 1e-6, "{lo} {hi}");
    }
}
