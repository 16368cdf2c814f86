//! The Paden–Kahan subproblems: the geometric building blocks of closed-form inverse
//! kinematics. Each rotates points (or free vectors, with the axis point at the origin)
//! about unit axes `ω` through points `r`, all in one frame.
//!
//! Every degenerate case is an explicit [`Solutions`] variant, never a NaN:
//! - [`Solutions::Approximate`]: no exact solution; the least-squares (closest) answer;
//! - [`Solutions::One`] / [`Solutions::Two`]: exact solutions (`One` at tangency);
//! - [`Solutions::Infinite`]: every angle (or a one-parameter family) works exactly —
//!   a point on the axis; the representative sets the free angle to 0 (for a point
//!   within the tolerance of the axis, to the angle that fits best).
//!
//! "Exact" is decided with a tolerance of `√ε` relative to the size of the data. Angles
//! are in `(−π, π]`.
//!
//! One file, ~700 lines: one family of closed forms, each subproblem built on the one
//! before, with their degenerate cases side by side.

use crate::ik::trig::{acos_sc, atan2};
use crate::scalar::{lit, sqrt_eps, Real, Vec3};

/// The outcome of a subproblem with solution type `S` (an angle or an angle pair).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Solutions<S> {
    /// No exact solution: the least-squares closest answer.
    Approximate(S),
    /// Exactly one solution (e.g. a tangency).
    One(S),
    /// Two distinct solutions.
    Two(S, S),
    /// Infinitely many solutions; one of them, with the free angle set to 0.
    Infinite(S),
}

impl<S: Copy> Solutions<S> {
    /// The solutions as a fixed array and a count (1 or 2), the approximate or
    /// representative answer included.
    #[must_use]
    pub fn to_array(&self) -> ([S; 2], usize) {
        match *self {
            Self::Approximate(a) | Self::One(a) | Self::Infinite(a) => ([a, a], 1),
            Self::Two(a, b) => ([a, b], 2),
        }
    }

    /// True unless [`Solutions::Approximate`].
    #[must_use]
    pub fn is_exact(&self) -> bool {
        !matches!(self, Self::Approximate(_))
    }

    /// The first solution (the approximate or representative one where applicable).
    #[must_use]
    pub fn first(&self) -> S {
        match *self {
            Self::Approximate(a) | Self::One(a) | Self::Infinite(a) | Self::Two(a, _) => a,
        }
    }
}

/// Tolerance for "equal" lengths: `√ε` relative to `scale` (and absolute near 0).
fn tol<T: Real>(scale: T) -> T {
    sqrt_eps::<T>() * (T::one() + scale)
}

/// `x − ω ωᵀ x`: the component of `x` perpendicular to the unit `ω`.
#[inline]
fn perp<T: Real>(w: &Vec3<T>, x: &Vec3<T>) -> Vec3<T> {
    x - w * w.dot(x)
}

/// Subproblem 1: the angle `θ` with `exp(ω̂θ)(p − r) = q − r` — rotate `p` about the
/// axis `(ω, r)` onto `q`. `θ = atan2(ωᵀ(u′ × v′), u′ᵀv′)` for the projections `u′`,
/// `v′` of `u = p − r`, `v = q − r` onto the plane normal to `ω`.
///
/// [`Solutions::One`] when `‖u′‖ = ‖v′‖` and `ωᵀu = ωᵀv` (to tolerance), else
/// [`Solutions::Approximate`] with the angle that brings `p` closest to `q`;
/// [`Solutions::Infinite`] when `p` is on the axis and equals `q`, and
/// [`Solutions::Approximate`] when `p` or `q` is on the axis and the other is not (no
/// angle helps), both with the angle between what is left of `u′` and `v′` within the
/// tolerance (0 when `p` or `q` is exactly on the axis).
#[must_use]
pub fn sp1<T: Real>(w: &Vec3<T>, r: &Vec3<T>, p: &Vec3<T>, q: &Vec3<T>) -> Solutions<T> {
    let u = p - r;
    let v = q - r;
    sp1_vec(w, &u, &v)
}

/// Subproblem 1 for free vectors (axis through the origin): `exp(ω̂θ) u = v`.
#[must_use]
pub fn sp1_vec<T: Real>(w: &Vec3<T>, u: &Vec3<T>, v: &Vec3<T>) -> Solutions<T> {
    angles(sp1_sc(w, u, v))
}

