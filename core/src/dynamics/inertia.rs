//! The inertia of one rigid body: mass, centre of mass and rotational inertia about the
//! centre of mass, validated as physically possible, and the two operations a model
//! importer needs — re-expressing it in another frame and lumping two bodies into one.

use core::fmt;

use crate::pose::Pose;
use crate::scalar::{lit, Mat3, Mat6, Real, Vec3};
use crate::so3;

/// Why a mass, centre of mass and rotational inertia are not a physical rigid body.
/// Exhaustive on purpose: the wire protocol (the `chasles-wire` crate) maps every
/// variant to its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InertiaError {
    /// The mass, the centre of mass or an inertia entry is NaN or infinite.
    NonFinite,
    /// The mass is negative.
    NegativeMass,
    /// The rotational inertia is not symmetric.
    NotSymmetric,
    /// The rotational inertia has a negative eigenvalue.
    NotPositiveSemiDefinite,
    /// The principal moments violate the triangle inequality (`I₁ + I₂ ≥ I₃` for every
    /// ordering): no mass distribution has them.
    TriangleInequality,
}

impl fmt::Display for InertiaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "mass, centre of mass or inertia is not finite",
            Self::NegativeMass => "mass is negative",
            Self::NotSymmetric => "inertia tensor is not symmetric",
            Self::NotPositiveSemiDefinite => "inertia tensor is not positive semi-definite",
            Self::TriangleInequality => {
                "principal moments of inertia violate the triangle inequality"
            }
        })
    }
}

impl core::error::Error for InertiaError {}

/// The inertia of a rigid body in some frame: mass `m`, centre of mass `c` and the
/// rotational inertia `I_c` about the centre of mass, in that frame's axes.
/// Invariants (checked by [`LinkInertia::new`]): finite, `m ≥ 0`, `I_c` symmetric,
/// positive semi-definite and satisfying the triangle inequality.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkInertia<T: Real> {
    mass: T,
    com: Vec3<T>,
    inertia: Mat3<T>,
}

/// Relative tolerance of the symmetry, definiteness and triangle checks: loose enough
/// for tensors printed with six digits (a thin disc sits exactly on the triangle
/// inequality's boundary).
fn tolerance<T: Real>() -> T {
    lit::<T>(1e-6).max(lit::<T>(100.0) * T::default_epsilon())
}

/// True when the symmetric `a` is positive semi-definite to within `tol` (relative to
/// `s`): every principal minor is ≥ `−tol sᵏ` (Sylvester's criterion for semi-definite
/// matrices needs all principal minors, not only the leading ones).
fn psd<T: Real>(a: &Mat3<T>, s: T, tol: T) -> bool {
    let (t1, t2, t3) = (tol * s, tol * s * s, tol * s * s * s);
    let d = [a[(0, 0)], a[(1, 1)], a[(2, 2)]];
    if d.iter().any(|x| *x < -t1) {
        return false;
    }
    let m2 = |i: usize, j: usize| a[(i, i)] * a[(j, j)] - a[(i, j)] * a[(j, i)];
    if [m2(0, 1), m2(0, 2), m2(1, 2)].iter().any(|x| *x < -t2) {
        return false;
    }
    a.determinant() >= -t3
}

impl<T: Real> LinkInertia<T> {
    /// A body of mass `m` with centre of mass `com` and rotational inertia `inertia`
    /// about the centre of mass (both in the same frame). A tensor symmetric to within
    /// the tolerance is symmetrised.
    ///
    /// # Errors
    /// [`InertiaError::NonFinite`], [`InertiaError::NegativeMass`],
    /// [`InertiaError::NotSymmetric`], [`InertiaError::NotPositiveSemiDefinite`] or
    /// [`InertiaError::TriangleInequality`], checked in that order.
    pub fn new(mass: T, com: Vec3<T>, inertia: Mat3<T>) -> Result<Self, InertiaError> {
        if !mass.is_finite() || !com.iter().chain(inertia.iter()).all(|x| x.is_finite()) {
            return Err(InertiaError::NonFinite);
        }
        if mass < T::zero() {
            return Err(InertiaError::NegativeMass);
        }
        let tol = tolerance::<T>();
        let scale = inertia.amax();
        let asym = (inertia - inertia.transpose()).amax();
        if asym > tol * scale {
            return Err(InertiaError::NotSymmetric);
        }
        let i = (inertia + inertia.transpose()) * lit::<T>(0.5);
        let s = i.trace().abs().max(scale);
        if !psd(&i, s, tol) {
            return Err(InertiaError::NotPositiveSemiDefinite);
        }
        // Σ = ½ tr(I) 1 − I is the second moment ∫ρ r rᵀ of the mass distribution about
        // the centre of mass; its eigenvalues are (I₂ + I₃ − I₁)/2, ...: it is positive
        // semi-definite exactly when the triangle inequality holds.
        let sigma = Mat3::identity() * (i.trace() * lit::<T>(0.5)) - i;
        if !psd(&sigma, s, tol) {
            return Err(InertiaError::TriangleInequality);
        }
        Ok(Self {
            mass,
            com,
            inertia: i,
        })
    }

