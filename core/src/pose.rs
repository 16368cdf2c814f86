//! SE(3) as a rotation matrix and a translation: composition, inverse, the action on
//! points, and the adjoint on `(v, ω)` twists.
//!
//! A [`Pose`] `g = (R, p)` maps coordinates in its child frame to its parent frame:
//! `g_st` maps tool coordinates to base coordinates.

use core::fmt;
use core::ops::Mul;

use crate::scalar::{cast, lit, sqrt_eps, Mat3, Mat4, Mat6, Real, Vec3};
use crate::so3;
use crate::spatial::Spatial;

/// A rigid transform `g = (R, p) ∈ SE(3)`, homogeneous form `[[R, p], [0, 1]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose<T: Real> {
    /// The rotation `R` (orthonormal, `det R = +1`).
    pub rotation: Mat3<T>,
    /// The translation `p`: the child frame's origin in parent coordinates.
    pub translation: Vec3<T>,
}

impl<T: Real> Default for Pose<T> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<T: Real> Pose<T> {
    /// The identity transform.
    #[must_use]
    pub fn identity() -> Self {
        Self {
            rotation: Mat3::identity(),
            translation: Vec3::zeros(),
        }
    }

    /// `(R, p)`, taken as given (see [`Pose::try_new`] for a checked constructor).
    #[must_use]
    pub fn new(rotation: Mat3<T>, translation: Vec3<T>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// A pure translation.
    #[must_use]
    pub fn from_translation(p: Vec3<T>) -> Self {
        Self::new(Mat3::identity(), p)
    }

    /// URDF origin: translation `xyz`, rotation `Rz(y) Ry(p) Rx(r)` from `rpy`.
    #[must_use]
    pub fn from_xyz_rpy(xyz: [T; 3], rpy: [T; 3]) -> Self {
        Self::new(
            so3::from_rpy(rpy[0], rpy[1], rpy[2]),
            Vec3::new(xyz[0], xyz[1], xyz[2]),
        )
    }

    /// `(R, p)` after checking that every entry is finite and that `R` is a rotation
    /// to within `√ε`; `R` is then re-orthonormalised to rounding.
    ///
    /// # Errors
    /// [`PoseError::NonFinite`] or [`PoseError::NotRotation`].
    pub fn try_new(rotation: Mat3<T>, translation: Vec3<T>) -> Result<Self, PoseError> {
        if !rotation
            .iter()
            .chain(translation.iter())
            .all(|x| x.is_finite())
        {
            return Err(PoseError::NonFinite);
        }
        if !so3::is_rotation(&rotation, lit::<T>(10.0) * sqrt_eps::<T>()) {
            return Err(PoseError::NotRotation);
        }
        Ok(Self::new(orthonormalize(&rotation), translation))
    }

    /// A pose from a 4×4 homogeneous matrix, checked as in [`Pose::try_new`], with a
    /// bottom row of `[0, 0, 0, 1]`.
    ///
    /// # Errors
    /// [`PoseError::NonFinite`], [`PoseError::NotRotation`] or [`PoseError::BadBottomRow`].
    pub fn try_from_homogeneous(m: &Mat4<T>) -> Result<Self, PoseError> {
        let tol = sqrt_eps::<T>();
        let bottom = [T::zero(), T::zero(), T::zero(), T::one()];
        if !m.iter().all(|x| x.is_finite()) {
            return Err(PoseError::NonFinite);
        }
        if (0..4).any(|j| (m[(3, j)] - bottom[j]).abs() > tol) {
            return Err(PoseError::BadBottomRow);
        }
        Self::try_new(
            m.fixed_view::<3, 3>(0, 0).into_owned(),
            m.fixed_view::<3, 1>(0, 3).into_owned(),
        )
    }

    /// The 4×4 homogeneous matrix `[[R, p], [0, 1]]`.
    #[must_use]
    pub fn to_homogeneous(&self) -> Mat4<T> {
        let mut m = Mat4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// `g⁻¹ = (Rᵀ, −Rᵀ p)`.
    #[inline]
    #[must_use]
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self::new(rt, -(rt * self.translation))
    }

    /// `self · other`: first `other`, then `self` (frames compose left to right).
    #[inline]
    #[must_use]
    pub fn compose(&self, other: &Self) -> Self {
        Self::new(
            self.rotation * other.rotation,
            self.rotation * other.translation + self.translation,
        )
    }

    /// `g q = R q + p`: a point in child coordinates, in parent coordinates.
    #[inline]
    #[must_use]
    pub fn transform_point(&self, q: &Vec3<T>) -> Vec3<T> {
        self.rotation * q + self.translation
    }

    /// `R w`: a free vector in child coordinates, in parent coordinates.
    #[inline]
    #[must_use]
    pub fn transform_vector(&self, w: &Vec3<T>) -> Vec3<T> {
        self.rotation * w
    }

    /// `Ad_g = [[R, p̂ R], [0, R]]`, acting on `(v, ω)` twists.
    #[must_use]
    pub fn adjoint(&self) -> Mat6<T> {
        let r = &self.rotation;
        let mut m = Mat6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(r);
        m.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(so3::hat(&self.translation) * r));
        m
    }