/// [`sp1_vec`] with the cosine and sine of the answer.
#[inline]
pub(crate) fn sp1_sc<T: Real>(w: &Vec3<T>, u: &Vec3<T>, v: &Vec3<T>) -> Solutions<Sc<T>> {
    let t = tol(u.norm().max(v.norm()));
    let axial_ok = (w.dot(u) - w.dot(v)).abs() <= t;
    sp1_normal(w, &perp(w, u), &perp(w, v), t, axial_ok)
}

/// Subproblem 1 from `u′`, `v′` (the components of `u`, `v` normal to `ω`), the
/// tolerance `t` and whether the axial components agree to it: the cases of
/// [`sp1_sc`].
#[inline(always)]
pub(crate) fn sp1_normal<T: Real>(
    w: &Vec3<T>,
    up: &Vec3<T>,
    vp: &Vec3<T>,
    t: T,
    axial_ok: bool,
) -> Solutions<Sc<T>> {
    let (nu, nv) = (up.norm(), vp.norm());
    sp1_of(nu, nv, w.dot(&up.cross(vp)), up.dot(vp), t, axial_ok)
}

/// Subproblem 1's cases from the lengths `nu`, `nv` of `u′`, `v′` and `s = ωᵀ(u′ × v′)`,
/// `c = u′ᵀv′` (see [`sp1_normal`]).
#[inline(always)]
pub(crate) fn sp1_of<T: Real>(nu: T, nv: T, s: T, c: T, t: T, axial_ok: bool) -> Solutions<Sc<T>> {
    if nu <= t || nv <= t {
        // p or q on the axis (to tolerance): the angle hardly matters; represented by
        // the one that best aligns what is left of u′ and v′ (0 when either is 0).
        let theta = Sc::of(c, s);
        return if nu <= t && nv <= t && axial_ok {
            Solutions::Infinite(theta)
        } else {
            Solutions::Approximate(theta)
        };
    }
    let n = T::one() / (nu * nv);
    let theta = Sc {
        t: atan2(s, c),
        c: c * n,
        s: s * n,
    };
    if axial_ok && (nu - nv).abs() <= t {
        Solutions::One(theta)
    } else {
        Solutions::Approximate(theta)
    }
}

/// Subproblem 2: angles `(θ₁, θ₂)` with `exp(ω̂₁θ₁) exp(ω̂₂θ₂)(p − r) = q − r` for two
/// axes through the common point `r` — rotate `p` about `ω₂`, then about `ω₁`, onto `q`.
///
/// With `c = exp(ω̂₂θ₂)u = exp(−ω̂₁θ₁)v = αω₁ + βω₂ + γ(ω₁ × ω₂)`:
/// `α = ((ω₁ᵀω₂)ω₂ᵀu − ω₁ᵀv)/((ω₁ᵀω₂)² − 1)`, `β = ((ω₁ᵀω₂)ω₁ᵀv − ω₂ᵀu)/((ω₁ᵀω₂)² − 1)`,
/// `γ² = (‖u‖² − α² − β² − 2αβ ω₁ᵀω₂)/‖ω₁ × ω₂‖²`; then each angle by subproblem 1.
///
/// [`Solutions::Two`] for `γ² ≥ 0`, [`Solutions::One`] for `γ²` below 0 by rounding,
/// [`Solutions::Approximate`] when `γ² < 0` or `‖u‖ ≠ ‖v‖` (least squares with
/// `γ = 0`), [`Solutions::Infinite`] when `p` lies on `ω₂` (θ₂ free), when `c` lies on
/// `ω₁` (θ₁ free), or when the axes are collinear (only `θ₁ + θ₂` matters; θ₂ = 0).
#[must_use]
pub fn sp2<T: Real>(
    w1: &Vec3<T>,
    w2: &Vec3<T>,
    r: &Vec3<T>,
    p: &Vec3<T>,
    q: &Vec3<T>,
) -> Solutions<(T, T)> {
    sp2_vec(w1, w2, &(p - r), &(q - r))
}

/// Subproblem 2 for free vectors (both axes through the origin):
/// `exp(ω̂₁θ₁) exp(ω̂₂θ₂) u = v`.
#[must_use]
pub fn sp2_vec<T: Real>(w1: &Vec3<T>, w2: &Vec3<T>, u: &Vec3<T>, v: &Vec3<T>) -> Solutions<(T, T)> {
    map(sp2_sc(w1, w2, u, v), |(a, b)| (a.t, b.t))
}

