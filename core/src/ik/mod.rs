//! Inverse kinematics: the Paden–Kahan [`subproblems`], closed-form solvers returning
//! all solutions for the common 6R families ([`analytic`]), and a numeric
//! box-constrained Levenberg–Marquardt solver for any chain ([`numeric`]), and the
//! same solver for partial goals ([`weighted`]: per-axis weights, position only, a
//! tool axis along a direction) that arms with fewer than six joints can meet.
//!
//! Targets are tool poses `g_d` (tool to base). Use [`AnalyticIk::new`] once per chain
//! to classify it; a chain it rejects with [`IkError::NotClosedForm`] is solved with
//! [`solve_numeric`].

use core::fmt;

pub mod analytic;
mod box_lsq;
pub mod numeric;
pub mod subproblems;
mod trig;
pub mod weighted;

pub use analytic::{solve_analytic, AnalyticIk, AnalyticSolutions, Classification, Family};
pub use numeric::{solve_numeric, solve_numeric_on, IkModel, NumericConfig, NumericSolution};
pub use weighted::{solve_weighted, solve_weighted_on, IkGoal};

/// Why an inverse-kinematics request could not be answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum IkError {
    /// The chain's geometry fits no closed-form family (use the numeric solver).
    NotClosedForm,
    /// A joint is prismatic or helical; the closed-form solvers need 6 revolute joints.
    NotRevolute,
    /// The target pose has a NaN or infinite entry.
    NonFiniteTarget,
    /// A seed has a NaN or infinite entry.
    NonFiniteSeed,
    /// A tolerance, step or damping setting is not positive and finite.
    InvalidConfig,
    /// A weight of a weighted goal is negative or not finite, or all six are zero.
    InvalidWeights,
    /// The tool axis or the direction of an axis goal is zero.
    ZeroAxis,
}

impl fmt::Display for IkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NotClosedForm => "chain geometry is not solvable in closed form",
            Self::NotRevolute => "closed-form IK needs six revolute joints with zero pitch",
            Self::NonFiniteTarget => "target pose is not finite",
            Self::NonFiniteSeed => "seed configuration is not finite",
            Self::InvalidConfig => "IK configuration has a non-positive or non-finite value",
            Self::InvalidWeights => "IK weights must be finite and >= 0, and not all zero",
            Self::ZeroAxis => "IK tool axis or direction is zero",
        })
    }
}

impl core::error::Error for IkError {}