    /// `Ad_g⁻¹ = Ad_{g⁻¹} = [[Rᵀ, −Rᵀ p̂], [0, Rᵀ]]`, acting on `(v, ω)` twists.
    #[must_use]
    pub fn adjoint_inverse(&self) -> Mat6<T> {
        self.inverse().adjoint()
    }

    /// The spatial vector `x`, given in this pose's frame `b` (where `self = g_ab`), in
    /// frame `a`: a [`Twist`](crate::Twist) by `Ad_g V = (R v + p × R ω, R ω)`, a
    /// [`Wrench`](crate::Wrench) by `Ad_{g⁻¹}ᵀ F = (R f, p × R f + R τ)`.
    #[inline]
    #[must_use]
    pub fn act<V: Spatial<T>>(&self, x: &V) -> V {
        x.transformed(self)
    }

    /// The inverse of [`Self::act`]: `x`, given in frame `a`, in frame `b`
    /// (`Ad_g⁻¹ V`, `Ad_gᵀ F`).
    #[inline]
    #[must_use]
    pub fn act_inv<V: Spatial<T>>(&self, x: &V) -> V {
        x.transformed_inv(self)
    }

    /// How far `target` is from this pose: the position error `‖p_d − p‖` and the
    /// rotation angle `‖log(Rᵀ R_d)‖` (by [`so3::log`], exact for small angles where
    /// `acos` of the trace loses half the digits). What the solver, the controller and
    /// the host's reports all measure.
    #[must_use]
    pub fn error_to(&self, target: &Self) -> (T, T) {
        (
            (target.translation - self.translation).norm(),
            so3::log(&(self.rotation.transpose() * target.rotation)).norm(),
        )
    }

    /// Largest absolute entry difference to `other` (rotation and translation alike).
    #[must_use]
    pub fn max_abs_diff(&self, other: &Self) -> T {
        let dr = (self.rotation - other.rotation).amax();
        let dp = (self.translation - other.translation).amax();
        dr.max(dp)
    }

    /// Casts to another scalar type (e.g. `f64` → `f32` for the MCU).
    #[must_use]
    pub fn cast<U: Real>(&self) -> Pose<U> {
        Pose::new(self.rotation.map(cast), self.translation.map(cast))
    }
}

impl<T: Real> Mul for Pose<T> {
    type Output = Pose<T>;
    fn mul(self, rhs: Self) -> Self {
        self.compose(&rhs)
    }
}

impl<T: Real> Mul<&Pose<T>> for &Pose<T> {
    type Output = Pose<T>;
    fn mul(self, rhs: &Pose<T>) -> Pose<T> {
        self.compose(rhs)
    }
}

/// The rotation nearest to `r` for a nearly orthonormal `r` (one Gram–Schmidt pass on
/// the first two columns, the third their cross product).
#[must_use]
pub fn orthonormalize<T: Real>(r: &Mat3<T>) -> Mat3<T> {
    let x = r.column(0).normalize();
    let y0 = r.column(1).into_owned();
    let y = (y0 - x * x.dot(&y0)).normalize();
    let z = x.cross(&y);
    Mat3::from_columns(&[x, y, z])
}

/// Why a 3×3 / 4×4 matrix is not a rigid transform.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PoseError {
    /// An entry is NaN or infinite.
    NonFinite,
    /// The rotation block is not orthonormal with determinant +1.
    NotRotation,
    /// The bottom row of a homogeneous matrix is not `[0, 0, 0, 1]`.
    BadBottomRow,
}

impl fmt::Display for PoseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "pose has a non-finite entry",
            Self::NotRotation => "rotation block is not orthonormal with det +1",
            Self::BadBottomRow => "bottom row of a homogeneous matrix is not [0 0 0 1]",
        })
    }
}

impl core::error::Error for PoseError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_to_is_exact_for_tiny_rotations_where_acos_of_the_trace_is_not() {
        for angle in [1e-9f64, 1e-7, 1e-4, 0.3, 3.0] {
            let r = so3::exp(&(Vec3::new(1.0, -2.0, 0.5).normalize() * angle));
            let a = Pose::new(Mat3::identity(), Vec3::new(0.1, 0.2, 0.3));
            let b = Pose::new(r, Vec3::new(0.1, 0.2, 0.7));
            let (p, o) = a.error_to(&b);
            assert!((p - 0.4).abs() < 1e-15, "{p}");
            assert!((o - angle).abs() <= 1e-15 * angle.max(1.0), "{angle}: {o}");
            // The angle from the trace, for contrast: no digits left at 1e-9.
            if angle == 1e-9 {
                let c = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
                assert!((c.acos() - angle).abs() > 1e-10, "acos unexpectedly exact");
            }
        }
    }
}
