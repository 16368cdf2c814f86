//! The profile shapes and their equations in closed form (see the module docs).
//!
//! The peak velocity `v_p` range `[−v_max, v_max]` is cut where the shape changes:
//! the cusp `v₀ + a₀|a₀|/(2j)` (the first velocity change flips direction), where it
//! starts or stops reaching `±a_max`, at `0` and `±a_max²/j` (the final stop is a
//! triangle or a trapezoid in acceleration). On each piece the displacement `D` and
//! the duration `T₁₃` of the two velocity changes are polynomials in one variable:
//!
//! | first change | final stop | variable `w`                         | `D(w) − d` |
//! |--------------|------------|--------------------------------------|------------|
//! | reaches a_max| trapezoid  | `v_p`                                | degree 2   |
//! | reaches a_max| triangle   | its peak `x = √(j·|v_p|)`            | degree 4   |
//! | triangle     | trapezoid  | its peak `y`                         | degree 4   |
//! | triangle     | triangle   | `y`, with `x = √(X₂(y))`: `A(y) + x·B(y)`, squared | degree 6 |
//!
//! so both the minimum-time equation `D = d` and the fixed-duration equation
//! `v_p·(T₁₃ − T) − (D − d) = 0` are polynomial roots in the piece
//! ([`super::roots`]); a squared equation's roots are kept only on the right branch
//! (`A + x·B = 0`, not `A − x·B = 0`).

use super::profile::{Profile, Ramp};
use super::roots::{self, Coeffs, MAX_DEG};
use super::{AxisLimits, AxisState, TrajectoryError};
use crate::scalar::{lit, Real};

/// Breakpoints of the peak-velocity range: its two ends and six shape changes.
const BREAKS: usize = 8;
/// Candidates without cruise kept (the family has at most three).
const MAX_CANDS: usize = 8;

/// The first velocity change's shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum First {
    /// Starts above `a_max` (in its direction) and ramps down to it, holds, ramps off.
    Above,
    /// A triangle in acceleration (peak `y ≤ a_max`).
    Triangle,
    /// A trapezoid (holds `a_max`).
    Trapezoid,
}

/// One piece of the peak-velocity range: `[lo, hi]`, one shape throughout.
#[derive(Clone, Copy, Debug)]
struct Piece<T> {
    lo: T,
    hi: T,
    /// Direction of the first velocity change (`±1`).
    s1: T,
    /// Direction of the final stop (`+1` for `v_p ≤ 0`).
    s3: T,
    first: First,
    /// The final stop is a triangle.
    tri: bool,
}

/// The variable a piece's polynomials are in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Var {
    /// `v_p` itself.
    Vp,
    /// The final stop's peak `x = √(j·|v_p|)`.
    X,
    /// The first change's peak `y = √(s₁·j·(v_p − v₀) + a₀²/2)`.
    Y,
}

/// A piece's polynomials: `v_p(w)`, `T₁₃(w) = t(w) + x·tb`, `D(w) − d = f(w) + x·fb(w)`
/// with `x = √(x2(w))` (the `x` parts only on a triangle–triangle piece, `split`).
#[derive(Clone, Copy, Debug)]
struct Forms<T> {
    var: Var,
    v: [T; 3],
    t: [T; 3],
    f: [T; 5],
    fb: [T; 3],
    tb: T,
    x2: [T; 3],
    split: bool,
}

/// The two velocity changes of peak `vp` integrated on their exact ramps (relative
/// positions): the first's end state, the stop's, and their total duration.
#[derive(Clone, Copy, Debug)]
struct Exact<T> {
    vp: T,
    e1: AxisState<T>,
    e3: AxisState<T>,
    t13: T,
}

fn tol_rel<T: Real>() -> T {
    T::default_epsilon() * lit::<T>(64.0)
}

/// Product of two polynomials into `Coeffs` (terms past degree 6 dropped; the callers'
/// products stay within it).
fn mul<T: Real>(a: &[T], b: &[T]) -> Coeffs<T> {
    let mut out = [T::zero(); MAX_DEG + 1];
    for (i, ai) in a.iter().enumerate() {
        for (k, bk) in b.iter().enumerate() {
            if let Some(o) = out.get_mut(i + k) {
                *o += *ai * *bk;
            }
        }
    }
    out
}

fn sub_assign<T: Real>(a: &mut Coeffs<T>, b: &[T]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x -= *y;
    }
}

/// The planning problem of one axis: its shapes' roots and the minimum-time candidate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Axis<T> {
    start: AxisState<T>,
    target: T,
    limits: AxisLimits<T>,
    d: T,
    /// Profiles without cruise: `(v_p, duration)`.
    cands: [(T, T); MAX_CANDS],
    n_cands: usize,
    /// Durations of the cruises at `+v_max` and `−v_max`, where they fit.
    cruise_hi: Option<T>,
    cruise_lo: Option<T>,
    /// `D(0) − d`, `T₁₃(0)`.
    f0: T,
    t0: T,
    /// Braking to rest lands on the target (verified).
    brakes_onto: bool,
    /// The candidate that was polished and verified (the fastest root); the others
    /// are when used.
    checked: Option<usize>,
    /// The minimum-time `(v_p, duration)`: the fastest candidate, polished and
    /// verified once `verified` (before, its root as solved).
    best: (T, T),
    verified: bool,
    /// The pieces of the peak-velocity range, ascending, cut and classified once and
    /// kept for the fixed-duration solves ([`Axis::piece`]): `n_pieces` of them,
    /// piece `k` from `bounds[k]` to `bounds[k + 1]` (contiguous) of shape
    /// `kinds[k]` (a few bytes each; the rest unused).
    bounds: [T; BREAKS + 1],
    kinds: [u8; BREAKS],
    n_pieces: usize,
}

impl<T: Real> Axis<T> {
    /// The axis with its minimum time polished and verified.
    pub(crate) fn new(
        start: &AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
    ) -> Result<Self, TrajectoryError> {
        let mut ax = Self::candidates(start, target, limits)?;
        ax.verify()?;
        Ok(ax)
    }

    /// The axis with its candidates solved but not yet verified: its minimum time is
    /// the fastest root as solved ([`Axis::verify`] polishes and checks it). A
    /// synchronised plan verifies only the joint that sets the common duration; the
    /// others' profiles are verified when solved for that duration.
    pub(crate) fn candidates(
        start: &AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
    ) -> Result<Self, TrajectoryError> {
        let mut ax = Self::blank(target);
        Self::candidates_into(&mut ax, start, target, limits)?;
        Ok(ax)
    }

