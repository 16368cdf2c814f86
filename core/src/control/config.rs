//! Settings of the control laws, each with its defaults.

use super::nonneg;
use crate::scalar::{lit, Real};

/// Damped-least-squares settings. Units of the thresholds are those of the Jacobian's
/// singular values (metres per radian for the linear rows of a revolute arm).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct DlsConfig<T> {
    /// `ε`: damping starts when the estimated `σ_min` falls below this.
    pub sigma_threshold: T,
    /// `λ_max`: the damping at `σ_min = 0`. Zero disables damping (plain
    /// pseudo-inverse; a singular Jacobian then gives [`ControlError::Singular`](super::ControlError::Singular)).
    pub max_damping: T,
    /// Inverse-iteration steps for the `σ_min` estimate (1–8 are useful; default 3).
    pub iterations: u8,
}

impl<T: Real> Default for DlsConfig<T> {
    fn default() -> Self {
        Self {
            sigma_threshold: lit(0.05),
            max_damping: lit(0.05),
            iterations: 3,
        }
    }
}

impl<T: Real> DlsConfig<T> {
    pub(crate) fn valid(&self) -> bool {
        nonneg(self.sigma_threshold) && nonneg(self.max_damping)
    }
}

/// Settings shared by all laws for the limit handling of [`apply_limits`](super::apply_limits).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct LimitConfig<T> {
    /// Look-ahead time `h` in seconds (0 = off): speeds are also bounded so that
    /// `θ + h θ̇` stays within the position limits (typically one control period). This
    /// bound joins the velocity limits in the common scale factor.
    pub lookahead: T,
    /// For the Jacobian-based laws: when a joint is blocked at a position limit, solve
    /// once more with its column removed so the remaining joints compensate.
    pub resolve_blocked: bool,
}

impl<T: Real> Default for LimitConfig<T> {
    fn default() -> Self {
        Self {
            lookahead: T::zero(),
            resolve_blocked: true,
        }
    }
}

/// Settings of [`pose_law`](super::pose_law), for either [`PoseLaw`](super::PoseLaw)
/// (`θ̇ = J_b⁺ K V_b` or `θ̇ = J_bᵀ K V_b`): the gains `K`, the damped least squares
/// and the limit handling.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct PoseLawConfig<T> {
    /// Gain on the linear part of the body twist error (1/s for the resolved-rate law).
    /// Keep equal to `angular_gain` for straight-line (screw) convergence.
    pub linear_gain: T,
    /// Gain on the angular part of the body twist error (1/s for the resolved-rate law).
    pub angular_gain: T,
    /// Damped least squares. The transpose law needs no inverse: it uses only
    /// `iterations`, for the `σ_min` estimate reported in the diagnostics.
    pub dls: DlsConfig<T>,
    /// Limit handling (`resolve_blocked` is not used by the transpose law).
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for PoseLawConfig<T> {
    fn default() -> Self {
        Self {
            linear_gain: T::one(),
            angular_gain: T::one(),
            dls: DlsConfig::default(),
            limits: LimitConfig::default(),
        }
    }
}

impl<T: Real> PoseLawConfig<T> {
    /// Whether both gains are finite and non-negative.
    pub(crate) fn gains_valid(&self) -> bool {
        nonneg(self.linear_gain) && nonneg(self.angular_gain)
    }
}

/// Settings of [`jog`](super::jog).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct JogConfig<T> {
    /// Damped least squares.
    pub dls: DlsConfig<T>,
    /// Limit handling.
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for JogConfig<T> {
    fn default() -> Self {
        Self {
            dls: DlsConfig::default(),
            limits: LimitConfig::default(),
        }
    }
}

/// Settings of [`joint_p`](super::joint_p).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct JointPConfig<T> {
    /// Proportional gain (1/s).
    pub gain: T,
    /// Limit handling (`resolve_blocked` is not used).
    pub limits: LimitConfig<T>,
}

impl<T: Real> Default for JointPConfig<T> {
    fn default() -> Self {
        Self {
            gain: T::one(),
            limits: LimitConfig::default(),
        }
    }
}
