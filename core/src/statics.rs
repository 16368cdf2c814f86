//! Statics: the joint torques that balance a wrench at the tool, `τ = Jᵀ F`.
//!
//! The wrench and the Jacobian must be in the same frame: `τ = (J^b)ᵀ F^b = (J^s)ᵀ F^s`,
//! with wrenches ordered `(f, τ)` like twists are `(v, ω)`, so `F · V` is power. A body
//! wrench becomes a spatial one by [`Pose::act`](crate::Pose::act):
//! `F^s = Ad_{g⁻¹}ᵀ F^b`, the dual of `V^s = Ad_g V^b`.

use crate::scalar::{Jacobian, Joints, Real};
use crate::spatial::Wrench;

/// `τ = Jᵀ F`: joint torques (forces for prismatic joints) from a `(f, τ)` wrench given in
/// the same frame as the Jacobian (body wrench with `J^b`, spatial wrench with `J^s`).
#[must_use]
pub fn joint_torques<T: Real, const N: usize>(
    j: &Jacobian<T, N>,
    wrench: &Wrench<T>,
) -> Joints<T, N> {
    j.tr_mul(wrench.as_vector())
}
