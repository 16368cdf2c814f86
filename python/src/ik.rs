//! `Robot.ik`: the offline inverse kinematics of `chasles ik` (closed form where the
//! family allows, numeric otherwise; the core's weighted solver for `position_only`,
//! `weights` and `axis`).

use chasles_core::Joints;
use chasles_host::offline::{self, Constraint, IkReport, Solver, IK_TOLERANCE};
use chasles_host::with_chain;
use pyo3::prelude::*;

use crate::arrays::{fixed, output};
use crate::errors::Fail;
use crate::robot::{target_pose, Robot};

/// The result of `Robot.ik`: the fields of `chasles ik --json`.
#[pyclass(module = "chasles", frozen, get_all)]
pub struct IkResult {
    /// Joint vectors reaching the target within 1e-9 m and 1e-9 rad, `(K, N)`
    /// (K = 0 when none does); nearest the seed first.
    solutions: Py<PyAny>,
    /// Whether `solutions` is not empty.
    converged: bool,
    /// Numeric-solver iterations over all starts (0 for a closed-form answer).
    iterations: u32,
    /// `‖p_d − p(q)‖` (m): the largest over `solutions`, or that of `closest`.
    position_error: f64,
    /// Rotation angle of `R(q)ᵀ R_d` (rad), as `position_error`.
    orientation_error: f64,
    /// `"analytic"`, `"numeric"` or `"analytic+numeric"`.
    solver: &'static str,
    /// What was solved for: `"pose"`, `"position-only"`, `"weights"` or `"axis"`
    /// (for a partial goal the errors are that goal's: over the weighted axes, or the
    /// angle between the tool axis and `axis`).
    constraint: &'static str,
    /// The closed-form family when the closed form ran, else None.
    family: Option<&'static str>,
    /// The movable joints, in value order.
    joint_names: Vec<String>,
    /// When not converged: the closest configuration found, `(N,)`; else None.
    closest: Option<Py<PyAny>>,
    /// The first solution, `(N,)`, or None when not converged.
    q: Option<Py<PyAny>>,
}

#[pymethods]
impl IkResult {
    fn __repr__(&self) -> String {
        format!(
            "IkResult(converged={}, solutions={}, solver='{}', constraint='{}', position_error={:e}, orientation_error={:e})",
            if self.converged { "True" } else { "False" },
            Python::attach(|py| self
                .solutions
                .bind(py)
                .len()
                .unwrap_or_default()),
            self.solver,
            self.constraint,
            self.position_error,
            self.orientation_error
        )
    }
}

fn result(py: Python<'_>, r: IkReport, n: usize) -> PyResult<IkResult> {
    let k = r.solutions.len();
    let first = r.solutions.first().cloned();
    let flat: Vec<f64> = r.solutions.into_iter().flatten().collect();
    Ok(IkResult {
        solutions: output(py, &[k, n], flat)?.unbind(),
        converged: r.converged,
        iterations: r.iterations,
        position_error: r.position_error,
        orientation_error: r.orientation_error,
        solver: r.solver,
        constraint: r.constraint,
        family: r.family,
        joint_names: r.joint_names,
        closest: match r.closest {
            Some(c) => Some(output(py, &[n], c)?.unbind()),
            None => None,
        },
        q: match first {
            Some(c) => Some(output(py, &[n], c)?.unbind()),
            None => None,
        },
    })
}

