//! The offline reports of a chain with coupled (mimic) joints, in its independent
//! coordinates: forward kinematics (the Jacobians' columns are the coordinates'),
//! numeric inverse kinematics within the coordinates' limits (the core's solvers on the
//! coupled model), and inverse dynamics (`Cᵀ τ` of the full chain's RNEA). The reports
//! are those of an ordinary chain, `joint_names` naming the coordinates.

use chasles_core::coupling::JointDrive;
use chasles_core::{
    solve_numeric_on, solve_weighted_on, Chain, IkGoal, IkModel, Jacobian, JointLimits, Joints,
    Pose,
};

use super::fk::{ChainJoints, FkReport, ManipulabilityReport};
use super::ik::{
    goal_error, numeric_config, numeric_solution_report, partial_goal, Constraint, IkReport,
    IkRequestError, GOAL_RESTARTS,
};
use super::{DynamicsInput, DynamicsReport, DynamicsRequestError, JointsError};
use crate::urdf::{CoupledArm, CoupledDynamics};
use crate::with_chain;

/// Checks that `x` has one finite value per coordinate of `arm`.
///
/// # Errors
/// [`JointsError::Count`] or [`JointsError::NonFinite`].
pub fn check_coordinates(arm: &CoupledArm, x: &[f64]) -> Result<(), JointsError> {
    if x.len() != arm.dof() {
        return Err(JointsError::Count {
            expected: arm.dof(),
            found: x.len(),
        });
    }
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(JointsError::NonFinite { index }),
        None => Ok(()),
    }
}

/// Forward kinematics of `arm` at coordinates `x`: the pose of the chain at the joints
/// they stand for, the Jacobians in the coordinates (`J C`), and the manipulability of
/// the coordinates' body Jacobian.
///
/// # Errors
/// [`JointsError`] when `x` does not fit the coordinates.
pub fn fk(arm: &CoupledArm, x: &[f64]) -> Result<FkReport, JointsError> {
    check_coordinates(arm, x)?;
    let q = arm.joint_positions(x);
    let mut r = super::fk(&arm.joints, &q)?;
    r.chain_joints = Some(ChainJoints {
        names: arm.joints.joint_names.clone(),
        q,
    });
    r.jacobian_space = arm.coordinate_rows(&r.jacobian_space);
    r.jacobian_body = arm.coordinate_rows(&r.jacobian_body);
    r.jacobian_base = arm.coordinate_rows(&r.jacobian_base);
    r.joint_names.clone_from(&arm.coordinate_names);
    r.manipulability = manipulability(&r.jacobian_body);
    Ok(r)
}

fn manipulability_n<const N: usize>(rows: &[Vec<f64>]) -> ManipulabilityReport {
    let j = Jacobian::<f64, N>::from_fn(|r, c| rows[r][c]);
    let m = chasles_core::Manipulability::of(&j);
    ManipulabilityReport {
        jacobian: "body",
        singular_values: m.singular_values.as_slice().to_vec(),
        sigma_min: m.sigma_min,
        inverse_condition: m.inverse_condition,
        yoshikawa: m.yoshikawa,
    }
}

/// The measures of [`ManipulabilityReport`] for a body Jacobian given as 6 rows.
fn manipulability(rows: &[Vec<f64>]) -> ManipulabilityReport {
    match rows.first().map_or(0, Vec::len) {
        1 => manipulability_n::<1>(rows),
        2 => manipulability_n::<2>(rows),
        3 => manipulability_n::<3>(rows),
        4 => manipulability_n::<4>(rows),
        5 => manipulability_n::<5>(rows),
        6 => manipulability_n::<6>(rows),
        7 => manipulability_n::<7>(rows),
        _ => manipulability_n::<8>(rows),
    }
}

/// The coupled chain as the core's numeric solvers see it, with `N` fixed.
struct Model<'a, const N: usize> {
    arm: &'a CoupledArm,
    limits: [JointLimits<f64>; N],
    wraps: [bool; N],
}

fn pose_jacobian<const M: usize, const N: usize>(
    c: &Chain<f64, M>,
    drives: &[JointDrive<f64>],
    x: &Joints<f64, N>,
) -> (Pose<f64>, Jacobian<f64, N>) {
    let q = Joints::<f64, M>::from_fn(|j, _| {
        let d = &drives[j];
        d.position(x[usize::from(d.coordinate)])
    });
    let k = c.kinematics(&q);
    let mut out = Jacobian::<f64, N>::zeros();
    for (i, d) in drives.iter().enumerate() {
        for r in 0..6 {
            out[(r, usize::from(d.coordinate))] += d.multiplier * k.jacobian_body[(r, i)];
        }
    }
    (k.pose, out)
}

impl<const N: usize> IkModel<f64, N> for Model<'_, N> {
    fn coordinate_limits(&self) -> &[JointLimits<f64>; N] {
        &self.limits
    }

    fn turns_modulo_2pi(&self, i: usize) -> bool {
        self.wraps.get(i).copied().unwrap_or(false)
    }

    fn pose_jacobian_body(&self, x: &Joints<f64, N>) -> (Pose<f64>, Jacobian<f64, N>) {
        with_chain!(&self.arm.joints.chain, c => pose_jacobian(c, &self.arm.drives, x))
    }
}

