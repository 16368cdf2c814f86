//! N joints on one clock: all start now and finish together.

use super::profile::Axis;
use super::{AxisLimits, AxisState, Profile, TrajectoryError};
use crate::scalar::Real;

/// Rounds of the common-duration search: each blocked round moves the duration to a
/// later candidate of some joint (a joint has at most a few), so this bounds it.
const ROUNDS: usize = 16;

/// Time-synchronised jerk-limited joint move: every joint starts now and reaches its
/// target at rest at the same time `T`, the smallest common feasible duration
/// (normally the slowest joint's minimum time). Faster joints take a lower peak
/// velocity; where one cannot finish at `T` (a blocked interval) `T` moves to the next
/// duration every joint can meet, never past a limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTrajectory<T, const N: usize> {
    profiles: [Profile<T>; N],
    duration: T,
}

impl<T: Real, const N: usize> JointTrajectory<T, N> {
    /// Plans from the current states to `target` at rest.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`], [`TrajectoryError::NonPositiveLimit`],
    /// [`TrajectoryError::Overflow`], or [`TrajectoryError::DurationBlocked`] if no
    /// common duration was found within the bounded search (not seen in the tests).
    pub fn plan(
        start: &[AxisState<T>; N],
        target: &[T; N],
        limits: &[AxisLimits<T>; N],
    ) -> Result<Self, TrajectoryError> {
        // Pass 1: each joint's minimum time. The scans are rebuilt below rather than
        // kept, so the stack holds one joint's scan at a time.
        let mut duration = T::zero();
        for ((s, q), l) in start.iter().zip(target).zip(limits) {
            duration = duration.max(Axis::new(s, *q, l)?.min_time());
        }
        let mut plan = [None; N];
        for _ in 0..ROUNDS {
            let mut later: Option<T> = None;
            for (((s, q), l), slot) in start.iter().zip(target).zip(limits).zip(plan.iter_mut()) {
                let ax = Axis::new(s, *q, l)?;
                *slot = ax.solve_for(duration);
                if slot.is_none() {
                    let next = ax
                        .next_feasible(duration)
                        .ok_or(TrajectoryError::DurationBlocked)?;
                    later = Some(later.map_or(next, |t: T| t.max(next)));
                }
            }
            match later {
                Some(t) if t > duration => duration = t,
                Some(_) => return Err(TrajectoryError::DurationBlocked),
                None => {
                    let mut profiles = [Profile::at_rest(T::zero()); N];
                    for ((((p, s), q), l), slot) in profiles
                        .iter_mut()
                        .zip(start)
                        .zip(target)
                        .zip(limits)
                        .zip(plan)
                    {
                        let (vp, cruise) = slot.ok_or(TrajectoryError::DurationBlocked)?;
                        *p = Profile::build(s, *q, l, vp, cruise, duration)?;
                    }
                    return Ok(Self { profiles, duration });
                }
            }
        }
        Err(TrajectoryError::DurationBlocked)
    }

    /// [`JointTrajectory::plan`] with every joint's limits scaled by
    /// [`AxisLimits::scaled`]: velocity by `speed`, acceleration **and jerk** by `accel`
    /// (fractions in `(0, 1]`).
    ///
    /// # Errors
    /// Those of [`JointTrajectory::plan`] and [`TrajectoryError::ScaleOutOfRange`].
    pub fn plan_scaled(
        start: &[AxisState<T>; N],
        target: &[T; N],
        limits: &[AxisLimits<T>; N],
        speed: T,
        accel: T,
    ) -> Result<Self, TrajectoryError> {
        let mut scaled = *limits;
        for l in &mut scaled {
            *l = l.scaled(speed, accel)?;
        }
        Self::plan(start, target, &scaled)
    }

    /// All joints at rest (duration zero).
    #[must_use]
    pub fn at_rest(position: &[T; N]) -> Self {
        Self {
            profiles: position.map(Profile::at_rest),
            duration: T::zero(),
        }
    }

    /// The common duration (s).
    #[must_use]
    pub fn duration(&self) -> T {
        self.duration
    }

    /// The per-joint profiles.
    #[must_use]
    pub fn profiles(&self) -> &[Profile<T>; N] {
        &self.profiles
    }

    /// The joint states at `t` (clamped to `[0, duration]`).
    #[must_use]
    pub fn sample(&self, t: T) -> [AxisState<T>; N] {
        self.profiles.map(|p| p.sample(t))
    }

    /// The joint states at `t` written into `out` (no array move).
    pub fn sample_into(&self, t: T, out: &mut [AxisState<T>; N]) {
        for (o, p) in out.iter_mut().zip(&self.profiles) {
            *o = p.sample(t);
        }
    }
}
