//! Offline joint-space planning: a move sampled at a period, and the errors of every
//! plan.

use chasles_core::path::PathError;
use chasles_core::trajectory::{AxisLimits, AxisState, JointTrajectory, TrajectoryError};
use chasles_core::{Chain, JointLimits};
use serde::Serialize;

use super::{check_joints, outside_limits, JointsError};
use crate::urdf::UrdfChain;
use crate::with_chain;

/// Why a move cannot be planned.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// `from` or `to` does not fit the chain.
    #[error("{which}: {error}")]
    Joints {
        /// `from` or `to`.
        which: &'static str,
        /// Why.
        error: JointsError,
    },
    /// `from` or `to` is outside a joint's position limits (the device refuses such a
    /// move).
    #[error("{which} is outside the position limits of joint {}", joint + 1)]
    OutsideLimits {
        /// `from` or `to`.
        which: &'static str,
        /// The first such joint (from 0).
        joint: usize,
    },
    /// The core's planner refused the input.
    #[error("cannot plan the move: {0}")]
    Trajectory(TrajectoryError),
    /// The sample period is not positive and finite.
    #[error("the sample period must be positive and finite")]
    Period,
    /// The move would take more than [`MAX_SAMPLES`] samples at the period: refused
    /// before any sample is built.
    #[error(
        "the move takes {duration:.1} s: more than {MAX_SAMPLES} samples at a {period} s period"
    )]
    TooManySamples {
        /// The move's duration (s).
        duration: f64,
        /// The sample period (s).
        period: f64,
    },
    /// The straight line cannot be made (a non-finite pose, bad limits).
    #[error("cannot make the straight line: {0}")]
    Path(PathError),
    /// The straight line leaves the workspace: no configuration reaches its pose at
    /// `s` (the fraction of the way), following on from the one before.
    #[error("the straight line leaves the workspace {:.1} % of the way along (no joint configuration reaches it there)", s * 100.0)]
    LeavesWorkspace {
        /// Fraction of the path, in `[0, 1]`.
        s: f64,
    },
    /// The straight line takes a joint outside its position limits.
    #[error("the straight line takes joint {} outside its position limits {:.1} % of the way along", joint + 1, s * 100.0)]
    LeavesLimits {
        /// The joint (from 0).
        joint: usize,
        /// Fraction of the path.
        s: f64,
    },
}

/// How a plan is scaled and sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    /// Fraction of the velocity limits the move may use, in `(0, 1]`.
    pub speed: f64,
    /// Fraction of the acceleration limits the move may use, in `(0, 1]`.
    pub accel: f64,
    /// The sample period (s).
    pub period: f64,
}

/// One sample of a planned move, in joint space.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanSample {
    /// Time from the start (s).
    pub t: f64,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations.
    pub qdd: Vec<f64>,
}

/// A planned move in joint space, sampled: a joint move ([`plan_joints`]), or the
/// joints along a straight line ([`LinePlan::joints`](super::LinePlan::joints)).
#[derive(Clone, Debug, PartialEq)]
pub struct JointPlan {
    /// The duration (s): of the joint move, every joint starting at 0 and arriving
    /// together; of a line, its Cartesian time scaling.
    pub duration: f64,
    /// The sample period (s).
    pub period: f64,
    /// The joints' names.
    pub joint_names: Vec<String>,
    /// The limits the peaks are compared with, per joint: for a joint move the ones it
    /// was planned within (those given, scaled by `speed`/`accel`); for a line those
    /// given (not scaled).
    pub limits: Vec<AxisLimits<f64>>,
    /// Largest `|q̇|` per joint over the samples.
    pub peak_velocity: Vec<f64>,
    /// Largest `|q̈|` per joint over the samples.
    pub peak_acceleration: Vec<f64>,
    /// Samples every `period` from 0, and one at `duration` (a joint move's target, at
    /// rest).
    pub samples: Vec<PlanSample>,
}

impl JointPlan {
    /// The plan of `samples` over `n` joints, with its peaks.
    pub(super) fn new(
        n: usize,
        (duration, period): (f64, f64),
        joint_names: &[String],
        limits: Vec<AxisLimits<f64>>,
        samples: Vec<PlanSample>,
    ) -> Self {
        let peak = |f: &dyn Fn(&PlanSample) -> &Vec<f64>| -> Vec<f64> {
            (0..n)
                .map(|j| {
                    samples
                        .iter()
                        .filter_map(|s| f(s).get(j))
                        .fold(0.0, |m: f64, x| m.max(x.abs()))
                })
                .collect()
        };
        Self {
            duration,
            period,
            joint_names: joint_names.to_vec(),
            limits,
            peak_velocity: peak(&|s| &s.qd),
            peak_acceleration: peak(&|s| &s.qdd),
            samples,
        }
    }
}

