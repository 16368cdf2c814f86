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

/// The joint's shapes and minimum time (its fastest root, not yet verified), into
/// `ax`.
#[cfg_attr(target_os = "none", inline(never))]
fn axis<T: Real>(
    ax: &mut Axis<T>,
    start: &AxisState<T>,
    target: T,
    limits: &AxisLimits<T>,
) -> Result<(), TrajectoryError> {
    Axis::candidates_into(ax, start, target, limits)
}

/// The common duration: the slowest joint's minimum time, verified. Only the joints
/// that may set it are verified (the slowest, again until the slowest is one whose
/// time is verified, and any within a rounding of it); a faster joint only has to
/// meet it, and its profile for it is verified when solved.
#[cfg_attr(target_os = "none", inline(never))]
fn slowest<T: Real>(axes: &mut [Axis<T>]) -> Result<T, TrajectoryError> {
    let z = T::zero();
    // Each pass verifies one joint: at most one per joint.
    for _ in 0..=axes.len() {
        let mut max: Option<(T, &mut Axis<T>)> = None;
        for ax in axes.iter_mut() {
            let t = ax.min_time();
            if max.as_ref().is_none_or(|(m, _)| t > *m) {
                max = Some((t, ax));
            }
        }
        let Some((_, ax)) = max else {
            return Ok(z);
        };
        if !ax.is_verified() {
            ax.verify()?;
            continue;
        }
        let t = ax.min_time();
        // Ties (identical joints): verified too, so that each meets `t` by its own
        // verified candidate.
        let near = t - crate::scalar::lit::<T>(1e-3) * (t + T::one());
        for other in axes.iter_mut() {
            if !other.is_verified() && other.min_time() >= near {
                other.verify()?;
            }
        }
        let mut m = z;
        for ax in axes.iter() {
            m = m.max(ax.min_time());
        }
        return Ok(m);
    }
    Err(TrajectoryError::Overflow)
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
        // Placeholders (every field is written by the build) of a run-time value,
        // stored straight into the array built (zeros are cleared word by word by a
        // call; a struct's array field is built aside and copied in).
        let fill = target.first().copied().unwrap_or(T::zero());
        let mut profiles = [Profile::placeholder(fill); N];
        let duration = plan_into(&mut profiles, start, target, limits)?;
        Ok(Self { profiles, duration })
    }

    /// [`JointTrajectory::plan`] in place: `self` becomes the plan from `start` to
    /// `target` at rest, by the same code as [`JointTrajectory::plan`] (no result is
    /// returned by value: a controller re-planning from the trajectory it follows
    /// keeps one). The profiles are built straight into `self`, a copy of it kept
    /// first: on an error `self` is restored from it, unchanged. (One copy of the
    /// trajectory costs less than building every profile twice, once to check it.)
    ///
    /// # Errors
    /// As [`JointTrajectory::plan`].
    #[cfg_attr(target_os = "none", inline(never))]
    pub fn replan(
        &mut self,
        start: &[AxisState<T>; N],
        target: &[T; N],
        limits: &[AxisLimits<T>; N],
    ) -> Result<(), TrajectoryError> {
        let saved = *self;
        match plan_into(&mut self.profiles, start, target, limits) {
            Ok(duration) => {
                self.duration = duration;
                Ok(())
            }
            Err(e) => {
                *self = saved;
                Err(e)
            }
        }
    }

    #[cfg(test)]
    fn plan_closed(
        start: &[AxisState<T>; N],
        target: &[T; N],
        limits: &[AxisLimits<T>; N],
    ) -> Result<Self, TrajectoryError> {
        let mut plan = [(T::zero(), T::zero()); N];
        let duration = closed_rounds(start, target, limits, &mut plan)?;
        let mut out = Self::at_rest(&[T::zero(); N]);
        build(
            &mut out.profiles,
            start,
            target,
            limits,
            &plan,
            duration,
            true,
        )?;
        out.duration = duration;
        Ok(out)
    }
}

/// [`JointTrajectory::plan`] into `profiles`: the common duration (`profiles` partly
/// written on an error).
fn plan_into<T: Real, const N: usize>(
    profiles: &mut [Profile<T>; N],
    start: &[AxisState<T>; N],
    target: &[T; N],
    limits: &[AxisLimits<T>; N],
) -> Result<T, TrajectoryError> {
    // Every slot is written by a search that succeeds (placeholders of a run-time
    // value: stores).
    let fill = target.first().copied().unwrap_or(T::zero());
    let mut plan = [(fill, fill); N];
    if let Ok(duration) = closed_rounds(start, target, limits, &mut plan) {
        if build(profiles, start, target, limits, &plan, duration, true).is_ok() {
            return Ok(duration);
        }
    }
    let duration = plan_scan(start, target, limits, &mut plan)?;
    build(profiles, start, target, limits, &plan, duration, false)?;
    Ok(duration)
}

