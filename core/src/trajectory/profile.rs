//! The 1-D time-optimal jerk-limited profile (see the module docs for the family).
//!
//! Its ramps, the build of the seven phases and the sampling; the shapes and their
//! equations are in `shapes.rs`.

use core::cmp::Ordering;

use super::scan;
use super::shapes::Axis;
use super::{AxisLimits, AxisState, MoveTime, Sample, TrajectoryError};
use crate::scalar::{lit, Real};

/// Phases of a profile: ramp (3) + cruise (1) + ramp (3).
pub(crate) const PHASES: usize = 7;

/// A time-optimal jerk-limited velocity change `(v₀, a₀) → (v₁, 0)`: three phases of
/// constant jerk (ramp `a` toward `±a_max`, hold, ramp back to zero).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ramp<T> {
    pub(crate) dur: [T; 3],
    pub(crate) jerk: [T; 3],
}

impl<T: Real> Ramp<T> {
    /// The velocity change; `amax`, `j` > 0. An `|a₀| > amax` is ramped back into the
    /// limit at full jerk first.
    pub(crate) fn new(v0: T, a0: T, v1: T, amax: T, j: T) -> Self {
        let z = T::zero();
        let two = lit::<T>(2.0);
        // The velocity reached by ramping `a` straight to zero.
        let v_stop = v0 + a0 * a0.abs() / (two * j);
        let s = if v1 >= v_stop { T::one() } else { -T::one() };
        // In the flipped frame the velocity has to rise by `dv` ≥ a·|a|/(2j).
        let a = s * a0;
        let dv = s * (v1 - v0);
        let (dur, jerk) = if a > amax {
            let hold = (dv - a * a / (two * j)) / amax;
            ([(a - amax) / j, hold, amax / j], [-j, z, -j])
        } else {
            let peak = (j * dv + a * a / two).max(z).sqrt_fast();
            if peak <= amax {
                ([(peak - a) / j, z, peak / j], [j, z, -j])
            } else {
                let hold = (dv - (two * amax * amax - a * a) / (two * j)) / amax;
                ([(amax - a) / j, hold, amax / j], [j, z, -j])
            }
        };
        Self {
            dur: dur.map(|d| d.max(z)),
            jerk: jerk.map(|x| x * s),
        }
    }

    /// `Ramp::new(vp, 0, 0, amax, j)`, the stop from `(vp, 0)` to rest, bit for bit
    /// (the terms of the start acceleration, zero, dropped: each was an exact `±0`).
    /// Out of line in an MCU image (one copy for its four callers).
    #[cfg_attr(target_os = "none", inline(never))]
    pub(crate) fn stop(vp: T, amax: T, j: T) -> Self {
        let z = T::zero();
        let two = lit::<T>(2.0);
        let s = if z >= vp { T::one() } else { -T::one() };
        let dv = s * (z - vp);
        // `+ z` as the general form's `+ a²/2` (a `−0` product becomes `+0`).
        let peak = (j * dv + z).max(z).sqrt_fast();
        // A triangle (peak ≤ a_max) or a trapezoid holding a_max; the ramps are never
        // negative (the general form's clamp changes only the hold).
        let (ramp, hold) = if peak <= amax {
            (peak, z)
        } else {
            (amax, ((dv - (two * amax * amax) / (two * j)) / amax).max(z))
        };
        let t = ramp / j;
        Self {
            dur: [t, hold, t],
            jerk: [j * s, z * s, -j * s],
        }
    }

    /// The duration.
    pub(crate) fn time(&self) -> T {
        self.dur.iter().fold(T::zero(), |t, d| t + *d)
    }

    /// The state at the end of the change, integrated phase by phase from `s`.
    pub(crate) fn end_state(&self, mut s: AxisState<T>) -> AxisState<T> {
        for (d, j) in self.dur.iter().zip(&self.jerk) {
            s = s.advance(*j, *d);
        }
        s
    }

    /// `(displacement, duration)` from velocity `v0`, acceleration `a0`.
    pub(crate) fn displacement_time(&self, v0: T, a0: T) -> (T, T) {
        let mut s = AxisState::new(T::zero(), v0, a0);
        let mut t = T::zero();
        for (d, j) in self.dur.iter().zip(&self.jerk) {
            s = s.advance(*j, *d);
            t += *d;
        }
        (s.position, t)
    }
}

