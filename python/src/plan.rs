//! `Robot.plan_joints` and `Robot.plan_line`: the controller's jerk-limited joint
//! trajectory, sampled at any times, and the offline straight line of `chasles plan`.

use chasles_core::trajectory::{AxisLimits, AxisState, JointTrajectory};
use chasles_core::JointLimits;
use chasles_host::offline::{self, JointsError, PlanError, Sampling};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::anyn::{by_dof, with_trajectory, AnyTrajectory};
use crate::arrays::{check_finite, floats, output, shape_text};
use crate::errors::Fail;
use crate::robot::{target_pose, Robot};

/// A planned joint move: every joint starts at rest at `q0` and arrives at rest at
/// `q1` together, within the velocity, acceleration and jerk limits.
#[pyclass(module = "chasles", frozen)]
pub struct Trajectory {
    traj: AnyTrajectory,
    names: Vec<String>,
}

/// Sample times: a float, or an array of them.
fn times(t: &Bound<'_, PyAny>) -> Result<(Vec<f64>, bool), Fail> {
    let f = floats(t, "t")?;
    let vector = match f.shape() {
        [] => false,
        [_] => true,
        s => {
            return Err(Fail::input(format!(
                "t has shape {}; give a time (s) or a 1-D array of times",
                shape_text(s)
            )))
        }
    };
    check_finite(f.values(), 1, false, "t")?;
    Ok((f.values().to_vec(), vector))
}

type Samples<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

fn samples<'py>(
    py: Python<'py>,
    n: usize,
    (t, vector): (Vec<f64>, bool),
    at: impl Fn(f64, &mut [f64], &mut [f64], &mut [f64]),
) -> PyResult<Samples<'py>> {
    let k = t.len();
    let (mut q, mut qd, mut qdd) = (vec![0.0; k * n], vec![0.0; k * n], vec![0.0; k * n]);
    let rows = q
        .chunks_exact_mut(n)
        .zip(qd.chunks_exact_mut(n).zip(qdd.chunks_exact_mut(n)));
    for (ti, (a, (b, c))) in t.iter().zip(rows) {
        at(*ti, a, b, c);
    }
    let shape = if vector { vec![k, n] } else { vec![n] };
    Ok((
        output(py, &shape, q)?,
        output(py, &shape, qd)?,
        output(py, &shape, qdd)?,
    ))
}

#[pymethods]
impl Trajectory {
    /// The duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        with_trajectory!(&self.traj, t => t.duration())
    }

    /// The joints' names.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names.clone()
    }

    /// Positions, velocities and accelerations at `t` (s from the start; held at the
    /// target after the end): three arrays `(N,)` for a float `t`, `(T, N)` for an
    /// array of `T` times.
    fn sample<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Samples<'py>> {
        let t = times(t)?;
        let n = self.names.len();
        let traj = self.traj;
        samples(py, n, t, |ti, q, qd, qdd| {
            with_trajectory!(&traj, tr => {
                for (i, s) in tr.sample(ti).iter().enumerate() {
                    q[i] = s.position;
                    qd[i] = s.velocity;
                    qdd[i] = s.acceleration;
                }
            });
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory({} joints, duration={:.6} s)",
            self.names.len(),
            self.duration()
        )
    }
}

/// A planned straight line of the tool: the joints at every sample (`period` apart,
/// and at the end), and the tool's position along the segment.
#[pyclass(module = "chasles", frozen)]
pub struct LinePlan {
    /// The duration of the Cartesian time scaling (s).
    #[pyo3(get)]
    duration: f64,
    /// The sample period (s).
    #[pyo3(get)]
    period: f64,
    /// Sample times, `(T,)`.
    #[pyo3(get)]
    t: Py<PyAny>,
    /// Joint positions, `(T, N)`.
    #[pyo3(get)]
    q: Py<PyAny>,
    /// Joint velocities (Jacobian (pseudo-)inverse of the tool's velocity), `(T, N)`.
    #[pyo3(get)]
    qd: Py<PyAny>,
    /// Joint accelerations (finite differences of `qd`), `(T, N)`.
    #[pyo3(get)]
    qdd: Py<PyAny>,
    /// The tool origin on the segment, `(T, 3)` (m, base frame).
    #[pyo3(get)]
    xyz: Py<PyAny>,
    /// Length of the segment (m).
    #[pyo3(get)]
    length: f64,
    /// Rotation angle from start to end (rad).
    #[pyo3(get)]
    angle: f64,
    /// The largest of |q̇|/v_max and |q̈|/a_max over joints and samples: above 1 the
    /// controller slows the line down where it happens.
    #[pyo3(get)]
    joint_limit_ratio: f64,
    /// The joints' names.
    #[pyo3(get)]
    joint_names: Vec<String>,
    samples: Vec<offline::PlanSample>,
}

