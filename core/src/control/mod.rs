//! Control laws as pure functions: the chain, the measured joint positions and a goal
//! in, a joint-velocity command and diagnostics out. No state, no heap, no panics.
//!
//! The laws:
//! - [`pose_law`] with [`PoseLaw::ResolvedRate`]: `θ̇ = J_b⁺ K V_b` with the body twist error
//!   `V_b = log(g_st(θ)⁻¹ g_d)^∨` (tool frame, `(v, ω)`). With equal linear and
//!   angular gains and no active limit or damping the error decays along a straight line
//!   in twist coordinates, `V_b(t) = e^{−Kt} V_b(0)`: the tool follows the screw from the
//!   current pose to the goal.
//! - [`jog`]: `θ̇ = J⁺ V` for a commanded twist `V`, in the base frame (tool-origin
//!   velocity and angular velocity in base coordinates, Pinocchio's
//!   LOCAL_WORLD_ALIGNED, [`Kinematics::jacobian_world_aligned`](crate::Kinematics::jacobian_world_aligned)), in the tool frame (body
//!   twist, `J^b`) or in the base frame (spatial twist, `J^s`); see [`ReferenceFrame`].
//! - [`pose_law`] with [`PoseLaw::JacobianTranspose`]: `θ̇ = J_bᵀ K V_b`, the gradient
//!   law (no inverse).
//! - [`joint_p`]: `θ̇ = K (θ_d − θ)` in joint space.
//!
//! ## Damped least squares
//! `J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹` for `N ≥ 6` and `(JᵀJ + λ²I)⁻¹Jᵀ` for `N < 6` (the smaller
//! Gram matrix). The damping rises smoothly as `σ_min` falls below a threshold `ε`:
//! `λ² = λ_max² (1 − (σ_min/ε)²)` for `σ_min < ε`, else 0 (Nakamura–Hanafusa /
//! Chiaverini). No SVD is computed per step: `σ_min²` is estimated as the smallest
//! eigenvalue of the Gram matrix `G` from its Cholesky factor, starting from the LINPACK
//! condition estimator's vector (a forward substitution with `±1` right-hand sides
//! chosen to grow the solution) and refined by a few steps of inverse iteration
//! finished with a Rayleigh quotient. The estimate is an upper bound on `σ_min`; it is
//! tight near a singularity, where `σ_min ≪ σ_{min+1}` and inverse iteration converges
//! fastest, and otherwise lies between `σ_min` and the next singular value (within 2×
//! of `σ_min` on a UR5 with the default three iterations). Squaring limits its
//! resolution to about `√(ε_mach · tr G)` (≈ 3e-4 in `f32` for a metre-sized arm),
//! ample for choosing a damping. Cost: one or two 6×6 Cholesky factorisations and a
//! handful of triangular solves.
//!
//! ## Limits
//! After solving, every law applies the same limit handling ([`apply_limits`]):
//! 1. a joint at or past a position limit is never commanded further out: its component
//!    is zeroed and the joint is reported (for the Jacobian laws, optionally after a
//!    second solve with that joint's column removed, so the other joints make up for it);
//! 2. the *whole* vector is scaled by one factor `s ≤ 1` so every joint respects its
//!    velocity limit (and, with a look-ahead time, will not cross a position limit
//!    within it): the direction in joint space, hence of the tool twist, is kept.
//!
//! Non-finite inputs are rejected with a [`ControlError`], and a command that is not
//! finite is never returned.
//!
//! ## Modules
//! - `config`: the laws' settings;
//! - `dls`: damped-least-squares numerics (Gram matrix, Cholesky, `σ_min` estimate);
//! - `dls6`: the same for the 6×6 Gram matrix, written out (packed, no loops);
//! - `limits`: the limit handling shared by every law;
//! - `laws`: the laws themselves.

use core::fmt;

use crate::pose::Pose;
use crate::scalar::{Joints, Real};
use crate::spatial::Twist;
use crate::twist;

mod config;
mod dls;
mod dls6;
mod laws;
mod limits;

pub use crate::kinematics::ReferenceFrame;
pub use config::{DlsConfig, JogConfig, JointPConfig, LimitConfig, PoseLawConfig};
pub use dls::{dls, sigma_min_estimate, DlsSolution};
pub(crate) use dls::{ldl, ldl_solve, Sq};
pub use laws::{jog, joint_p, pose_law, PoseLaw};
pub use limits::{apply_limits, LimitReport};

/// Why a control law produced no command. The caller should command zero velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ControlError {
    /// A measured joint position is NaN or infinite.
    NonFiniteJoints,
    /// The target pose or target joint vector has a NaN or infinite entry.
    NonFiniteTarget,
    /// The commanded jog twist has a NaN or infinite entry.
    NonFiniteTwist,
    /// A gain, threshold or damping in the configuration is negative or not finite.
    InvalidConfig,
    /// The Jacobian is rank deficient and the configuration allows no damping
    /// (`max_damping = 0`), so there is no least-squares solution to return.
    Singular,
    /// The computation produced a non-finite value (e.g. overflow from huge inputs).
    NumericalFailure,
}

impl fmt::Display for ControlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NonFiniteJoints => "joint positions are not finite",
            Self::NonFiniteTarget => "target is not finite",
            Self::NonFiniteTwist => "commanded twist is not finite",
            Self::InvalidConfig => "control configuration has a negative or non-finite value",
            Self::Singular => "Jacobian is singular and no damping is allowed",
            Self::NumericalFailure => "control law produced a non-finite value",
        })
    }
}

impl core::error::Error for ControlError {}

/// Diagnostics of one control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Diagnostics<T> {
    /// Estimated smallest singular value of the Jacobian used (`None` for [`joint_p`]).
    pub sigma_min: Option<T>,
    /// The damping `λ` used (0 when undamped or for laws without an inverse).
    pub damping: T,
    /// The limit handling's report (scale factor, limiting joints).
    pub limits: LimitReport<T>,
    /// `‖p_d − p‖` in metres (pose laws).
    pub position_error: Option<T>,
    /// Rotation angle of `R⁻¹ R_d` in radians (pose laws).
    pub orientation_error: Option<T>,
    /// `‖θ_d − θ‖` (joint law; target clamped into the limits).
    pub joint_error: Option<T>,
}

/// A joint-velocity command with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityCommand<T: Real, const N: usize> {
    /// Joint velocities θ̇ (rad/s or m/s), within every limit.
    pub velocity: Joints<T, N>,
    /// What the law saw and did.
    pub diagnostics: Diagnostics<T>,
}

/// The body twist error `V_b = log(g⁻¹ g_d)^∨` from `current = g` to `target = g_d`:
/// the twist, in the current tool frame and `(v, ω)` order, whose exponential carries
/// the tool onto the target (`g_d = g e^{V̂_b}`).
#[must_use]
pub fn body_twist_error<T: Real>(current: &Pose<T>, target: &Pose<T>) -> Twist<T> {
    twist::log(&current.inverse().compose(target))
}

/// `x > 0`, false for NaN.
pub(crate) fn is_positive<T: Real>(x: T) -> bool {
    x.partial_cmp(&T::zero()) == Some(core::cmp::Ordering::Greater)
}

pub(crate) fn nonneg<T: Real>(x: T) -> bool {
    x.is_finite() && x >= T::zero()
}

pub(crate) fn all_finite<'a, T: Real + 'a>(mut it: impl Iterator<Item = &'a T>) -> bool {
    it.all(|x| x.is_finite())
}

pub(crate) fn joint_index(i: usize) -> u8 {
    u8::try_from(i).unwrap_or(u8::MAX)
}