/// Most samples a plan may hold (a day at 1 ms would be 86 million).
pub const MAX_SAMPLES: f64 = 10_000_000.0;

/// The times a plan is sampled at: every `period` from 0 while before `duration`, and
/// `duration` itself.
///
/// # Errors
/// [`PlanError::TooManySamples`] past [`MAX_SAMPLES`], checked before any is built.
pub(super) fn sample_times(duration: f64, period: f64) -> Result<Vec<f64>, PlanError> {
    let n = duration / period;
    if n.is_nan() || n > MAX_SAMPLES {
        return Err(PlanError::TooManySamples { duration, period });
    }
    let mut times = Vec::new();
    let mut k = 0u64;
    loop {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * period;
        if t >= duration {
            break;
        }
        times.push(t);
        k += 1;
    }
    times.push(duration);
    Ok(times)
}

/// Checks a plan's start or end `q` (`which`) as the device would: one finite value
/// per joint, within the position limits.
pub(super) fn check_plan_joints(
    arm: &UrdfChain,
    which: &'static str,
    q: &[f64],
) -> Result<(), PlanError> {
    check_joints(arm, q).map_err(|error| PlanError::Joints { which, error })?;
    match outside_limits(arm, q).first() {
        Some(&joint) => Err(PlanError::OutsideLimits { which, joint }),
        None => Ok(()),
    }
}

/// Checks a sample period: positive and finite.
pub(super) fn check_period(period: f64) -> Result<(), PlanError> {
    if period.is_finite() && period > 0.0 {
        Ok(())
    } else {
        Err(PlanError::Period)
    }
}

/// The plan for the `N` of `c`, its joints named `joint_names`.
fn plan_for<const N: usize>(
    _c: &Chain<f64, N>,
    limits: &[JointLimits<f64>],
    (from, to): (&[f64], &[f64]),
    &Sampling {
        speed,
        accel,
        period,
    }: &Sampling,
    joint_names: &[String],
) -> Result<JointPlan, PlanError> {
    let start: [AxisState<f64>; N] = std::array::from_fn(|i| AxisState::at_rest(from[i]));
    let target: [f64; N] = std::array::from_fn(|i| to[i]);
    let lim: [AxisLimits<f64>; N] = std::array::from_fn(|i| AxisLimits::from(&limits[i]));
    let traj = JointTrajectory::plan_scaled(&start, &target, &lim, speed, accel)
        .map_err(PlanError::Trajectory)?;
    let mut scaled = Vec::with_capacity(N);
    for l in &lim {
        scaled.push(l.scaled(speed, accel).map_err(PlanError::Trajectory)?);
    }
    let duration = traj.duration();
    let samples = sample_times(duration, period)?
        .into_iter()
        .map(|t| {
            let s = traj.sample(t);
            PlanSample {
                t,
                q: s.iter().map(|a| a.position).collect(),
                qd: s.iter().map(|a| a.velocity).collect(),
                qdd: s.iter().map(|a| a.acceleration).collect(),
            }
        })
        .collect();
    Ok(JointPlan::new(
        N,
        (duration, period),
        joint_names,
        scaled,
        samples,
    ))
}

/// Plans the jerk-limited, time-synchronised joint move of `arm` from `from` (at rest)
/// to `to` with the core's [`JointTrajectory`] — the planner the controller runs —
/// within `limits` (one per joint: the chain's, or with a `joint_limits.yaml` applied)
/// scaled by `sampling.speed` and `.accel`, and samples it every `.period` seconds.
///
/// # Errors
/// [`PlanError`] for joint vectors that do not fit or lie outside the position limits,
/// a bad period, or what the planner refuses (bad limits or fractions).
pub fn plan_joints(
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    to: &[f64],
    sampling: &Sampling,
) -> Result<JointPlan, PlanError> {
    for (which, q) in [("from", from), ("to", to)] {
        check_plan_joints(arm, which, q)?;
    }
    check_period(sampling.period)?;
    if limits.len() != arm.dof() {
        return Err(PlanError::Joints {
            which: "limits",
            error: JointsError::Count {
                expected: arm.dof(),
                found: limits.len(),
            },
        });
    }
    with_chain!(&arm.chain, c => {
        plan_for(c, limits, (from, to), sampling, &arm.joint_names)
    })
}