    /// A placeholder (every field is set by [`Axis::candidates_into`], and the arrays
    /// are read only up to their counts), every number `fill`. Given a run-time value,
    /// it is written by a few stores where zeros are cleared word by word by a call (a
    /// plan clears six).
    pub(crate) fn blank(fill: T) -> Self {
        let f = fill;
        Self {
            start: AxisState {
                position: f,
                velocity: f,
                acceleration: f,
            },
            target: f,
            limits: AxisLimits {
                velocity: f,
                acceleration: f,
                jerk: f,
            },
            d: f,
            cands: [(f, f); MAX_CANDS],
            n_cands: 0,
            cruise_hi: None,
            cruise_lo: None,
            f0: f,
            t0: f,
            brakes_onto: false,
            checked: None,
            best: (f, f),
            verified: false,
            bounds: [f; BREAKS + 1],
            kinds: [0; BREAKS],
            n_pieces: 0,
        }
    }

    /// [`Axis::candidates`] written into `ax` (a synchronised plan keeps one per
    /// joint: no copy of each).
    pub(crate) fn candidates_into(
        ax: &mut Self,
        start: &AxisState<T>,
        target: T,
        limits: &AxisLimits<T>,
    ) -> Result<(), TrajectoryError> {
        limits.validate()?;
        if !start.is_finite() || !target.is_finite() {
            return Err(TrajectoryError::NonFinite);
        }
        let d = target - start.position;
        if !d.is_finite() {
            return Err(TrajectoryError::Overflow);
        }
        let z = T::zero();
        // Field by field: the arrays are read only up to their counts, so they are
        // not cleared (a re-plan writes six axes).
        ax.start = *start;
        ax.target = target;
        ax.limits = *limits;
        ax.d = d;
        ax.n_cands = 0;
        ax.cruise_hi = None;
        ax.cruise_lo = None;
        ax.brakes_onto = false;
        ax.checked = None;
        ax.best = (z, z);
        ax.verified = false;
        let vmax = limits.velocity;
        // Braking to rest (`v_p = 0`), on the exact ramp: where it ends against the
        // target. It is the shortest stop, so every `v_p` on the far side of zero
        // from the target ends farther from it still (`D(v_p) − d` has the sign of
        // `f₀` there): no root, no cruise, and those pieces are skipped.
        let (d1, t1) = Ramp::new(
            start.velocity,
            start.acceleration,
            z,
            limits.acceleration,
            limits.jerk,
        )
        .displacement_time(start.velocity, start.acceleration);
        ax.f0 = d1 - d;
        ax.t0 = t1;
        let side = if ax.f0.abs() <= ax.tol_d() {
            z
        } else if ax.f0 < z {
            T::one()
        } else {
            -T::one()
        };
        ax.breaks();
        let n = ax.n_pieces;
        let mut roots = [z; MAX_DEG];
        // Outward from zero on the target's side. Past the stretch where both
        // velocity changes push the same way (between 0 and the cusp, where `D` has a
        // hump), `D` grows monotonically with `|v_p|`: once a root is found there,
        // the pieces farther out hold none (nor a cruise at `±v_max`).
        for i in 0..n {
            let k = if side < z { n - 1 - i } else { i };
            let (Some(&lo), Some(&hi)) = (ax.bounds.get(k), ax.bounds.get(k + 1)) else {
                break;
            };
            if (side > z && hi <= z) || (side < z && lo >= z) {
                continue;
            }
            let Some(p) = ax.piece(k) else {
                break;
            };
            let p = &p;
            let fm = ax.forms(p);
            let k = ax.piece_roots(p, &fm, None, false, &mut roots);
            for w in roots.iter().take(k) {
                let (vp, t13, _, _) = fm.at(*w);
                let vp = vp.max(p.lo).min(p.hi);
                if t13.is_finite() {
                    if let Some(c) = ax.cands.get_mut(ax.n_cands) {
                        *c = (vp, t13);
                        ax.n_cands += 1;
                    }
                }
            }
            // Past the hump, a root ends the search (and no cruise fits farther out).
            if side != z && p.s1 != p.s3 && k > 0 {
                break;
            }
            // The ends: the cruises at ±v_max, and the braking to rest at v_p = 0.
            if p.hi >= vmax {
                let (_, t13, f, _) = fm.at(ax.w_of(p, &fm, vmax));
                if f <= z {
                    ax.cruise_hi = ax.verified(vmax, Some(t13 - f / vmax));
                }
            }
            if p.lo <= -vmax {
                let (_, t13, f, _) = fm.at(ax.w_of(p, &fm, -vmax));
                if f >= z {
                    ax.cruise_lo = ax.verified(-vmax, Some(t13 + f / vmax));
                }
            }
        }
        // Braking to rest lands on the target (the equation can vanish identically
        // there: from rest to the start itself). Checked on the exact ramps too.
        ax.brakes_onto = ax.f0.abs() <= ax.tol_d() && ax.verified(z, None).is_some();
        if ax.brakes_onto {
            if let Some(c) = ax.cands.get_mut(ax.n_cands) {
                *c = (z, ax.t0);
                ax.n_cands += 1;
            }
        }
        // The fastest candidate as solved (verified by `verify`).
        let mut best: Option<(T, T)> = None;
        for &(vp, t) in ax.cands.iter().take(ax.n_cands) {
            if best.is_none_or(|(_, bt)| t < bt) {
                best = Some((vp, t));
            }
        }
        ax.best = ax.with_cruises(best).ok_or(TrajectoryError::Overflow)?;
        Ok(())
    }

    /// `best` or a faster cruise at ±v_max (verified when kept).
    fn with_cruises(&self, mut best: Option<(T, T)>) -> Option<(T, T)> {
        let vmax = self.limits.velocity;
        let mut consider = |vp: T, t: T| {
            if t.is_finite() && best.is_none_or(|(_, bt)| t < bt) {
                best = Some((vp, t));
            }
        };
        if let Some(t) = self.cruise_hi {
            consider(vmax, t);
        }
        if let Some(t) = self.cruise_lo {
            consider(-vmax, t);
        }
        best
    }

    /// Whether the minimum time is verified.
    pub(crate) fn is_verified(&self) -> bool {
        self.verified
    }

