//! Inverse kinematics: closed form or numeric, and the solution nearest a move's start.

use chasles_core::{
    solve_numeric, solve_weighted, AnalyticIk, Chain, IkError, IkGoal, Joints, NumericConfig,
    NumericSolution, Pose, Vec3,
};
use serde::Serialize;

use super::{check_joints, JointsError};
use crate::any_chain::{family_name, AnyChain};
use crate::urdf::UrdfChain;
use crate::with_chain;

/// Which inverse-kinematics solver to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Solver {
    /// Closed form when the chain allows it, numeric otherwise (and numeric when the
    /// closed form finds no exact solution within the joint limits).
    #[default]
    Auto,
    /// Levenberg–Marquardt within the joint limits, from the seed (or the zero
    /// configuration clamped into the limits) and then deterministic restarts.
    Numeric,
    /// Closed form (Paden–Kahan) only, all solutions; the chain must be one of the
    /// supported 6R families.
    Analytic,
}

/// Why an inverse-kinematics request could not be answered (an unreachable target is
/// not an error: it is a report with `converged: false`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum IkRequestError {
    /// The seed does not fit the chain.
    #[error("seed: {0}")]
    Seed(JointsError),
    /// [`Solver::Analytic`] on a chain that has not six joints.
    #[error("closed-form IK needs 6 joints, the chain has {dof}")]
    AnalyticDof {
        /// The chain's joint count.
        dof: usize,
    },
    /// [`Solver::Analytic`] on a chain the closed-form solvers do not cover.
    #[error("{0}")]
    NotClosedForm(IkError),
    /// [`Solver::Analytic`] for a partial goal (the closed form solves whole poses).
    #[error("the closed-form solver solves whole poses, not a {constraint} goal")]
    AnalyticPartial {
        /// The goal's [`Constraint::name`].
        constraint: &'static str,
    },
    /// A partial goal that cannot be solved for: weights negative, not finite or all
    /// zero, a zero axis, or a non-finite target.
    #[error("IK goal: {0}")]
    Goal(IkError),
    /// The core's solver failed (a bad setting or a non-finite value).
    #[error("IK solver failed: {0}")]
    Solver(IkError),
}

/// The result of an inverse-kinematics request. The first five fields are the
/// required keys of `chasles ik --json`; the others are additions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IkReport {
    /// Joint vectors reaching the target within tolerance, each one value per joint
    /// (all closed-form solutions within the limits; one for the numeric solver).
    /// Empty when the target was not reached.
    pub solutions: Vec<Vec<f64>>,
    /// Whether at least one solution reaches the target within tolerance.
    pub converged: bool,
    /// Numeric-solver iterations used over all starts (0 for a closed-form answer).
    pub iterations: u32,
    /// `‖p_d − p(θ)‖` (m): the largest over `solutions`, or that of `closest` when
    /// there is no solution.
    pub position_error: f64,
    /// Rotation angle of `R(θ)ᵀ R_d` (rad), as `position_error`.
    pub orientation_error: f64,
    /// `"analytic"`, `"numeric"`, or `"analytic+numeric"` (closed form found nothing
    /// within the limits; the numeric solver was run from its branches).
    pub solver: &'static str,
    /// The closed-form family when the analytic solver ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub family: Option<&'static str>,
    /// The movable joints, in the order of each solution's values.
    pub joint_names: Vec<String>,
    /// When `converged` is false: the closest configuration found, whose residuals
    /// `position_error` and `orientation_error` are.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub closest: Option<Vec<f64>>,
    /// What was solved for ([`Constraint::name`]): `"pose"`, `"position-only"`,
    /// `"weights"` or `"axis"`. For a partial goal, `position_error` and
    /// `orientation_error` are that goal's errors (over the weighted axes; for
    /// `"axis"`, the angle between the tool axis and the direction).
    pub constraint: &'static str,
    /// The weights on `(x, y, z, rx, ry, rz)` of a `"weights"` or `"position-only"` goal.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub weights: Option<[f64; 6]>,
    /// The tool-frame axis of an `"axis"` goal (unit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tool_axis: Option<[f64; 3]>,
    /// The base-frame direction of an `"axis"` goal (unit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
}

