//! The 1-D time-optimal jerk-limited profile (see the module docs for the family).
//!
//! One file, ~740 lines: one algorithm, the 1-D profile (its ramps, the phase search
//! and the sampling), whose cases are checked against each other.

use core::cmp::Ordering;

use super::{AxisLimits, AxisState, MoveTime, Sample, TrajectoryError};
use crate::scalar::{lit, Real};

/// Phases of a profile: ramp (3) + cruise (1) + ramp (3).
pub(crate) const PHASES: usize = 7;
/// Geometric refinement levels of the peak-velocity scan on each side of the cusp.
const LEVELS: usize = 10;
/// Scan points: `LEVELS + 1` on each side plus the cusp.
const GRID: usize = 2 * LEVELS + 3;
/// At most this many roots of `D(v_p) = d` are kept (the family has at most three).
const MAX_ROOTS: usize = 8;
const MAX_POINTS: usize = GRID + MAX_ROOTS;
/// Root-finding step cap.
const MAX_ITER: usize = 100;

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
            let peak = (j * dv + a * a / two).max(z).sqrt();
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

/// One point of the peak-velocity scan.
#[derive(Clone, Copy, Debug)]
struct Point<T> {
    vp: T,
    /// `D(v_p) − d`.
    f: T,
    /// Duration of the two velocity changes, without cruise.
    t13: T,
    /// Whether `D(v_p) = d` here (a candidate without cruise).
    root: bool,
}

/// The planning problem of one axis: scan, roots and minimum-time candidate.
pub(crate) struct Axis<T> {
    start: AxisState<T>,
    target: T,
    limits: AxisLimits<T>,
    d: T,
    points: [Point<T>; MAX_POINTS],
    len: usize,
    /// `D(0) − d`, `T₁₃(0)`.
    f0: T,
    t0: T,
    /// The minimum-time `(v_p, duration)`.
    best: (T, T),
}

fn tol_rel<T: Real>() -> T {
    T::default_epsilon() * lit::<T>(64.0)
}

impl<T: Real> Axis<T> {
    pub(crate) fn new(
        start: &AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
    ) -> Result<Self, TrajectoryError> {
        limits.validate()?;
        if !start.is_finite() || !target.is_finite() {
            return Err(TrajectoryError::NonFinite);
        }
        let d = target - start.position;
        if !d.is_finite() {
            return Err(TrajectoryError::Overflow);
        }
        let z = T::zero();
        let vmax = limits.velocity;
        let blank = Point {
            vp: z,
            f: z,
            t13: z,
            root: false,
        };
        let mut ax = Self {
            start: *start,
            target,
            limits: *limits,
            d,
            points: [blank; MAX_POINTS],
            len: 0,
            f0: z,
            t0: z,
            best: (z, z),
        };
        let (f0, t0) = ax.eval(z);
        ax.f0 = f0;
        ax.t0 = t0;

        // The scan: geometric toward the cusp from both sides.
        let two = lit::<T>(2.0);
        let (v0, a0, j) = (start.velocity, start.acceleration, limits.jerk);
        let cusp = (v0 + a0 * a0.abs() / (two * j)).max(-vmax).min(vmax);
        let cusp = if cusp.is_finite() { cusp } else { z };
        let (wl, wr) = (cusp + vmax, vmax - cusp);
        let mut grid = [z; GRID];
        let mut scale = T::one();
        for (k, g) in grid.iter_mut().enumerate() {
            // k = 0..=LEVELS: left side, −vmax first; LEVELS+1: cusp; then right side.
            *g = if k <= LEVELS {
                let w = wl * scale;
                scale /= two;
                cusp - w
            } else if k == LEVELS + 1 {
                scale = T::one();
                for _ in 0..LEVELS {
                    scale /= two;
                }
                cusp
            } else {
                let w = wr * scale;
                scale *= two;
                cusp + w
            };
        }
        // Exact ends: the cruise candidates test `vp == ±vmax`.
        if let Some(g) = grid.first_mut() {
            *g = -vmax;
        }
        if let Some(g) = grid.last_mut() {
            *g = vmax;
        }
        let mut prev: Option<Point<T>> = None;
        let mut roots = 0;
        for vp in grid {
            let (f, t13) = ax.eval(vp);
            let p = Point {
                vp,
                f,
                t13,
                root: f == z,
            };
            if let Some(q) = prev {
                if vp <= q.vp {
                    // Degenerate width (cusp at ±vmax): skip duplicates.
                    continue;
                }
                if roots < MAX_ROOTS && q.f != z && f != z && (q.f < z) != (f < z) {
                    let r = illinois(q.vp, q.f, vp, f, |x| ax.eval(x).0, vmax);
                    let (fr, tr) = ax.eval(r);
                    ax.push(Point {
                        vp: r,
                        f: fr,
                        t13: tr,
                        root: true,
                    });
                    roots += 1;
                }
            }
            ax.push(p);
            if p.root {
                roots += 1;
            }
            prev = Some(p);
        }

        // Minimum time over the roots and the cruises at ±vmax.
        let mut best: Option<(T, T)> = None;
        let mut consider = |vp: T, t: T| {
            if t.is_finite() && best.is_none_or(|(_, bt)| t < bt) {
                best = Some((vp, t));
            }
        };
        for p in ax.points() {
            if p.root {
                consider(p.vp, p.t13);
            }
        }
        if let Some(last) = ax.points().last() {
            if last.f <= z && last.vp >= vmax {
                consider(vmax, last.t13 - last.f / vmax);
            }
        }
        if let Some(first) = ax.points().first() {
            if first.f >= z && first.vp <= -vmax {
                consider(-vmax, first.t13 + first.f / vmax);
            }
        }
        ax.best = best.ok_or(TrajectoryError::Overflow)?;
        Ok(ax)
    }