    /// Polishes and verifies the minimum time: the fastest root that verifies
    /// (polished first); a root that does not is dropped and the next tried. The
    /// others are verified when used.
    ///
    /// # Errors
    /// [`TrajectoryError::Overflow`] if no root verifies and no cruise fits.
    pub(crate) fn verify(&mut self) -> Result<(), TrajectoryError> {
        if self.verified {
            return Ok(());
        }
        let z = T::zero();
        let mut best: Option<(T, T)> = None;
        while self.n_cands > 0 {
            let mut k_min = 0;
            for (k, c) in self.cands.iter().enumerate().take(self.n_cands) {
                if self.cands.get(k_min).is_some_and(|m| c.1 < m.1) {
                    k_min = k;
                }
            }
            let Some(&(vp, _)) = self.cands.get(k_min) else {
                break;
            };
            if let Some((vp, t, _)) = self.polish_verify(vp, z, None) {
                if let Some(c) = self.cands.get_mut(k_min) {
                    *c = (vp, t);
                }
                self.checked = Some(k_min);
                best = Some((vp, t));
                break;
            }
            self.n_cands -= 1;
            self.cands.swap(k_min, self.n_cands);
        }
        self.best = self.with_cruises(best).ok_or(TrajectoryError::Overflow)?;
        self.verified = true;
        Ok(())
    }

    /// Cuts `[−v_max, v_max]` at its breakpoints into pieces, ascending, each
    /// classified (kept in `bounds` and `kinds`).
    fn breaks(&mut self) {
        let z = T::zero();
        let two = lit::<T>(2.0);
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (vmax, am, j) = (
            self.limits.velocity,
            self.limits.acceleration,
            self.limits.jerk,
        );
        let cusp = v0 + a0 * a0.abs() / (two * j);
        let tri_end = am * am / j;
        let reach = (am * am - a0 * a0 / two) / j;
        // The points, sorted in `bounds` itself (no scratch array to clear): the ends
        // and each shape change strictly inside (at most eight; `v_max` stands for a
        // change that does not occur: it is not inside).
        let mut np = 0;
        let mut push = |pts: &mut [T; BREAKS + 1], x: T| {
            if let Some(s) = pts.get_mut(np) {
                *s = x;
                np += 1;
            }
        };
        push(&mut self.bounds, -vmax);
        let inside = [
            cusp,
            z,
            tri_end,
            -tri_end,
            if a0 <= am { v0 + reach } else { vmax },
            if -a0 <= am { v0 - reach } else { vmax },
        ];
        for x in inside {
            if x.is_finite() && x > -vmax && x < vmax {
                push(&mut self.bounds, x);
            }
        }
        push(&mut self.bounds, vmax);
        let pts = &mut self.bounds;
        // Insertion sort (at most eight values).
        for i in 1..np {
            let mut k = i;
            while k > 0 {
                let (Some(&x), Some(&y)) = (pts.get(k - 1), pts.get(k)) else {
                    break;
                };
                if x <= y {
                    break;
                }
                pts.swap(k - 1, k);
                k -= 1;
            }
        }
        // The pieces: the nonempty intervals, so each starts where the last ended
        // (compacted in place: piece `n` ends at `bounds[n + 1]`, never ahead of the
        // point `i` read).
        let mut n = 0;
        let Some(&mut mut lo) = self.bounds.first_mut() else {
            self.n_pieces = 0;
            return;
        };
        for i in 1..np {
            let Some(&hi) = self.bounds.get(i) else {
                break;
            };
            if hi <= lo {
                continue;
            }
            let kind = self.classify(lo, hi, cusp).kind();
            if let (Some(k), Some(b1)) = (self.kinds.get_mut(n), self.bounds.get_mut(n + 1)) {
                *k = kind;
                *b1 = hi;
                n += 1;
            }
            lo = hi;
        }
        self.n_pieces = n;
    }

    /// Piece `k` of the peak-velocity range (`None` past the last). Out of line in an
    /// MCU image (one copy of the decoding for its callers).
    #[cfg_attr(target_os = "none", inline(never))]
    fn piece(&self, k: usize) -> Option<Piece<T>> {
        if k >= self.n_pieces {
            return None;
        }
        let (&lo, &hi, &kind) = (
            self.bounds.get(k)?,
            self.bounds.get(k + 1)?,
            self.kinds.get(k)?,
        );
        Some(Piece::of_kind(lo, hi, kind))
    }

    /// The shape throughout `[lo, hi]`, from its middle.
    fn classify(&self, lo: T, hi: T, cusp: T) -> Piece<T> {
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (am, j) = (self.limits.acceleration, self.limits.jerk);
        let mid = (lo + hi) * lit(0.5);
        let one = T::one();
        let s1 = if mid >= cusp { one } else { -one };
        let a = s1 * a0;
        let first = if a > am {
            First::Above
        } else if s1 * j * (mid - v0) + a * a * lit(0.5) <= am * am {
            First::Triangle
        } else {
            First::Trapezoid
        };
        let s3 = if mid <= T::zero() { one } else { -one };
        Piece {
            lo,
            hi,
            s1,
            s3,
            first,
            tri: j * mid.abs() <= am * am,
        }
    }