/// A 1-D time-optimal jerk-limited move from any state to a target at rest: seven
/// phases of constant jerk, stored with the state at the start of each, so sampling is
/// one cubic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Profile<T> {
    start: AxisState<T>,
    target: T,
    /// Start time of each phase (compensated, so a phase hours into a move is
    /// sampled with the resolution of its own time).
    t_start: [MoveTime<T>; PHASES],
    /// State at the start of each phase.
    s_start: [AxisState<T>; PHASES],
    /// Jerk of each phase.
    jerk: [T; PHASES],
    duration: T,
    peak_velocity: T,
}

impl<T: Real> Profile<T> {
    /// The time-optimal profile from `start` to `target` at rest (`v = a = 0`).
    ///
    /// A start with `|v₀| > v_max` or `|a₀| > a_max` is first braked into the limits
    /// at full jerk; a start from which a velocity overshoot cannot be avoided
    /// (`|v₀ + a₀|a₀|/(2j)| > v_max`) overshoots only as far as it must.
    ///
    /// # Errors
    /// [`TrajectoryError::NonFinite`], [`TrajectoryError::NonPositiveLimit`],
    /// [`TrajectoryError::Overflow`].
    pub fn plan(
        start: AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
    ) -> Result<Self, TrajectoryError> {
        Axis::new(&start, target, limits)
            .and_then(|ax| ax.best_profile())
            .and_then(|p| p.landed(limits).map(|()| p))
            .or_else(|_| scan::Axis::new(&start, target, limits)?.best_profile())
    }

    /// The same end state, reached at exactly `duration`, within the limits (a lower
    /// peak velocity and a longer cruise).
    ///
    /// # Errors
    /// Those of [`Profile::plan`]; [`TrajectoryError::DurationTooShort`] below the
    /// minimum time; [`TrajectoryError::DurationBlocked`] in a blocked interval.
    pub fn plan_with_duration(
        start: AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
        duration: T,
    ) -> Result<Self, TrajectoryError> {
        if !duration.is_finite() {
            return Err(TrajectoryError::NonFinite);
        }
        limits.validate()?;
        let closed = Axis::new(&start, target, limits).and_then(|ax| {
            if duration < ax.min_time() - ax.tol_t(ax.min_time()) {
                return Ok(Err(TrajectoryError::DurationTooShort));
            }
            match ax.solve_for(duration)? {
                Some((vp, cruise)) => {
                    let p = ax.profile(vp, cruise, duration)?;
                    p.landed(limits)?;
                    Ok(Ok(p))
                }
                None => Err(TrajectoryError::DurationBlocked),
            }
        });
        match closed {
            Ok(found) => found,
            // No verified closed-form profile, or a blocked interval: the scan decides.
            Err(_) => {
                let ax = scan::Axis::new(&start, target, limits)?;
                if duration < ax.min_time() - ax.tol_t(ax.min_time()) {
                    return Err(TrajectoryError::DurationTooShort);
                }
                let (vp, cruise) = ax
                    .solve_for(duration)
                    .ok_or(TrajectoryError::DurationBlocked)?;
                ax.profile(vp, cruise, duration)
            }
        }
    }

    /// The minimum time from `start` to `target` (as [`Profile::plan`] would plan).
    ///
    /// # Errors
    /// As [`Profile::plan`].
    pub fn min_duration(
        start: AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
    ) -> Result<T, TrajectoryError> {
        match Axis::new(&start, target, limits) {
            Ok(ax) => Ok(ax.min_time()),
            Err(_) => Ok(scan::Axis::new(&start, target, limits)?.min_time()),
        }
    }

