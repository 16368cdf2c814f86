//! Spatial vectors: the twist `V = (v, ω)` (a velocity) and the wrench `F = (f, τ)` (a
//! force), distinct types so that a transformation meant for one cannot be applied to
//! the other.
//!
//! A rigid transformation `g` carries them between frames differently: a twist by the
//! adjoint, `V_a = Ad_g V_b`, a wrench by its dual, `F_a = Ad_{g⁻¹}ᵀ F_b`, so that the
//! power `⟨F, V⟩ = f·v + τ·ω` is the same in every frame. Both are [`Pose::act`] (as in
//! Pinocchio, where `SE3::act` takes a motion or a force), each through its own
//! [`Spatial`] impl.

use core::fmt;
use core::ops::{Add, AddAssign, Index, Mul, Neg, Sub, SubAssign};

use nalgebra::Vector6;

use crate::pose::Pose;
use crate::scalar::{Real, Vec3};

/// A twist `ξ = (v, ω)`, linear part first: a velocity (`V^s`, `V^b`), a joint screw, or
/// a displacement's logarithm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Twist<T>(Vector6<T>);

/// A wrench `F = (f, τ)`, force first, moment about the frame's origin second.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench<T>(Vector6<T>);

/// A spatial vector that a rigid transformation carries from one frame to another:
/// [`Twist`] by `Ad_g`, [`Wrench`] by `Ad_{g⁻¹}ᵀ`. Sealed: the two kinds are the only ones.
pub trait Spatial<T: Real>: Copy + sealed::Sealed {
    /// This vector, given in frame `b`, in frame `a`, where `g = g_ab`.
    #[must_use]
    fn transformed(&self, g: &Pose<T>) -> Self;
    /// This vector, given in frame `a`, in frame `b`, where `g = g_ab`.
    #[must_use]
    fn transformed_inv(&self, g: &Pose<T>) -> Self;
}

mod sealed {
    pub trait Sealed {}
    impl<T> Sealed for super::Twist<T> {}
    impl<T> Sealed for super::Wrench<T> {}
}

/// What both kinds offer: construction from and access to the six coordinates, and the
/// vector-space operations (sum, difference, negation, scaling) within one kind.
macro_rules! spatial_vector {
    ($ty:ident, $first:ident, $second:ident, $what:literal, $first_doc:literal, $second_doc:literal) => {
        impl<T: Real> $ty<T> {
            #[doc = concat!("The ", $what, " from its six coordinates, ", $first_doc, " first.")]
            #[inline]
            #[must_use]
            pub fn new(a: T, b: T, c: T, d: T, e: T, f: T) -> Self {
                Self(Vector6::new(a, b, c, d, e, f))
            }

            #[doc = concat!("The ", $what, " from its two halves.")]
            #[inline]
            #[must_use]
            pub fn from_parts($first: &Vec3<T>, $second: &Vec3<T>) -> Self {
                Self::new(
                    $first.x, $first.y, $first.z, $second.x, $second.y, $second.z,
                )
            }

            #[doc = concat!("The ", $what, " whose coordinates are `x`, ordered (", $first_doc, ", ", $second_doc, ").")]
            #[inline]
            #[must_use]
            pub const fn from_vector(x: Vector6<T>) -> Self {
                Self(x)
            }

            #[doc = concat!("The zero ", $what, ".")]
            #[inline]
            #[must_use]
            pub fn zeros() -> Self {
                Self(Vector6::zeros())
            }

            #[doc = concat!("The ", $first_doc, " half.")]
            #[inline]
            #[must_use]
            pub fn $first(&self) -> Vec3<T> {
                Vec3::new(self.0[0], self.0[1], self.0[2])
            }

            #[doc = concat!("The ", $second_doc, " half.")]
            #[inline]
            #[must_use]
            pub fn $second(&self) -> Vec3<T> {
                Vec3::new(self.0[3], self.0[4], self.0[5])
            }

            /// The six coordinates, in this type's order.
            #[inline]
            #[must_use]
            pub const fn as_vector(&self) -> &Vector6<T> {
                &self.0
            }

            /// The six coordinates, in this type's order.
            #[inline]
            #[must_use]
            pub const fn to_vector(self) -> Vector6<T> {
                self.0
            }

            /// The coordinates as an array, in this type's order.
            #[inline]
            #[must_use]
            pub fn to_array(self) -> [T; 6] {
                self.0.into()
            }

            /// Whether every coordinate is finite.
            #[inline]
            #[must_use]
            pub fn is_finite(&self) -> bool {
                self.0.iter().all(|x| x.is_finite())
            }

            /// The largest absolute coordinate.
            #[inline]
            #[must_use]
            pub fn amax(&self) -> T {
                self.0.amax()
            }

            /// The squared Euclidean norm of the six coordinates (mixes units: for merits
            /// and tolerances).
            #[inline]
            #[must_use]
            pub fn norm_squared(&self) -> T {
                self.0.norm_squared()
            }

            /// The Euclidean norm of the six coordinates (mixes units: for tolerances).
            #[inline]
            #[must_use]
            pub fn norm(&self) -> T {
                self.0.norm()
            }

            /// This value in another precision.
            #[must_use]
            pub fn cast<U: Real>(&self) -> $ty<U> {
                $ty(self.0.map(crate::scalar::cast::<T, U>))
            }
        }

        /// Coordinate `k` in this type's order; panics for `k ≥ 6`, as an array does.
        impl<T> Index<usize> for $ty<T> {
            type Output = T;
            #[inline]
            fn index(&self, k: usize) -> &T {
                &self.0.as_slice()[k]
            }
        }

        impl<T: Real> fmt::Display for $ty<T> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                fmt::Display::fmt(&self.0, f)
            }
        }

        impl<T: Real> From<[T; 6]> for $ty<T> {
            fn from(a: [T; 6]) -> Self {
                Self(Vector6::from(a))
            }
        }

        impl<T: Real> Add for $ty<T> {
            type Output = Self;
            #[inline]
            fn add(self, o: Self) -> Self {
                Self(self.0 + o.0)
            }
        }

        impl<T: Real> Sub for $ty<T> {
            type Output = Self;
            #[inline]
            fn sub(self, o: Self) -> Self {
                Self(self.0 - o.0)
            }
        }

        impl<T: Real> AddAssign for $ty<T> {
            #[inline]
            fn add_assign(&mut self, o: Self) {
                self.0 += o.0;
            }
        }

        impl<T: Real> SubAssign for $ty<T> {
            #[inline]
            fn sub_assign(&mut self, o: Self) {
                self.0 -= o.0;
            }
        }

        impl<T: Real> Neg for $ty<T> {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self {
                Self(-self.0)
            }
        }

        impl<T: Real> Mul<T> for $ty<T> {
            type Output = Self;
            #[inline]
            fn mul(self, s: T) -> Self {
                Self(self.0 * s)
            }
        }
    };
}