    /// The piece's polynomials (closed form; see the table in the module docs).
    fn forms(&self, p: &Piece<T>) -> Forms<T> {
        let z = T::zero();
        let (v0, a) = (self.start.velocity, self.start.acceleration);
        let (am, j) = (self.limits.acceleration, self.limits.jerk);
        let (s1, s3, d) = (p.s1, p.s3, self.d);
        let two = lit::<T>(2.0);
        let j2 = j * j;
        let a2 = a * a;
        let mut fm = Forms {
            var: Var::Vp,
            v: [z, T::one(), z],
            t: [z; 3],
            f: [z; 5],
            fb: [z; 3],
            tb: z,
            x2: [z; 3],
            split: false,
        };
        match p.first {
            First::Above | First::Trapezoid => {
                // The first change holds ±a_max: its hold is linear in v_p.
                let sign = if p.first == First::Above {
                    T::one()
                } else {
                    -T::one()
                };
                let sq = a - s1 * am;
                let f0 = -(a2 * a2 * s1 / (lit::<T>(8.0) * am * j2)
                    - a2 * a / (lit::<T>(3.0) * j2)
                    + a2 * am * s1 / (lit::<T>(4.0) * j2)
                    + sign * v0 * sq * sq / (two * am * j)
                    + d
                    + s1 * v0 * v0 / (two * am));
                let t0 = if p.first == First::Above {
                    -(a2 / (two * am * j) - a * s1 / j - am / j + s1 * v0 / am)
                } else {
                    -(-a2 / (two * am * j) + a * s1 / j - two * am / j + s1 * v0 / am)
                };
                if p.tri {
                    fm.var = Var::X;
                    fm.v = [z, z, -s3 / j];
                    fm.f = [f0, z, -am * s3 / (two * j2), -s3 / j2, s1 / (two * am * j2)];
                    fm.t = [t0 - am / j, two / j, -s1 * s3 / (am * j)];
                } else {
                    fm.f = [f0, am / j, (s1 - s3) / (two * am), z, z];
                    fm.t = [t0, (s1 - s3) / am, z];
                }
            }
            First::Triangle => {
                fm.var = Var::Y;
                // v_p at y = 0.
                let c0 = v0 - a2 * s1 / (two * j);
                fm.v = [c0, z, s1 / j];
                if p.tri {
                    fm.split = true;
                    fm.f = [
                        a2 * a / (lit::<T>(3.0) * j2) - a * s1 * v0 / j - d,
                        two * c0 / j,
                        z,
                        s1 / j2,
                        z,
                    ];
                    fm.fb = [c0 / j, z, s1 / j2];
                    fm.t = [-a * s1 / j, two / j, z];
                    fm.tb = two / j;
                    fm.x2 = [-s3 * j * c0, z, -s1 * s3];
                } else {
                    let f0 = -a2 * a2 * s3 / (lit::<T>(8.0) * am * j2)
                        + a2 * a / (lit::<T>(3.0) * j2)
                        - a2 * am * s1 / (lit::<T>(4.0) * j2)
                        + a2 * s1 * s3 * v0 / (two * am * j)
                        - a * s1 * v0 / j
                        + am * v0 / (two * j)
                        - d
                        - s3 * v0 * v0 / (two * am);
                    fm.f = [
                        f0,
                        two * c0 / j,
                        a2 * s3 / (two * am * j2) + am * s1 / (two * j2) - s1 * s3 * v0 / (am * j),
                        s1 / j2,
                        -s3 / (two * am * j2),
                    ];
                    fm.t = [
                        a2 * s1 * s3 / (two * am * j) - a * s1 / j + am / j - s3 * v0 / am,
                        two / j,
                        -s1 * s3 / (am * j),
                    ];
                }
            }
        }
        fm
    }

    /// The piece variable at `vp`.
    fn w_of(&self, p: &Piece<T>, fm: &Forms<T>, vp: T) -> T {
        let z = T::zero();
        let j = self.limits.jerk;
        match fm.var {
            Var::Vp => vp,
            Var::X => (-p.s3 * j * vp).max(z).sqrt_fast(),
            Var::Y => {
                let a = self.start.acceleration;
                (p.s1 * j * (vp - self.start.velocity) + a * a * lit(0.5))
                    .max(z)
                    .sqrt_fast()
            }
        }
    }

    /// The piece's range of its variable, widened by a few roundings so that a root at
    /// a shape change is not lost between the two pieces (its `v_p` is clamped back).
    fn w_range(&self, p: &Piece<T>, fm: &Forms<T>) -> (T, T) {
        let (a, b) = (self.w_of(p, fm, p.lo), self.w_of(p, fm, p.hi));
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        let pad = tol_rel::<T>() * (a.abs() + b.abs());
        (a - pad, b + pad)
    }

    /// The roots, as values of the piece variable `w`, of `D − d = 0` (`duration`
    /// `None`) or of `v_p·(T₁₃ − T) − (D − d) = 0` on the piece; returns how many.
    ///
    /// On a piece where `D` is monotone (all but a triangular first change pushing
    /// the same way as the stop) `D = d` has a root only where it changes sign; on the
    /// others `D` has at most one extremum (checked against the scan on 20,000 random
    /// cases in the tests).
    fn piece_roots(
        &self,
        p: &Piece<T>,
        fm: &Forms<T>,
        duration: Option<T>,
        single: bool,
        out: &mut [T; MAX_DEG],
    ) -> usize {
        let monotone = match duration {
            None => !(p.first == First::Triangle && p.s1 == p.s3),
            Some(_) => single,
        };
        let z = T::zero();
        // The equation's `x`-free part `a(w)` and `x`'s factor `b(w)`.
        let (mut a, mut b) = ([z; MAX_DEG + 1], [z; 3]);
        for (x, y) in a.iter_mut().zip(fm.f) {
            *x = y;
        }
        for (x, y) in b.iter_mut().zip(fm.fb) {
            *x = y;
        }
        if let Some(t) = duration {
            let mut ta = fm.t;
            ta[0] -= t;
            let mut ga = mul(&fm.v, &ta);
            sub_assign(&mut ga, &fm.f);
            a = ga;
            for ((g, v), f) in b.iter_mut().zip(fm.v).zip(fm.fb) {
                *g = v * fm.tb - f;
            }
        }
        let (wlo, whi) = self.w_range(p, fm);
        if !fm.split {
            return if monotone {
                roots::single_in(&a, wlo, whi, out)
            } else if duration.is_none() {
                roots::unimodal_in(&a, wlo, whi, out)
            } else {
                roots::roots_in(&a, wlo, whi, out)
            };
        }
        // Triangle–triangle: on the conic x² = x2(y), rationally parametrised, the
        // equation `a(y) + x·b(y) = 0` times `q³` is one polynomial (no squaring, so
        // no spurious branch and no merged roots near x = 0).
        let Some(c) = Conic::of(&fm.x2) else {
            return 0;
        };
        let x_at = |y: T| roots::eval(&fm.x2, y).max(z).sqrt_fast();
        let (ulo, uhi) = {
            let (u1, u2) = (
                c.param(x_at(wlo.max(z)), wlo.max(z)),
                c.param(x_at(whi), whi),
            );
            let (u1, u2) = if u1 <= u2 { (u1, u2) } else { (u2, u1) };
            let pad = tol_rel::<T>() * (u1.abs() + u2.abs());
            (u1 - pad, u2 + pad)
        };
        let eq = c.compose(&a, &b);
        let mut us = [z; MAX_DEG];
        let k = if monotone {
            roots::single_in(&eq, ulo, uhi, &mut us)
        } else if duration.is_none() {
            roots::unimodal_in(&eq, ulo, uhi, &mut us)
        } else {
            roots::roots_in(&eq, ulo, uhi, &mut us)
        };
        let mut n = 0;
        for u in us.iter().take(k) {
            if let Some(y) = c.y(*u) {
                if let Some(o) = out.get_mut(n) {
                    *o = y;
                    n += 1;
                }
            }
        }
        n
    }