    /// No mass at all.
    #[must_use]
    pub fn zero() -> Self {
        Self {
            mass: T::zero(),
            com: Vec3::zeros(),
            inertia: Mat3::zeros(),
        }
    }

    /// A point mass at `com`.
    ///
    /// # Errors
    /// [`InertiaError::NonFinite`] or [`InertiaError::NegativeMass`].
    pub fn point_mass(mass: T, com: Vec3<T>) -> Result<Self, InertiaError> {
        Self::new(mass, com, Mat3::zeros())
    }

    /// The mass `m` (kg).
    #[must_use]
    pub fn mass(&self) -> T {
        self.mass
    }

    /// The centre of mass `c` (m).
    #[must_use]
    pub fn com(&self) -> Vec3<T> {
        self.com
    }

    /// The rotational inertia `I_c` about the centre of mass (kg m²), symmetric.
    #[must_use]
    pub fn inertia(&self) -> Mat3<T> {
        self.inertia
    }

    /// The rotational inertia about the frame's origin: `I_c − m ĉ ĉ`.
    #[must_use]
    pub fn inertia_about_origin(&self) -> Mat3<T> {
        let h = so3::hat(&self.com);
        self.inertia - h * h * self.mass
    }

    /// True when the mass and the rotational inertia are both zero.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.mass == T::zero() && self.inertia.iter().all(|x| *x == T::zero())
    }

    /// The same body expressed in another frame, where `g` maps this frame's
    /// coordinates to the other's: `c' = g c`, `I_c' = R I_c Rᵀ`.
    #[must_use]
    pub fn expressed_in(&self, g: &Pose<T>) -> Self {
        let r = g.rotation;
        Self {
            mass: self.mass,
            com: g.transform_point(&self.com),
            inertia: r * self.inertia * r.transpose(),
        }
    }

    /// The two bodies, given in the same frame, as one rigid body: masses add, the
    /// centre of mass is the weighted mean, and each rotational inertia moves to the new
    /// centre of mass by the parallel-axis theorem `I + m (‖d‖² 1 − d dᵀ)`. Two massless
    /// bodies give a massless body at the origin.
    #[must_use]
    pub fn combined(&self, other: &Self) -> Self {
        let mass = self.mass + other.mass;
        let com = if mass > T::zero() {
            (self.com * self.mass + other.com * other.mass) / mass
        } else {
            Vec3::zeros()
        };
        let shift = |b: &Self| {
            let d = b.com - com;
            (Mat3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        Self {
            mass,
            com,
            inertia: self.inertia + shift(self) + other.inertia + shift(other),
        }
    }

    /// The 6×6 spatial inertia in this frame, acting on `(v, ω)` twists and giving
    /// the momentum `(p, L)` (linear, then angular about the origin; its product with
    /// an acceleration twist is a `(f, τ)` wrench): `[[m 1, −m ĉ], [m ĉ, I_c − m ĉ ĉ]]`.
    #[must_use]
    pub fn spatial(&self) -> Mat6<T> {
        let h = so3::hat(&self.com) * self.mass;
        let mut g = Mat6::zeros();
        g.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Mat3::identity() * self.mass));
        g.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-h));
        g.fixed_view_mut::<3, 3>(3, 0).copy_from(&h);
        g.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&self.inertia_about_origin());
        g
    }

    /// The same body in another precision.
    #[must_use]
    pub fn cast<U: Real>(&self) -> LinkInertia<U> {
        LinkInertia {
            mass: crate::scalar::cast(self.mass),
            com: self.com.map(crate::scalar::cast),
            inertia: self.inertia.map(crate::scalar::cast),
        }
    }
}

impl<T: Real> Default for LinkInertia<T> {
    fn default() -> Self {
        Self::zero()
    }
}
