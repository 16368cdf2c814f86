//! `chasles.Robot`: a serial chain (from a URDF, a DH table or screws) and, from a URDF
//! with `<inertial>`s, its dynamic model; kinematics and dynamics on numpy arrays.

use std::path::Path;

use chasles_core::{
    chain_from_dh, Chain, DhConvention, DhRow, DynamicChain, JointKind, JointLimits, Joints,
    LinkInertia, Mat4, Pose, Twist, Vec3, Wrench,
};
use chasles_host::urdf::{self, UrdfError};
use chasles_host::{with_chain, AnyChain, UrdfChain, MAX_JOINTS};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::anyn::{by_dof, with_dynamics, AnyDynamics};
use crate::arrays::{check_finite, fixed, floats, matrix4, output, shape_text, Floats};
use crate::errors::Fail;

/// The dynamic model of a robot loaded from a URDF with inertias.
#[derive(Clone, Debug)]
pub struct Model {
    /// The model, default gravity.
    pub dynamics: AnyDynamics,
    /// Per link, its inertia in base coordinates at the home configuration (what
    /// `upload_model` sends).
    pub home_inertias: Vec<LinkInertia<f64>>,
    /// What the import approximated (links off the chain).
    pub warnings: Vec<String>,
}

/// A serial arm: its chain, joint names and limits, and (from a URDF with
/// `<inertial>` elements) its dynamic model.
///
/// Joint vectors are numpy float64 arrays (lists are converted): one configuration
/// of shape `(N,)`, or a batch of shape `(B, N)`, computed without holding the GIL.
/// Twists and Jacobian rows are `(v, ω)`, linear first.
///
/// A URDF chain with coupled joints (a `<mimic>` whose leader is on the chain too)
/// takes one value per independent joint (`joint_names`), the coupled ones following
/// (`chain_joint_names`); `fk`, `jacobian`, `kinematics`, the dynamics and `ik` work in
/// those coordinates, planning and uploading need independent joints.
#[pyclass(module = "chasles", frozen)]
pub struct Robot {
    pub(crate) arm: UrdfChain,
    pub(crate) model: Result<Model, String>,
    /// A chain with coupled joints: `arm` is the chain of all its joints.
    pub(crate) coupled: Option<Box<Coupled>>,
}

/// The coupling of a [`Robot`] whose chain has coupled joints, and its dynamics.
pub(crate) struct Coupled {
    pub(crate) arm: urdf::CoupledArm,
    dynamics: Result<urdf::CoupledDynamics, String>,
}

/// A checked joint input: one configuration or a batch of `rows`.
pub struct JointInput<'py> {
    pub floats: Floats<'py>,
    pub rows: usize,
    pub batched: bool,
}

impl JointInput<'_> {
    /// The output shape for per-row results of shape `tail`.
    pub fn shape(&self, tail: &[usize]) -> Vec<usize> {
        let mut s = Vec::with_capacity(tail.len() + 1);
        if self.batched {
            s.push(self.rows);
        }
        s.extend_from_slice(tail);
        s
    }
}

/// Runs `f` without the GIL for a batch, with it for one configuration (where
/// releasing it would cost more than the work).
pub fn maybe_detach<T: Send, F: Send + FnOnce() -> T>(py: Python<'_>, batched: bool, f: F) -> T {
    if batched {
        py.detach(f)
    } else {
        f()
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

fn list(names: &[String]) -> String {
    const SHOWN: usize = 12;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(", ... ({} links)", names.len()));
    }
    s
}

/// A URDF error with what to do, as the CLI words it (with the argument names of
/// `Robot.from_urdf`).
pub fn urdf_fail(e: &UrdfError) -> Fail {
    let todo = match e {
        UrdfError::Read { .. } => "check the path".to_owned(),
        UrdfError::Parse { .. } => "give a well-formed URDF file".to_owned(),
        UrdfError::NotUrdf {
            origin,
            xacro: true,
            ..
        } => format!("expand it first with `xacro {origin} > robot.urdf` and load robot.urdf"),
        UrdfError::NotUrdf { .. } => "give a URDF file (an XML file whose root element is <robot> with <link> and <joint> elements)".to_owned(),
        UrdfError::MissingBase { known, .. } => {
            format!("choose base from the URDF's links: {}", list(known))
        }
        UrdfError::MissingTip { known, .. } => {
            format!("choose tip from the URDF's links: {}", list(known))
        }
        UrdfError::NotDescendant { reversed: true, .. } => "swap base and tip".to_owned(),
        UrdfError::NotDescendant { .. } => {
            "choose a tip reached from base by going from parent to child links".to_owned()
        }
        UrdfError::UnsupportedJoint { .. } | UrdfError::MimicJoint { .. } => {
            "choose base and tip so the chain avoids that joint".to_owned()
        }
        UrdfError::NoJoints { .. } => "choose base and tip with at least one revolute, continuous or prismatic joint between them".to_owned(),
        UrdfError::NoInertia { .. } => {
            "give the links the chain moves <inertial> elements with their mass and inertia"
                .to_owned()
        }
        UrdfError::Inertial { .. } => "fix that link's <inertial>: mass >= 0, a positive semi-definite tensor whose principal moments satisfy the triangle inequality".to_owned(),
        UrdfError::TooManyJoints { .. } => {
            format!("choose base and tip spanning at most {MAX_JOINTS} movable joints")
        }
        _ => "fix the URDF file".to_owned(),
    };
    Fail::model(format!("{e}; {todo}"))
}

fn model_of(d: &urdf::UrdfDynamics) -> Result<Model, String> {
    let dynamics = with_chain!(&d.arm.chain, c => build_model(c, d).map(AnyDynamics::from))
        .map_err(|e| format!("the URDF's inertias do not make a dynamic model: {e}"))?;
    Ok(Model {
        home_inertias: with_dynamics!(&dynamics, m => m.home_inertias().to_vec()),
        dynamics,
        warnings: d.warnings.clone(),
    })
}