/// [`sp2_vec`] with the cosines and sines of the answers.
#[inline]
pub(crate) fn sp2_sc<T: Real>(
    w1: &Vec3<T>,
    w2: &Vec3<T>,
    u: &Vec3<T>,
    v: &Vec3<T>,
) -> Solutions<(Sc<T>, Sc<T>)> {
    let one = T::one();
    let scale = u.norm().max(v.norm());
    let t = tol(scale);
    let x = w1.cross(w2);
    let x2 = x.norm_squared();
    if x2.sqrt() <= sqrt_eps::<T>() {
        // Collinear axes: one rotation about ω₁ by θ₁ + θ₂.
        return match sp1_sc(w1, u, v) {
            Solutions::Approximate(a) => Solutions::Approximate((a, Sc::zero())),
            s => Solutions::Infinite((s.first(), Sc::zero())),
        };
    }
    let norms_ok = (u.norm() - v.norm()).abs() <= t;
    let c12 = w1.dot(w2);
    let den = c12 * c12 - one; // = −‖ω₁ × ω₂‖²
    let a = (c12 * w2.dot(u) - w1.dot(v)) / den;
    let b = (c12 * w1.dot(v) - w2.dot(u)) / den;
    // γ²‖x‖² = ‖u‖² − α² − β² − 2αβ ω₁ᵀω₂ = ‖v′‖² − β²‖x‖² = ‖u″‖² − α²‖x‖² for
    // the components v′ of v normal to ω₁ and u″ of u normal to ω₂ (the rotations keep
    // them). The first form cancels catastrophically (γ off by √ε) when v is near ω₁
    // or u near ω₂ — at the shoulder or wrist singularity, where γ → 0 without a
    // tangency; the form with the smaller normal component has only small terms there.
    let (h1, h2) = (perp(w1, v).norm_squared(), perp(w2, u).norm_squared());
    let g2 = if h1 <= h2 {
        h1 / x2 - b * b
    } else {
        h2 / x2 - a * a
    };
    let base = w1 * a + w2 * b;
    // |γ²| below the rounding of its terms counts as a tangency.
    let g2tol = lit::<T>(64.0) * T::default_epsilon() * (one + scale * scale) / x2;
    let finish = |c: Vec3<T>| -> (Sc<T>, Sc<T>, bool, bool) {
        let s2 = sp1_sc(w2, u, &c);
        let s1 = sp1_sc(w1, v, &c); // exp(ω̂₁φ) v = c, θ₁ = −φ
        let free = matches!(s2, Solutions::Infinite(_)) || matches!(s1, Solutions::Infinite(_));
        let p1 = s1.first();
        (
            Sc {
                // −φ in (−π, π]
                t: if p1.t >= T::pi() { p1.t } else { -p1.t },
                c: p1.c,
                s: -p1.s,
            },
            s2.first(),
            s1.is_exact() && s2.is_exact(),
            free,
        )
    };
    // γ² ≥ 0: two solutions (possibly nearly equal); γ² within rounding below 0: a
    // tangency; further below: no exact solution (least squares with γ = 0).
    if g2 >= T::zero() {
        let g = g2.sqrt();
        let (a1, a2, e1, f1) = finish(base + x * g);
        let (b1, b2, e2, f2) = finish(base - x * g);
        if !(norms_ok && e1 && e2) {
            return Solutions::Approximate((a1, a2));
        }
        if f1 || f2 {
            return Solutions::Infinite((a1, a2));
        }
        Solutions::Two((a1, a2), (b1, b2))
    } else {
        let (a1, a2, e, f) = finish(base);
        if !(norms_ok && e) || g2 < -g2tol {
            Solutions::Approximate((a1, a2))
        } else if f {
            Solutions::Infinite((a1, a2))
        } else {
            Solutions::One((a1, a2))
        }
    }
}

