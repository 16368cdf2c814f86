//! Error enums of the core: small, `Copy`, one variant per cause, no strings.

use core::fmt;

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

/// Why a kinematic chain (screw axes, home pose, limits) is invalid. `joint` is the
/// zero-based joint index. On the wire inside
/// [`ModelError::Chain`](crate::wire::ModelError::Chain): variants are append only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum ChainError {
    /// A screw, home-pose or limit entry is NaN (or an infinite screw/home entry).
    NonFinite {
        /// The joint, or `None` for the home pose.
        joint: Option<u8>,
    },
    /// A revolute joint's rotation axis is not of unit length.
    AxisNotUnit {
        /// The joint.
        joint: u8,
    },
    /// A prismatic joint has a rotational part, or its direction is not unit length.
    BadPrismatic {
        /// The joint.
        joint: u8,
    },
    /// The home pose's rotation is not a rotation matrix.
    HomeNotRigid,
    /// A joint's lower position limit is above its upper limit.
    LimitsOrder {
        /// The joint.
        joint: u8,
    },
    /// A joint's velocity limit is not positive.
    VelocityLimit {
        /// The joint.
        joint: u8,
    },
    /// More joints were added than the chain's fixed size `N`.
    TooManyJoints,
    /// A joint's acceleration limit is not positive.
    AccelerationLimit {
        /// The joint.
        joint: u8,
    },
    /// A joint's jerk limit is not positive.
    JerkLimit {
        /// The joint.
        joint: u8,
    },
    /// Fewer joints were added than the chain's fixed size `N`.
    TooFewJoints {
        /// How many were added.
        found: u8,
    },
    /// A joint axis (a revolute screw's moment `‖v‖`) or the home position lies farther
    /// than [`MAX_REACH`](crate::chain::MAX_REACH) from the base: no arm's geometry, and
    /// beyond it `f32` kinematics lose the precision the controller needs.
    OutOfReach {
        /// The joint, or `None` for the home pose.
        joint: Option<u8>,
    },
}

impl fmt::Display for ChainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { joint: Some(j) } => write!(f, "joint {j} has a non-finite value"),
            Self::NonFinite { joint: None } => f.write_str("home pose has a non-finite value"),
            Self::AxisNotUnit { joint } => {
                write!(f, "joint {joint}: rotation axis is not unit length")
            }
            Self::BadPrismatic { joint } => {
                write!(f, "joint {joint}: prismatic screw must be (unit v, 0)")
            }
            Self::HomeNotRigid => f.write_str("home pose rotation is not a rotation matrix"),
            Self::LimitsOrder { joint } => {
                write!(f, "joint {joint}: lower limit above upper limit")
            }
            Self::VelocityLimit { joint } => {
                write!(f, "joint {joint}: velocity limit must be positive")
            }
            Self::AccelerationLimit { joint } => {
                write!(f, "joint {joint}: acceleration limit must be positive")
            }
            Self::JerkLimit { joint } => write!(f, "joint {joint}: jerk limit must be positive"),
            Self::TooManyJoints => f.write_str("more joints than the chain's size"),
            Self::TooFewJoints { found } => write!(f, "only {found} joints for the chain's size"),
            Self::OutOfReach { joint: Some(j) } => {
                write!(f, "joint {j}'s axis lies farther than 100 m from the base")
            }
            Self::OutOfReach { joint: None } => {
                f.write_str("the home position lies farther than 100 m from the base")
            }
        }
    }
}

impl core::error::Error for ChainError {}

/// Why the ZYZ analytical Jacobian does not exist at a configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum AnalyticError {
    /// `sin β ≈ 0`: the ZYZ rate map `T(φ)` is singular (representation singularity).
    EulerSingular,
}

impl fmt::Display for AnalyticError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EulerSingular => f.write_str("ZYZ Euler rate map is singular (sin beta = 0)"),
        }
    }
}

impl core::error::Error for AnalyticError {}