spatial_vector!(Twist, linear, angular, "twist", "linear `v`", "angular `ω`");
spatial_vector!(Wrench, force, moment, "wrench", "force `f`", "moment `τ`");

impl<T: Real> Wrench<T> {
    /// The power `⟨F, V⟩ = f·v + τ·ω` this wrench delivers on a twist given in the same
    /// frame (invariant under a change of frame).
    #[inline]
    #[must_use]
    pub fn power(&self, v: &Twist<T>) -> T {
        self.0.dot(&v.0)
    }
}

impl<T: Real> Spatial<T> for Twist<T> {
    /// `Ad_g V = (R v + p × R ω, R ω)` without forming the 6×6 matrix.
    #[inline]
    fn transformed(&self, g: &Pose<T>) -> Self {
        let rw = g.rotation * self.angular();
        let rv = g.rotation * self.linear() + g.translation.cross(&rw);
        Self::from_parts(&rv, &rw)
    }

    /// `Ad_g⁻¹ V = (Rᵀ(v − p × ω), Rᵀ ω)` without forming the 6×6 matrix.
    #[inline]
    fn transformed_inv(&self, g: &Pose<T>) -> Self {
        let w = self.angular();
        let rt = g.rotation.transpose();
        Self::from_parts(&(rt * (self.linear() - g.translation.cross(&w))), &(rt * w))
    }
}

impl<T: Real> Spatial<T> for Wrench<T> {
    /// `Ad_{g⁻¹}ᵀ F = (R f, p × R f + R τ)`.
    #[inline]
    fn transformed(&self, g: &Pose<T>) -> Self {
        let rf = g.rotation * self.force();
        let rt = g.rotation * self.moment() + g.translation.cross(&rf);
        Self::from_parts(&rf, &rt)
    }

    /// `Ad_gᵀ F = (Rᵀ f, Rᵀ(τ − p × f))`.
    #[inline]
    fn transformed_inv(&self, g: &Pose<T>) -> Self {
        let f = self.force();
        let rt = g.rotation.transpose();
        Self::from_parts(&(rt * f), &(rt * (self.moment() - g.translation.cross(&f))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose() -> Pose<f64> {
        let r = crate::so3::exp(&Vec3::new(0.3, -0.7, 1.1));
        Pose::new(r, Vec3::new(0.4, -1.2, 0.9))
    }

    #[test]
    fn twist_act_is_the_adjoint_and_wrench_act_its_dual() {
        let g = pose();
        let v = Twist::new(0.1, -0.2, 0.3, 0.7, 0.5, -0.4);
        let f = Wrench::new(2.0, -1.0, 0.5, 0.3, 0.2, -0.6);
        let ad = g.adjoint();
        assert!((g.act(&v).to_vector() - ad * v.to_vector()).amax() < 1e-14);
        let dual = g.adjoint_inverse().transpose();
        assert!((g.act(&f).to_vector() - dual * f.to_vector()).amax() < 1e-14);
        assert!((g.act_inv(&g.act(&v)) - v).amax() < 1e-14);
        assert!((g.act_inv(&g.act(&f)) - f).amax() < 1e-14);
        // The power is the same in both frames, and the adjoint would not keep it.
        let p = f.power(&v);
        assert!((g.act(&f).power(&g.act(&v)) - p).abs() < 1e-14);
        let wrong = Wrench::from_vector(ad * f.to_vector());
        assert!((wrong.power(&g.act(&v)) - p).abs() > 1e-3);
    }

    #[test]
    fn halves_round_trip() {
        let v = Twist::from_parts(&Vec3::new(1.0, 2.0, 3.0), &Vec3::new(4.0, 5.0, 6.0));
        assert_eq!(v.to_array(), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(v.angular(), Vec3::new(4.0, 5.0, 6.0));
        let f = Wrench::<f64>::from([1.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(f.force(), Vec3::x());
        assert_eq!(f.moment(), Vec3::z());
    }
}