/// What an IK request solves for: the whole pose, or a partial goal that arms with
/// fewer than six joints can meet (the core's [`solve_weighted`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Constraint {
    /// The whole tool pose.
    #[default]
    Pose,
    /// The tool frame's origin only (weights `1, 1, 1, 0, 0, 0`).
    PositionOnly,
    /// Per-axis weights on the base-aligned error `(x, y, z, rx, ry, rz)`: each finite
    /// and `>= 0`, not all zero.
    Weights([f64; 6]),
    /// The tool frame's origin, and the tool-frame axis `tool_axis` along the
    /// base-frame `direction`; rotation about it free. Neither need be unit.
    Axis {
        /// The tool-frame axis (the tool's z axis: `[0, 0, 1]`).
        tool_axis: [f64; 3],
        /// The base-frame direction it must point along.
        direction: [f64; 3],
    },
}

impl Constraint {
    /// `"pose"`, `"position-only"`, `"weights"` or `"axis"`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Pose => "pose",
            Self::PositionOnly => "position-only",
            Self::Weights(_) => "weights",
            Self::Axis { .. } => "axis",
        }
    }
}

/// Tolerance (m and rad) for a configuration to count as reaching the target: the
/// numeric solver's stopping tolerance, and the check every closed-form solution
/// passes (one that misses it is polished by a few Newton steps first).
pub const IK_TOLERANCE: f64 = 1e-9;
/// Pseudo-random restarts of the numeric solver after the seeds.
const RESTARTS: u8 = 24;

fn residuals<const N: usize>(
    c: &Chain<f64, N>,
    q: &Joints<f64, N>,
    target: &Pose<f64>,
) -> (f64, f64) {
    c.fk(q).error_to(target)
}

/// `q` moved by multiples of 2π into the limits of revolute joints, if possible.
fn fit_limits<const N: usize>(c: &Chain<f64, N>, q: &Joints<f64, N>) -> Option<Joints<f64, N>> {
    let mut out = *q;
    for (i, (x, l)) in out.iter_mut().zip(c.limits()).enumerate() {
        if l.contains(*x) {
            continue;
        }
        if !c.turns_modulo_2pi(i) {
            return None;
        }
        let tau = std::f64::consts::TAU;
        *x = [*x - tau, *x + tau].into_iter().find(|y| l.contains(*y))?;
    }
    Some(out)
}

pub(super) fn numeric_config() -> NumericConfig<f64> {
    let mut cfg = NumericConfig::default();
    cfg.position_tolerance = IK_TOLERANCE;
    cfg.orientation_tolerance = IK_TOLERANCE;
    cfg.restarts = RESTARTS;
    cfg
}

fn numeric_report<const N: usize>(
    c: &Chain<f64, N>,
    target: &Pose<f64>,
    seeds: &[Joints<f64, N>],
) -> Result<IkReport, IkRequestError> {
    let s = solve_numeric(c, target, seeds, &numeric_config()).map_err(IkRequestError::Solver)?;
    Ok(numeric_solution_report(&s))
}

