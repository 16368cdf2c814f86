//! `Robot.ik`: the offline inverse kinematics of `chasles ik` (closed form where the
//! family allows, numeric otherwise), and a weighted numeric solver for
//! `position_only` / `weights`, which the core's solver (full pose only) does not take.

use chasles_core::nalgebra::{SMatrix, SVector};
use chasles_core::{so3, Chain, JointKind, Joints, Pose};
use chasles_host::offline::{self, IkReport, Solver, IK_TOLERANCE};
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
            "IkResult(converged={}, solutions={}, solver='{}', position_error={:e}, orientation_error={:e})",
            if self.converged { "True" } else { "False" },
            Python::attach(|py| self
                .solutions
                .bind(py)
                .len()
                .unwrap_or_default()),
            self.solver,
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
                    arm.dof(),
                    arm.dof()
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
    let weights = match (weights, position_only) {
        (None, false) => None,
        (w, position_only) => {
            let mut w = match w {
                Some(w) => fixed::<6>(w, "weights")?,
                None => [1.0; 6],
            };
            if position_only {
                w[3..].fill(0.0);
            }
            if w.iter().any(|x| *x < 0.0) || w.iter().all(|x| *x == 0.0) {
                return Err(Fail::input(format!(
                    "weights {w:?} are not usable; give six weights >= 0 on (x, y, z, rx, ry, rz), not all zero"
                ))
                .into());
            }
            if chosen == Solver::Analytic {
                return Err(Fail::input(
                    "the closed-form solver solves the whole pose; use solver='auto' or 'numeric' with position_only or weights",
                )
                .into());
            }
            Some(w)
        }
    };
    let mut report = py.detach(|| match weights {
        Some(w) => Ok(
            with_chain!(&arm.chain, c => weighted(c, &pose, seed.as_deref(), &w, &arm.joint_names)),
        ),
        None => {
            offline::ik(arm, &pose, seed.as_deref(), chosen).map_err(|e| Fail::input(e.to_string()))
        }
    })?;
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

/// The weighted error `W (p_d − p, log(R_d Rᵀ))`, base axes, and its parts' norms.
fn error<const N: usize>(
    c: &Chain<f64, N>,
    q: &Joints<f64, N>,
    target: &Pose<f64>,
    w: &[f64; 6],
) -> (SVector<f64, 6>, (f64, f64)) {
    let g = c.fk(q);
    let dp = target.translation - g.translation;
    let dr = g.rotation * so3::log(&(g.rotation.transpose() * target.rotation));
    let e = SVector::<f64, 6>::from_fn(|i, _| {
        let x = if i < 3 { dp[i] } else { dr[i - 3] };
        x * w[i]
    });
    (e, (dp.norm(), dr.norm()))
}

/// Converged when the weighted position and orientation parts are within tolerance.
fn within(e: &SVector<f64, 6>, w: &[f64; 6]) -> bool {
    let part = |r: core::ops::Range<usize>| {
        r.map(|i| {
            if w[i] > 0.0 {
                (e[i] / w[i]).powi(2)
            } else {
                0.0
            }
        })
        .sum::<f64>()
        .sqrt()
    };
    part(0..3) <= IK_TOLERANCE && part(3..6) <= IK_TOLERANCE
}

fn clamp_into<const N: usize>(c: &Chain<f64, N>, q: &mut Joints<f64, N>) {
    for (x, l) in q.iter_mut().zip(c.limits()) {
        *x = x.clamp(l.lower, l.upper);
    }
}

/// Damped Gauss–Newton (Levenberg–Marquardt) on the weighted error, projected into
/// the joint limits, from the seed (or zero clamped into the limits) and then 24
/// deterministic pseudo-random starts inside the limits: the numeric solver's
/// budget (100 iterations a start), reporting as `chasles ik --json` does.
fn weighted<const N: usize>(
    c: &Chain<f64, N>,
    target: &Pose<f64>,
    seed: Option<&[f64]>,
    w: &[f64; 6],
    names: &[String],
) -> IkReport {
    const STARTS: usize = 25;
    const ITERATIONS: u32 = 100;
    let mut rng: u32 = 0x2545_F491;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 17;
        rng ^= rng << 5;
        f64::from(rng) / f64::from(u32::MAX)
    };
    let mut best: Option<(f64, Joints<f64, N>)> = None;
    let mut iterations = 0;
    let mut converged = None;
    for start in 0..STARTS {
        let mut q = match (start, seed) {
            (0, Some(s)) => Joints::from_column_slice(s),
            (0, None) => Joints::zeros(),
            _ => Joints::from_fn(|i, _| {
                let l = &c.limits()[i];
                let span = if c.kinds()[i] == JointKind::Prismatic {
                    1.0
                } else {
                    std::f64::consts::PI
                };
                let (lo, hi) = (l.lower.max(-span), l.upper.min(span));
                lo + (hi - lo) * next()
            }),
        };
        clamp_into(c, &mut q);
        let (mut e, _) = error(c, &q, target, w);
        let mut cost = e.norm_squared();
        let mut lambda = 1e-3;
        for _ in 0..ITERATIONS {
            if within(&e, w) {
                break;
            }
            iterations += 1;
            let j = c.kinematics(&q).jacobian_world_aligned();
            let jw = SMatrix::<f64, 6, N>::from_fn(|r, k| j[(r, k)] * w[r]);
            let h = jw.transpose() * jw;
            let g = jw.transpose() * e;
            let scale = h.diagonal().amax().max(1e-12);
            let damped = h + SMatrix::<f64, N, N>::identity() * (lambda * scale);
            let Some(step) = damped.cholesky().map(|ch| ch.solve(&g)) else {
                lambda *= 10.0;
                continue;
            };
            let big = step.amax();
            let step = if big > 0.5 { step * (0.5 / big) } else { step };
            let mut trial = q + step;
            clamp_into(c, &mut trial);
            let (te, _) = error(c, &trial, target, w);
            let tc = te.norm_squared();
            if tc < cost {
                (q, e, cost) = (trial, te, tc);
                lambda = (lambda * 0.3).max(1e-12);
            } else {
                lambda *= 10.0;
                if lambda > 1e12 {
                    break;
                }
            }
        }
        if best.as_ref().is_none_or(|(b, _)| cost < *b) {
            best = Some((cost, q));
        }
        if within(&e, w) {
            converged = Some(q);
            break;
        }
    }
    let q = converged
        .or(best.map(|b| b.1))
        .unwrap_or_else(Joints::zeros);
    let (_, (p, o)) = error(c, &q, target, w);
    let v: Vec<f64> = q.iter().copied().collect();
    IkReport {
        solutions: if converged.is_some() {
            vec![v.clone()]
        } else {
            Vec::new()
        },
        converged: converged.is_some(),
        iterations,
        position_error: p,
        orientation_error: o,
        solver: "numeric",
        family: None,
        joint_names: names.to_vec(),
        closest: converged.is_none().then_some(v),
    }
}
