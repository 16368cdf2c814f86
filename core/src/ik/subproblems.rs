//! The Paden–Kahan subproblems: the geometric building blocks of closed-form inverse
//! kinematics. Each rotates points (or free vectors, with the axis point at the origin)
//! about unit axes `ω` through points `r`, all in one frame.
//!
//! Every degenerate case is an explicit [`Solutions`] variant, never a NaN:
//! - [`Solutions::Approximate`]: no exact solution; the least-squares (closest) answer;
//! - [`Solutions::One`] / [`Solutions::Two`]: exact solutions (`One` at tangency);
//! - [`Solutions::Infinite`]: every angle (or a one-parameter family) works exactly —
//!   a point on the axis; the representative sets the free angle to 0.
//!
//! "Exact" is decided with a tolerance of `√ε` relative to the size of the data. Angles
//! are in `(−π, π]`.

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
/// [`Solutions::Infinite`]`(0)` when `p` is on the axis and equals `q`, and
/// [`Solutions::Approximate`]`(0)` when `p` is on the axis and `q` is not `p` (no angle
/// helps).
#[must_use]
pub fn sp1<T: Real>(w: &Vec3<T>, r: &Vec3<T>, p: &Vec3<T>, q: &Vec3<T>) -> Solutions<T> {
    let u = p - r;
    let v = q - r;
    sp1_vec(w, &u, &v)
}

/// Subproblem 1 for free vectors (axis through the origin): `exp(ω̂θ) u = v`.
#[must_use]
pub fn sp1_vec<T: Real>(w: &Vec3<T>, u: &Vec3<T>, v: &Vec3<T>) -> Solutions<T> {
    let up = perp(w, u);
    let vp = perp(w, v);
    let (nu, nv) = (up.norm(), vp.norm());
    let t = tol(u.norm().max(v.norm()));
    let axial_ok = (w.dot(u) - w.dot(v)).abs() <= t;
    if nu <= t {
        return if nv <= t && axial_ok {
            Solutions::Infinite(T::zero())
        } else {
            Solutions::Approximate(T::zero())
        };
    }
    if nv <= t {
        // q on the axis, p not: every angle is equally far.
        return Solutions::Approximate(T::zero());
    }
    let theta = w.dot(&up.cross(&vp)).atan2(up.dot(&vp));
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
    let zero = T::zero();
    let one = T::one();
    let scale = u.norm().max(v.norm());
    let t = tol(scale);
    let x = w1.cross(w2);
    let x2 = x.norm_squared();
    if x2.sqrt() <= sqrt_eps::<T>() {
        // Collinear axes: one rotation about ω₁ by θ₁ + θ₂.
        return match sp1_vec(w1, u, v) {
            Solutions::Approximate(a) => Solutions::Approximate((a, zero)),
            s => Solutions::Infinite((s.first(), zero)),
        };
    }
    let norms_ok = (u.norm() - v.norm()).abs() <= t;
    let c12 = w1.dot(w2);
    let den = c12 * c12 - one; // = −‖ω₁ × ω₂‖²
    let a = (c12 * w2.dot(u) - w1.dot(v)) / den;
    let b = (c12 * w1.dot(v) - w2.dot(u)) / den;
    let g2 = (u.norm_squared() - a * a - b * b - lit::<T>(2.0) * a * b * c12) / x2;
    let base = w1 * a + w2 * b;
    // |γ²| below the rounding of its terms counts as a tangency.
    let g2tol = lit::<T>(64.0) * T::default_epsilon() * (one + scale * scale) / x2;
    let finish = |c: Vec3<T>| -> (T, T, bool, bool) {
        let s2 = sp1_vec(w2, u, &c);
        let s1 = sp1_vec(w1, v, &c); // exp(ω̂₁φ) v = c, θ₁ = −φ
        let free = matches!(s2, Solutions::Infinite(_)) || matches!(s1, Solutions::Infinite(_));
        (
            -s1.first(),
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
    let one = T::one();
    let u = p - r;
    let v = q - r;
    let up = perp(w, &u);
    let vp = perp(w, &v);
    let (nu, nv) = (up.norm(), vp.norm());
    let scale = u.norm().max(v.norm()).max(delta.abs());
    let t = tol(scale);
    let axial = w.dot(&(u - v));
    let dp2 = delta * delta - axial * axial;
    if nu <= t || nv <= t {
        // The distance does not depend on θ.
        let d = (dp2.max(T::zero())).sqrt();
        let exact = dp2 >= -t * scale && (d - (nu + nv)).abs() <= t;
        return if exact {
            Solutions::Infinite(T::zero())
        } else {
            Solutions::Approximate(T::zero())
        };
    }
    let theta0 = w.dot(&up.cross(&vp)).atan2(up.dot(&vp));
    let c = (nu * nu + nv * nv - dp2) / (lit::<T>(2.0) * nu * nv);
    let ctol = lit::<T>(64.0) * T::default_epsilon() * (one + scale * scale) / (nu * nv);
    if c.abs() <= one {
        let phi = c.acos();
        Solutions::Two(wrap(theta0 + phi), wrap(theta0 - phi))
    } else if c.abs() <= one + ctol && dp2 >= -t * scale {
        Solutions::One(wrap(if c > T::zero() {
            theta0
        } else {
            theta0 + T::pi()
        }))
    } else if c > T::zero() {
        // Too close even at the nearest angle... unreachable: closest is θ₀ (c > 1) —
        // the target distance is shorter than the minimum.
        Solutions::Approximate(wrap(theta0))
    } else {
        // Target distance longer than the maximum: farthest angle.
        Solutions::Approximate(wrap(theta0 + T::pi()))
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
    let one = T::one();
    let up = perp(w, u);
    let a = h.dot(&up);
    let b = h.dot(&w.cross(u));
    let c = d - h.dot(w) * w.dot(u);
    let rho = (a * a + b * b).sqrt();
    let scale = u.norm() * h.norm() + d.abs();
    let t = tol(scale);
    if rho <= t {
        return if c.abs() <= t {
            Solutions::Infinite(T::zero())
        } else {
            Solutions::Approximate(T::zero())
        };
    }
    let phi = b.atan2(a);
    let x = c / rho;
    let xtol = lit::<T>(64.0) * T::default_epsilon() * (one + scale) / rho;
    if x.abs() <= one {
        let s = x.acos();
        Solutions::Two(wrap(phi + s), wrap(phi - s))
    } else if x.abs() <= one + xtol {
        Solutions::One(wrap(if x > T::zero() { phi } else { phi + T::pi() }))
    } else if x > T::zero() {
        Solutions::Approximate(wrap(phi))
    } else {
        Solutions::Approximate(wrap(phi + T::pi()))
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

/// `a` wrapped into `(−π, π]`.
#[inline]
pub(crate) fn wrap<T: Real>(a: T) -> T {
    crate::kinematics::wrap_angle(a)
}