/// Builds every joint's profile of `plan` (its `(v_p, cruise)`) ending at `duration`
/// into `profiles`; with `landed`, each is checked to land (the closed form's last
/// check). On an error `profiles` is partly written.
fn build<T: Real, const N: usize>(
    profiles: &mut [Profile<T>; N],
    start: &[AxisState<T>; N],
    target: &[T; N],
    limits: &[AxisLimits<T>; N],
    plan: &[(T, T); N],
    duration: T,
    landed: bool,
) -> Result<(), TrajectoryError> {
    for ((((p, s), q), l), (vp, cruise)) in profiles
        .iter_mut()
        .zip(start)
        .zip(target)
        .zip(limits)
        .zip(plan)
    {
        p.build_into(s, *q, l, *vp, *cruise, duration)?;
        if landed {
            p.landed(l)?;
        }
    }
    Ok(())
}

/// The common duration, and each joint's `(v_p, cruise)` for it into `plan`, by the
/// closed-form shapes (`plan` partly written on an error).
#[cfg_attr(target_os = "none", inline(never))]
fn closed_rounds<T: Real, const N: usize>(
    start: &[AxisState<T>; N],
    target: &[T; N],
    limits: &[AxisLimits<T>; N],
    plan: &mut [(T, T); N],
) -> Result<T, TrajectoryError> {
    // Pass 1: each joint's shapes and minimum time (a few words each, kept).
    // Each joint's axis written in place (an array of results would be copied
    // from, each a few hundred bytes).
    // Placeholders of a run-time value (stores, not six calls clearing words).
    let fill = target.first().copied().unwrap_or(T::zero());
    let mut axes: [Axis<T>; N] = [Axis::blank(fill); N];
    for (((s, q), l), ax) in start.iter().zip(target).zip(limits).zip(axes.iter_mut()) {
        axis(ax, s, *q, l)?;
    }
    let mut duration = slowest(&mut axes)?;
    for _ in 0..ROUNDS {
        let mut later: Option<T> = None;
        for (ax, slot) in axes.iter().zip(plan.iter_mut()) {
            match round(ax, duration)? {
                Ok(found) => *slot = found,
                Err(next) => {
                    later = Some(later.map_or(next, |t: T| t.max(next)));
                }
            }
        }
        match later {
            Some(t) if t > duration => duration = t,
            Some(_) => return Err(TrajectoryError::DurationBlocked),
            // No joint blocked: every slot was written this round.
            None => return Ok(duration),
        }
    }
    Err(TrajectoryError::DurationBlocked)
}

impl<T: Real, const N: usize> JointTrajectory<T, N> {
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

/// [`JointTrajectory::plan`] by the peak-velocity scan (the fallback), as
/// [`closed_rounds`]. The scans are rebuilt each round rather than kept, so the stack
/// holds one joint's scan at a time.
#[cfg_attr(target_os = "none", inline(never))]
fn plan_scan<T: Real, const N: usize>(
    start: &[AxisState<T>; N],
    target: &[T; N],
    limits: &[AxisLimits<T>; N],
    plan: &mut [(T, T); N],
) -> Result<T, TrajectoryError> {
    let mut duration = T::zero();
    for ((s, q), l) in start.iter().zip(target).zip(limits) {
        duration = duration.max(scan_min_time(s, *q, l)?);
    }
    for _ in 0..ROUNDS {
        let mut later: Option<T> = None;
        for (((s, q), l), slot) in start.iter().zip(target).zip(limits).zip(plan.iter_mut()) {
            match scan_round(s, *q, l, duration)? {
                Ok(found) => *slot = found,
                Err(next) => {
                    later = Some(later.map_or(next, |t: T| t.max(next)));
                }
            }
        }
        match later {
            Some(t) if t > duration => duration = t,
            Some(_) => return Err(TrajectoryError::DurationBlocked),
            // No joint blocked: every slot was written this round.
            None => return Ok(duration),
        }
    }
    Err(TrajectoryError::DurationBlocked)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]

    use super::*;

    /// splitmix64: the same cases every run.
    struct Rng(u64);
    impl Rng {
        fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            #[allow(clippy::cast_precision_loss)]
            let x = ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
            x
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
    }