/// Subproblem 3: the angles `θ` with `‖q − exp(ω̂θ)(p − r) − r‖ = δ` — rotate `p`
/// about the axis `(ω, r)` to distance `δ ≥ 0` from `q`.
///
/// With `u′`, `v′` the projections of `u = p − r`, `v = q − r` normal to `ω`,
/// `δ′² = δ² − (ωᵀ(p − q))²`, `θ₀ = atan2(ωᵀ(u′ × v′), u′ᵀv′)`:
/// `θ = θ₀ ± acos((‖u′‖² + ‖v′‖² − δ′²)/(2‖u′‖‖v′‖))`.
///
/// [`Solutions::Two`] when the cosine is in [−1, 1] (two equal angles at ±1: a
/// tangency is not collapsed, so no accuracy is lost next to it), [`Solutions::One`]
/// when it is beyond ±1 by no more than rounding,
/// [`Solutions::Approximate`] when no angle reaches `δ` (the angle of closest
/// approach), [`Solutions::Infinite`]`(0)` when `p` or `q` projects onto the axis and
/// the distance is `δ` for every angle (else `Approximate(0)`).
#[must_use]
pub fn sp3<T: Real>(w: &Vec3<T>, r: &Vec3<T>, p: &Vec3<T>, q: &Vec3<T>, delta: T) -> Solutions<T> {
    angles(Sp3::new(w, &(p - r), &(q - r)).solve(delta))
}

/// Subproblem 3 with the geometry fixed (`u = p − r`, `v = q − r` and the axis) and
/// only the distance `δ` varying: everything but the final `acos` is computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sp3<T> {
    /// `‖u′‖`, `‖v′‖`: the lengths normal to the axis.
    nu: T,
    nv: T,
    /// `max(‖u‖, ‖v‖)`.
    size: T,
    /// `ωᵀ(u − v)`.
    axial: T,
    /// `‖u′‖² + ‖v′‖² + (ωᵀ(u − v))²` and `1/(2‖u′‖‖v′‖)`: the cosine is
    /// `(k − δ²)·inv`.
    k: T,
    inv: T,
    /// `θ₀ = atan2(ωᵀ(u′ × v′), u′ᵀv′)`.
    th0: Sc<T>,
}

impl<T: Real> Sp3<T> {
    /// The fixed part of [`sp3`] for the axis `ω` and `u = p − r`, `v = q − r`.
    pub(crate) fn new(w: &Vec3<T>, u: &Vec3<T>, v: &Vec3<T>) -> Self {
        let up = perp(w, u);
        let vp = perp(w, v);
        let (nu, nv) = (up.norm(), vp.norm());
        let axial = w.dot(&(u - v));
        Self {
            nu,
            nv,
            size: u.norm().max(v.norm()),
            axial,
            k: nu * nu + nv * nv + axial * axial,
            inv: T::one() / (lit::<T>(2.0) * nu * nv),
            th0: Sc::of(up.dot(&vp), w.dot(&up.cross(&vp))),
        }
    }

    /// The phase `θ₀` (the middle of a pair of roots `θ₀ ± φ`).
    pub(crate) fn phase(&self) -> Sc<T> {
        self.th0
    }

    /// The reachable range `[|‖u′‖ − ‖v′‖|, ‖u′‖ + ‖v′‖]` of the distance normal to
    /// the axis, and the axial offset `ωᵀ(u − v)`.
    pub(crate) fn reach(&self) -> (T, T, T) {
        ((self.nu - self.nv).abs(), self.nu + self.nv, self.axial)
    }

    /// The solutions for the distance `δ`, as [`sp3`], with cosines and sines.
    #[inline(always)]
    pub(crate) fn solve(&self, delta: T) -> Solutions<Sc<T>> {
        self.solve_with(delta, false)
    }

    /// As [`Sp3::solve`], but a pair of roots [`Solutions::Two`] comes with its cosines
    /// and sines only (angles 0): for callers that evaluate the angles later.
    #[inline(always)]
    pub(crate) fn solve_lazy(&self, delta: T) -> Solutions<Sc<T>> {
        self.solve_with(delta, true)
    }