fn build_model<const N: usize>(
    c: &Chain<f64, N>,
    d: &urdf::UrdfDynamics,
) -> Result<DynamicChain<f64, N>, chasles_core::DynamicsError> {
    let frames: [Pose<f64>; N] = core::array::from_fn(|i| d.frames[i]);
    let bodies: [LinkInertia<f64>; N] = core::array::from_fn(|i| d.bodies[i]);
    DynamicChain::new(*c, &frames, &bodies)
}

fn no_inertias(source: &str) -> String {
    format!("a robot made from {source} has no inertias; load a URDF with <inertial> elements with Robot.from_urdf for dynamics")
}

/// The frame names `jacobian` takes.
fn frame(name: &str) -> Result<chasles_core::ReferenceFrame, Fail> {
    use chasles_core::ReferenceFrame as F;
    match name {
        "space" => Ok(F::Space),
        "body" => Ok(F::Body),
        "world_aligned" => Ok(F::WorldAligned),
        other => Err(Fail::input(format!(
            "frame is '{other}'; give 'space', 'body' or 'world_aligned'"
        ))),
    }
}

/// Writes `g` row-major as 4×4 into `o` (16 values).
fn put_pose(g: &Pose<f64>, o: &mut [f64]) {
    for i in 0..3 {
        for j in 0..3 {
            o[4 * i + j] = g.rotation[(i, j)];
        }
        o[4 * i + 3] = g.translation[i];
    }
    o[12..16].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]);
}

/// Writes a 6×N Jacobian row-major into `o`.
fn put_rows<const R: usize, const N: usize>(
    m: &chasles_core::nalgebra::SMatrix<f64, R, N>,
    o: &mut [f64],
) {
    for r in 0..R {
        for c in 0..N {
            o[r * N + c] = m[(r, c)];
        }
    }
}

fn fk_rows<const N: usize>(c: &Chain<f64, N>, q: &[f64], out: &mut [f64]) {
    for (qi, o) in q.chunks_exact(N).zip(out.chunks_exact_mut(16)) {
        put_pose(&c.fk(&Joints::from_column_slice(qi)), o);
    }
}

fn jacobian_rows<const N: usize>(
    c: &Chain<f64, N>,
    frame: chasles_core::ReferenceFrame,
    q: &[f64],
    out: &mut [f64],
) {
    use chasles_core::ReferenceFrame as F;
    for (qi, o) in q.chunks_exact(N).zip(out.chunks_exact_mut(6 * N)) {
        let q = Joints::from_column_slice(qi);
        let j = match frame {
            F::Space => c.jacobian_space(&q),
            F::Body => c.jacobian_body(&q),
            _ => c.kinematics(&q).jacobian_world_aligned(),
        };
        put_rows(&j, o);
    }
}

fn kinematics_rows<const N: usize>(
    c: &Chain<f64, N>,
    q: &[f64],
    (pose, space, body): (&mut [f64], &mut [f64], &mut [f64]),
) {
    let rows = q.chunks_exact(N).zip(pose.chunks_exact_mut(16)).zip(
        space
            .chunks_exact_mut(6 * N)
            .zip(body.chunks_exact_mut(6 * N)),
    );
    for ((qi, p), (s, b)) in rows {
        let k = c.kinematics(&Joints::from_column_slice(qi));
        put_pose(&k.pose, p);
        put_rows(&k.jacobian_space, s);
        put_rows(&k.jacobian_body, b);
    }
}

/// What one dynamics call computes per row.
#[derive(Clone, Copy)]
enum Term {
    Inverse,
    Gravity,
    Coriolis,
    Mass,
    Forward,
}

struct DynArgs<'a> {
    q: &'a [f64],
    a: Option<&'a [f64]>,
    b: Option<&'a [f64]>,
    tip: Option<Wrench<f64>>,
}

fn dynamics_rows<const N: usize>(
    m: &DynamicChain<f64, N>,
    term: Term,
    x: &DynArgs<'_>,
    out: &mut [f64],
) -> Result<(), (usize, chasles_core::DynamicsError)> {
    let width = if matches!(term, Term::Mass) { N * N } else { N };
    let zero = Joints::<f64, N>::zeros();
    let row = |v: Option<&[f64]>, i: usize| {
        v.map_or(zero, |v| Joints::from_column_slice(&v[i * N..(i + 1) * N]))
    };
    for (i, (qi, o)) in
        x.q.chunks_exact(N)
            .zip(out.chunks_exact_mut(width))
            .enumerate()
    {
        let q = Joints::from_column_slice(qi);
        let r = match term {
            Term::Inverse => m.inverse_dynamics(&q, &row(x.a, i), &row(x.b, i), x.tip.as_ref()),
            Term::Gravity => m.gravity_torques(&q),
            Term::Coriolis => m.coriolis_torques(&q, &row(x.a, i)),
            Term::Forward => m
                .forward_dynamics(&q, &row(x.a, i), &row(x.b, i), x.tip.as_ref())
                .map_err(|e| (i, e))?,
            Term::Mass => {
                put_rows(&m.mass_matrix(&q), o);
                continue;
            }
        };
        o.copy_from_slice(r.as_slice());
    }
    Ok(())
}