    /// `Ok` if its integrated phases end on the target at rest (the closed-form
    /// planner's last check before a profile is used), else an error (the caller
    /// falls back on the scan). By reference: a profile is a few hundred bytes.
    pub(crate) fn landed(&self, limits: &AxisLimits<T>) -> Result<(), TrajectoryError> {
        let eps = T::default_epsilon();
        let last = PHASES - 1;
        let (Some(ts), Some(s), Some(j)) = (
            self.t_start.get(last),
            self.s_start.get(last),
            self.jerk.get(last),
        ) else {
            return Err(TrajectoryError::Overflow);
        };
        let h = MoveTime::at(self.duration).since_time(ts);
        let end = s.advance(*j, h.max(T::zero()));
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let ab = a0.abs() + limits.acceleration;
        let vs = v0.abs() + limits.velocity + ab * ab / limits.jerk;
        // The positions the phases pass through, and the ground each covers: what
        // their sums are rounded to (not `v_max·T`, loose over a long move).
        let mut travel = self.start.position.abs() + self.target.abs() + end.position.abs();
        let mut prev = self.start.position;
        for p in &self.s_start {
            travel += (p.position - prev).abs() + p.position.abs();
            prev = p.position;
        }
        let tol_p = lit::<T>(256.0) * eps * travel;
        // The phase boundaries are rounded to the move's time: `j·ε·T` in `a`.
        let t1 = self.duration + T::one();
        let ok = (end.position - self.target).abs() <= tol_p
            && end.velocity.abs() <= lit::<T>(1024.0) * eps * (vs + ab * t1)
            && end.acceleration.abs() <= lit::<T>(1024.0) * eps * (ab + limits.jerk * t1);
        if ok {
            Ok(())
        } else {
            Err(TrajectoryError::Overflow)
        }
    }

    /// Rest at `position` (duration zero).
    #[must_use]
    pub fn at_rest(position: T) -> Self {
        let s = AxisState::at_rest(position);
        Self {
            start: s,
            target: position,
            t_start: [MoveTime::zero(); PHASES],
            s_start: [s; PHASES],
            jerk: [T::zero(); PHASES],
            duration: T::zero(),
            peak_velocity: T::zero(),
        }
    }

    /// A placeholder for [`Profile::build_into`] (which writes every field), every
    /// number `fill`: given a run-time value, a few stores (zeros would be cleared
    /// word by word by a call).
    pub(crate) fn placeholder(fill: T) -> Self {
        let s = AxisState {
            position: fill,
            velocity: fill,
            acceleration: fill,
        };
        Self {
            start: s,
            target: fill,
            t_start: [MoveTime::placeholder(fill); PHASES],
            s_start: [s; PHASES],
            jerk: [fill; PHASES],
            duration: fill,
            peak_velocity: fill,
        }
    }

    /// Makes `self` the profile from `start` to `target` of peak velocity `vp` with
    /// `cruise` at it, ending at `duration`. (Written in place, and out of line in an
    /// MCU image: the synchronised plan builds one per joint.)
    #[cfg_attr(target_os = "none", inline(never))]
    pub(crate) fn build_into(
        &mut self,
        start: &AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
        vp: T,
        cruise: T,
        duration: T,
    ) -> Result<(), TrajectoryError> {
        let z = T::zero();
        let (am, j) = (limits.acceleration, limits.jerk);
        let r1 = Ramp::new(start.velocity, start.acceleration, vp, am, j);
        let r3 = Ramp::stop(vp, am, j);
        let [d0, d1, d2] = r1.dur;
        let [d4, d5, d6] = r3.dur;
        let [j0, j1, j2] = r1.jerk;
        let [j4, j5, j6] = r3.jerk;
        let durs = [d0, d1, d2, cruise, d4, d5, d6];
        let jerk = [j0, j1, j2, z, j4, j5, j6];
        // Every field is written below (the seven phases' times and states in the
        // loop): no reset first.
        let p = self;
        p.target = target;
        p.start = *start;
        p.jerk = jerk;
        p.peak_velocity = vp;
        let (mut s, mut t) = (*start, MoveTime::zero());
        for (k, (((ts, ss), mut dur), jk)) in p
            .t_start
            .iter_mut()
            .zip(p.s_start.iter_mut())
            .zip(durs)
            .zip(jerk)
            .enumerate()
        {
            let mut next = None;
            if k == 3 {
                // The first velocity change ends at exactly (v_p, 0): drop its rounding
                // so a residual acceleration is not integrated over a long cruise.
                s.velocity = vp;
                s.acceleration = z;
                // With a cruise, the last three phases are placed to end at `duration`
                // itself (to the compensated time's precision): the cruise takes up
                // the rounding of the phase sums, and the final ramp is not cut short
                // or stretched by it at the end.
                if dur > z {
                    let mut t4 = MoveTime::at(duration);
                    for d in [d6, d5, d4] {
                        t4.advance(-d);
                    }
                    let c = t4.since_time(&t);
                    if c > z {
                        dur = c;
                        next = Some(t4);
                    }
                }
            }
            *ts = t;
            *ss = s;
            s = s.advance(jk, dur);
            match next {
                Some(n) => t = n,
                None => t.advance(dur),
            }
        }
        p.duration = duration;
        if !s.is_finite() || !t.seconds().is_finite() || !duration.is_finite() {
            return Err(TrajectoryError::Overflow);
        }
        Ok(())
    }

