//! N joints on one clock: all start now and finish together.

use super::scan;
use super::shapes::Axis;
use super::{AxisLimits, AxisState, MoveTime, Profile, Sample, TrajectoryError};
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

// One joint's share of [`JointTrajectory::plan`], generic over the scalar only and out
// of line in an MCU image: the joint loops then unroll to calls, not to N copies of
// the shapes and the profile build (cold code, once per move command).

/// The joint's shapes and minimum time.
#[cfg_attr(target_os = "none", inline(never))]
fn axis<T: Real>(
    start: &AxisState<T>,
    target: T,
    limits: &AxisLimits<T>,
) -> Result<Axis<T>, TrajectoryError> {
    Axis::new(start, target, limits)
}

/// `Ok((v_p, cruise))` of the joint's profile of exactly `duration`, or `Err(next)`:
/// the next duration it can meet.
#[cfg_attr(target_os = "none", inline(never))]
fn round<T: Real>(ax: &Axis<T>, duration: T) -> Result<Result<(T, T), T>, TrajectoryError> {
    match ax.solve_for(duration)? {
        Some(found) => Ok(Ok(found)),
        None => ax
            .next_feasible(duration)
            .map(Err)
            .ok_or(TrajectoryError::DurationBlocked),
    }
}

impl<T: Real, const N: usize> JointTrajectory<T, N> {
    /// Plans from the current states to `target` at rest.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`], [`TrajectoryError::NonPositiveLimit`],
    /// [`TrajectoryError::Overflow`], or [`TrajectoryError::DurationBlocked`] if no
    /// common duration was found within the bounded search (not seen in the tests).
    /// (Out of line in an MCU image: planning is cold, once per move command.)
    ///
    /// The closed-form shapes plan it; a profile that fails their verification (or a
    /// blocked search) is re-planned by the peak-velocity scan, the reference.
    #[cfg_attr(target_os = "none", inline(never))]
    pub fn plan(
        start: &[AxisState<T>; N],
        target: &[T; N],
        limits: &[AxisLimits<T>; N],
    ) -> Result<Self, TrajectoryError> {
        Self::plan_closed(start, target, limits).or_else(|_| plan_scan(start, target, limits))
    }

    fn plan_closed(
        start: &[AxisState<T>; N],
        target: &[T; N],
        limits: &[AxisLimits<T>; N],
    ) -> Result<Self, TrajectoryError> {
        // Pass 1: each joint's shapes and minimum time (a few words each, kept).
        let mut axes: [Option<Axis<T>>; N] = [None; N];
        let mut duration = T::zero();
        for (((s, q), l), slot) in start.iter().zip(target).zip(limits).zip(axes.iter_mut()) {
            let ax = axis(s, *q, l)?;
            duration = duration.max(ax.min_time());
            *slot = Some(ax);
        }
        let mut plan = [None; N];
        for _ in 0..ROUNDS {
            let mut later: Option<T> = None;
            for (ax, slot) in axes.iter().zip(plan.iter_mut()) {
                let ax = ax.as_ref().ok_or(TrajectoryError::DurationBlocked)?;
                match round(ax, duration)? {
                    Ok(found) => *slot = Some(found),
                    Err(next) => {
                        *slot = None;
                        later = Some(later.map_or(next, |t: T| t.max(next)));
                    }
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
                        p.build_into(s, *q, l, vp, cruise, duration)?;
                        *p = p.landed(l)?;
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

    /// Each joint's state and jerk at `t`, seconds or a compensated [`MoveTime`]
    /// (see [`Profile::sample`]).
    #[must_use]
    pub fn sample(&self, t: impl Into<MoveTime<T>>) -> [Sample<T>; N] {
        let t = t.into();
        // By reference: `profiles.map` would copy every profile first.
        let mut out = [Sample::new(AxisState::at_rest(T::zero()), T::zero()); N];
        for (o, p) in out.iter_mut().zip(&self.profiles) {
            *o = p.sample(t);
        }
        out
    }

    /// Each joint's mean velocity over `[t, t + dt]` (see [`Profile::mean_velocity`]).
    #[must_use]
    pub fn mean_velocities(&self, t: impl Into<MoveTime<T>>, dt: T) -> [T; N] {
        let t = t.into();
        let mut out = [T::zero(); N];
        for (o, p) in out.iter_mut().zip(&self.profiles) {
            *o = p.mean_velocity(t, dt);
        }
        out
    }
}

/// The joint's minimum time by the scan.
#[cfg_attr(target_os = "none", inline(never))]
fn scan_min_time<T: Real>(
    start: &AxisState<T>,
    target: T,
    limits: &AxisLimits<T>,
) -> Result<T, TrajectoryError> {
    Ok(scan::Axis::new(start, target, limits)?.min_time())
}

/// A round of the scan's common-duration search for one joint (as [`round`]).
#[cfg_attr(target_os = "none", inline(never))]
fn scan_round<T: Real>(
    start: &AxisState<T>,
    target: T,
    limits: &AxisLimits<T>,
    duration: T,
) -> Result<Result<(T, T), T>, TrajectoryError> {
    let ax = scan::Axis::new(start, target, limits)?;
    match ax.solve_for(duration) {
        Some(found) => Ok(Ok(found)),
        None => ax
            .next_feasible(duration)
            .map(Err)
            .ok_or(TrajectoryError::DurationBlocked),
    }
}

/// [`JointTrajectory::plan`] by the peak-velocity scan (the fallback). The scans are
/// rebuilt each round rather than kept, so the stack holds one joint's scan at a time.
#[cfg_attr(target_os = "none", inline(never))]
fn plan_scan<T: Real, const N: usize>(
    start: &[AxisState<T>; N],
    target: &[T; N],
    limits: &[AxisLimits<T>; N],
) -> Result<JointTrajectory<T, N>, TrajectoryError> {
    let mut duration = T::zero();
    for ((s, q), l) in start.iter().zip(target).zip(limits) {
        duration = duration.max(scan_min_time(s, *q, l)?);
    }
    let mut plan = [None; N];
    for _ in 0..ROUNDS {
        let mut later: Option<T> = None;
        for (((s, q), l), slot) in start.iter().zip(target).zip(limits).zip(plan.iter_mut()) {
            match scan_round(s, *q, l, duration)? {
                Ok(found) => *slot = Some(found),
                Err(next) => {
                    *slot = None;
                    later = Some(later.map_or(next, |t: T| t.max(next)));
                }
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
                    p.build_into(s, *q, l, vp, cruise, duration)?;
                }
                return Ok(JointTrajectory { profiles, duration });
            }
        }
    }
    Err(TrajectoryError::DurationBlocked)
}