fn limits_from(dict: Option<&Bound<'_, PyDict>>, n: usize) -> Result<Vec<JointLimits<f64>>, Fail> {
    let mut out = vec![JointLimits::unlimited(); n];
    let Some(d) = dict else {
        return Ok(out);
    };
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            Fail::input(
                "limits keys are strings: 'lower', 'upper', 'velocity', 'acceleration', 'jerk'",
            )
        })?;
        let name = format!("limits['{key}']");
        let f = floats(&v, &name)?;
        if f.shape() != [n] {
            return Err(Fail::input(format!(
                "{name} has shape {}; give one value per joint, shape ({n},)",
                shape_text(f.shape())
            )));
        }
        if let Some(i) = f.values().iter().position(|x| x.is_nan()) {
            return Err(Fail::input(format!(
                "value {} of {name} is nan; give numbers (inf for no limit)",
                i + 1
            )));
        }
        for (l, x) in out.iter_mut().zip(f.values()) {
            match key.as_str() {
                "lower" => l.lower = *x,
                "upper" => l.upper = *x,
                "velocity" => l.velocity = *x,
                "acceleration" => l.acceleration = *x,
                "jerk" => l.jerk = *x,
                other => {
                    return Err(Fail::input(format!(
                        "limits has the key '{other}'; give 'lower', 'upper', 'velocity', 'acceleration' or 'jerk'"
                    )))
                }
            }
        }
    }
    Ok(out)
}

fn names_for(n: usize, given: Option<Vec<String>>) -> Result<Vec<String>, Fail> {
    match given {
        None => Ok((1..=n).map(|i| format!("j{i}")).collect()),
        Some(v) if v.len() == n => Ok(v),
        Some(v) => Err(Fail::input(format!(
            "joint_names has {} name{} but the chain has {n} joint{}; give one name per joint",
            v.len(),
            plural(v.len()),
            plural(n)
        ))),
    }
}

fn chain_fail(e: &dyn std::fmt::Display) -> Fail {
    Fail::model(format!("the chain is not valid: {e}"))
}

pub(crate) fn pose_from(m: &[f64; 16], name: &str) -> Result<Pose<f64>, Fail> {
    Pose::try_from_homogeneous(&Mat4::from_row_slice(m)).map_err(|e| {
        Fail::input(format!(
            "{name} is not a rigid transform: {e}; give [[R, p], [0, 0, 0, 1]] row-major, with R orthonormal and det R = +1"
        ))
    })
}

pub(crate) fn target_pose(obj: &Bound<'_, PyAny>, name: &str) -> Result<Pose<f64>, Fail> {
    pose_from(&matrix4(obj, name)?, name)
}

impl Robot {
    fn new(arm: UrdfChain, model: Result<Model, String>) -> Self {
        Self {
            arm,
            model,
            coupled: None,
        }
    }

    /// The number of coordinates: the joints, or the independent joints of a chain
    /// with coupled ones.
    pub(crate) fn n(&self) -> usize {
        self.coupled
            .as_ref()
            .map_or(self.arm.dof(), |c| c.arm.dof())
    }

    /// The coordinates' names.
    fn names(&self) -> &[String] {
        self.coupled
            .as_ref()
            .map_or(&self.arm.joint_names, |c| &c.arm.coordinate_names)
    }

    /// Refuses a chain with coupled joints where only independent ones can go.
    pub(crate) fn independent(&self) -> Result<(), Fail> {
        match &self.coupled {
            Some(c) => c.arm.independent().map(|_| ()).map_err(|e| urdf_fail(&e)),
            None => Ok(()),
        }
    }

    /// The pose and the three Jacobians of a coupled chain per row of `qv`, through
    /// `fill(row, report)`.
    fn coupled_fk(
        c: &Coupled,
        qv: &[f64],
        mut fill: impl FnMut(usize, &chasles_host::offline::FkReport),
    ) -> Result<(), Fail> {
        let n = c.arm.dof();
        for (i, x) in qv.chunks_exact(n).enumerate() {
            let r = chasles_host::offline::coupled::fk(&c.arm, x)
                .map_err(|e| Fail::input(e.to_string()))?;
            fill(i, &r);
        }
        Ok(())
    }

    /// The dynamic model, or why there is none.
    pub(crate) fn model(&self) -> Result<&Model, Fail> {
        self.model.as_ref().map_err(|m| Fail::model(m.clone()))
    }