    /// Only the slowest joint's minimum time is verified in a plan (the others are
    /// solved for the common duration and verified then): the common duration is
    /// still the largest of the joints' verified minimum times, bit for bit, unless a
    /// blocked interval moved it later (never earlier).
    #[test]
    fn the_common_duration_is_the_slowest_verified_minimum_time() {
        let mut r = Rng(0x51_0E57);
        let (n, mut equal) = (2_000, 0);
        for _ in 0..n {
            let mut st = [AxisState::at_rest(0.0f32); 6];
            let mut tg = [0.0f32; 6];
            let mut li = [AxisLimits::new(1.0f32, 1.0, 1.0).unwrap(); 6];
            #[allow(clippy::cast_possible_truncation)]
            let c = |x: f64| x as f32;
            for k in 0..6 {
                let l = AxisLimits::new(
                    c(r.range(1.0, 3.15)),
                    c(r.range(5.0, 15.0)),
                    c(r.range(50.0, 200.0)),
                )
                .unwrap();
                li[k] = l;
                st[k] = AxisState::new(
                    c(r.range(-2.5, 2.5)),
                    c(r.range(-0.8, 0.8)) * l.velocity,
                    c(r.range(-0.8, 0.8)) * l.acceleration,
                );
                tg[k] = c(r.range(-2.5, 2.5));
            }
            let Ok(t) = JointTrajectory::plan_closed(&st, &tg, &li) else {
                continue;
            };
            let mut slowest = 0.0f32;
            for k in 0..6 {
                slowest = slowest.max(Profile::min_duration(st[k], tg[k], &li[k]).unwrap());
            }
            assert!(t.duration() >= slowest, "{} < {slowest}", t.duration());
            equal += usize::from(t.duration() == slowest);
        }
        assert!(
            equal * 100 >= n * 99,
            "{equal} of {n} at the slowest minimum time"
        );
    }

    /// The scan is a fallback, not the planner: over 5,000 random six-joint moves from
    /// moving states inside the limits (arm-like and wide limits), the closed form
    /// plans all but one in a thousand itself (none at the time of writing), f64 and
    /// f32, and its duration is
    /// the scan's.
    #[test]
    fn the_closed_form_plans_nearly_every_move_itself() {
        let mut r = Rng(0xC10_5ED);
        let (n, mut fell_64, mut fell_32) = (5_000, 0, 0);
        for _ in 0..n {
            let mut st = [AxisState::at_rest(0.0); 6];
            let mut tg = [0.0; 6];
            let mut li = [AxisLimits::new(1.0, 1.0, 1.0).unwrap(); 6];
            for k in 0..6 {
                let l = if r.unit() < 0.5 {
                    AxisLimits::new(r.range(1.0, 3.15), r.range(5.0, 15.0), r.range(50.0, 200.0))
                } else {
                    AxisLimits::new(
                        r.range(0.2f64.ln(), 4.0f64.ln()).exp(),
                        r.range(0.5f64.ln(), 20.0f64.ln()).exp(),
                        r.range(2.0f64.ln(), 300.0f64.ln()).exp(),
                    )
                }
                .unwrap();
                li[k] = l;
                st[k] = AxisState::new(
                    r.range(-2.5, 2.5),
                    r.range(-1.0, 1.0) * l.velocity,
                    r.range(-1.0, 1.0) * l.acceleration,
                );
                tg[k] = r.range(-2.5, 2.5);
            }
            match JointTrajectory::plan_closed(&st, &tg, &li) {
                Ok(c) => {
                    let b = plan_scan(&st, &tg, &li, &mut [(0.0, 0.0); 6]).unwrap();
                    let a = c.duration();
                    assert!((a - b).abs() <= 1e-6 * (1.0 + b), "{a} vs the scan's {b}");
                }
                Err(_) => fell_64 += 1,
            }
            #[allow(clippy::cast_possible_truncation)]
            let c = |x: f64| x as f32;
            let st32 = st.map(|s| AxisState::new(c(s.position), c(s.velocity), c(s.acceleration)));
            let li32 =
                li.map(|l| AxisLimits::new(c(l.velocity), c(l.acceleration), c(l.jerk)).unwrap());
            if JointTrajectory::plan_closed(&st32, &tg.map(c), &li32).is_err() {
                fell_32 += 1;
            }
        }
        assert!(
            fell_64 * 1000 <= n,
            "f64: {fell_64} of {n} fell back on the scan"
        );
        assert!(
            fell_32 * 1000 <= n,
            "f32: {fell_32} of {n} fell back on the scan"
        );
    }
}
