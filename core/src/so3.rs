//! SO(3): skew matrices, Rodrigues' exponential, a logarithm that stays exact near
//! θ = 0 and θ = π, and the Euler-angle parameterisations the rest of the crate uses
//! (URDF roll-pitch-yaw, and ZYZ for the analytical Jacobian).

use crate::scalar::{lit, Mat3, Real, Vec3};

/// `ω̂`: the skew matrix with `ω̂ p = ω × p`.
#[inline]
#[must_use]
pub fn hat<T: Real>(w: &Vec3<T>) -> Mat3<T> {
    let z = T::zero();
    Mat3::new(z, -w.z, w.y, w.z, z, -w.x, -w.y, w.x, z)
}

/// `vee`: the inverse of [`hat`]. For a matrix that is not exactly skew it returns the
/// vee of its skew part `½(M − Mᵀ)`.
#[inline]
#[must_use]
pub fn vee<T: Real>(m: &Mat3<T>) -> Vec3<T> {
    let h = lit::<T>(0.5);
    Vec3::new(
        (m[(2, 1)] - m[(1, 2)]) * h,
        (m[(0, 2)] - m[(2, 0)]) * h,
        (m[(1, 0)] - m[(0, 1)]) * h,
    )
}

/// Rodrigues' formula for a unit axis `ω` given `sin θ` and `cos θ`:
/// `exp(ω̂θ) = cosθ I + sinθ ω̂ + (1 − cosθ) ω ωᵀ`.
#[inline]
#[must_use]
pub fn exp_unit_sc<T: Real>(w: &Vec3<T>, s: T, c: T) -> Mat3<T> {
    let k = T::one() - c;
    let (x, y, z) = (w.x, w.y, w.z);
    let (kxy, kxz, kyz) = (k * x * y, k * x * z, k * y * z);
    let (sx, sy, sz) = (s * x, s * y, s * z);
    Mat3::new(
        c + k * x * x,
        kxy - sz,
        kxz + sy,
        kxy + sz,
        c + k * y * y,
        kyz - sx,
        kxz - sy,
        kyz + sx,
        c + k * z * z,
    )
}

/// `exp(ω̂θ)` for a unit axis `ω` (Rodrigues).
#[inline]
#[must_use]
pub fn exp_unit<T: Real>(w: &Vec3<T>, theta: T) -> Mat3<T> {
    let (s, c) = theta.sin_cos_fast();
    exp_unit_sc(w, s, c)
}

/// `exp(φ̂)` for a rotation vector `φ = ωθ` of any length (θ = ‖φ‖), with a series
/// expansion near θ = 0.
#[must_use]
pub fn exp<T: Real>(phi: &Vec3<T>) -> Mat3<T> {
    let t2 = phi.norm_squared();
    let t = t2.sqrt();
    // sinθ/θ and (1 − cosθ)/θ², each by series where the closed form loses digits.
    let (a, b) = if t < lit(1e-4) {
        (T::one() - t2 / lit(6.0), lit::<T>(0.5) - t2 / lit(24.0))
    } else {
        // 1 − cosθ = 2 sin²(θ/2): no cancellation at small θ.
        let sh = (t * lit(0.5)).sin();
        (t.sin() / t, (sh * sh + sh * sh) / t2)
    };
    let h = hat(phi);
    Mat3::identity() + h * a + h * h * b
}

/// The rotation vector `φ = ωθ`, θ ∈ [0, π], with `exp(φ̂) = R`.
///
/// Exact to rounding over the whole range: the antisymmetric part of `R` is used for
/// θ < π/2 and the symmetric part (`R + Rᵀ = 2cosθ I + 2(1 − cosθ) ωωᵀ`) above it,
/// where the antisymmetric part vanishes. At θ = π exactly either sign of the axis is
/// a valid answer.
#[must_use]
pub fn log<T: Real>(r: &Mat3<T>) -> Vec3<T> {
    let one = T::one();
    let a = vee(r); // = sinθ ω
    let s = a.norm_squared().sqrt_fast();
    let c = ((r.trace() - one) * lit(0.5)).max(-one).min(one);
    let theta = s.atan2(c);
    if c > T::zero() {
        // θ < π/2: φ = a θ / sinθ, with a series for θ/sinθ near 0.
        let k = if theta < lit(1e-4) {
            one + theta * theta / lit(6.0)
        } else {
            theta / s
        };
        return a * k;
    }
    // θ ≥ π/2: B = ½(R + Rᵀ) − cosθ I = (1 − cosθ) ωωᵀ. Take the column with the
    // largest diagonal for the best conditioning.
    let mut b = (r + r.transpose()) * lit::<T>(0.5);
    for i in 0..3 {
        b[(i, i)] -= c;
    }
    let mut i = 0;
    if b[(1, 1)] > b[(i, i)] {
        i = 1;
    }
    if b[(2, 2)] > b[(i, i)] {
        i = 2;
    }
    let denom = (b[(i, i)] * (one - c)).sqrt();
    if denom <= T::zero() {
        return Vec3::zeros();
    }
    let mut w: Vec3<T> = b.column(i).into_owned() / denom;
    // The antisymmetric part fixes the sign (it is 2 sinθ ω with sinθ ≥ 0).
    if w.dot(&a) < T::zero() {
        w = -w;
    }
    let n = w.norm();
    if n > T::zero() {
        w /= n;
    }
    w * theta
}

