//! The scalar abstraction: `f32` on the MCU, `f64` on the host.
//!
//! Everything in the core is generic over [`Real`], nalgebra's `RealField` plus `Copy`,
//! so one implementation serves both precisions. Tolerances derive from the type's
//! machine epsilon, never from a hard-coded `f64` literal.

use nalgebra::{Matrix3, Matrix4, Matrix6, RealField, SMatrix, SVector, Vector3, Vector6};

/// A real scalar the core computes in: `f32` or `f64`.
pub trait Real: RealField + Copy {
    /// The value as `f64` (exact).
    fn as_f64(self) -> f64;
    /// The nearest value to `x`.
    fn of_f64(x: f64) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn of_f64(x: f64) -> Self {
        x
    }
}

impl Real for f32 {
    #[inline(always)]
    fn as_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    #[allow(clippy::cast_possible_truncation)]
    fn of_f64(x: f64) -> Self {
        x as f32
    }
}

/// Converts between precisions (through `f64`).
#[inline(always)]
#[must_use]
pub fn cast<T: Real, U: Real>(x: T) -> U {
    U::of_f64(x.as_f64())
}

/// A 3-vector.
pub type Vec3<T> = Vector3<T>;
/// A 3×3 matrix (rotations, skew matrices).
pub type Mat3<T> = Matrix3<T>;
/// A 4×4 matrix (homogeneous transforms, twist matrices).
pub type Mat4<T> = Matrix4<T>;
/// A 6×6 matrix (adjoints), acting on `(v, ω)`-ordered twists.
pub type Mat6<T> = Matrix6<T>;
/// A twist `ξ = (v, ω)`, linear part first; also used for wrenches `F = (f, τ)`.
pub type Twist<T> = Vector6<T>;
/// A wrench `F = (f, τ)`, force first.
pub type Wrench<T> = Vector6<T>;
/// A 6×N Jacobian whose rows are ordered `(v, ω)`.
pub type Jacobian<T, const N: usize> = SMatrix<T, 6, N>;
/// A joint-space vector (positions, velocities or torques).
pub type Joints<T, const N: usize> = SVector<T, N>;

/// Converts an `f64` constant into `T` (exact for `f64`, rounded for `f32`).
#[inline(always)]
#[must_use]
pub fn lit<T: Real>(x: f64) -> T {
    T::of_f64(x)
}

/// The square root of the type's machine epsilon: the default tolerance for "unit"
/// and "orthonormal" checks (≈1.5e-8 in `f64`, ≈3.5e-4 in `f32`).
#[inline]
#[must_use]
pub fn sqrt_eps<T: Real>() -> T {
    T::default_epsilon().sqrt()
}