    /// The position tolerance of "lands on the target".
    fn tol_d(&self) -> T {
        tol_rel::<T>()
            * (self.start.position.abs()
                + self.target.abs()
                + (self.f0 + self.d).abs()
                + self.limits.velocity)
    }

    pub(crate) fn min_time(&self) -> T {
        self.best.1
    }

    pub(crate) fn tol_t(&self, t: T) -> T {
        tol_rel::<T>() * (t.abs() + T::one())
    }

    /// The exact duration of the two velocity changes at `vp` (the build's).
    fn t13(&self, vp: T) -> T {
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (am, j) = (self.limits.acceleration, self.limits.jerk);
        Ramp::new(v0, a0, vp, am, j).time() + Ramp::stop(vp, am, j).time()
    }

    fn with_cruise(&self, vp: T, duration: T) -> (T, T) {
        (vp, (duration - self.t13(vp)).max(T::zero()))
    }

    /// `Ok(Some((v_p, cruise time)))` of a profile of exactly `duration`, `Ok(None)` if
    /// none exists (a blocked interval), `Err` if the root found fails its
    /// verification (the caller then falls back on the scan).
    pub(crate) fn solve_for(&self, duration: T) -> Result<Option<(T, T)>, TrajectoryError> {
        let z = T::zero();
        if !duration.is_finite() || duration < self.best.1 - self.tol_t(self.best.1) {
            return Ok(None);
        }
        let vmax = self.limits.velocity;
        let tol = self.tol_t(duration);
        // (a) A candidate's own duration (the minimum, another root, a cruise at ±vmax).
        for (k, &(vp, t)) in self.cands.iter().enumerate().take(self.n_cands) {
            if (duration - t).abs() > tol {
                continue;
            }
            if self.checked == Some(k) || (vp == z && self.brakes_onto) {
                // `t` is its exact duration.
                return Ok(Some((vp, (duration - t).max(z))));
            }
            if let Some((vp, _, t13)) = self.polish_verify(vp, z, Some(duration)) {
                return Ok(Some((vp, (duration - t13).max(z))));
            }
        }
        let own = self
            .cruise_hi
            .map(|t| (vmax, t))
            .into_iter()
            .chain(self.cruise_lo.map(|t| (-vmax, t)))
            .find(|(_, t)| (duration - *t).abs() <= tol);
        if let Some((vp, _)) = own {
            // Verified when kept.
            return Ok(Some(self.with_cruise(vp, duration)));
        }
        // (b) Braking to rest lands on the target: dwell there.
        if self.brakes_onto {
            return Ok((duration >= self.t0).then_some((z, duration - self.t0)));
        }
        let n = self.n_pieces;
        let mut roots = [z; MAX_DEG];
        // (c) The interval next to v_p = 0 on the side braking to rest falls short
        // of (`s₀`), up to the nearest root `r₀` of `D = d` there (or the cruise at
        // `s₀·v_max`): the duration falls from +∞ to `T(r₀)` along it, so every
        // `T ≥ T(r₀)` is met on it, and the cruise is positive. The piece where `T`
        // is crossed is found from the exact durations at the breakpoints, and the
        // equation solved on it (one bracketed Newton solve).
        if let Some(vp) = self.near_zero(n, duration, &mut roots) {
            if let Some((vp, _, t13)) = self.polish_verify(vp, duration, Some(duration)) {
                return Ok(Some((vp, (duration - t13).max(z))));
            }
        }
        // (d) Otherwise a root of the duration equation whose cruise is not negative,
        // the smallest |v_p| first.
        let mut found: Option<T> = None;
        // The pieces nearest v_p = 0 first (0 is a breakpoint: `right` is the first
        // piece above it): done once a root is nearer than the next piece.
        let right = (0..n)
            .position(|k| self.bounds.get(k).is_some_and(|lo| *lo >= z))
            .unwrap_or(n);
        let (mut l, mut r) = (right, right);
        while l > 0 || r < n {
            let left_d = l
                .checked_sub(1)
                .and_then(|i| self.bounds.get(i + 1))
                .map(|hi| -*hi);
            let right_d = self.bounds.get(r).filter(|_| r < n).copied();
            let (idx, dist) = match (left_d, right_d) {
                (Some(a), Some(b)) if a <= b => (l - 1, a),
                (Some(a), None) => (l - 1, a),
                (_, Some(b)) => (r, b),
                (None, None) => break,
            };
            if idx < right {
                l -= 1;
            } else {
                r += 1;
            }
            if found.is_some_and(|f| f.abs() <= dist) {
                break;
            }
            let Some(p) = self.piece(idx) else { break };
            let p = &p;
            let fm = self.forms(p);
            // A sign change first (one Newton solve), all the roots if it gives none.
            for single in [true, false] {
                let k = self.piece_roots(p, &fm, Some(duration), single, &mut roots);
                let mut here = false;
                for w in roots.iter().take(k) {
                    let (vp, t13, _, _) = fm.at(*w);
                    if vp == z || t13 > duration + tol {
                        continue;
                    }
                    let vp = vp.max(p.lo).min(p.hi);
                    here = true;
                    if found.is_none_or(|b| vp.abs() < b.abs()) {
                        found = Some(vp);
                    }
                }
                if here {
                    break;
                }
            }
        }
        let Some(vp) = found else {
            return Ok(None);
        };
        match self.polish_verify(vp, duration, Some(duration)) {
            Some((vp, _, t13)) => Ok(Some((vp, (duration - t13).max(z)))),
            None => Err(TrajectoryError::Overflow),
        }
    }

