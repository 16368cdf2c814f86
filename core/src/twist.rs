//! Twists `ξ = (v, ω)` (linear part first), their exponential and logarithm on SE(3),
//! and the screw (axis, point, pitch, magnitude) ⇄ twist conversions of Chasles'
//! theorem.

use crate::pose::Pose;
use crate::scalar::{lit, Mat3, Mat4, Real, Vec3};
use crate::so3;
use crate::spatial::Twist;

/// `ξ̂ = [[ω̂, v], [0, 0]]` for a `(v, ω)` twist.
#[must_use]
pub fn hat<T: Real>(xi: &Twist<T>) -> Mat4<T> {
    let mut m = Mat4::zeros();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&so3::hat(&xi.angular()));
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&xi.linear());
    m
}

/// The `(v, ω)` twist of a 4×4 twist matrix (inverse of [`hat`]; the skew part of the
/// rotation block is used).
#[must_use]
pub fn vee<T: Real>(m: &Mat4<T>) -> Twist<T> {
    let w = so3::vee(&m.fixed_view::<3, 3>(0, 0).into_owned());
    let v = m.fixed_view::<3, 1>(0, 3).into_owned();
    Twist::from_parts(&v, &w)
}

/// The revolute twist about the unit axis `ω` through the point `q`: `(−ω × q, ω)`.
#[must_use]
pub fn revolute<T: Real>(axis: &Vec3<T>, point: &Vec3<T>) -> Twist<T> {
    Twist::from_parts(&(-axis.cross(point)), axis)
}

/// The prismatic twist along the unit direction `v`: `(v, 0)`.
#[must_use]
pub fn prismatic<T: Real>(dir: &Vec3<T>) -> Twist<T> {
    Twist::from_parts(dir, &Vec3::zeros())
}

/// `exp(ξ̂θ)` for a joint screw whose `ω` is unit length (revolute or helical) or zero
/// (prismatic, `v` unit length): `R = exp(ω̂θ)`, `p = (I − R)(ω × v) + ω ωᵀ v θ`, or
/// `R = I`, `p = vθ`. Twist `(v, ω)`.
#[inline]
#[must_use]
pub fn exp_joint<T: Real>(xi: &Twist<T>, theta: T) -> Pose<T> {
    let v = xi.linear();
    let w = xi.angular();
    if w.norm_squared() == T::zero() {
        return Pose::from_translation(v * theta);
    }
    let r = so3::exp_unit(&w, theta);
    let p = (Mat3::identity() - r) * w.cross(&v) + w * (w.dot(&v) * theta);
    Pose::new(r, p)
}

/// `exp(ξ̂)` for a `(v, ω)` twist of any magnitude (`θ = ‖ω‖`, or a pure translation
/// when `ω = 0`), with series expansions near θ = 0:
/// `p = (I + (1 − cosθ)/θ² ω̂ + (θ − sinθ)/θ³ ω̂²) v`.
#[must_use]
pub fn exp<T: Real>(xi: &Twist<T>) -> Pose<T> {
    let v = xi.linear();
    let phi = xi.angular();
    let t2 = phi.norm_squared();
    let t = t2.sqrt_fast();
    let (b, c) = if t < lit(1e-4) {
        (
            lit::<T>(0.5) - t2 / lit(24.0),
            lit::<T>(1.0 / 6.0) - t2 / lit(120.0),
        )
    } else {
        // 1 − cosθ = 2 sin²(θ/2): no cancellation at small θ.
        let sh = (t * lit(0.5)).sin();
        ((sh * sh + sh * sh) / t2, (t - t.sin()) / (t2 * t))
    };
    let h = so3::hat(&phi);
    let h2 = h * h;
    let vmat = Mat3::identity() + h * b + h2 * c;
    Pose::new(so3::exp(&phi), vmat * v)
}

/// The `(v, ω)` twist `ξ` with `exp(ξ̂) = g`, `‖ω‖ ∈ [0, π]`: `ω = log R`,
/// `v = (I − ½ω̂ + (1 − (θ/2) cot(θ/2))/θ² ω̂²) p`, by series near θ = 0. Exact near
/// θ = π too, since `log R` is.
#[must_use]
pub fn log<T: Real>(g: &Pose<T>) -> Twist<T> {
    let phi = so3::log(&g.rotation);
    let t2 = phi.norm_squared();
    let t = t2.sqrt_fast();
    let k = if t < lit(1e-3) {
        lit::<T>(1.0 / 12.0) + t2 / lit(720.0) + t2 * t2 / lit(30240.0)
    } else {
        let half = t * lit(0.5);
        let (s, c) = half.sin_cos_fast();
        (T::one() - half * c / s) / t2
    };
    let h = so3::hat(&phi);
    let vinv = Mat3::identity() - h * lit::<T>(0.5) + h * h * k;
    Twist::from_parts(&(vinv * g.translation), &phi)
}

/// The pitch of a screw: finite (rotation with `h` metres of translation per radian)
/// or infinite (pure translation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pitch<T> {
    /// `h = ωᵀv / ‖ω‖²`.
    Finite(T),
    /// `ω = 0`: a pure translation.
    Infinite,
}

/// A screw motion (Chasles): a rotation by `magnitude` about the line through `point`
/// along the unit `axis` together with a translation of `pitch × magnitude` along it,
/// or, for an infinite pitch, a translation by `magnitude` along `axis`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScrewMotion<T> {
    /// Unit direction of the screw axis.
    pub axis: Vec3<T>,
    /// A point on the axis (the one closest to the origin; zero for infinite pitch).
    pub point: Vec3<T>,
    /// The pitch.
    pub pitch: Pitch<T>,
    /// The magnitude: rotation angle (finite pitch) or translation (infinite pitch).
    pub magnitude: T,
}

impl<T: Real> ScrewMotion<T> {
    /// The screw of a `(v, ω)` twist. A zero twist gives a zero-magnitude translation
    /// along x.
    #[must_use]
    pub fn from_twist(xi: &Twist<T>) -> Self {
        let v = xi.linear();
        let w = xi.angular();
        let wn2 = w.norm_squared();
        if wn2 > T::zero() {
            let m = wn2.sqrt();
            Self {
                axis: w / m,
                point: w.cross(&v) / wn2,
                pitch: Pitch::Finite(w.dot(&v) / wn2),
                magnitude: m,
            }
        } else {
            let m = v.norm();
            let axis = if m > T::zero() { v / m } else { Vec3::x() };
            Self {
                axis,
                point: Vec3::zeros(),
                pitch: Pitch::Infinite,
                magnitude: m,
            }
        }
    }

    /// The `(v, ω)` twist: `M (−ω × q + h ω, ω)`, or `M (ω, 0)` for infinite pitch.
    #[must_use]
    pub fn to_twist(&self) -> Twist<T> {
        let m = self.magnitude;
        match self.pitch {
            Pitch::Finite(h) => Twist::from_parts(
                &((-self.axis.cross(&self.point) + self.axis * h) * m),
                &(self.axis * m),
            ),
            Pitch::Infinite => Twist::from_parts(&(self.axis * m), &Vec3::zeros()),
        }
    }
}
