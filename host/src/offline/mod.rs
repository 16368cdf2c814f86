//! The offline computations of the `chasles` tool (no device needed), as serialisable
//! reports whose JSON form is the contract of `docs/design.md` §7.
//!
//! Each function takes a [`UrdfChain`] and runtime-sized joint vectors, checks them, and
//! runs the core's fixed-size code through [`with_chain!`](crate::with_chain).
//! Jacobians are reported as 6 rows of `N` numbers, rows ordered `(v, ω)` — linear
//! first (`"twist_order": "v_w"`).
//!
//! One file per report: [`fk`](mod@fk) (forward kinematics and manipulability),
//! [`ik`](mod@ik) (closed-form and numeric inverse kinematics, and the nearest
//! solution for a move), [`dynamics`](mod@dynamics) (inverse dynamics at one state),
//! [`plan`](mod@plan) (a sampled joint move) and [`line`](mod@line) (a sampled
//! straight line); the joint-vector checks they share are here. Every item is
//! re-exported here, so callers name `offline::fk`, `offline::PlanError`, …

use chasles_core::nalgebra::SMatrix;

use crate::urdf::UrdfChain;

pub mod coupled;
pub mod dynamics;
pub mod fk;
pub mod ik;
pub mod ik_path;
pub mod line;
pub mod plan;
pub mod program;

pub use crate::any_chain::ik_family;
pub use dynamics::{dynamics, DynamicsInput, DynamicsReport, DynamicsRequestError};
pub use fk::{fk, ChainJoints, FkReport, ManipulabilityReport};
pub use ik::{
    ik, ik_constrained, ik_nearest, Constraint, IkReport, IkRequestError, Solver, IK_TOLERANCE,
};
pub use ik_path::{ik_path, IkPathError};
pub use line::{plan_line, LinePlan, LinePoint};
pub use plan::{plan_joints, JointPlan, PlanError, PlanSample, Sampling, MAX_SAMPLES};
pub use program::{plan_program, ProgramPlan, SegmentEnd, Waypoint, WaypointGoal};

/// The value of the `twist_order` key: twists and Jacobian rows are `(v, ω)`.
pub const TWIST_ORDER: &str = "v_w";

/// Why a joint vector does not fit a chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum JointsError {
    /// Not one value per joint.
    #[error("{found} joint values given, the chain has {expected} joints")]
    Count {
        /// The chain's joint count.
        expected: usize,
        /// The number of values given.
        found: usize,
    },
    /// A value is NaN or infinite.
    #[error("joint value {} is not finite", index + 1)]
    NonFinite {
        /// Zero-based index of the value.
        index: usize,
    },
}

/// Checks that `q` has one finite value per joint of `arm`.
///
/// # Errors
/// [`JointsError::Count`] or [`JointsError::NonFinite`].
pub fn check_joints(arm: &UrdfChain, q: &[f64]) -> Result<(), JointsError> {
    if q.len() != arm.dof() {
        return Err(JointsError::Count {
            expected: arm.dof(),
            found: q.len(),
        });
    }
    match q.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(JointsError::NonFinite { index }),
        None => Ok(()),
    }
}

/// The zero-based indices of the joints of `arm` whose value in `q` is outside its
/// position limits.
#[must_use]
pub fn outside_limits(arm: &UrdfChain, q: &[f64]) -> Vec<usize> {
    arm.chain
        .limits()
        .iter()
        .zip(q)
        .enumerate()
        .filter(|(_, (l, x))| !l.contains(**x))
        .map(|(i, _)| i)
        .collect()
}

/// A matrix as a vector of rows.
#[must_use]
pub fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

#[cfg(test)]
mod tests;