    /// Step (c) of [`Axis::solve_for`]: the `v_p` on the interval next to zero (to be
    /// polished), if `duration` is met there.
    fn near_zero(&self, n: usize, duration: T, roots: &mut [T; MAX_DEG]) -> Option<T> {
        let z = T::zero();
        let vmax = self.limits.velocity;
        let s0 = if self.f0 < z { T::one() } else { -T::one() };
        // r₀ and its duration.
        let mut r0: Option<(T, T)> = None;
        for &(vp, t) in self.cands.iter().take(self.n_cands) {
            if vp * s0 > z && r0.is_none_or(|(r, _)| vp.abs() < r.abs()) {
                r0 = Some((vp, t));
            }
        }
        let cruise = if s0 > z {
            self.cruise_hi
        } else {
            self.cruise_lo
        };
        let (r0, t_r0) = r0.or_else(|| cruise.map(|t| (s0 * vmax, t)))?;
        if duration < t_r0 - self.tol_t(duration) {
            return None;
        }
        // The pieces between 0 and r₀, from r₀'s end toward zero.
        let mut far = r0;
        for k in 0..n {
            let idx = if s0 > z { n - 1 - k } else { k };
            // In `s₀`'s direction: `near` the end at zero's side, `outer` the other
            // (from the bounds: the piece is decoded only if it is solved).
            let (&lo, &hi) = (self.bounds.get(idx)?, self.bounds.get(idx + 1)?);
            let (near, outer) = if s0 > z { (lo, hi) } else { (hi, lo) };
            if near * s0 < z || near * s0 >= far * s0 || outer * s0 <= z {
                continue;
            }
            let g_near = if near == z {
                T::one()
            } else {
                self.duration_with_cruise(near) - duration
            };
            if g_near < z {
                far = near;
                continue;
            }
            let mut q = self.piece(idx)?;
            if s0 > z {
                q.hi = q.hi.min(far);
            } else {
                q.lo = q.lo.max(far);
            }
            let fm = self.forms(&q);
            let k = self.piece_roots(&q, &fm, Some(duration), true, roots);
            let w = roots.get(..k)?.first()?;
            let (vp, _, _, _) = fm.at(*w);
            let vp = vp.max(q.lo).min(q.hi);
            return (vp != z).then_some(vp);
        }
        None
    }

    /// The total duration at peak `vp ≠ 0` with the cruise that ends on the target
    /// (exact ramps).
    fn duration_with_cruise(&self, vp: T) -> T {
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (am, j) = (self.limits.acceleration, self.limits.jerk);
        let z = T::zero();
        let (d1, t1) = Ramp::new(v0, a0, vp, am, j).displacement_time(v0, a0);
        let (d3, t3) = Ramp::stop(vp, am, j).displacement_time(vp, z);
        t1 + t3 + (self.d - d1 - d3) / vp
    }

    /// The duration of the profile of peak `vp` (and, with `duration`, a cruise to
    /// it), if that profile is one: `|v_p| ≤ v_max`, no negative cruise, and its exact
    /// ramps, integrated phase by phase, reach `(v_p, 0)` and then the target at rest
    /// within a few hundred roundings of the move's scale. A wrong root or shape (a
    /// polynomial on the wrong branch, a root lost to rounding) fails here.
    fn verified(&self, vp: T, duration: Option<T>) -> Option<T> {
        self.check(&self.exact(vp)?, duration)
            .map(|(total, _)| total)
    }

    /// The two velocity changes at peak `vp`, integrated on their exact ramps (`None`
    /// past `v_max`).
    fn exact(&self, vp: T) -> Option<Exact<T>> {
        let z = T::zero();
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (vmax, am, j) = (
            self.limits.velocity,
            self.limits.acceleration,
            self.limits.jerk,
        );
        if vp.abs() > vmax * (T::one() + tol_rel::<T>()) || !vp.is_finite() {
            return None;
        }
        let r1 = Ramp::new(v0, a0, vp, am, j);
        let r3 = Ramp::stop(vp, am, j);
        Some(Exact {
            vp,
            e1: r1.end_state(AxisState::new(z, v0, a0)),
            e3: r3.end_state(AxisState::new(z, vp, z)),
            t13: r1.time() + r3.time(),
        })
    }

    /// The end-position miss of `ex` with the cruise that makes it last `duration`
    /// (none if shorter).
    fn miss_of(&self, ex: &Exact<T>, duration: T) -> T {
        ex.e1.position + ex.e3.position + ex.vp * (duration - ex.t13).max(T::zero()) - self.d
    }

    /// [`Axis::verified`] on an evaluated `ex`: `(total duration, T₁₃)`.
    fn check(&self, ex: &Exact<T>, duration: Option<T>) -> Option<(T, T)> {
        let z = T::zero();
        let (v0, a0) = (self.start.velocity, self.start.acceleration);
        let (vmax, am, j) = (
            self.limits.velocity,
            self.limits.acceleration,
            self.limits.jerk,
        );
        let eps = T::default_epsilon();
        let (e1, e3, vp) = (&ex.e1, &ex.e3, ex.vp);
        let total = duration.unwrap_or(ex.t13);
        let cruise = total - ex.t13;
        let ab = a0.abs() + am;
        let vs = v0.abs() + vmax + ab * ab / j;
        let tol_v = lit::<T>(1024.0) * eps * vs;
        let tol_a = lit::<T>(1024.0) * eps * ab;
        let cruise_d = vp * cruise.max(z);
        // The rounding of the sum itself and of the positions it is taken between (a
        // bound by `v_max·T` instead would pass a miss of 0.5 rad over an hour's move
        // in `f32`).
        let tol_p = lit::<T>(256.0)
            * eps
            * (self.d.abs()
                + self.start.position.abs()
                + self.target.abs()
                + e1.position.abs()
                + e3.position.abs()
                + cruise_d.abs());
        let miss = e1.position + e3.position + cruise_d - self.d;
        let ok = cruise >= -self.tol_t(total)
            && (e1.velocity - vp).abs() <= tol_v
            && e1.acceleration.abs() <= tol_a
            && e3.velocity.abs() <= tol_v
            && e3.acceleration.abs() <= tol_a
            && miss.abs() <= tol_p
            && total.is_finite();
        ok.then_some((total, ex.t13))
    }

    /// `vp` polished ([`Axis::polish`], on a cruise to `polish_for`) and verified (for
    /// `duration`, see [`Axis::verified`]): `(v_p, total duration, T₁₃)`. The exact
    /// evaluations are shared.
    fn polish_verify(&self, vp: T, polish_for: T, duration: Option<T>) -> Option<(T, T, T)> {
        let ex = self.exact(vp)?;
        let ex = self.polished(ex, polish_for);
        let (total, t13) = self.check(&ex, duration)?;
        Some((ex.vp, total, t13))
    }