/// Closed-form IK of a 6-joint chain; `Ok(None)` when the chain is not of a supported
/// family.
fn analytic_report(
    c: &Chain<f64, 6>,
    target: &Pose<f64>,
    seed: Option<&Joints<f64, 6>>,
    fallback: bool,
) -> Result<Result<IkReport, IkError>, IkRequestError> {
    let ik = match AnalyticIk::new(c) {
        Ok(ik) => ik,
        Err(e @ (IkError::NotClosedForm | IkError::NotRevolute)) => return Ok(Err(e)),
        Err(e) => return Err(IkRequestError::Solver(e)),
    };
    let family = Some(family_name(ik.classification().family));
    let sols = crate::accel::solve_analytic(&ik, target).map_err(IkRequestError::Solver)?;
    let mut found: Vec<(Joints<f64, 6>, f64, f64)> = Vec::new();
    let mut iterations = 0;
    // The closest rejected branch, for the report when nothing is accepted: within the
    // limits if any is, then by residual.
    let mut closest: Option<(bool, Joints<f64, 6>, f64, f64)> = None;
    for (i, raw) in sols.as_slice().iter().enumerate() {
        let fitted = fit_limits(c, raw);
        let mut q = fitted.unwrap_or(*raw);
        let (mut p, mut o) = residuals(c, &q, target);
        if fitted.is_some() && sols.is_exact(i) && (p > IK_TOLERANCE || o > IK_TOLERANCE) {
            // Rounding near a singularity: a few local steps from the branch (no
            // restart, which could land on another branch).
            let mut cfg = numeric_config();
            cfg.restarts = 0;
            cfg.restart_stalled = false;
            if let Ok(s) = solve_numeric(c, target, &[q], &cfg) {
                iterations += s.iterations;
                if s.converged {
                    (q, p, o) = (s.q, s.position_error, s.orientation_error);
                }
            }
        }
        let within = fitted.is_some();
        if within && p <= IK_TOLERANCE && o <= IK_TOLERANCE {
            if !found.iter().any(|(f, _, _)| (f - q).amax() < 1e-9) {
                found.push((q, p, o));
            }
        } else if closest
            .as_ref()
            .is_none_or(|(cw, _, cp, co)| (within, -(p + o)) > (*cw, -(cp + co)))
        {
            closest = Some((within, q, p, o));
        }
    }
    if found.is_empty() && fallback {
        // Nothing within the limits: the numeric solver, from the branches (clamped).
        let seeds: Vec<Joints<f64, 6>> = seed
            .into_iter()
            .copied()
            .chain(sols.as_slice().iter().copied())
            .collect();
        let mut r = numeric_report(c, target, &seeds)?;
        r.solver = "analytic+numeric";
        r.family = family;
        r.iterations += iterations;
        return Ok(Ok(r));
    }
    if let Some(s) = seed {
        found.sort_by(|a, b| (a.0 - s).norm().total_cmp(&(b.0 - s).norm()));
    }
    let converged = !found.is_empty();
    let (pe, oe) = match (&closest, converged) {
        (_, true) => found.iter().fold((0.0f64, 0.0f64), |(p, o), (_, fp, fo)| {
            (p.max(*fp), o.max(*fo))
        }),
        (Some((_, _, p, o)), false) => (*p, *o),
        // No branch at all (the solver always returns some): the home configuration.
        (None, false) => residuals(c, &Joints::zeros(), target),
    };
    Ok(Ok(IkReport {
        solutions: found
            .iter()
            .map(|(q, _, _)| q.iter().copied().collect())
            .collect(),
        converged,
        iterations,
        position_error: pe,
        orientation_error: oe,
        solver: "analytic",
        family,
        joint_names: Vec::new(),
        closest: if converged {
            None
        } else {
            closest.map(|(_, q, _, _)| q.iter().copied().collect())
        },
        constraint: "pose",
        weights: None,
        tool_axis: None,
        axis: None,
    }))
}

fn numeric_n<const N: usize>(
    c: &Chain<f64, N>,
    target: &Pose<f64>,
    seed: Option<&[f64]>,
) -> Result<IkReport, IkRequestError> {
    let seeds: Vec<Joints<f64, N>> = seed.map(Joints::from_column_slice).into_iter().collect();
    numeric_report(c, target, &seeds)
}

/// Inverse kinematics of `arm` for the tool pose `target` (tool to base).
///
/// [`Solver::Auto`] uses the closed form for a 6R chain of a supported family and falls
/// back to the numeric solver when the closed form has no exact solution within the
/// joint limits; the numeric solver for any other chain. Without `seed` the numeric
/// solver starts from the zero configuration clamped into the limits, then makes
/// deterministic pseudo-random restarts inside them. With a seed, closed-form
/// solutions are listed nearest to it first.
///
/// # Errors
/// [`IkRequestError::Seed`] for a seed that does not fit the chain;
/// [`IkRequestError::AnalyticDof`] / [`IkRequestError::NotClosedForm`] for
/// [`Solver::Analytic`] on a chain without a closed form; [`IkRequestError::Solver`]
/// if the core's solver rejects its input. An unreachable pose is not an error.
pub fn ik(
    arm: &UrdfChain,
    target: &Pose<f64>,
    seed: Option<&[f64]>,
    solver: Solver,
) -> Result<IkReport, IkRequestError> {
    if let Some(s) = seed {
        check_joints(arm, s).map_err(IkRequestError::Seed)?;
    }
    let mut report = match (&arm.chain, solver) {
        (AnyChain::C6(c), Solver::Auto | Solver::Analytic) => {
            let seed6 = seed.map(Joints::<f64, 6>::from_column_slice);
            match analytic_report(c, target, seed6.as_ref(), solver == Solver::Auto)? {
                Ok(r) => r,
                Err(e) if solver == Solver::Analytic => {
                    return Err(IkRequestError::NotClosedForm(e))
                }
                Err(_) => numeric_n(c, target, seed)?,
            }
        }
        (_, Solver::Analytic) => {
            return Err(IkRequestError::AnalyticDof { dof: arm.dof() });
        }
        (chain, _) => with_chain!(chain, c => numeric_n(c, target, seed))?,
    };
    report.joint_names.clone_from(&arm.joint_names);
    Ok(report)
}

/// Restarts of the numeric solver for a partial goal. An axis goal on a 5-joint arm
/// is square (five equations): its few solutions can have small basins. On random
/// 4- and 5-joint chains every reachable target of 20,000 converged with this many
/// (one did not with 24); most converge from the first start.
pub(super) const GOAL_RESTARTS: u8 = 49;

