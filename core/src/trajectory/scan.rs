//! The peak-velocity scan that planned profiles before the closed-form shapes: the
//! reference the shapes are checked against, and the fallback a plan takes when no
//! closed-form candidate passes its verification (see `shapes.rs`).

use super::profile::{Profile, Ramp};
use super::{AxisLimits, AxisState, TrajectoryError};
use crate::scalar::{lit, Real};

/// Geometric refinement levels of the peak-velocity scan on each side of the cusp.
const LEVELS: usize = 10;
/// Scan points: `LEVELS + 1` on each side plus the cusp.
const GRID: usize = 2 * LEVELS + 3;
/// At most this many roots of `D(v_p) = d` are kept (the family has at most three).
const MAX_ROOTS: usize = 8;
const MAX_POINTS: usize = GRID + MAX_ROOTS;
/// Root-finding step cap.
const MAX_ITER: usize = 100;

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

    pub(crate) fn tol_t(&self, t: T) -> T {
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