    /// One secant step on the exact miss where the polynomial's root (its
    /// coefficients rounded) misses by more than a few roundings of the move's scale:
    /// a long cruise amplifies an error of `v_p` by its duration.
    fn polished(&self, ex: Exact<T>, duration: T) -> Exact<T> {
        let vp = ex.vp;
        let r = self.miss_of(&ex, duration);
        let scale = self.d.abs()
            + ex.e1.position.abs()
            + ex.e3.position.abs()
            + (vp * (duration - ex.t13).max(T::zero())).abs();
        if r.abs() <= tol_rel::<T>() * scale || vp == T::zero() {
            return ex;
        }
        let h = vp * T::default_epsilon().sqrt_fast();
        let Some(rh) = self.exact(vp + h).map(|e| self.miss_of(&e, duration)) else {
            return ex;
        };
        if rh == r {
            return ex;
        }
        let next = vp - r * h / (rh - r);
        if !next.is_finite() || (next > T::zero()) != (vp > T::zero()) {
            return ex;
        }
        match self.exact(next) {
            Some(e) if self.miss_of(&e, duration).abs() < r.abs() => e,
            _ => ex,
        }
    }

    /// The shortest candidate duration at or after `duration` that [`Axis::solve_for`]
    /// meets (a root or a cruise at ±vmax; the nearest root always qualifies).
    pub(crate) fn next_feasible(&self, duration: T) -> Option<T> {
        self.cands
            .iter()
            .take(self.n_cands)
            .map(|(_, t)| *t)
            .chain(self.cruise_hi)
            .chain(self.cruise_lo)
            .filter(|t| *t >= duration && t.is_finite())
            .fold(None, |b: Option<T>, t| Some(b.map_or(t, |b| b.min(t))))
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
        // Polished on the exact ramps and verified when kept.
        let (vp, t) = self.best;
        let (vp, cruise) = self.with_cruise(vp, t);
        self.profile(vp, cruise, t)
    }
}

impl<T: Real> Piece<T> {
    /// Its shape in one byte: bit 0 `s₁ < 0`, bit 1 `s₃ < 0`, bit 2 a triangular
    /// stop, bits 3–4 the first change's shape.
    fn kind(&self) -> u8 {
        let first = match self.first {
            First::Above => 0,
            First::Triangle => 1,
            First::Trapezoid => 2,
        };
        u8::from(self.s1 < T::zero())
            | (u8::from(self.s3 < T::zero()) << 1)
            | (u8::from(self.tri) << 2)
            | (first << 3)
    }

    /// The piece `[lo, hi]` of shape `kind` ([`Piece::kind`]).
    fn of_kind(lo: T, hi: T, kind: u8) -> Self {
        let sign = |neg: bool| if neg { -T::one() } else { T::one() };
        Self {
            lo,
            hi,
            s1: sign(kind & 1 != 0),
            s3: sign(kind & 2 != 0),
            first: match kind >> 3 {
                0 => First::Above,
                1 => First::Triangle,
                _ => First::Trapezoid,
            },
            tri: kind & 4 != 0,
        }
    }
}

impl<T: Real> Forms<T> {
    /// `(v_p, T₁₃, D − d with +x, D − d with −x)` at `w` (the last two equal off a
    /// split piece).
    fn at(&self, w: T) -> (T, T, T, T) {
        let vp = roots::eval(&self.v, w);
        let t = roots::eval(&self.t, w);
        let f = roots::eval(&self.f, w);
        if self.split {
            let x = roots::eval(&self.x2, w).max(T::zero()).sqrt_fast();
            let fb = x * roots::eval(&self.fb, w);
            (vp, t + self.tb * x, f + fb, f - fb)
        } else {
            (vp, t, f, f)
        }
    }
}

/// The rational parametrisation of a triangle–triangle piece's conic `x² = k + σ·y²`
/// (`σ = ±1`, `x, y ≥ 0`): `x = nx(u)/q(u)`, `y = ny(u)/q(u)`. A hyperbola (`σ = +1`)
/// by `u = x + y`; a circle (`σ = −1`) by the half-angle `u = y/(r + x)`.
struct Conic<T> {
    nx: [T; 3],
    ny: [T; 3],
    q: [T; 3],
    circle: bool,
    r: T,
}

impl<T: Real> Conic<T> {
    fn of(x2: &[T; 3]) -> Option<Self> {
        let z = T::zero();
        let half = lit::<T>(0.5);
        let (k, sigma) = (x2[0], x2[2]);
        if sigma > z {
            Some(Self {
                nx: [k * half, z, half],
                ny: [-k * half, z, half],
                q: [z, T::one(), z],
                circle: false,
                r: z,
            })
        } else if k > z {
            let r = k.sqrt_fast();
            Some(Self {
                nx: [r, z, -r],
                ny: [z, r + r, z],
                q: [T::one(), z, T::one()],
                circle: true,
                r,
            })
        } else {
            None
        }
    }

    fn param(&self, x: T, y: T) -> T {
        if self.circle {
            let den = self.r + x;
            if den > T::zero() {
                y / den
            } else {
                T::zero()
            }
        } else {
            x + y
        }
    }

    fn y(&self, u: T) -> Option<T> {
        let q = roots::eval(&self.q, u);
        let y = roots::eval(&self.ny, u) / q;
        (q != T::zero() && y.is_finite()).then_some(y.max(T::zero()))
    }

    /// `q³·(a(y) + x·b(y))` in `u` (`a` of degree ≤ 3, `b` ≤ 2), expanded in closed
    /// form for each conic.
    fn compose(&self, a: &Coeffs<T>, b: &[T; 3]) -> Coeffs<T> {
        let [a0, a1, a2, a3, ..] = *a;
        let [b0, b1, b2] = *b;
        let (two, three, four, eight) =
            (lit::<T>(2.0), lit::<T>(3.0), lit::<T>(4.0), lit::<T>(8.0));
        if self.circle {
            let r = self.r;
            let (r2, r3) = (r * r, r * r * r);
            [
                a0 + b0 * r,
                two * (a1 * r + b1 * r2),
                three * a0 + four * (a2 * r2 + b2 * r3) + b0 * r,
                four * a1 * r + eight * a3 * r3,
                three * a0 + four * (a2 * r2 - b2 * r3) - b0 * r,
                two * (a1 * r - b1 * r2),
                a0 - b0 * r,
            ]
        } else {
            // x = (u² + k)/(2u), y = (u² − k)/(2u).
            let k = self.nx[0] * two;
            let (k2, k3) = (k * k, k * k * k);
            if k == T::zero() {
                // x = y = u/2: the factor u³ divided out.
                let z = T::zero();
                return [
                    a0,
                    (a1 + b0) / two,
                    (a2 + b1) / four,
                    (a3 + b2) / eight,
                    z,
                    z,
                    z,
                ];
            }
            [
                (b2 - a3) * k3 / eight,
                (a2 - b1) * k2 / four,
                (b0 - a1) * k / two + (three * a3 - b2) * k2 / eight,
                a0 - a2 * k / two,
                (a1 + b0) / two - (three * a3 + b2) * k / eight,
                (a2 + b1) / four,
                (a3 + b2) / eight,
            ]
        }
    }
}

