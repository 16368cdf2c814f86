//! Where a planned joint trajectory goes: whether it stays inside the position limits
//! on its way, not only at its end.
//!
//! A plan from a moving state overshoots when it cannot brake before its target within
//! its (scaled) acceleration: a target near a limit, taken at speed under a small
//! acceleration scale, is then planned past the limit, where the guard would hold the
//! joint and the tracking check fault. Each profile is bang-bang in jerk, so between
//! phase boundaries the velocity is a quadratic in time: the position's extremes are
//! at the phase boundaries or at the velocity's roots inside a phase, found in closed
//! form.

use chasles_core::trajectory::{JointTrajectory, Profile};
use chasles_core::JointLimits;

/// How far past a position limit a plan may go (rad or m): rounding, not motion.
const SLACK: f32 = 1e-5;

/// Whether any joint's trajectory leaves its position limits on the way.
pub(super) fn leaves_limits<const N: usize>(
    traj: &JointTrajectory<f32, N>,
    limits: &[JointLimits<f32>; N],
) -> bool {
    traj.profiles().iter().zip(limits).any(|(p, l)| {
        let (lo, hi) = position_range(p);
        lo < l.lower - SLACK || hi > l.upper + SLACK
    })
}

/// The lowest and highest positions `p` passes through.
fn position_range(p: &Profile<f32>) -> (f32, f32) {
    let s = p.start();
    let (mut x, mut v, mut a) = (s.position, s.velocity, s.acceleration);
    let (mut lo, mut hi) = (x.min(p.target()), x.max(p.target()));
    for (d, j) in p.phases() {
        if d <= 0.0 {
            continue;
        }
        // v(t) = v + a·t + j·t²/2 on [0, d]: its roots inside are the extremes.
        let at = |t: f32| x + t * (v + t * (a / 2.0 + t * j / 6.0));
        for t in velocity_roots(v, a, j) {
            if t > 0.0 && t < d {
                let y = at(t);
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
        let end = at(d);
        lo = lo.min(end);
        hi = hi.max(end);
        x = end;
        v += d * (a + d * j / 2.0);
        a += d * j;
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
}