    fn push(&mut self, p: Point<T>) {
        if let Some(slot) = self.points.get_mut(self.len) {
            *slot = p;
            self.len += 1;
        }
    }

    fn points(&self) -> &[Point<T>] {
        self.points.get(..self.len).unwrap_or(&[])
    }

    /// `(D(v_p) − d, T₁₃(v_p))`.
    fn eval(&self, vp: T) -> (T, T) {
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (am, j) = (self.limits.acceleration, self.limits.jerk);
        let (d1, t1) = Ramp::new(v0, a0, vp, am, j).displacement_time(v0, a0);
        let (d3, t3) = Ramp::new(vp, T::zero(), T::zero(), am, j).displacement_time(vp, T::zero());
        (d1 + d3 - self.d, t1 + t3)
    }

    /// The total duration with cruise at `vp ≠ 0`.
    fn duration_at(&self, vp: T) -> T {
        let (f, t13) = self.eval(vp);
        t13 - f / vp
    }

    pub(crate) fn min_time(&self) -> T {
        self.best.1
    }

    fn tol_t(&self, t: T) -> T {
        tol_rel::<T>() * (t.abs() + T::one())
    }

    /// `(v_p, cruise time)` of a profile of exactly `duration`, if one exists.
    pub(crate) fn solve_for(&self, duration: T) -> Option<(T, T)> {
        let z = T::zero();
        if !duration.is_finite() || duration < self.best.1 - self.tol_t(self.best.1) {
            return None;
        }
        let vmax = self.limits.velocity;
        // (a) A candidate's own duration (the minimum, another root, a cruise at ±vmax).
        let mut cands = self
            .points()
            .iter()
            .filter(|p| p.root)
            .map(|p| (p.vp, p.t13));
        let cruise = |p: Option<&Point<T>>, v: T| {
            p.filter(|p| p.vp == v && (p.f == z || (p.f < z) == (v > z)))
                .map(|p| (v, p.t13 - p.f / v))
        };
        let hi = cruise(self.points().last(), vmax);
        let lo = cruise(self.points().first(), -vmax);
        if let Some((vp, _)) = cands
            .by_ref()
            .chain(hi)
            .chain(lo)
            .find(|(_, t)| (duration - *t).abs() <= self.tol_t(duration))
        {
            let (_, t13) = self.eval(vp);
            return Some((vp, (duration - t13).max(z)));
        }
        // (b) Braking to rest lands on the target: dwell there.
        let tol_d = tol_rel::<T>()
            * (self.start.position.abs() + self.target.abs() + (self.f0 + self.d).abs() + vmax);
        if self.f0.abs() <= tol_d {
            return (duration >= self.t0).then_some((z, duration - self.t0));
        }
        let g = |vp: T| self.duration_at(vp) - duration;
        // (c) The interval next to v_p = 0, where the duration grows without bound.
        let s0 = if self.f0 < z { T::one() } else { -T::one() };
        let r0 = self
            .points()
            .iter()
            .filter(|p| p.root && p.vp * s0 > z)
            .map(|p| p.vp)
            .fold(s0 * vmax, |a, b| if b.abs() < a.abs() { b } else { a });
        let g_r0 = g(r0);
        if g_r0 <= z {
            if g_r0 == z {
                return Some(self.with_cruise(r0, duration));
            }
            let (mut lo, mut hi, mut g_hi) = (r0 / lit(2.0), r0, g_r0);
            for _ in 0..MAX_ITER {
                let g_lo = g(lo);
                if g_lo >= z {
                    let vp = illinois(lo, g_lo, hi, g_hi, g, vmax);
                    return Some(self.with_cruise(vp, duration));
                }
                (hi, g_hi) = (lo, g_lo);
                lo /= lit(2.0);
            }
            return None;
        }
        // (d) Farther feasible intervals: a sign change of `g` between two feasible
        // neighbours of the scan on the same side of zero.
        let feasible = |p: &Point<T>| p.vp != z && (p.root || p.f == z || (p.f < z) == (p.vp > z));
        let pts = self.points();
        for (p, q) in pts.iter().zip(pts.iter().skip(1)) {
            if !feasible(p) || !feasible(q) || (p.vp > z) != (q.vp > z) {
                continue;
            }
            let (gp, gq) = (p.t13 - p.f / p.vp - duration, q.t13 - q.f / q.vp - duration);
            if (gp <= z) != (gq <= z) {
                let vp = illinois(p.vp, gp, q.vp, gq, g, vmax);
                let f = self.eval(vp).0;
                if f == z || (f < z) == (vp > z) {
                    return Some(self.with_cruise(vp, duration));
                }
            }
        }
        None
    }