#[cfg(test)]
mod tests {
    //! The closed-form shapes against the peak-velocity scan they replace, on
    //! thousands of random arm-like cases (f64 and f32).
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )]

    use super::super::scan;
    use super::*;

    /// A small seeded generator (splitmix64): the cases are the same every run.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    fn case(r: &mut Rng, wide: bool) -> (AxisState<f64>, f64, AxisLimits<f64>) {
        let l = if r.next() < 0.5 {
            AxisLimits {
                velocity: r.range(1.0, 3.15),
                acceleration: r.range(5.0, 15.0),
                jerk: r.range(50.0, 200.0),
            }
        } else {
            AxisLimits {
                velocity: r.range(0.2f64.ln(), 4.0f64.ln()).exp(),
                acceleration: r.range(0.5f64.ln(), 20.0f64.ln()).exp(),
                jerk: r.range(2.0f64.ln(), 300.0f64.ln()).exp(),
            }
        };
        // A share from rest (the conics degenerate there: x = y).
        let k = if r.next() < 0.15 {
            0.0
        } else if wide {
            1.3
        } else {
            0.8
        };
        let s = AxisState::new(
            r.range(-2.0, 2.0),
            r.range(-k, k) * l.velocity,
            r.range(-k, k) * l.acceleration,
        );
        let q = if r.next() < 0.2 {
            s.position + r.range(-0.05, 0.05)
        } else {
            r.range(-3.0, 3.0)
        };
        (s, q, l)
    }

    /// The kept pieces (bounds and one shape byte each) tile `[−v_max, v_max]` in
    /// ascending order, and each decodes to the shape classified from its bounds.
    #[test]
    fn the_kept_pieces_tile_the_range_and_decode_to_their_shapes() {
        let mut r = Rng(5);
        for i in 0..5_000 {
            let (s, q, l) = case(&mut r, i % 4 == 3);
            let ax = Axis::new(&s, q, &l).unwrap();
            let n = ax.n_pieces;
            assert!((1..=BREAKS).contains(&n), "case {i}: {n} pieces");
            assert_eq!(ax.bounds[0], -l.velocity, "case {i}");
            assert_eq!(ax.bounds[n], l.velocity, "case {i}");
            let cusp = s.velocity + s.acceleration * s.acceleration.abs() / (2.0 * l.jerk);
            for k in 0..n {
                let p = ax.piece(k).unwrap();
                assert!(p.lo < p.hi, "case {i}: piece {k} [{}, {}]", p.lo, p.hi);
                assert_eq!((p.lo, p.hi), (ax.bounds[k], ax.bounds[k + 1]));
                let c = ax.classify(p.lo, p.hi, cusp);
                assert_eq!(
                    (p.s1, p.s3, p.first, p.tri),
                    (c.s1, c.s3, c.first, c.tri),
                    "case {i}: piece {k}"
                );
            }
            assert!(ax.piece(n).is_none());
        }
    }

    #[test]
    fn min_time_equals_the_scan() {
        let mut r = Rng(7);
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let (s, q, l) = case(&mut r, i % 4 == 3);
            let new = Axis::new(&s, q, &l).unwrap().min_time();
            let old = scan::Axis::new(&s, q, &l).unwrap().min_time();
            let e = (new - old).abs() / (1.0 + old);
            assert!(
                e < 1e-9,
                "case {i}: {s:?} → {q}, {l:?}: closed form {new}, scan {old}"
            );
            worst = worst.max(e);
        }
        assert!(worst < 1e-9);
    }

    #[test]
    fn fixed_duration_meets_it_where_the_scan_does() {
        let mut r = Rng(11);
        for i in 0..20_000 {
            let (s, q, l) = case(&mut r, i % 4 == 3);
            let ax = Axis::new(&s, q, &l).unwrap();
            let old = scan::Axis::new(&s, q, &l).unwrap();
            let t = ax.min_time() * r.range(1.0, 2.5);
            let new = ax.solve_for(t).unwrap();
            let was = old.solve_for(t);
            if let Some((vp, cruise)) = new {
                let p = ax.profile(vp, cruise, t).unwrap();
                let e = p.sample(t * (1.0 - 1e-12)).position - q;
                assert!(e.abs() < 1e-9 * (1.0 + (q - s.position).abs() + l.velocity * t), "case {i}: {s:?} → {q}, {l:?}, T {t}: vp {vp} cruise {cruise} misses by {e} (scan {was:?})");
            }
            assert!(
                new.is_some() || was.is_none(),
                "case {i}: {s:?} → {q}, {l:?}, T {t} (min {}): none, the scan found {was:?}",
                ax.min_time()
            );
        }
    }

    #[test]
    fn f32_min_time_and_fixed_duration_match_the_scan() {
        let mut r = Rng(13);
        let c = |x: f64| x as f32;
        for i in 0..5_000 {
            let (s, q, l) = case(&mut r, false);
            let s32 = AxisState::new(c(s.position), c(s.velocity), c(s.acceleration));
            let l32 = AxisLimits {
                velocity: c(l.velocity),
                acceleration: c(l.acceleration),
                jerk: c(l.jerk),
            };
            let ax = Axis::new(&s32, c(q), &l32).unwrap();
            let old = scan::Axis::new(&s32, c(q), &l32).unwrap();
            let (new_t, old_t) = (f64::from(ax.min_time()), f64::from(old.min_time()));
            assert!(
                (new_t - old_t).abs() <= 2e-4 * (1.0 + old_t),
                "case {i}: {s32:?} → {q}, {l32:?}: closed form {new_t}, scan {old_t}"
            );
            let t = ax.min_time() * c(r.range(1.0, 2.5));
            let found = ax.solve_for(t).unwrap();
            if let Some((vp, cruise)) = found {
                let p = ax.profile(vp, cruise, t).unwrap();
                let e = f64::from(p.sample(t * (1.0 - 1e-6)).position) - f64::from(c(q));
                let scale = 1.0 + (q - s.position).abs() + l.velocity * f64::from(t);
                assert!(e.abs() < 1e-5 * scale, "case {i}: T {t}: misses by {e}");
            }
            assert!(
                found.is_some() || old.solve_for(t).is_none(),
                "case {i}: {s32:?} → {q}, {l32:?}, T {t}: none, the scan found one"
            );
        }
    }
}