/// `Robot.ik`.
#[allow(clippy::too_many_arguments)]
pub fn ik(
    robot: &Robot,
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    seed: Option<&Bound<'_, PyAny>>,
    all_solutions: bool,
    position_only: bool,
    weights: Option<&Bound<'_, PyAny>>,
    axis: Option<&Bound<'_, PyAny>>,
    tool_axis: Option<&Bound<'_, PyAny>>,
    solver: &str,
) -> PyResult<IkResult> {
    let arm = &robot.arm;
    let pose = target_pose(target, "target")?;
    let seed = match seed {
        Some(s) => {
            let j = robot.joints(s, "seed")?;
            if j.batched {
                return Err(Fail::input(format!(
                    "seed has shape ({}, {}); give one configuration, shape ({},)",
                    j.rows,
                    robot.n(),
                    robot.n()
                ))
                .into());
            }
            Some(j.floats.values().to_vec())
        }
        None => None,
    };
    let chosen = match solver {
        "auto" => Solver::Auto,
        "numeric" => Solver::Numeric,
        "analytic" => Solver::Analytic,
        other => {
            return Err(Fail::input(format!(
                "solver is '{other}'; give 'auto', 'numeric' or 'analytic'"
            ))
            .into())
        }
    };
    let constraint = match (axis, weights, position_only) {
        (Some(a), None, false) => Constraint::Axis {
            tool_axis: match tool_axis {
                Some(t) => fixed::<3>(t, "tool_axis")?,
                None => [0.0, 0.0, 1.0],
            },
            direction: fixed::<3>(a, "axis")?,
        },
        (Some(_), _, _) => return Err(Fail::input(
            "axis is given with position_only or weights; give one of axis, weights, position_only",
        )
        .into()),
        (None, Some(w), position_only) => {
            let mut w = fixed::<6>(w, "weights")?;
            if position_only {
                w[3..].fill(0.0);
            }
            Constraint::Weights(w)
        }
        (None, None, true) => Constraint::PositionOnly,
        (None, None, false) => Constraint::Pose,
    };
    if tool_axis.is_some() && axis.is_none() {
        return Err(Fail::input("tool_axis is given without axis; give axis too").into());
    }
    let tol = [IK_TOLERANCE; 2];
    if let Some(c) = &robot.coupled {
        // Numeric in the independent joints; the coupled ones follow.
        if chosen == Solver::Analytic {
            return Err(Fail::input(
                "solver is 'analytic' but the chain has coupled joints, which no closed form covers; give solver='numeric' or 'auto'",
            )
            .into());
        }
        let report = py
            .detach(|| offline::coupled::ik(&c.arm, &pose, &constraint, seed.as_deref(), tol))
            .map_err(|e| Fail::input(e.to_string()))?;
        return result(py, report, c.arm.dof());
    }
    let mut report = py
        .detach(|| offline::ik_constrained(arm, &pose, &constraint, seed.as_deref(), chosen, tol))
        .map_err(|e| Fail::input(e.to_string()))?;
    if !all_solutions && report.solutions.len() > 1 {
        report.solutions.truncate(1);
        if let Some(q) = report.solutions.first() {
            let (p, o) =
                with_chain!(&arm.chain, c => c.fk(&Joints::from_column_slice(q)).error_to(&pose));
            report.position_error = p;
            report.orientation_error = o;
        }
    }
    result(py, report, arm.dof())
}

/// `Robot.ik_path`: a path of tool positions solved into joint targets row by row
/// (`chasles stream --position-only | --axis`): `(M, N)`.
#[allow(clippy::too_many_arguments)]
pub fn ik_path<'py>(
    robot: &Robot,
    py: Python<'py>,
    positions: &Bound<'py, PyAny>,
    seed: &Bound<'py, PyAny>,
    axis: Option<&Bound<'py, PyAny>>,
    tool_axis: Option<&Bound<'py, PyAny>>,
    max_step: f64,
    within: (f64, f64),
) -> PyResult<Bound<'py, PyAny>> {
    robot.independent()?;
    let f = crate::arrays::floats(positions, "positions")?;
    let rows = match *f.shape() {
        [m, 3] => m,
        ref s => {
            return Err(Fail::input(format!(
                "positions has shape {}; give one x, y, z per row, shape (M, 3)",
                crate::arrays::shape_text(s)
            ))
            .into())
        }
    };
    crate::arrays::check_finite(f.values(), 3, true, "positions")?;
    let goals: Vec<[f64; 3]> = f
        .values()
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let seed = robot.joints(seed, "seed")?;
    if seed.batched {
        return Err(Fail::input(format!(
            "seed has shape ({}, {}); give one configuration, shape ({},)",
            seed.rows,
            robot.n(),
            robot.n()
        ))
        .into());
    }
    let seed = seed.floats.values().to_vec();
    let constraint = match axis {
        Some(a) => Constraint::Axis {
            tool_axis: match tool_axis {
                Some(t) => fixed::<3>(t, "tool_axis")?,
                None => [0.0, 0.0, 1.0],
            },
            direction: fixed::<3>(a, "axis")?,
        },
        None if tool_axis.is_some() => {
            return Err(Fail::input("tool_axis is given without axis; give axis too").into())
        }
        None => Constraint::PositionOnly,
    };
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let tol = |x: f64| x.is_finite() && x >= 0.0;
    if !(ok(max_step) && tol(within.0) && tol(within.1)) {
        return Err(Fail::input(format!(
            "max_step is {max_step}, within ({}, {}); give a positive max_step and finite tolerances >= 0",
            within.0, within.1
        ))
        .into());
    }
    let arm = &robot.arm;
    let q = py
        .detach(|| {
            offline::ik_path(
                arm,
                &goals,
                &constraint,
                &seed,
                [within.0, within.1],
                max_step,
            )
        })
        .map_err(|e| match e {
            offline::IkPathError::Request(e) => Fail::input(e.to_string()),
            // "goal K" is row K of `positions`.
            e => Fail::new(crate::errors::Kind::Unreachable, e.to_string()),
        })?;
    output(py, &[rows, robot.n()], q.into_iter().flatten().collect())
}