    /// The duration (s).
    #[must_use]
    pub fn duration(&self) -> T {
        self.duration
    }

    /// The start state.
    #[must_use]
    pub fn start(&self) -> AxisState<T> {
        self.start
    }

    /// The target position (reached at rest).
    #[must_use]
    pub fn target(&self) -> T {
        self.target
    }

    /// The peak (or cruise) velocity `v_p` of the family.
    #[must_use]
    pub fn peak_velocity(&self) -> T {
        self.peak_velocity
    }

    /// `(duration, jerk)` of the seven phases (some may be of zero length; phase 4 is
    /// the cruise at the peak velocity).
    #[must_use]
    pub fn phases(&self) -> [(T, T); PHASES] {
        let mut out = [(T::zero(), T::zero()); PHASES];
        let end = MoveTime::at(self.duration);
        let mut next = self.t_start.iter().skip(1).copied().chain([end]);
        for ((o, ts), j) in out.iter_mut().zip(&self.t_start).zip(&self.jerk) {
            let te = next.next().unwrap_or(end);
            *o = (te.since_time(ts).max(T::zero()), *j);
        }
        out
    }

    /// The state and jerk at time `t`, clamped to `[0, duration]` (NaN gives the
    /// start). At and after the end: exactly the target at rest, jerk zero.
    ///
    /// `t` is seconds (`T`) or a compensated [`MoveTime`]: the time into the current
    /// phase is then taken from its two parts, so a phase that starts hours into a move
    /// is sampled with the resolution of its own time (what a controller advancing `t`
    /// by one period a tick needs in `f32`).
    #[must_use]
    pub fn sample(&self, t: impl Into<MoveTime<T>>) -> Sample<T> {
        let time = t.into();
        let z = T::zero();
        let (s, jerk) = if time.seconds().partial_cmp(&z) != Some(Ordering::Greater) {
            (self.start, self.jerk.first().copied().unwrap_or(z))
        } else if time.is_at_or_after(&MoveTime::at(self.duration)) {
            // Compared as compensated times: a boundary misplaced by the rounding of
            // `t` (0.1 % of a 1 ms period 8 s into an f32 move, 1 % at 80 s) would
            // evaluate a phase's cubic past its end.
            (AxisState::at_rest(self.target), z)
        } else {
            self.in_phase(self.phase_at(&time), &time)
        };
        Sample::new(s, jerk)
    }

    /// The mean velocity over `[t, t + dt]`, `(p(t + dt) − p(t))/dt`: what a velocity
    /// held over the interval must be to arrive at `p(t + dt)`. Integrated phase by
    /// phase from each phase's own state (the positions themselves never cancel, so
    /// it is as exact in `f32` as the states); the rest after the end counts zero.
    /// The sampled state's velocity for `dt ≤ 0`; before the start, the start velocity
    /// (the profile is not defined there).
    ///
    /// Not a sample: a secant over an interval (the velocity a controller commands for
    /// the coming period), which no state at one instant gives.
    #[must_use]
    pub fn mean_velocity(&self, t: impl Into<MoveTime<T>>, dt: T) -> T {
        let t = &t.into();
        let z = T::zero();
        if dt.partial_cmp(&z) != Some(Ordering::Greater) {
            return self.sample(*t).velocity;
        }
        let end = MoveTime::at(self.duration);
        if t.is_at_or_after(&end) {
            return z;
        }
        let (k0, s0, j0) = if t.is_at_or_after(&MoveTime::zero()) {
            let k = self.phase_at(t);
            let (s, j) = self.in_phase(k, t);
            (k, s, j)
        } else {
            (0, self.start, self.jerk.first().copied().unwrap_or(z))
        };
        let mut disp = z;
        let mut rem = dt;
        let mut state = AxisState::new(z, s0.velocity, s0.acceleration);
        let (mut jerk, mut now) = (j0, *t);
        if !t.is_at_or_after(&MoveTime::zero()) {
            // Before the start: the start velocity until it.
            let wait = MoveTime::zero().since_time(t).min(rem);
            disp += state.velocity * wait;
            rem -= wait;
            now = MoveTime::zero();
        }
        for k in k0..PHASES {
            if rem <= z {
                break;
            }
            let next = self.t_start.get(k + 1).copied().unwrap_or(end);
            let h = next.since_time(&now).max(z).min(rem);
            disp += state.advance(jerk, h).position;
            rem -= h;
            let Some(s) = self.s_start.get(k + 1) else {
                break;
            };
            state = AxisState::new(z, s.velocity, s.acceleration);
            jerk = self.jerk.get(k + 1).copied().unwrap_or(z);
            now = next;
        }
        disp / dt
    }