/// The report of a numeric solution (a whole pose; no joint names yet).
pub(super) fn numeric_solution_report<const N: usize>(s: &NumericSolution<f64, N>) -> IkReport {
    let q: Vec<f64> = s.q.iter().copied().collect();
    IkReport {
        solutions: if s.converged {
            vec![q.clone()]
        } else {
            Vec::new()
        },
        converged: s.converged,
        iterations: s.iterations,
        position_error: s.position_error,
        orientation_error: s.orientation_error,
        solver: "numeric",
        family: None,
        joint_names: Vec::new(),
        closest: (!s.converged).then_some(q),
        constraint: "pose",
        weights: None,
        tool_axis: None,
        axis: None,
    }
}

/// A weighted solve's error: the goal's fault, or the solver's.
pub(super) fn goal_error(e: IkError) -> IkRequestError {
    match e {
        IkError::InvalidWeights | IkError::ZeroAxis | IkError::NonFiniteTarget => {
            IkRequestError::Goal(e)
        }
        e => IkRequestError::Solver(e),
    }
}

/// The solver's goal for a partial `constraint` on `target` (`None` for a whole
/// pose), with the weights and the `(tool axis, direction)` the report names.
///
/// # Errors
/// [`IkRequestError::Goal`] for a zero axis.
pub(super) fn partial_goal(
    constraint: &Constraint,
    target: &Pose<f64>,
) -> Result<PartialGoal, IkRequestError> {
    Ok(match *constraint {
        Constraint::Pose => (None, None, None),
        Constraint::PositionOnly => {
            let w = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
            (Some(IkGoal::weighted(*target, w)), Some(w), None)
        }
        Constraint::Weights(w) => (Some(IkGoal::weighted(*target, w)), Some(w), None),
        Constraint::Axis {
            tool_axis,
            direction,
        } => {
            let (Some(t), Some(d)) = (unit3(tool_axis), unit3(direction)) else {
                return Err(IkRequestError::Goal(IkError::ZeroAxis));
            };
            let goal = IkGoal::Axis {
                position: target.translation,
                tool_axis: Vec3::from(t),
                direction: Vec3::from(d),
            };
            (Some(goal), None, Some((t, d)))
        }
    })
}

/// What [`partial_goal`] gives: the goal, its weights, its axes.
pub(super) type PartialGoal = (
    Option<IkGoal<f64>>,
    Option<[f64; 6]>,
    Option<([f64; 3], [f64; 3])>,
);

fn unit3(v: [f64; 3]) -> Option<[f64; 3]> {
    let v = Vec3::from(v);
    let m = v.amax();
    (m.is_finite() && m > 0.0).then(|| {
        let s = v / m;
        (s / s.norm()).into()
    })
}

fn goal_n<const N: usize>(
    c: &Chain<f64, N>,
    goal: &IkGoal<f64>,
    seed: Option<&[f64]>,
    tolerance: [f64; 2],
    local: bool,
) -> Result<IkReport, IkRequestError> {
    let seeds: Vec<Joints<f64, N>> = seed.map(Joints::from_column_slice).into_iter().collect();
    let mut cfg = numeric_config();
    cfg.restarts = GOAL_RESTARTS;
    if local {
        cfg.restarts = 0;
        cfg.restart_stalled = false;
    }
    [cfg.position_tolerance, cfg.orientation_tolerance] = tolerance;
    let s = solve_weighted(c, goal, &seeds, &cfg).map_err(goal_error)?;
    Ok(numeric_solution_report(&s))
}

/// Inverse kinematics of `arm` for `target` under `constraint`: [`ik`] for
/// [`Constraint::Pose`], otherwise the core's numeric [`solve_weighted`] (within the
/// joint limits, from `seed` and then deterministic restarts). For
/// [`Constraint::Axis`] only `target`'s translation is used; for
/// [`Constraint::PositionOnly`] its rotation is unused. [`Solver::Auto`] and
/// [`Solver::Numeric`] are the same for a partial goal. `tolerance` (m, rad) is the
/// convergence test of a partial goal ([`IK_TOLERANCE`] for both is the default of
/// `chasles ik`); a whole pose is always solved to [`IK_TOLERANCE`].
///
/// # Errors
/// As [`ik`]; [`IkRequestError::AnalyticPartial`] for [`Solver::Analytic`] with a
/// partial goal; [`IkRequestError::Goal`] for unusable weights or a zero axis;
/// [`IkRequestError::Solver`] for a tolerance that is not positive and finite.
pub fn ik_constrained(
    arm: &UrdfChain,
    target: &Pose<f64>,
    constraint: &Constraint,
    seed: Option<&[f64]>,
    solver: Solver,
    tolerance: [f64; 2],
) -> Result<IkReport, IkRequestError> {
    if *constraint == Constraint::Pose {
        return ik(arm, target, seed, solver);
    }
    if solver == Solver::Analytic {
        return Err(IkRequestError::AnalyticPartial {
            constraint: constraint.name(),
        });
    }
    if let Some(s) = seed {
        check_joints(arm, s).map_err(IkRequestError::Seed)?;
    }
    let (Some(goal), weights, axes) = partial_goal(constraint, target)? else {
        return ik(arm, target, seed, solver);
    };
    let report = with_chain!(&arm.chain, c => goal_n(c, &goal, seed, tolerance, false))?;
    Ok(labelled(report, arm, constraint, weights, axes))
}