#[pymethods]
impl LinePlan {
    /// Positions, velocities and accelerations at `t`, interpolated linearly between
    /// the samples (held at the end): as `Trajectory.sample`.
    fn sample<'py>(&self, py: Python<'py>, t: &Bound<'py, PyAny>) -> PyResult<Samples<'py>> {
        let t = times(t)?;
        let n = self.joint_names.len();
        let s = &self.samples;
        samples(py, n, t, |ti, q, qd, qdd| {
            let k = s.partition_point(|x| x.t <= ti);
            let (a, b) = match (k.checked_sub(1).and_then(|i| s.get(i)), s.get(k)) {
                (Some(a), Some(b)) => (a, b),
                (Some(a), None) => (a, a),
                (None, Some(b)) => (b, b),
                (None, None) => return,
            };
            let f = if b.t > a.t {
                ((ti - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            for i in 0..n {
                q[i] = a.q[i] + f * (b.q[i] - a.q[i]);
                qd[i] = a.qd[i] + f * (b.qd[i] - a.qd[i]);
                qdd[i] = a.qdd[i] + f * (b.qdd[i] - a.qdd[i]);
            }
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "LinePlan({} samples, duration={:.6} s, length={:.6} m, angle={:.6} rad)",
            self.samples.len(),
            self.duration,
            self.length,
            self.angle
        )
    }
}

fn plan_fail(e: &PlanError) -> Fail {
    Fail::plan(e.to_string())
}

/// A start or end configuration of a plan: one per joint, finite, within the limits.
fn endpoint(robot: &Robot, obj: &Bound<'_, PyAny>, which: &'static str) -> Result<Vec<f64>, Fail> {
    let j = robot.joints(obj, which)?;
    if j.batched {
        return Err(Fail::input(format!(
            "{which} has shape {}; give one configuration, shape ({},)",
            shape_text(j.floats.shape()),
            robot.arm.dof()
        )));
    }
    let q = j.floats.values().to_vec();
    if let Some(&joint) = offline::outside_limits(&robot.arm, &q).first() {
        return Err(plan_fail(&PlanError::OutsideLimits { which, joint }));
    }
    Ok(q)
}

fn axis_limits(
    robot: &Robot,
    limits: Option<&Bound<'_, PyDict>>,
) -> Result<Vec<AxisLimits<f64>>, Fail> {
    let mut out: Vec<AxisLimits<f64>> = robot
        .arm
        .chain
        .limits()
        .iter()
        .map(AxisLimits::from)
        .collect();
    let Some(d) = limits else {
        return Ok(out);
    };
    let n = out.len();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            Fail::input("limits keys are strings: 'velocity', 'acceleration', 'jerk'")
        })?;
        let name = format!("limits['{key}']");
        let f = floats(&v, &name)?;
        if f.shape() != [n] {
            return Err(Fail::input(format!(
                "{name} has shape {}; give one value per joint, shape ({n},)",
                shape_text(f.shape())
            )));
        }
        check_finite(f.values(), n, false, &name)?;
        for (l, x) in out.iter_mut().zip(f.values()) {
            match key.as_str() {
                "velocity" => l.velocity = *x,
                "acceleration" => l.acceleration = *x,
                "jerk" => l.jerk = *x,
                other => {
                    return Err(Fail::input(format!(
                        "limits has the key '{other}'; give 'velocity', 'acceleration' or 'jerk'"
                    )))
                }
            }
        }
    }
    Ok(out)
}

/// `Robot.plan_joints`.
pub fn plan_joints(
    robot: &Robot,
    q0: &Bound<'_, PyAny>,
    q1: &Bound<'_, PyAny>,
    limits: Option<&Bound<'_, PyDict>>,
    speed: f64,
    accel: f64,
) -> PyResult<Trajectory> {
    let from = endpoint(robot, q0, "q0")?;
    let to = endpoint(robot, q1, "q1")?;
    let lim = axis_limits(robot, limits)?;
    let n = robot.arm.dof();
    let traj: Result<AnyTrajectory, PlanError> = by_dof!(n, N => {
        let start: [AxisState<f64>; N] = core::array::from_fn(|i| AxisState::at_rest(from[i]));
        let target: [f64; N] = core::array::from_fn(|i| to[i]);
        let l: [AxisLimits<f64>; N] = core::array::from_fn(|i| lim[i]);
        JointTrajectory::plan_scaled(&start, &target, &l, speed, accel)
            .map(AnyTrajectory::from)
            .map_err(PlanError::Trajectory)
    }, _ => Err(PlanError::Joints { which: "q0", error: JointsError::Count { expected: n, found: n } }));
    Ok(Trajectory {
        traj: traj.map_err(|e| plan_fail(&e))?,
        names: robot.arm.joint_names.clone(),
    })
}

/// `Robot.plan_line`.
pub fn plan_line(
    robot: &Robot,
    py: Python<'_>,
    q0: &Bound<'_, PyAny>,
    target: &Bound<'_, PyAny>,
    speed: f64,
    accel: f64,
    period: f64,
) -> PyResult<LinePlan> {
    let from = endpoint(robot, q0, "q0")?;
    let pose = target_pose(target, "target")?;
    let arm = &robot.arm;
    let limits: Vec<JointLimits<f64>> = arm.chain.limits().to_vec();
    let sampling = Sampling {
        speed,
        accel,
        period,
    };
    let plan = py
        .detach(|| offline::plan_line(arm, &limits, &from, &pose, &sampling))
        .map_err(|e| plan_fail(&e))?;
    let n = arm.dof();
    let s = &plan.joints.samples;
    let k = s.len();
    let col = |f: fn(&offline::PlanSample) -> &Vec<f64>| -> Vec<f64> {
        s.iter().flat_map(|x| f(x).iter().copied()).collect()
    };
    Ok(LinePlan {
        duration: plan.joints.duration,
        period: plan.joints.period,
        t: output(py, &[k], s.iter().map(|x| x.t).collect())?.unbind(),
        q: output(py, &[k, n], col(|x| &x.q))?.unbind(),
        qd: output(py, &[k, n], col(|x| &x.qd))?.unbind(),
        qdd: output(py, &[k, n], col(|x| &x.qdd))?.unbind(),
        xyz: output(
            py,
            &[k, 3],
            plan.points.iter().flat_map(|p| p.xyz).collect(),
        )?
        .unbind(),
        length: plan.length,
        angle: plan.angle,
        joint_limit_ratio: plan.joint_limit_ratio,
        joint_names: arm.joint_names.clone(),
        samples: plan.joints.samples,
    })
}