    fn with_cruise(&self, vp: T, duration: T) -> (T, T) {
        (vp, (duration - self.eval(vp).1).max(T::zero()))
    }

    /// The shortest candidate duration at or after `duration` that [`Axis::solve_for`]
    /// meets (a root or a cruise at ±vmax; the nearest root always qualifies).
    pub(crate) fn next_feasible(&self, duration: T) -> Option<T> {
        let z = T::zero();
        let vmax = self.limits.velocity;
        let mut best: Option<T> = None;
        let mut consider = |t: T| {
            if t >= duration && t.is_finite() && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        };
        for p in self.points() {
            if p.root {
                consider(p.t13);
            }
            if (p.vp == vmax || p.vp == -vmax) && (p.f == z || (p.f < z) == (p.vp > z)) {
                consider(p.t13 - p.f / p.vp);
            }
        }
        best
    }

    pub(crate) fn profile(
        &self,
        vp: T,
        cruise: T,
        duration: T,
    ) -> Result<Profile<T>, TrajectoryError> {
        let mut p = Profile::at_rest(self.target);
        p.build_into(&self.start, self.target, &self.limits, vp, cruise, duration)?;
        Ok(p)
    }

    pub(crate) fn best_profile(&self) -> Result<Profile<T>, TrajectoryError> {
        let (vp, t) = self.best;
        let (_, t13) = self.eval(vp);
        self.profile(vp, (t - t13).max(T::zero()), t)
    }
}

/// Illinois regula falsi on a bracket `f(a)·f(b) ≤ 0`, with a bisection every fifth
/// step; at most [`MAX_ITER`] evaluations. `scale` sets the absolute tolerance.
fn illinois<T: Real>(mut a: T, mut fa: T, mut b: T, mut fb: T, f: impl Fn(T) -> T, scale: T) -> T {
    let z = T::zero();
    let half = lit::<T>(0.5);
    let eps = T::default_epsilon();
    for i in 0..MAX_ITER {
        if fa == z {
            return a;
        }
        if fb == z {
            return b;
        }
        let tol = eps * lit(4.0) * (a.abs() + b.abs() + scale * eps);
        if (b - a).abs() <= tol {
            break;
        }
        let secant = b - fb * (b - a) / (fb - fa);
        let (lo, hi) = (a.min(b), a.max(b));
        let c = if i % 5 == 4 || !(secant > lo && secant < hi) {
            (a + b) * half
        } else {
            secant
        };
        let fc = f(c);
        if !fc.is_finite() {
            break;
        }
        if (fc < z) != (fb < z) {
            a = b;
            fa = fb;
        } else {
            fa *= half;
        }
        b = c;
        fb = fc;
    }
    if fb.abs() <= fa.abs() {
        b
    } else {
        a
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
        Axis::new(&start, target, limits)?.best_profile()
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
        let ax = Axis::new(&start, target, limits)?;
        if duration < ax.min_time() - ax.tol_t(ax.min_time()) {
            return Err(TrajectoryError::DurationTooShort);
        }
        let (vp, cruise) = ax
            .solve_for(duration)
            .ok_or(TrajectoryError::DurationBlocked)?;
        ax.profile(vp, cruise, duration)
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
        Ok(Axis::new(&start, target, limits)?.min_time())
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
        let r3 = Ramp::new(vp, z, z, am, j);
        let [d0, d1, d2] = r1.dur;
        let [d4, d5, d6] = r3.dur;
        let [j0, j1, j2] = r1.jerk;
        let [j4, j5, j6] = r3.jerk;
        let durs = [d0, d1, d2, cruise, d4, d5, d6];
        let jerk = [j0, j1, j2, z, j4, j5, j6];
        *self = Self::at_rest(target);
        let p = self;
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
