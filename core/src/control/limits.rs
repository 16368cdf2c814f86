//! The limit handling every law applies after solving.

use super::joint_index;
use crate::chain::JointLimits;
use crate::scalar::{lit, Joints, Real};

/// What the limit handling did (see [`apply_limits`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitReport<T> {
    /// The factor `s ∈ [0, 1]` the whole velocity vector was multiplied by.
    pub scale: T,
    /// The joint whose velocity (or look-ahead) limit set `s`, when `s < 1`.
    pub velocity_limited_joint: Option<u8>,
    /// The first joint whose component was zeroed at a position limit.
    pub position_limited_joint: Option<u8>,
    /// How many joints were zeroed at a position limit.
    pub position_limited_count: u8,
}

/// Marks joints at or past a position limit whose command points further out.
pub(super) fn blocked<T: Real, const N: usize>(
    limits: &[JointLimits<T>; N],
    q: &Joints<T, N>,
    qd: &Joints<T, N>,
) -> [bool; N] {
    let mut out = [false; N];
    for ((o, l), (p, v)) in out
        .iter_mut()
        .zip(limits.iter())
        .zip(q.iter().zip(qd.iter()))
    {
        *o = (*p >= l.upper && *v > T::zero()) || (*p <= l.lower && *v < T::zero());
    }
    out
}

/// Limit handling shared by all laws, in place on `qd` at positions `q`:
/// 1. each joint at or past a position limit (`q ≥ upper` or `q ≤ lower`) whose
///    command points further out gets a zero component, and is reported;
/// 2. the whole vector is multiplied by the largest `s ∈ [0, 1]` with
///    `s |θ̇_i| ≤ v_max,i` for every joint and, when `lookahead = h > 0`,
///    `θ_i + h s θ̇_i ∈ [lower_i, upper_i]` for every joint inside its limits — so the
///    direction of the command is kept.
///
/// A NaN component (which the laws never produce) is set to zero.
pub fn apply_limits<T: Real, const N: usize>(
    limits: &[JointLimits<T>; N],
    q: &Joints<T, N>,
    qd: &mut Joints<T, N>,
    lookahead: T,
) -> LimitReport<T> {
    let block = blocked(limits, q, qd);
    apply_limits_blocked(limits, q, qd, lookahead, &block)
}

/// [`apply_limits`] with `block = blocked(limits, q, qd)` already computed.
pub(super) fn apply_limits_blocked<T: Real, const N: usize>(
    limits: &[JointLimits<T>; N],
    q: &Joints<T, N>,
    qd: &mut Joints<T, N>,
    lookahead: T,
    block: &[bool; N],
) -> LimitReport<T> {
    let zero = T::zero();
    let mut report = LimitReport {
        scale: T::one(),
        velocity_limited_joint: None,
        position_limited_joint: None,
        position_limited_count: 0,
    };
    for (i, (v, b)) in qd.iter_mut().zip(block.iter()).enumerate() {
        if !v.is_finite() {
            *v = zero;
        }
        if *b {
            *v = zero;
            report.position_limited_count = report.position_limited_count.saturating_add(1);
            if report.position_limited_joint.is_none() {
                report.position_limited_joint = Some(joint_index(i));
            }
        }
    }
    // The common scale: the largest ratio of demanded to allowed speed.
    let mut worst = T::one();
    for (i, ((v, l), p)) in qd.iter().zip(limits.iter()).zip(q.iter()).enumerate() {
        let speed = v.abs();
        if speed == zero {
            continue;
        }
        let mut allowed = l.velocity;
        if lookahead > zero {
            let room = if *v > zero {
                l.upper - *p
            } else {
                *p - l.lower
            };
            allowed = allowed.min(room.max(zero) / lookahead);
        }
        // speed / allowed > worst, without dividing by a zero `allowed`.
        if speed > worst * allowed {
            worst = if allowed > zero {
                speed / allowed
            } else {
                lit(f64::INFINITY)
            };
            report.velocity_limited_joint = Some(joint_index(i));
        }
    }
    if report.velocity_limited_joint.is_some() {
        let s = if worst.is_finite() {
            T::one() / worst
        } else {
            zero
        };
        *qd *= s;
        report.scale = s;
    }
    report
}