    /// `obj` as joint values: `(N,)` or `(B, N)`, finite; the CLI's messages with
    /// `name` for the flag.
    pub(crate) fn joints<'py>(
        &self,
        obj: &Bound<'py, PyAny>,
        name: &str,
    ) -> Result<JointInput<'py>, Fail> {
        let f = floats(obj, name)?;
        let n = self.n();
        let (rows, batched) = match *f.shape() {
            [k] if k == n => (1, false),
            [b, k] if k == n => (b, true),
            [k] => return Err(self.count_error(name, k, "")),
            [_, k] => return Err(self.count_error(name, k, " per row")),
            ref s => {
                return Err(Fail::input(format!(
                    "{name} has shape {}; give one value per joint, shape ({n},), or a batch of shape (B, {n})",
                    shape_text(s)
                )))
            }
        };
        check_finite(f.values(), n, batched, name)?;
        Ok(JointInput {
            floats: f,
            rows,
            batched,
        })
    }

    /// A second joint input that must have the shape of `like`.
    fn joints_like<'py>(
        &self,
        obj: Option<&Bound<'py, PyAny>>,
        name: &str,
        like: &JointInput<'_>,
    ) -> Result<Option<JointInput<'py>>, Fail> {
        let Some(obj) = obj else {
            return Ok(None);
        };
        let j = self.joints(obj, name)?;
        if j.floats.shape() != like.floats.shape() {
            return Err(Fail::input(format!(
                "{name} has shape {} but q has shape {}; give one of the same shape",
                shape_text(j.floats.shape()),
                shape_text(like.floats.shape())
            )));
        }
        Ok(Some(j))
    }

    fn count_error(&self, name: &str, k: usize, per_row: &str) -> Fail {
        let a = &self.arm;
        let n = self.n();
        Fail::input(format!(
            "{name} has {k} value{}{per_row} but the chain {} -> {} has {n} joint{} ({}); give one value per joint, in that order",
            plural(k),
            a.base,
            a.tip,
            plural(n),
            self.names().join(", ")
        ))
    }

    fn from_any(chain: AnyChain, names: Vec<String>, source: &str) -> Self {
        Self::new(
            UrdfChain {
                chain,
                joint_names: names,
                base: "base".into(),
                tip: "tool".into(),
                robot: source.into(),
            },
            Err(no_inertias(if source == "dh" {
                "a DH table"
            } else {
                "screws"
            })),
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn dynamics_call<'py>(
        &self,
        py: Python<'py>,
        term: Term,
        q: &Bound<'py, PyAny>,
        a: (Option<&Bound<'py, PyAny>>, &str),
        b: (Option<&Bound<'py, PyAny>>, &str),
        gravity: Option<&Bound<'py, PyAny>>,
        tip_wrench: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if let Some(c) = &self.coupled {
            return self.coupled_dynamics(py, c, term, q, a, b, gravity, tip_wrench);
        }
        let model = self.model()?;
        let qj = self.joints(q, "q")?;
        let aj = self.joints_like(a.0, a.1, &qj)?;
        let bj = self.joints_like(b.0, b.1, &qj)?;
        let mut m = model.dynamics;
        if let Some(g) = gravity {
            let g = fixed::<3>(g, "gravity")?;
            m = with_dynamics!(&m, d => d.with_gravity(Vec3::from(g)).map(AnyDynamics::from))
                .map_err(|e| Fail::input(format!("gravity: {e}")))?;
        }
        let tip = match tip_wrench {
            Some(w) => Some(Wrench::from(fixed::<6>(w, "tip_wrench")?)),
            None => None,
        };
        let n = self.arm.dof();
        let tail = if matches!(term, Term::Mass) {
            vec![n, n]
        } else {
            vec![n]
        };
        let mut out = vec![0.0; qj.rows * tail.iter().product::<usize>()];
        let args = DynArgs {
            q: qj.floats.values(),
            a: aj.as_ref().map(|j| j.floats.values()),
            b: bj.as_ref().map(|j| j.floats.values()),
            tip,
        };
        let done = maybe_detach(
            py,
            qj.batched,
            || with_dynamics!(&m, d => dynamics_rows(d, term, &args, &mut out)),
        );
        if let Err((row, e)) = done {
            let at = if qj.batched {
                format!(" at q[{row}]")
            } else {
                String::new()
            };
            return Err(Fail::model(format!("forward dynamics failed{at}: {e}")).into());
        }
        output(py, &qj.shape(&tail), out)
    }
}

#[pymethods]
impl Robot {
    /// The serial chain from link `base` to link `tip` of a URDF file, with its dynamic
    /// model when the links carry `<inertial>` elements.
    ///
    /// Raises `ModelError` with the CLI's message for a file or chain it cannot use.
    #[staticmethod]
    fn from_urdf(
        py: Python<'_>,
        path: std::path::PathBuf,
        base: &str,
        tip: &str,
    ) -> PyResult<Self> {
        let path = Path::new(&path);
        let coupled = py.detach(|| urdf::load_coupled(path, base, tip));
        match coupled {
            Ok(c) if c.is_coupled() => {
                let d = py.detach(|| urdf::load_coupled_dynamics(path, base, tip));
                Ok(Self::loaded_coupled(c, d))
            }
            Ok(c) => {
                let dynamics = py.detach(|| urdf::load_dynamics(path, base, tip));
                Self::loaded((Ok(c.joints), dynamics))
            }
            Err(e) => Err(urdf_fail(&e).into()),
        }
    }

    /// As `from_urdf`, from the text of a URDF file.
    #[staticmethod]
    fn from_urdf_string(text: &str, base: &str, tip: &str) -> PyResult<Self> {
        match urdf::coupled_from_str(text, base, tip) {
            Ok(c) if c.is_coupled() => Ok(Self::loaded_coupled(
                c,
                urdf::coupled_dynamics_from_str(text, base, tip),
            )),
            Ok(c) => Self::loaded((Ok(c.joints), urdf::dynamics_from_str(text, base, tip))),
            Err(e) => Err(urdf_fail(&e).into()),
        }
    }

    /// A chain from a Denavit–Hartenberg table: `dh` has one row `(a, alpha, d, theta)`
    /// per joint (m, rad; `theta` and `d` at q = 0), `convention` is `"standard"` or
    /// `"modified"` (Craig), `kinds` a string of `R` (revolute) and `P` (prismatic),
    /// `tool` the 4×4 transform from the last DH frame to the tool, `limits` a dict of
    /// per-joint arrays (`lower`, `upper`, `velocity`, `acceleration`, `jerk`).
    #[staticmethod]
    #[pyo3(signature = (dh, convention="standard", kinds=None, tool=None, limits=None, joint_names=None))]
    fn from_dh(
        dh: &Bound<'_, PyAny>,
        convention: &str,
        kinds: Option<&str>,
        tool: Option<&Bound<'_, PyAny>>,
        limits: Option<&Bound<'_, PyDict>>,
        joint_names: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let table = floats(dh, "dh")?;
        let n = match *table.shape() {
            [n, 4] if (1..=MAX_JOINTS).contains(&n) => n,
            ref s => {
                return Err(Fail::input(format!(
                    "dh has shape {}; give one row (a, alpha, d, theta) per joint, shape (N, 4) with N from 1 to {MAX_JOINTS}",
                    shape_text(s)
                ))
                .into())
            }
        };
        check_finite(table.values(), 4, true, "dh")?;
        let conv = match convention {
            "standard" => DhConvention::Standard,
            "modified" => DhConvention::Modified,
            other => {
                return Err(Fail::input(format!(
                    "convention is '{other}'; give 'standard' or 'modified'"
                ))
                .into())
            }
        };
        let kinds: Vec<JointKind> = match kinds {
            None => vec![JointKind::Revolute; n],
            Some(k) => k
                .chars()
                .map(|c| match c {
                    'R' | 'r' => Ok(JointKind::Revolute),
                    'P' | 'p' => Ok(JointKind::Prismatic),
                    other => Err(Fail::input(format!(
                        "kinds has '{other}'; give one letter per joint: R (revolute) or P (prismatic)"
                    ))),
                })
                .collect::<Result<_, _>>()?,
        };
        if kinds.len() != n {
            return Err(Fail::input(format!(
                "kinds has {} letter{} but dh has {n} row{}; give one letter per joint",
                kinds.len(),
                plural(kinds.len()),
                plural(n)
            ))
            .into());
        }
        let tool = match tool {
            Some(t) => target_pose(t, "tool")?,
            None => Pose::identity(),
        };
        let lim = limits_from(limits, n)?;
        let names = names_for(n, joint_names)?;
        let v = table.values();
        let row = |i: usize| DhRow {
            a: v[4 * i],
            alpha: v[4 * i + 1],
            d: v[4 * i + 2],
            theta: v[4 * i + 3],
            kind: kinds[i],
        };
        let chain: Result<AnyChain, chasles_core::ChainError> = by_dof!(n, N => {
            let rows: [DhRow<f64>; N] = core::array::from_fn(row);
            let l: [JointLimits<f64>; N] = core::array::from_fn(|i| lim[i]);
            chain_from_dh(&rows, conv, &tool, l).map(AnyChain::from)
        }, _ => Err(chasles_core::ChainError::NonFinite { joint: None }));
        let chain = chain.map_err(|e| chain_fail(&e))?;
        Ok(Self::from_any(chain, names, "dh"))
    }

    /// A chain from its space screws: `screws` has one row `(v, ω)` per joint at the
    /// home configuration (base frame; `ω = 0` for a prismatic joint), `home` is the
    /// 4×4 tool pose at q = 0, `limits` as for `from_dh`.
    #[staticmethod]
    #[pyo3(signature = (screws, home, limits=None, joint_names=None))]
    fn from_screws(
        screws: &Bound<'_, PyAny>,
        home: &Bound<'_, PyAny>,
        limits: Option<&Bound<'_, PyDict>>,
        joint_names: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let s = floats(screws, "screws")?;
        let n = match *s.shape() {
            [n, 6] if (1..=MAX_JOINTS).contains(&n) => n,
            ref sh => {
                return Err(Fail::input(format!(
                    "screws has shape {}; give one row (v, w) per joint, shape (N, 6) with N from 1 to {MAX_JOINTS}",
                    shape_text(sh)
                ))
                .into())
            }
        };
        check_finite(s.values(), 6, true, "screws")?;
        let home = target_pose(home, "home")?;
        let lim = limits_from(limits, n)?;
        let names = names_for(n, joint_names)?;
        let v = s.values();
        let chain: Result<AnyChain, chasles_core::ChainError> = by_dof!(n, N => {
            let xi: [Twist<f64>; N] = core::array::from_fn(|i| {
                let r = &v[6 * i..6 * i + 6];
                Twist::new(r[0], r[1], r[2], r[3], r[4], r[5])
            });
            let l: [JointLimits<f64>; N] = core::array::from_fn(|i| lim[i]);
            Chain::new(xi, home).and_then(|c| c.with_limits(l)).map(AnyChain::from)
        }, _ => Err(chasles_core::ChainError::NonFinite { joint: None }));
        let chain = chain.map_err(|e| chain_fail(&e))?;
        Ok(Self::from_any(chain, names, "screws"))
    }

    /// The number of movable joints (of independent joints, on a chain with coupled
    /// ones).
    #[getter]
    fn dof(&self) -> usize {
        self.n()
    }

    /// The movable joints' names, base to tip (the order of every joint vector); the
    /// independent joints', on a chain with coupled ones.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names().to_vec()
    }

    /// Every movable joint of the chain, coupled ones included, base to tip.
    #[getter]
    fn chain_joint_names(&self) -> Vec<String> {
        self.arm.joint_names.clone()
    }

    /// The coupled joints: `(joint, independent joint, multiplier, offset)` each,
    /// `joint = multiplier * independent + offset`; empty for an ordinary chain.
    #[getter]
    fn coupled_joints(&self) -> Vec<(String, String, f64, f64)> {
        self.coupled.as_ref().map_or_else(Vec::new, |c| {
            c.arm
                .mimics()
                .into_iter()
                .map(|m| (m.joint, m.coordinate, m.multiplier, m.offset))
                .collect()
        })
    }

    /// The base link (`"base"` for a DH or screw chain).
    #[getter]
    fn base(&self) -> String {
        self.arm.base.clone()
    }

    /// The tip link (`"tool"` for a DH or screw chain).
    #[getter]
    fn tip(&self) -> String {
        self.arm.tip.clone()
    }

    /// The robot's name from the URDF (`"dh"` or `"screws"` otherwise).
    #[getter]
    fn name(&self) -> String {
        self.arm.robot.clone()
    }

    /// The joint kinds, base to tip: `"revolute"` or `"prismatic"`.
    #[getter]
    fn kinds(&self) -> Vec<&'static str> {
        let kinds = self.arm.chain.kinds();
        self.names()
            .iter()
            .filter_map(|n| {
                let i = self.arm.joint_names.iter().position(|m| m == n)?;
                kinds.get(i)
            })
            .map(|k| match k {
                JointKind::Prismatic => "prismatic",
                _ => "revolute",
            })
            .collect()
    }

    /// The joint limits: a dict of arrays of shape `(N,)`, `lower`, `upper` (rad or m,
    /// ±inf when none), `velocity`, `acceleration`, `jerk`.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = self
            .coupled
            .as_ref()
            .map_or(self.arm.chain.limits(), |c| c.arm.limits.as_slice());
        let d = PyDict::new(py);
        let col = |f: fn(&JointLimits<f64>) -> f64| l.iter().map(f).collect::<Vec<f64>>();
        d.set_item("lower", output(py, &[l.len()], col(|x| x.lower))?)?;
        d.set_item("upper", output(py, &[l.len()], col(|x| x.upper))?)?;
        d.set_item("velocity", output(py, &[l.len()], col(|x| x.velocity))?)?;
        d.set_item(
            "acceleration",
            output(py, &[l.len()], col(|x| x.acceleration))?,
        )?;
        d.set_item("jerk", output(py, &[l.len()], col(|x| x.jerk))?)?;
        Ok(d)
    }

    /// The tool pose at q = 0, `(4, 4)`.
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut o = vec![0.0; 16];
        match &self.coupled {
            Some(c) => put_pose(&c.arm.fk(&vec![0.0; c.arm.dof()]), &mut o),
            None => put_pose(self.arm.chain.home(), &mut o),
        }
        output(py, &[4, 4], o)
    }

    /// The space screws `(v, ω)` at q = 0, one row per joint, `(N, 6)` (per joint of
    /// `chain_joint_names` on a chain with coupled joints).
    #[getter]
    fn screws<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.arm.chain.space_screws();
        let v = s.iter().flat_map(|x| x.to_array()).collect();
        output(py, &[s.len(), 6], v)
    }

    /// How `ik` solves this chain by default: `closed form (FAMILY)` or `numeric`.
    #[getter]
    fn ik_family(&self) -> String {
        if self.coupled.is_some() {
            return "numeric".to_owned();
        }
        chasles_host::offline::ik_family(&self.arm.chain)
    }

    /// Whether the robot has a dynamic model (a URDF with `<inertial>` elements).
    #[getter]
    fn has_dynamics(&self) -> bool {
        match &self.coupled {
            Some(c) => c.dynamics.is_ok(),
            None => self.model.is_ok(),
        }
    }

    /// The mass the joints carry (kg). Raises `ModelError` without a dynamic model.
    #[getter]
    fn total_mass(&self) -> PyResult<f64> {
        if let Some(c) = &self.coupled {
            let d = c.dynamics.as_ref().map_err(|m| Fail::model(m.clone()))?;
            return Ok(d.dynamics.total_mass());
        }
        let m = self.model()?;
        Ok(with_dynamics!(&m.dynamics, d => d.total_mass()))
    }

    /// What the URDF import approximated (links off the chain), one line each.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        if let Some(c) = &self.coupled {
            return c
                .dynamics
                .as_ref()
                .map(|d| d.dynamics.warnings.clone())
                .unwrap_or_default();
        }
        self.model
            .as_ref()
            .map(|m| m.warnings.clone())
            .unwrap_or_default()
    }

    /// The tool pose `g_st(q)` (tool to base): `(4, 4)`, or `(B, 4, 4)` for a batch.
    fn fk<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let j = self.joints(q, "q")?;
        let mut out = vec![0.0; j.rows * 16];
        if let Some(c) = &self.coupled {
            Self::coupled_fk(c, j.floats.values(), |i, r| {
                out[16 * i..16 * (i + 1)].copy_from_slice(&r.pose.concat());
            })?;
            return output(py, &j.shape(&[4, 4]), out);
        }
        let (qv, chain) = (j.floats.values(), &self.arm.chain);
        maybe_detach(
            py,
            j.batched,
            || with_chain!(chain, c => fk_rows(c, qv, &mut out)),
        );
        output(py, &j.shape(&[4, 4]), out)
    }

    /// The geometric Jacobian, rows `(v, ω)`: `(6, N)`, or `(B, 6, N)` for a batch.
    /// `frame`: `"space"` (J^s, base frame), `"body"` (J^b, tool frame) or
    /// `"world_aligned"` (rows (ṗ, ω) of the tool origin in base axes, Pinocchio's
    /// LOCAL_WORLD_ALIGNED).
    #[pyo3(signature = (q, frame="space"))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let f = self::frame(frame)?;
        let j = self.joints(q, "q")?;
        let n = self.n();
        let mut out = vec![0.0; j.rows * 6 * n];
        if let Some(c) = &self.coupled {
            use chasles_core::ReferenceFrame as F;
            Self::coupled_fk(c, j.floats.values(), |i, r| {
                let rows = match f {
                    F::Space => &r.jacobian_space,
                    F::Body => &r.jacobian_body,
                    F::WorldAligned => &r.jacobian_base,
                };
                out[6 * n * i..6 * n * (i + 1)].copy_from_slice(&rows.concat());
            })?;
            return output(py, &j.shape(&[6, n]), out);
        }
        let (qv, chain) = (j.floats.values(), &self.arm.chain);
        maybe_detach(
            py,
            j.batched,
            || with_chain!(chain, c => jacobian_rows(c, f, qv, &mut out)),
        );
        output(py, &j.shape(&[6, n]), out)
    }

    /// The pose and both Jacobians in one pass: `(pose, J_space, J_body)` with the
    /// shapes of `fk` and `jacobian`.
    fn kinematics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let j = self.joints(q, "q")?;
        let n = self.n();
        let mut pose = vec![0.0; j.rows * 16];
        let mut space = vec![0.0; j.rows * 6 * n];
        let mut body = vec![0.0; j.rows * 6 * n];
        if let Some(c) = &self.coupled {
            Self::coupled_fk(c, j.floats.values(), |i, r| {
                pose[16 * i..16 * (i + 1)].copy_from_slice(&r.pose.concat());
                space[6 * n * i..6 * n * (i + 1)].copy_from_slice(&r.jacobian_space.concat());
                body[6 * n * i..6 * n * (i + 1)].copy_from_slice(&r.jacobian_body.concat());
            })?;
            return Ok((
                output(py, &j.shape(&[4, 4]), pose)?,
                output(py, &j.shape(&[6, n]), space)?,
                output(py, &j.shape(&[6, n]), body)?,
            ));
        }
        let (qv, chain) = (j.floats.values(), &self.arm.chain);
        maybe_detach(
            py,
            j.batched,
            || with_chain!(chain, c => kinematics_rows(c, qv, (&mut pose, &mut space, &mut body))),
        );
        Ok((
            output(py, &j.shape(&[4, 4]), pose)?,
            output(py, &j.shape(&[6, n]), space)?,
            output(py, &j.shape(&[6, n]), body)?,
        ))
    }

    /// Inverse dynamics `τ = M q̈ + C q̇ + g + J^bᵀ F_tip` (N·m or N): `qd`, `qdd`
    /// default to zero, `gravity` to (0, 0, -9.81) m/s² in the base frame,
    /// `tip_wrench` `(f, τ)` exerted by the tool, tool frame, to none.
    #[pyo3(signature = (q, qd=None, qdd=None, gravity=None, tip_wrench=None))]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: Option<&Bound<'py, PyAny>>,
        qdd: Option<&Bound<'py, PyAny>>,
        gravity: Option<&Bound<'py, PyAny>>,
        tip_wrench: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.dynamics_call(
            py,
            Term::Inverse,
            q,
            (qd, "qd"),
            (qdd, "qdd"),
            gravity,
            tip_wrench,
        )
    }

    /// Gravity torques `g(q)`: the torques that hold the arm still.
    #[pyo3(signature = (q, gravity=None))]
    fn gravity_torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.dynamics_call(
            py,
            Term::Gravity,
            q,
            (None, "qd"),
            (None, "qdd"),
            gravity,
            None,
        )
    }

    /// Coriolis and centrifugal torques `C(q, q̇) q̇`.
    fn coriolis_torques<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.dynamics_call(
            py,
            Term::Coriolis,
            q,
            (Some(qd), "qd"),
            (None, "qdd"),
            None,
            None,
        )
    }

    /// The joint-space mass matrix `M(q)`: `(N, N)`, or `(B, N, N)`.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.dynamics_call(py, Term::Mass, q, (None, "qd"), (None, "qdd"), None, None)
    }

    /// Forward dynamics `q̈ = M⁻¹ (τ − C q̇ − g − J^bᵀ F_tip)`.
    #[pyo3(signature = (q, qd, tau, gravity=None, tip_wrench=None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
        tip_wrench: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.dynamics_call(
            py,
            Term::Forward,
            q,
            (Some(qd), "qd"),
            (Some(tau), "tau"),
            gravity,
            tip_wrench,
        )
    }

    /// Inverse kinematics for the 4×4 tool pose `target` (tool to base), with the
    /// result fields of `chasles ik --json`: closed form for a 6R chain of a supported
    /// family (falling back to the numeric solver when no solution is within the
    /// limits), numeric otherwise. `all_solutions=False` keeps the first solution
    /// (nearest `seed`); `position_only`, `weights` (six weights on the position and
    /// orientation error, base axes) or `axis` (the tool's z axis, or `tool_axis`,
    /// along this base-frame direction, at the target's position) use the core's
    /// weighted numeric solver.
    #[pyo3(signature = (target, seed=None, all_solutions=false, position_only=false, weights=None, solver="auto", axis=None, tool_axis=None))]
    #[allow(clippy::too_many_arguments)]
    fn ik(
        &self,
        py: Python<'_>,
        target: &Bound<'_, PyAny>,
        seed: Option<&Bound<'_, PyAny>>,
        all_solutions: bool,
        position_only: bool,
        weights: Option<&Bound<'_, PyAny>>,
        solver: &str,
        axis: Option<&Bound<'_, PyAny>>,
        tool_axis: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<crate::ik::IkResult> {
        crate::ik::ik(
            self,
            py,
            target,
            seed,
            all_solutions,
            position_only,
            weights,
            axis,
            tool_axis,
            solver,
        )
    }

    /// A path of tool positions `(M, 3)` solved into joint targets `(M, N)`, as
    /// `chasles stream --position-only` (or `--axis`) does: the first row from `seed`
    /// (and restarts), each later row from the row before's solution, so consecutive
    /// rows stay on one branch; a row not reached within `within` (m, rad), or only
    /// with a joint moving more than `max_step` from the row before, raises
    /// `UnreachableError` naming it. `axis` (with `tool_axis`) holds the tool's axis
    /// along a base-frame direction; without it, position only.
    #[pyo3(signature = (positions, seed, axis=None, tool_axis=None, max_step=0.5, within=(1e-3, 1e-2)))]
    #[allow(clippy::too_many_arguments)]
    fn ik_path<'py>(
        &self,
        py: Python<'py>,
        positions: &Bound<'py, PyAny>,
        seed: &Bound<'py, PyAny>,
        axis: Option<&Bound<'py, PyAny>>,
        tool_axis: Option<&Bound<'py, PyAny>>,
        max_step: f64,
        within: (f64, f64),
    ) -> PyResult<Bound<'py, PyAny>> {
        crate::ik::ik_path(self, py, positions, seed, axis, tool_axis, max_step, within)
    }

    /// The jerk-limited joint move from `q0` to `q1` (both at rest, within the position
    /// limits) the controller would run: velocity, acceleration and jerk limits from
    /// the chain (or `limits`, a dict of `(N,)` arrays), scaled by `speed` and `accel`.
    #[pyo3(signature = (q0, q1, limits=None, speed=1.0, accel=1.0))]
    fn plan_joints(
        &self,
        q0: &Bound<'_, PyAny>,
        q1: &Bound<'_, PyAny>,
        limits: Option<&Bound<'_, PyDict>>,
        speed: f64,
        accel: f64,
    ) -> PyResult<crate::plan::Trajectory> {
        self.independent()?;
        crate::plan::plan_joints(self, q0, q1, limits, speed, accel)
    }

    /// The straight line of the tool from its pose at `q0` to the 4×4 pose `target`,
    /// as `chasles plan line`: sampled every `period` seconds, joints by inverse
    /// kinematics continued sample to sample.
    #[pyo3(signature = (q0, target, speed=1.0, accel=1.0, period=0.001))]
    fn plan_line(
        &self,
        py: Python<'_>,
        q0: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        speed: f64,
        accel: f64,
        period: f64,
    ) -> PyResult<crate::plan::LinePlan> {
        self.independent()?;
        crate::plan::plan_line(self, py, q0, target, speed, accel, period)
    }

    fn __repr__(&self) -> String {
        let a = &self.arm;
        format!(
            "Robot('{}', {} -> {}, {} joint{})",
            a.robot,
            a.base,
            a.tip,
            self.n(),
            plural(self.n())
        )
    }
}