    #[inline(always)]
    fn solve_with(&self, delta: T, lazy: bool) -> Solutions<Sc<T>> {
        let one = T::one();
        let (nu, nv) = (self.nu, self.nv);
        let scale = self.size.max(delta.abs());
        let t = tol(scale);
        let dp2 = delta * delta - self.axial * self.axial;
        if nu <= t || nv <= t {
            // The distance does not depend on θ.
            let d = (dp2.max(T::zero())).sqrt();
            let exact = dp2 >= -t * scale && (d - (nu + nv)).abs() <= t;
            return if exact {
                Solutions::Infinite(Sc::zero())
            } else {
                Solutions::Approximate(Sc::zero())
            };
        }
        let th0 = self.th0;
        let c = (self.k - delta * delta) * self.inv;
        if c.abs() <= one {
            // sin(acos c) without the cancellation of 1 − c² near ±1.
            let sp = ((one - c) * (one + c)).sqrt();
            return root_pair(th0, c, sp, lazy);
        }
        // Beyond reach: closest (c > 1, the target distance is shorter than the
        // minimum) at θ₀, farthest (c < −1, longer than the maximum) at θ₀ + π.
        let best = if c > T::zero() {
            th0
        } else {
            Sc {
                t: wrap(th0.t + T::pi()),
                c: -th0.c,
                s: -th0.s,
            }
        };
        let ctol = lit::<T>(64.0) * T::default_epsilon() * (one + scale * scale) / (nu * nv);
        if c.abs() <= one + ctol && dp2 >= -t * scale {
            Solutions::One(best)
        } else {
            Solutions::Approximate(best)
        }
    }
}

/// Subproblem 4: the angles `θ` with `hᵀ exp(ω̂θ)(p − r) = d` — rotate `p` about the
/// axis `(ω, r)` into the plane `hᵀx = d` (relative to `r`). With `u = p − r`:
/// `A cosθ + B sinθ = d − (hᵀω)(ωᵀu)` for `A = hᵀu′`, `B = hᵀ(ω × u)`.
///
/// [`Solutions::Two`] (equal at tangency), [`Solutions::One`] just beyond tangency by
/// rounding, [`Solutions::Approximate`] when
/// the plane is out of reach (the closest angle), [`Solutions::Infinite`]`(0)` when the
/// left side does not depend on θ and equals `d` (else `Approximate(0)`).
#[must_use]
pub fn sp4<T: Real>(h: &Vec3<T>, w: &Vec3<T>, r: &Vec3<T>, p: &Vec3<T>, d: T) -> Solutions<T> {
    sp4_vec(h, w, &(p - r), d)
}

/// Subproblem 4 for a free vector (axis through the origin): `hᵀ exp(ω̂θ) u = d`.
#[must_use]
pub fn sp4_vec<T: Real>(h: &Vec3<T>, w: &Vec3<T>, u: &Vec3<T>, d: T) -> Solutions<T> {
    let up = perp(w, u);
    let a = h.dot(&up);
    let b = h.dot(&w.cross(u));
    let c = d - h.dot(w) * w.dot(u);
    let scale = u.norm() * h.norm() + d.abs();
    angles(Harmonic::new(a, b).solve(c, scale))
}

/// An angle with its cosine and sine (consistent to rounding), so that callers can
/// build rotations without evaluating `sin`/`cos` again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sc<T> {
    /// The angle, in `(−π, π]`.
    pub t: T,
    /// `cos t`.
    pub c: T,
    /// `sin t`.
    pub s: T,
}

impl<T: Real> Sc<T> {
    /// The zero angle.
    #[inline]
    pub(crate) fn zero() -> Self {
        Self {
            t: T::zero(),
            c: T::one(),
            s: T::zero(),
        }
    }

    /// This angle relative to `from` (`self − from`) as cosine and sine, its angle
    /// left unevaluated.
    #[inline(always)]
    pub(crate) fn rel(self, from: Self) -> Self {
        Self {
            t: T::zero(),
            c: self.c * from.c + self.s * from.s,
            s: self.s * from.c - self.c * from.s,
        }
    }

    /// The angle of the direction `(c, s)`, which need not be normalised (a zero
    /// vector gives the zero angle).
    #[inline]
    pub(crate) fn of(c: T, s: T) -> Self {
        let n = (c * c + s * s).sqrt();
        if n > T::zero() {
            Self {
                t: atan2(s, c),
                c: c / n,
                s: s / n,
            }
        } else {
            Self::zero()
        }
    }
}

/// The two roots `φ ± s` about the phase `φ` (`ph`, with its cosine and sine) for
/// `cos s = x`, `sin s = sx ≥ 0`, with cosines and sines; their angles too unless
/// `lazy` (then 0, for callers that evaluate them later).
#[inline(always)]
fn root_pair<T: Real>(ph: Sc<T>, x: T, sx: T, lazy: bool) -> Solutions<Sc<T>> {
    let (ta, tb) = if lazy {
        (T::zero(), T::zero())
    } else {
        let s = acos_sc(x, sx);
        (wrap(ph.t + s), wrap(ph.t - s))
    };
    let (p, q) = (ph.c * x, ph.s * x);
    let (u, v) = (ph.s * sx, ph.c * sx);
    Solutions::Two(
        Sc {
            t: ta,
            c: p - u,
            s: q + v,
        },
        Sc {
            t: tb,
            c: p + u,
            s: q - v,
        },
    )
}