/// Rotation about x by `a`.
#[must_use]
pub fn rot_x<T: Real>(a: T) -> Mat3<T> {
    let (s, c) = a.sin_cos_fast();
    let (o, z) = (T::one(), T::zero());
    Mat3::new(o, z, z, z, c, -s, z, s, c)
}

/// Rotation about y by `a`.
#[must_use]
pub fn rot_y<T: Real>(a: T) -> Mat3<T> {
    let (s, c) = a.sin_cos_fast();
    let (o, z) = (T::one(), T::zero());
    Mat3::new(c, z, s, z, o, z, -s, z, c)
}

/// Rotation about z by `a`.
#[must_use]
pub fn rot_z<T: Real>(a: T) -> Mat3<T> {
    let (s, c) = a.sin_cos_fast();
    let (o, z) = (T::one(), T::zero());
    Mat3::new(c, -s, z, s, c, z, z, z, o)
}

/// URDF's roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)` (fixed axes x, y, z).
#[must_use]
pub fn from_rpy<T: Real>(roll: T, pitch: T, yaw: T) -> Mat3<T> {
    rot_z(yaw) * rot_y(pitch) * rot_x(roll)
}

/// Roll, pitch, yaw of `R = Rz(yaw) Ry(pitch) Rx(roll)`, pitch ∈ [−π/2, π/2]. At
/// pitch = ±π/2 (gimbal lock) roll is set to 0 and yaw carries the whole rotation.
#[must_use]
pub fn to_rpy<T: Real>(r: &Mat3<T>) -> (T, T, T) {
    let one = T::one();
    let sp = (-r[(2, 0)]).max(-one).min(one);
    let pitch = sp.asin();
    let cp = (r[(0, 0)] * r[(0, 0)] + r[(1, 0)] * r[(1, 0)]).sqrt();
    if cp > lit::<T>(1e3) * T::default_epsilon() {
        let roll = r[(2, 1)].atan2(r[(2, 2)]);
        let yaw = r[(1, 0)].atan2(r[(0, 0)]);
        (roll, pitch, yaw)
    } else {
        // R = Rz(yaw ∓ roll) Ry(±π/2): choose roll = 0.
        let yaw = (-r[(0, 1)]).atan2(r[(1, 1)]);
        (T::zero(), pitch, yaw)
    }
}

/// ZYZ Euler angles `(α, β, γ)` of `R = Rz(α) Ry(β) Rz(γ)`, β ∈ [0, π]. At β = 0 or π
/// the decomposition is not unique: γ is set to 0.
#[must_use]
pub fn to_zyz<T: Real>(r: &Mat3<T>) -> (T, T, T) {
    let sb = (r[(0, 2)] * r[(0, 2)] + r[(1, 2)] * r[(1, 2)]).sqrt();
    let beta = sb.atan2(r[(2, 2)]);
    if sb > lit::<T>(1e3) * T::default_epsilon() {
        let alpha = r[(1, 2)].atan2(r[(0, 2)]);
        let gamma = r[(2, 1)].atan2(-r[(2, 0)]);
        (alpha, beta, gamma)
    } else if r[(2, 2)] > T::zero() {
        (r[(1, 0)].atan2(r[(0, 0)]), beta, T::zero())
    } else {
        ((-r[(1, 0)]).atan2(-r[(0, 0)]), beta, T::zero())
    }
}

/// `Rz(α) Ry(β) Rz(γ)`.
#[must_use]
pub fn from_zyz<T: Real>(alpha: T, beta: T, gamma: T) -> Mat3<T> {
    rot_z(alpha) * rot_y(beta) * rot_z(gamma)
}

/// True when `R` is a rotation within `tol`: finite, `‖RᵀR − I‖_max ≤ tol`, `det R > 0`.
#[must_use]
pub fn is_rotation<T: Real>(r: &Mat3<T>, tol: T) -> bool {
    if !r.iter().all(|x| x.is_finite()) {
        return false;
    }
    let e = r.transpose() * r - Mat3::identity();
    e.iter().all(|x| x.abs() <= tol) && r.determinant() > T::zero()
}

/// The base axis (`x`, `y` or `z`) least aligned with `w` (the one of its smallest
/// absolute component, the first on ties): the seed of a vector normal to `w` whose
/// cross product or projection with `w` is well conditioned.
#[must_use]
pub fn least_aligned_axis<T: Real>(w: &Vec3<T>) -> Vec3<T> {
    let a = w.map(|c| c.abs());
    if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    }
}