/// Restarts for a whole pose on a coupled chain: its coordinates rarely reach every
/// pose, and no closed form covers it.
const POSE_RESTARTS: u8 = 24;

fn ik_n<const N: usize>(
    arm: &CoupledArm,
    goal: Option<&IkGoal<f64>>,
    target: &Pose<f64>,
    seed: Option<&[f64]>,
    tolerance: [f64; 2],
) -> Result<IkReport, IkRequestError> {
    let model = Model::<N> {
        arm,
        limits: core::array::from_fn(|i| arm.limits[i]),
        wraps: core::array::from_fn(|i| arm.turns_modulo_2pi(i)),
    };
    let seeds: Vec<Joints<f64, N>> = seed.map(Joints::from_column_slice).into_iter().collect();
    let mut cfg = numeric_config();
    let s = match goal {
        None => {
            cfg.restarts = POSE_RESTARTS;
            solve_numeric_on(&model, target, &seeds, &cfg).map_err(IkRequestError::Solver)?
        }
        Some(goal) => {
            cfg.restarts = GOAL_RESTARTS;
            [cfg.position_tolerance, cfg.orientation_tolerance] = tolerance;
            solve_weighted_on(&model, goal, &seeds, &cfg).map_err(goal_error)?
        }
    };
    let mut report = numeric_solution_report(&s);
    report.joint_names.clone_from(&arm.coordinate_names);
    Ok(report)
}

/// Numeric inverse kinematics of `arm` in its coordinates for `target` under
/// `constraint` (the core's solvers on the coupled model, within the coordinates'
/// limits, so every joint stays within its own): as
/// [`ik_constrained`](fn@super::ik_constrained) with [`Solver::Numeric`](super::Solver),
/// a whole pose solved to [`IK_TOLERANCE`](super::IK_TOLERANCE) with restarts.
///
/// # Errors
/// [`IkRequestError::Seed`] for a seed that does not fit the coordinates,
/// [`IkRequestError::Goal`] for unusable weights or a zero axis,
/// [`IkRequestError::Solver`] for a bad tolerance.
pub fn ik(
    arm: &CoupledArm,
    target: &Pose<f64>,
    constraint: &Constraint,
    seed: Option<&[f64]>,
    tolerance: [f64; 2],
) -> Result<IkReport, IkRequestError> {
    if let Some(s) = seed {
        check_coordinates(arm, s).map_err(IkRequestError::Seed)?;
    }
    let (goal, weights, axes) = partial_goal(constraint, target)?;
    let g = goal.as_ref();
    let mut r = match arm.dof() {
        1 => ik_n::<1>(arm, g, target, seed, tolerance),
        2 => ik_n::<2>(arm, g, target, seed, tolerance),
        3 => ik_n::<3>(arm, g, target, seed, tolerance),
        4 => ik_n::<4>(arm, g, target, seed, tolerance),
        5 => ik_n::<5>(arm, g, target, seed, tolerance),
        6 => ik_n::<6>(arm, g, target, seed, tolerance),
        7 => ik_n::<7>(arm, g, target, seed, tolerance),
        _ => ik_n::<8>(arm, g, target, seed, tolerance),
    }?;
    r.constraint = constraint.name();
    r.weights = weights;
    r.tool_axis = axes.map(|a| a.0);
    r.axis = axes.map(|a| a.1);
    Ok(r)
}

/// Inverse dynamics of `d` in its coordinates: the full chain's at `q = C x + b`,
/// `q̇ = C ẋ`, `q̈ = C ẍ`, mapped back by `Cᵀ` (torques, gravity, Coriolis) and
/// `Cᵀ M C` (the mass matrix). `input`'s vectors are one value per coordinate.
///
/// # Errors
/// As [`dynamics`](fn@super::dynamics), the counts against the coordinates.
pub fn dynamics(
    d: &CoupledDynamics,
    input: &DynamicsInput<'_>,
) -> Result<DynamicsReport, DynamicsRequestError> {
    let arm = &d.arm;
    let check = |which, x: Option<&[f64]>| match x {
        Some(x) => {
            check_coordinates(arm, x).map_err(|error| DynamicsRequestError::Joints { which, error })
        }
        None => Ok(()),
    };
    check("q", Some(input.q))?;
    check("qd", input.qd)?;
    check("qdd", input.qdd)?;
    let q = arm.joint_positions(input.q);
    let qd = input.qd.map(|v| arm.joint_rates(v));
    let qdd = input.qdd.map(|v| arm.joint_rates(v));
    let full = DynamicsInput {
        q: &q,
        qd: qd.as_deref(),
        qdd: qdd.as_deref(),
        gravity: input.gravity,
        wrench: input.wrench,
    };
    let mut r = super::dynamics(&d.dynamics, &full)?;
    r.tau = arm.coordinate_forces(&r.tau);
    r.gravity_torque = arm.coordinate_forces(&r.gravity_torque);
    r.coriolis = arm.coordinate_forces(&r.coriolis);
    r.mass_matrix = arm.coordinate_mass_matrix(&r.mass_matrix);
    r.joint_names.clone_from(&arm.coordinate_names);
    Ok(r)
}