/// The trigonometric equation of subproblem 4, `A cos θ + B sin θ = C`, with `A` and
/// `B` fixed so that the phase `φ = atan2(B, A)` can be computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Harmonic<T> {
    rho: T,
    /// `1/ρ` (infinite for `ρ = 0`, never used then).
    inv: T,
    phi: T,
    ca: T,
    sa: T,
}

impl<T: Real> Harmonic<T> {
    /// The left side `A cos θ + B sin θ`.
    #[inline]
    pub(crate) fn new(a: T, b: T) -> Self {
        let rho = (a * a + b * b).sqrt();
        let inv = T::one() / rho;
        let (ca, sa) = if rho > T::zero() {
            (a * inv, b * inv)
        } else {
            (T::one(), T::zero())
        };
        Self {
            rho,
            inv,
            phi: atan2(b, a),
            ca,
            sa,
        }
    }

    /// The phase `φ = atan2(B, A)` (the middle of a pair of roots `φ ± s`).
    pub(crate) fn phase(&self) -> Sc<T> {
        Sc {
            t: self.phi,
            c: self.ca,
            s: self.sa,
        }
    }

    /// `ρ² = A² + B²`.
    pub(crate) fn rho2(&self) -> T {
        self.rho * self.rho
    }

    /// `C/ρ` for the right side `C`: the cosine of the angle from the phase.
    #[inline]
    pub(crate) fn ratio(&self, c: T) -> T {
        c * self.inv
    }

    /// The solutions for the right side `c`, tolerances relative to `scale` (as in
    /// [`sp4_vec`]): [`Solutions::Two`] (equal at tangency), [`Solutions::One`] just
    /// beyond tangency by rounding, [`Solutions::Approximate`] with the closest angle,
    /// [`Solutions::Infinite`]`(0)` when `A = B = 0` and `c = 0` (else
    /// `Approximate(0)`).
    #[inline(always)]
    pub(crate) fn solve(&self, c: T, scale: T) -> Solutions<Sc<T>> {
        let x = c * self.inv;
        self.solve_with(c, x, (T::one() - x) * (T::one() + x), scale, false)
    }

    /// As [`Harmonic::solve`] with the quadrature `Q² = ρ² − C²` (`Q = B cos θ − A sin θ`
    /// at a solution) supplied by the caller — near a double root (`C ≈ ±ρ`) `Q` is
    /// small, and `ρ² − C²` from `C` has only √ε accuracy while the caller may know it
    /// to ε from other data — and a pair of roots [`Solutions::Two`] with its cosines
    /// and sines only (angles 0), for callers that evaluate the angles later.
    #[inline(always)]
    pub(crate) fn solve_q_lazy(&self, c: T, q2: T, scale: T) -> Solutions<Sc<T>> {
        self.solve_with(c, c * self.inv, q2 * self.inv * self.inv, scale, true)
    }

    /// The solutions for `x = C/ρ` with `1 − x² = sx2`.
    #[inline(always)]
    fn solve_with(&self, c: T, x: T, sx2: T, scale: T, lazy: bool) -> Solutions<Sc<T>> {
        let one = T::one();
        let t = tol(scale);
        let (phi, ca, sa) = (self.phi, self.ca, self.sa);
        if self.rho <= t {
            // The left side hardly depends on θ. Above the rounding of A and B the
            // equation still has its two (ill-conditioned but exact) solutions, unless
            // `C` is out of their reach; else every angle is as good.
            let noise = lit::<T>(64.0) * T::default_epsilon() * (one + scale);
            if !(self.rho > noise && sx2 >= T::zero()) {
                let best = if self.rho <= noise {
                    Sc::zero()
                } else if x > T::zero() {
                    Sc {
                        t: phi,
                        c: ca,
                        s: sa,
                    }
                } else {
                    Sc {
                        t: wrap(phi + T::pi()),
                        c: -ca,
                        s: -sa,
                    }
                };
                return if c.abs() <= t {
                    Solutions::Infinite(best)
                } else {
                    Solutions::Approximate(best)
                };
            }
        }
        if sx2 >= T::zero() {
            // sin(acos x), given without the cancellation of 1 − x² near ±1.
            let sx = sx2.sqrt();
            return root_pair(self.phase(), x, sx, lazy);
        }
        let near = Sc {
            t: phi,
            c: ca,
            s: sa,
        };
        let far = Sc {
            t: wrap(phi + T::pi()),
            c: -ca,
            s: -sa,
        };
        let xtol = lit::<T>(64.0) * T::default_epsilon() * (one + scale) / self.rho;
        let best = if x > T::zero() { near } else { far };
        if x.abs() <= one + xtol {
            Solutions::One(best)
        } else {
            Solutions::Approximate(best)
        }
    }
}

