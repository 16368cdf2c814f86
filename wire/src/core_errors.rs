//! The core's validation errors on the wire: [`WireChainError`] and [`WireInertiaError`]
//! mirror [`ChainError`] and [`InertiaError`] variant for variant, in the same order,
//! so a refusal names the same cause on both ends. They are the wire's own types: the
//! core's enums stay free to change, and these only grow at the end (append only; the
//! golden-byte tests pin their encoding). The conversions both ways are total and
//! exhaustive: a variant added to the core does not compile here until it is mapped.
//! Messages come from the core's `Display`, so the host prints what the core says.

use core::fmt;

use chasles_core::{ChainError, InertiaError};
use serde::{Deserialize, Serialize};

/// [`ChainError`] on the wire (inside [`ModelError::Chain`](crate::ModelError::Chain)).
/// `joint` is the zero-based joint index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WireChainError {
    /// [`ChainError::NonFinite`].
    NonFinite {
        /// The joint, or `None` for the home pose.
        joint: Option<u8>,
    },
    /// [`ChainError::AxisNotUnit`].
    AxisNotUnit {
        /// The joint.
        joint: u8,
    },
    /// [`ChainError::BadPrismatic`].
    BadPrismatic {
        /// The joint.
        joint: u8,
    },
    /// [`ChainError::HomeNotRigid`].
    HomeNotRigid,
    /// [`ChainError::LimitsOrder`].
    LimitsOrder {
        /// The joint.
        joint: u8,
    },
    /// [`ChainError::VelocityLimit`].
    VelocityLimit {
        /// The joint.
        joint: u8,
    },
    /// [`ChainError::TooManyJoints`].
    TooManyJoints,
    /// [`ChainError::AccelerationLimit`].
    AccelerationLimit {
        /// The joint.
        joint: u8,
    },
    /// [`ChainError::JerkLimit`].
    JerkLimit {
        /// The joint.
        joint: u8,
    },
    /// [`ChainError::TooFewJoints`].
    TooFewJoints {
        /// How many were added.
        found: u8,
    },
    /// [`ChainError::OutOfReach`].
    OutOfReach {
        /// The joint, or `None` for the home pose.
        joint: Option<u8>,
    },
}

impl From<ChainError> for WireChainError {
    fn from(e: ChainError) -> Self {
        match e {
            ChainError::NonFinite { joint } => Self::NonFinite { joint },
            ChainError::AxisNotUnit { joint } => Self::AxisNotUnit { joint },
            ChainError::BadPrismatic { joint } => Self::BadPrismatic { joint },
            ChainError::HomeNotRigid => Self::HomeNotRigid,
            ChainError::LimitsOrder { joint } => Self::LimitsOrder { joint },
            ChainError::VelocityLimit { joint } => Self::VelocityLimit { joint },
            ChainError::TooManyJoints => Self::TooManyJoints,
            ChainError::AccelerationLimit { joint } => Self::AccelerationLimit { joint },
            ChainError::JerkLimit { joint } => Self::JerkLimit { joint },
            ChainError::TooFewJoints { found } => Self::TooFewJoints { found },
            ChainError::OutOfReach { joint } => Self::OutOfReach { joint },
        }
    }
}

impl From<WireChainError> for ChainError {
    fn from(e: WireChainError) -> Self {
        use WireChainError as W;
        match e {
            W::NonFinite { joint } => Self::NonFinite { joint },
            W::AxisNotUnit { joint } => Self::AxisNotUnit { joint },
            W::BadPrismatic { joint } => Self::BadPrismatic { joint },
            W::HomeNotRigid => Self::HomeNotRigid,
            W::LimitsOrder { joint } => Self::LimitsOrder { joint },
            W::VelocityLimit { joint } => Self::VelocityLimit { joint },
            W::TooManyJoints => Self::TooManyJoints,
            W::AccelerationLimit { joint } => Self::AccelerationLimit { joint },
            W::JerkLimit { joint } => Self::JerkLimit { joint },
            W::TooFewJoints { found } => Self::TooFewJoints { found },
            W::OutOfReach { joint } => Self::OutOfReach { joint },
        }
    }
}

impl fmt::Display for WireChainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&ChainError::from(*self), f)
    }
}

/// [`InertiaError`] on the wire (inside
/// [`ModelError::Inertia`](crate::ModelError::Inertia)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WireInertiaError {
    /// [`InertiaError::NonFinite`].
    NonFinite,
    /// [`InertiaError::NegativeMass`].
    NegativeMass,
    /// [`InertiaError::NotSymmetric`].
    NotSymmetric,
    /// [`InertiaError::NotPositiveSemiDefinite`].
    NotPositiveSemiDefinite,
    /// [`InertiaError::TriangleInequality`].
    TriangleInequality,
}

impl From<InertiaError> for WireInertiaError {
    fn from(e: InertiaError) -> Self {
        match e {
            InertiaError::NonFinite => Self::NonFinite,
            InertiaError::NegativeMass => Self::NegativeMass,
            InertiaError::NotSymmetric => Self::NotSymmetric,
            InertiaError::NotPositiveSemiDefinite => Self::NotPositiveSemiDefinite,
            InertiaError::TriangleInequality => Self::TriangleInequality,
        }
    }
}

impl From<WireInertiaError> for InertiaError {
    fn from(e: WireInertiaError) -> Self {
        use WireInertiaError as W;
        match e {
            W::NonFinite => Self::NonFinite,
            W::NegativeMass => Self::NegativeMass,
            W::NotSymmetric => Self::NotSymmetric,
            W::NotPositiveSemiDefinite => Self::NotPositiveSemiDefinite,
            W::TriangleInequality => Self::TriangleInequality,
        }
    }
}

impl fmt::Display for WireInertiaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&InertiaError::from(*self), f)
    }
}