/// A partial goal's report with what was solved for and the joints' names.
fn labelled(
    mut report: IkReport,
    arm: &UrdfChain,
    constraint: &Constraint,
    weights: Option<[f64; 6]>,
    axes: Option<([f64; 3], [f64; 3])>,
) -> IkReport {
    report.constraint = constraint.name();
    report.weights = weights;
    report.tool_axis = axes.map(|a| a.0);
    report.axis = axes.map(|a| a.1);
    report.joint_names.clone_from(&arm.joint_names);
    report
}

/// As [`ik_constrained`] with the numeric solver, but from `seed` alone: no restarts,
/// and a start that stalls is not replaced. The solution, when there is one, is the
/// one the solver descends to from `seed` — on its branch of the arm's inverse
/// kinematics — where a restart could land on another branch radians away. What a
/// path of goals needs, each solved from the last one's solution. A whole pose
/// ([`Constraint::Pose`]) is solved as the weighted goal of weights 1.
///
/// # Errors
/// As [`ik_constrained`].
pub fn ik_constrained_local(
    arm: &UrdfChain,
    target: &Pose<f64>,
    constraint: &Constraint,
    seed: &[f64],
    tolerance: [f64; 2],
) -> Result<IkReport, IkRequestError> {
    check_joints(arm, seed).map_err(IkRequestError::Seed)?;
    let (goal, weights, axes) = match partial_goal(constraint, target)? {
        (Some(goal), weights, axes) => (goal, weights, axes),
        (None, ..) => (IkGoal::weighted(*target, [1.0; 6]), None, None),
    };
    let report = with_chain!(&arm.chain, c => goal_n(c, &goal, Some(seed), tolerance, true))?;
    Ok(labelled(report, arm, constraint, weights, axes))
}

/// `q` with each revolute joint of pitch 0 moved by whole turns to the value nearest
/// `seed` that stays within its limits (any number of turns: a joint whose limits span
/// many, a continuous joint); other joints, and a joint no turn of which is inside its
/// limits, as they are.
pub(super) fn nearest_turns(arm: &UrdfChain, q: &[f64], seed: &[f64]) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    q.iter()
        .zip(seed)
        .zip(arm.chain.limits())
        .enumerate()
        .map(|(i, ((&x, &s), l))| {
            if !arm.chain.turns_modulo_2pi(i) {
                return x;
            }
            let (lo, hi) = (((l.lower - x) / tau).ceil(), ((l.upper - x) / tau).floor());
            let k = ((s - x) / tau).round();
            if !(lo <= hi && k.is_finite()) {
                return x;
            }
            x + k.max(lo).min(hi) * tau
        })
        .collect()
}

/// Inverse kinematics for a move from `current`: as [`ik`] with `current` as the seed
/// (closed form when the chain has one, numeric from `current` otherwise), with every
/// solution's revolute joints moved by whole turns toward `current` within their
/// limits, and the solutions sorted nearest to `current` first (Euclidean distance in
/// joint space), so `solutions[0]` is the configuration a joint-space move to the pose
/// travels least to.
///
/// # Errors
/// As [`ik`].
pub fn ik_nearest(
    arm: &UrdfChain,
    target: &Pose<f64>,
    current: &[f64],
) -> Result<IkReport, IkRequestError> {
    let mut r = ik(arm, target, Some(current), Solver::Auto)?;
    let dist = |q: &[f64]| -> f64 {
        q.iter()
            .zip(current)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
    };
    let mut sols: Vec<Vec<f64>> = r
        .solutions
        .iter()
        .map(|q| nearest_turns(arm, q, current))
        .collect();
    sols.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
    r.solutions = sols;
    Ok(r)
}