/// The angle `φ` of a rotation `M` about the unit axis `ω` (`M = exp(ω̂φ)`):
/// `φ = atan2(ωᵀ vee(M), (tr M − 1)/2)`; for a general rotation, the angle of its
/// projection onto rotations about `ω`.
#[must_use]
pub fn angle_about<T: Real>(w: &Vec3<T>, m: &crate::scalar::Mat3<T>) -> T {
    let s = w.dot(&crate::so3::vee(m));
    let c = (m.trace() - T::one()) * lit::<T>(0.5);
    s.atan2(c)
}

/// The same solutions with another payload.
#[inline]
pub(crate) fn map<S: Copy, U>(s: Solutions<S>, f: impl Fn(S) -> U) -> Solutions<U> {
    match s {
        Solutions::Approximate(a) => Solutions::Approximate(f(a)),
        Solutions::One(a) => Solutions::One(f(a)),
        Solutions::Two(a, b) => Solutions::Two(f(a), f(b)),
        Solutions::Infinite(a) => Solutions::Infinite(f(a)),
    }
}

/// The angles alone.
#[inline]
fn angles<T: Real>(s: Solutions<Sc<T>>) -> Solutions<T> {
    map(s, |a| a.t)
}

/// A vector split about a unit axis `ω` into `ωωᵀx`, `x − ωωᵀx` and `ω × x`, so that
/// `exp(ω̂θ) x = par + cosθ perp + sinθ cross` costs six multiplications.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Split<T: Real> {
    par: Vec3<T>,
    perp: Vec3<T>,
    cross: Vec3<T>,
}

impl<T: Real> Split<T> {
    /// The split of `x` about `w`.
    pub(crate) fn new(w: &Vec3<T>, x: &Vec3<T>) -> Self {
        let par = w * w.dot(x);
        Self {
            par,
            perp: x - par,
            cross: w.cross(x),
        }
    }

    /// `exp(ω̂θ) x` for `(cos θ, sin θ) = (c, s)`.
    #[inline]
    pub(crate) fn rot(&self, c: T, s: T) -> Vec3<T> {
        self.par + self.perp * c + self.cross * s
    }
}

/// `exp(ω̂θ) x` (Rodrigues on a vector) for a unit `ω` and `(cos θ, sin θ) = (c, s)`.
#[inline]
pub(crate) fn rot_vec<T: Real>(w: &Vec3<T>, c: T, s: T, x: &Vec3<T>) -> Vec3<T> {
    x * c + w.cross(x) * s + w * (w.dot(x) * (T::one() - c))
}

/// `exp(ω̂θ) x` for `ω = (0, 0, 1)` (a frame chosen so): the plane rotation of x and y,
/// for `(cos θ, sin θ) = (c, s)`.
#[inline(always)]
pub(crate) fn rot_z<T: Real>(c: T, s: T, x: &Vec3<T>) -> Vec3<T> {
    Vec3::new(c * x.x - s * x.y, s * x.x + c * x.y, x.z)
}

/// `a` wrapped into `(−π, π]`: two comparisons for `|a| ≤ 3π` (sums and differences
/// of angles already in range), the general remainder otherwise.
#[inline]
pub(crate) fn wrap<T: Real>(a: T) -> T {
    let pi = T::pi();
    if a > pi {
        let b = a - T::two_pi();
        if b <= pi {
            return b;
        }
    } else if a <= -pi {
        let b = a + T::two_pi();
        if b > -pi {
            return b;
        }
    } else {
        return a;
    }
    wrap_far(a)
}

/// The general remainder, out of line: inlined, the compiler would evaluate it
/// speculatively (`frem` has no side effects) on every call of [`wrap`].
#[cold]
#[inline(never)]
fn wrap_far<T: Real>(a: T) -> T {
    crate::kinematics::wrap_angle(a)
}