impl Robot {
    /// [`Robot::dynamics_call`] on a chain with coupled joints: the host's
    /// `offline::coupled::dynamics` row by row (`Cᵀ τ`, `Cᵀ M C` of the full chain).
    #[allow(clippy::too_many_arguments)]
    fn coupled_dynamics<'py>(
        &self,
        py: Python<'py>,
        c: &Coupled,
        term: Term,
        q: &Bound<'py, PyAny>,
        a: (Option<&Bound<'py, PyAny>>, &str),
        b: (Option<&Bound<'py, PyAny>>, &str),
        gravity: Option<&Bound<'py, PyAny>>,
        tip_wrench: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        use chasles_host::offline::{coupled, DynamicsInput};
        let d = c.dynamics.as_ref().map_err(|m| Fail::model(m.clone()))?;
        let qj = self.joints(q, "q")?;
        let aj = self.joints_like(a.0, a.1, &qj)?;
        let bj = self.joints_like(b.0, b.1, &qj)?;
        let gravity = match gravity {
            Some(g) => Some(fixed::<3>(g, "gravity")?),
            None => None,
        };
        let wrench = match tip_wrench {
            Some(w) => Some(fixed::<6>(w, "tip_wrench")?),
            None => None,
        };
        let n = c.arm.dof();
        let mass = matches!(term, Term::Mass);
        let tail = if mass { vec![n, n] } else { vec![n] };
        let width = tail.iter().product::<usize>();
        let mut out = vec![0.0; qj.rows * width];
        let row = |j: &Option<JointInput<'_>>, i: usize| {
            j.as_ref()
                .map(|j| j.floats.values()[i * n..(i + 1) * n].to_vec())
        };
        for (i, o) in out.chunks_exact_mut(width).enumerate() {
            let x = &qj.floats.values()[i * n..(i + 1) * n];
            let (ra, rb) = (row(&aj, i), row(&bj, i));
            // Forward dynamics: the bias at ẍ = 0, then M ẍ = τ − bias.
            let (qd, qdd) = match term {
                Term::Inverse => (ra.as_deref(), rb.as_deref()),
                Term::Coriolis | Term::Forward => (ra.as_deref(), None),
                Term::Gravity | Term::Mass => (None, None),
            };
            let input = DynamicsInput {
                q: x,
                qd,
                qdd,
                gravity,
                wrench: if matches!(term, Term::Inverse | Term::Forward) {
                    wrench
                } else {
                    None
                },
            };
            let r = coupled::dynamics(d, &input).map_err(|e| Fail::model(e.to_string()))?;
            match term {
                Term::Inverse => o.copy_from_slice(&r.tau),
                Term::Gravity => o.copy_from_slice(&r.gravity_torque),
                Term::Coriolis => o.copy_from_slice(&r.coriolis),
                Term::Mass => o.copy_from_slice(&r.mass_matrix.concat()),
                Term::Forward => {
                    let rhs: Vec<f64> = rb
                        .unwrap_or_default()
                        .iter()
                        .zip(&r.tau)
                        .map(|(t, h)| t - h)
                        .collect();
                    let x = solve_spd(&r.mass_matrix, &rhs).ok_or_else(|| {
                        let at = if qj.batched {
                            format!(" at q[{i}]")
                        } else {
                            String::new()
                        };
                        Fail::model(format!(
                            "forward dynamics failed{at}: mass matrix is not positive definite (a joint moves no inertia)"
                        ))
                    })?;
                    o.copy_from_slice(&x);
                }
            }
        }
        output(py, &qj.shape(&tail), out)
    }