    /// The phase `time` is in: the last that started at or before it (0 if none).
    fn phase_at(&self, time: &MoveTime<T>) -> usize {
        self.t_start
            .iter()
            .rposition(|ts| time.is_at_or_after(ts))
            .unwrap_or(0)
    }

    /// The state at `time` on phase `k`'s cubic, and its jerk.
    fn in_phase(&self, k: usize, time: &MoveTime<T>) -> (AxisState<T>, T) {
        let ts = self.t_start.get(k).copied().unwrap_or(MoveTime::zero());
        let s = self.s_start.get(k).copied().unwrap_or(self.start);
        let j = self.jerk.get(k).copied().unwrap_or(T::zero());
        (s.advance(j, time.since_time(&ts)), j)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::indexing_slicing)]

    use super::Ramp;

    /// `Ramp::stop` is `Ramp::new` from zero acceleration to rest, bit for bit (the
    /// build and the verification use one each): over triangles, trapezoids, signed
    /// zeros and the switch between them, in `f64` and `f32`.
    #[test]
    fn the_stop_ramp_is_the_general_one_bit_for_bit() {
        let mut seed = 0x5EED_u64;
        let mut unit = || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            #[allow(clippy::cast_precision_loss)]
            let x = (seed >> 11) as f64 / (1u64 << 53) as f64;
            x
        };
        let same64 = |a: &Ramp<f64>, b: &Ramp<f64>| {
            a.dur.iter().chain(&a.jerk).map(|x| x.to_bits()).eq(b
                .dur
                .iter()
                .chain(&b.jerk)
                .map(|x| x.to_bits()))
        };
        let same32 = |a: &Ramp<f32>, b: &Ramp<f32>| {
            a.dur.iter().chain(&a.jerk).map(|x| x.to_bits()).eq(b
                .dur
                .iter()
                .chain(&b.jerk)
                .map(|x| x.to_bits()))
        };
        for i in 0..50_000 {
            let am = 0.5 + 20.0 * unit();
            let j = 2.0 + 300.0 * unit();
            // Around the triangle/trapezoid switch |v| = a²/j, and zeros.
            let vp = match i % 5 {
                0 => 0.0,
                1 => -0.0,
                2 => (unit() - 0.5) * 8.0,
                _ => {
                    (if unit() < 0.5 { -1.0 } else { 1.0 }) * am * am / j
                        * (1.0 + (unit() - 0.5) * 1e-6)
                }
            };
            let (a, b) = (Ramp::stop(vp, am, j), Ramp::new(vp, 0.0, 0.0, am, j));
            assert!(same64(&a, &b), "f64 v {vp} a {am} j {j}: {a:?} vs {b:?}");
            #[allow(clippy::cast_possible_truncation)]
            let (v32, a32, j32) = (vp as f32, am as f32, j as f32);
            let (a, b) = (
                Ramp::stop(v32, a32, j32),
                Ramp::new(v32, 0.0, 0.0, a32, j32),
            );
            assert!(
                same32(&a, &b),
                "f32 v {v32} a {a32} j {j32}: {a:?} vs {b:?}"
            );
        }
    }
}