    fn loaded_coupled(
        arm: urdf::CoupledArm,
        dynamics: Result<urdf::CoupledDynamics, UrdfError>,
    ) -> Self {
        let dynamics = dynamics.map_err(|e| urdf_fail(&e).message);
        Self {
            arm: arm.joints.clone(),
            model: Err(
                "a chain with coupled joints has its dynamics in its coordinates".to_owned(),
            ),
            coupled: Some(Box::new(Coupled { arm, dynamics })),
        }
    }

    fn loaded(
        (arm, dynamics): (
            Result<UrdfChain, UrdfError>,
            Result<urdf::UrdfDynamics, UrdfError>,
        ),
    ) -> PyResult<Self> {
        let arm = arm.map_err(|e| urdf_fail(&e))?;
        let model = match dynamics {
            Ok(d) => model_of(&d),
            Err(e) => Err(urdf_fail(&e).message),
        };
        Ok(Self::new(arm, model))
    }
}

/// `A x = b` for a symmetric positive-definite `A` (rows), by Cholesky; `None` when
/// `A` is not numerically positive definite.
fn solve_spd(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let scale = (0..n).fold(0.0f64, |s, i| s.max(a[i][i]));
    let floor = scale * f64::EPSILON * n as f64;
    let mut l = vec![vec![0.0; n]; n];
    for j in 0..n {
        let d = a[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        if d.partial_cmp(&floor) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        l[j][j] = d.sqrt();
        for i in j + 1..n {
            l[i][j] = (a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        x[i] = (y[i] - (i + 1..n).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}
