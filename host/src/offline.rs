//! The offline computations of the `chasles` tool (no device needed), as serialisable
//! reports whose JSON form is the contract of `docs/design.md` §7.
//!
//! Each function takes a [`UrdfChain`] and runtime-sized joint vectors, checks them, and
//! runs the core's fixed-size code through [`with_chain!`](crate::with_chain).
//! Jacobians are reported as 6 rows of `N` numbers, rows ordered `(v, ω)` — linear
//! first (`"twist_order": "v_w"`).

use chasles_core::ik::Family;
use chasles_core::nalgebra::SMatrix;
use chasles_core::path::{CartesianLimits, LinePath, PathError};
use chasles_core::trajectory::{AxisLimits, AxisState, JointTrajectory, Profile, TrajectoryError};
use chasles_core::{
    so3, solve_numeric, AnalyticIk, Chain, IkError, JointKind, JointLimits, Joints, Mat3,
    NumericConfig, Pose, Vec3,
};
use serde::Serialize;

use crate::any_chain::AnyChain;
use crate::urdf::{UrdfChain, UrdfDynamics};
use crate::with_chain;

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

/// Manipulability measures of the body Jacobian (the same singular values as the
/// base-frame geometric Jacobian, which differs from it by a rotation).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ManipulabilityReport {
    /// Which Jacobian the measures are of: `"body"`.
    pub jacobian: &'static str,
    /// The `min(6, N)` singular values, largest first.
    pub singular_values: Vec<f64>,
    /// `σ_min`.
    pub sigma_min: f64,
    /// `σ_min / σ_max`.
    pub inverse_condition: f64,
    /// Yoshikawa's `√det(J Jᵀ)` (product of the singular values).
    pub yoshikawa: f64,
}

/// Forward kinematics at one configuration. The first four fields are the required
/// keys of `chasles fk --json`; the others are additions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FkReport {
    /// `g_st(θ)` (tool to base) as a row-major 4×4 homogeneous matrix.
    pub pose: [[f64; 4]; 4],
    /// Spatial Jacobian `J^s`: 6 rows `(v, ω)` of `N` numbers, base frame.
    pub jacobian_space: Vec<Vec<f64>>,
    /// Body Jacobian `J^b`: 6 rows `(v, ω)` of `N` numbers, tool frame.
    pub jacobian_body: Vec<Vec<f64>>,
    /// Always [`TWIST_ORDER`].
    pub twist_order: &'static str,
    /// The movable joints, in the order of the Jacobian columns.
    pub joint_names: Vec<String>,
    /// The geometric Jacobian in the base frame: rows `(ṗ, ω)`, tool-origin velocity
    /// and angular velocity, both in base coordinates (`blockdiag(R, R) J^b`).
    pub jacobian_base: Vec<Vec<f64>>,
    /// Manipulability of `J^b`.
    pub manipulability: ManipulabilityReport,
}

impl FkReport {
    /// The rotation block of [`FkReport::pose`].
    #[must_use]
    pub fn rotation(&self) -> Mat3<f64> {
        Mat3::from_fn(|i, j| self.pose[i][j])
    }

    /// The translation of [`FkReport::pose`] (m).
    #[must_use]
    pub fn translation(&self) -> Vec3<f64> {
        Vec3::new(self.pose[0][3], self.pose[1][3], self.pose[2][3])
    }

    /// Roll, pitch, yaw of the tool rotation, URDF convention `R = Rz(y) Ry(p) Rx(r)`.
    #[must_use]
    pub fn rpy(&self) -> [f64; 3] {
        let (r, p, y) = so3::to_rpy(&self.rotation());
        [r, p, y]
    }
}

/// A matrix as a vector of rows.
#[must_use]
pub fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

fn fk_n<const N: usize>(c: &Chain<f64, N>, q: &[f64], names: &[String]) -> FkReport {
    let k = c.kinematics(&Joints::<f64, N>::from_column_slice(q));
    let h = k.pose.to_homogeneous();
    let m = chasles_core::Manipulability::of(&k.jacobian_body);
    FkReport {
        pose: core::array::from_fn(|i| core::array::from_fn(|j| h[(i, j)])),
        jacobian_space: rows(&k.jacobian_space),
        jacobian_body: rows(&k.jacobian_body),
        twist_order: TWIST_ORDER,
        joint_names: names.to_vec(),
        jacobian_base: rows(&k.jacobian_world_aligned()),
        manipulability: ManipulabilityReport {
            jacobian: "body",
            singular_values: m.singular_values.as_slice().to_vec(),
            sigma_min: m.sigma_min,
            inverse_condition: m.inverse_condition,
            yoshikawa: m.yoshikawa,
        },
    }
}

/// Forward kinematics of `arm` at `q` (one value per joint, radians or metres).
///
/// # Errors
/// [`JointsError`] when `q` does not fit the chain.
pub fn fk(arm: &UrdfChain, q: &[f64]) -> Result<FkReport, JointsError> {
    check_joints(arm, q)?;
    Ok(with_chain!(&arm.chain, c => fk_n(c, q, &arm.joint_names)))
}

// ---- inverse kinematics ----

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

fn numeric_config() -> NumericConfig<f64> {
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
    let q: Vec<f64> = s.q.iter().copied().collect();
    Ok(IkReport {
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
    })
}

/// How [`ik`] solves `chain` by default: `closed form (FAMILY)` for a 6R chain of a
/// family the closed-form solvers cover, else `numeric`.
#[must_use]
pub fn ik_family(chain: &AnyChain) -> String {
    if let AnyChain::C6(c) = chain {
        if let Ok(ik) = AnalyticIk::new(c) {
            return format!("closed form ({})", family_name(ik.classification().family));
        }
    }
    "numeric".to_owned()
}

fn family_name(f: Family) -> &'static str {
    match f {
        Family::SphericalWristIntersecting => "spherical_wrist_intersecting",
        Family::SphericalWristParallel => "spherical_wrist_parallel",
        Family::ThreeParallel => "three_parallel",
        _ => "other",
    }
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

// ---- dynamics ----

/// Why a dynamics request could not be answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DynamicsRequestError {
    /// A joint vector (`"q"`, `"qd"` or `"qdd"`) does not fit the chain.
    #[error("{which}: {error}")]
    Joints {
        /// Which vector.
        which: &'static str,
        /// What is wrong with it.
        error: JointsError,
    },
    /// The gravity vector or the tip wrench has a non-finite entry.
    #[error("{which} is not finite")]
    NonFinite {
        /// `"gravity"` or `"wrench"`.
        which: &'static str,
    },
    /// The core rejected the model (a check the import does not repeat).
    #[error("invalid dynamic model: {0}")]
    Model(chasles_core::DynamicsError),
}

/// Inverse dynamics at one state. The five fields are the keys of
/// `chasles dynamics --json` (`docs/design.md` §7); the others are additions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DynamicsReport {
    /// `τ = M q̈ + C q̇ + g + J^bᵀ F_tip`, one value per joint (N m or N).
    pub tau: Vec<f64>,
    /// `g(q)`: the torques that hold the arm still against gravity.
    pub gravity_torque: Vec<f64>,
    /// `C(q, q̇) q̇`: Coriolis and centrifugal torques.
    pub coriolis: Vec<f64>,
    /// `M(q)`: N rows of N numbers, symmetric positive definite.
    pub mass_matrix: Vec<Vec<f64>>,
    /// The mass the joints carry (kg): every body the chain moves.
    pub total_mass: f64,
    /// The movable joints, in the order of the values.
    pub joint_names: Vec<String>,
    /// The gravity vector used (base frame, m/s²).
    pub gravity: [f64; 3],
    /// The tip wrench used: `(f, τ)` exerted by the tool, tool frame.
    pub wrench: [f64; 6],
}

/// One state of a dynamics request: `qd` and `qdd` default to zero, gravity to
/// `(0, 0, −9.81)`, the tip wrench to none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DynamicsInput<'a> {
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities (zero when `None`).
    pub qd: Option<&'a [f64]>,
    /// Joint accelerations (zero when `None`).
    pub qdd: Option<&'a [f64]>,
    /// Gravity in the base frame (m/s²).
    pub gravity: Option<[f64; 3]>,
    /// Tip wrench `(f, τ)` exerted by the tool on its environment, tool frame.
    pub wrench: Option<[f64; 6]>,
}

fn dynamics_n<const N: usize>(
    c: &Chain<f64, N>,
    d: &UrdfDynamics,
    input: &DynamicsInput<'_>,
    gravity: [f64; 3],
    wrench: [f64; 6],
) -> Result<DynamicsReport, DynamicsRequestError> {
    let frames: [Pose<f64>; N] = core::array::from_fn(|i| d.frames[i]);
    let bodies: [chasles_core::LinkInertia<f64>; N] = core::array::from_fn(|i| d.bodies[i]);
    let model = chasles_core::DynamicChain::new(*c, &frames, &bodies)
        .and_then(|m| m.with_gravity(Vec3::from(gravity)))
        .map_err(DynamicsRequestError::Model)?;
    let v = |x: Option<&[f64]>| x.map_or_else(Joints::<f64, N>::zeros, Joints::from_column_slice);
    let q = Joints::<f64, N>::from_column_slice(input.q);
    let (qd, qdd) = (v(input.qd), v(input.qdd));
    let f = chasles_core::Wrench::<f64>::from(wrench);
    let tip = input.wrench.is_some().then_some(&f);
    let list = |x: Joints<f64, N>| x.iter().copied().collect::<Vec<f64>>();
    Ok(DynamicsReport {
        tau: list(model.inverse_dynamics(&q, &qd, &qdd, tip)),
        gravity_torque: list(model.gravity_torques(&q)),
        coriolis: list(model.coriolis_torques(&q, &qd)),
        mass_matrix: rows(&model.mass_matrix(&q)),
        total_mass: model.total_mass(),
        joint_names: d.arm.joint_names.clone(),
        gravity,
        wrench,
    })
}

/// Inverse dynamics, gravity and Coriolis torques and the mass matrix of the chain in
/// `d` at one state.
///
/// # Errors
/// [`DynamicsRequestError::Joints`] when a joint vector does not fit the chain,
/// [`DynamicsRequestError::NonFinite`] for a non-finite gravity or wrench,
/// [`DynamicsRequestError::Model`] if the core rejects the imported inertias.
pub fn dynamics(
    d: &UrdfDynamics,
    input: &DynamicsInput<'_>,
) -> Result<DynamicsReport, DynamicsRequestError> {
    let check = |which, x: Option<&[f64]>| match x {
        Some(x) => {
            check_joints(&d.arm, x).map_err(|error| DynamicsRequestError::Joints { which, error })
        }
        None => Ok(()),
    };
    check("q", Some(input.q))?;
    check("qd", input.qd)?;
    check("qdd", input.qdd)?;
    let gravity = input.gravity.unwrap_or([0.0, 0.0, -9.81]);
    if !gravity.iter().all(|x| x.is_finite()) {
        return Err(DynamicsRequestError::NonFinite { which: "gravity" });
    }
    let wrench = input.wrench.unwrap_or([0.0; 6]);
    if !wrench.iter().all(|x| x.is_finite()) {
        return Err(DynamicsRequestError::NonFinite { which: "wrench" });
    }
    with_chain!(&d.arm.chain, c => dynamics_n(c, d, input, gravity, wrench))
}

/// `q` with each revolute joint moved by whole turns (±2π, ±4π) to the value nearest
/// `seed` that stays within its limits.
fn nearest_turns(arm: &UrdfChain, q: &[f64], seed: &[f64]) -> Vec<f64> {
    let tau = std::f64::consts::TAU;
    q.iter()
        .zip(seed)
        .zip(arm.chain.kinds().iter().zip(arm.chain.limits()))
        .map(|((&x, &s), (k, l))| {
            if *k != JointKind::Revolute {
                return x;
            }
            [-2.0, -1.0, 0.0, 1.0, 2.0]
                .into_iter()
                .map(|n| x + n * tau)
                .filter(|y| l.contains(*y))
                .min_by(|a, b| (a - s).abs().total_cmp(&(b - s).abs()))
                .unwrap_or(x)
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

// ---- offline trajectory planning ----

/// Why a move cannot be planned.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// `from` or `to` does not fit the chain.
    #[error("{which}: {error}")]
    Joints {
        /// `from` or `to`.
        which: &'static str,
        /// Why.
        error: JointsError,
    },
    /// `from` or `to` is outside a joint's position limits (the device refuses such a
    /// move).
    #[error("{which} is outside the position limits of joint {}", joint + 1)]
    OutsideLimits {
        /// `from` or `to`.
        which: &'static str,
        /// The first such joint (from 0).
        joint: usize,
    },
    /// The core's planner refused the input.
    #[error("cannot plan the move: {0}")]
    Trajectory(TrajectoryError),
    /// The sample period is not positive and finite.
    #[error("the sample period must be positive and finite")]
    Period,
    /// The move would take more than [`MAX_SAMPLES`] samples at the period: refused
    /// before any sample is built.
    #[error(
        "the move takes {duration:.1} s: more than {MAX_SAMPLES} samples at a {period} s period"
    )]
    TooManySamples {
        /// The move's duration (s).
        duration: f64,
        /// The sample period (s).
        period: f64,
    },
    /// The straight line cannot be made (a non-finite pose, bad limits).
    #[error("cannot make the straight line: {0}")]
    Path(PathError),
    /// The straight line leaves the workspace: no configuration reaches its pose at
    /// `s` (the fraction of the way), following on from the one before.
    #[error("the straight line leaves the workspace {:.1} % of the way along (no joint configuration reaches it there)", s * 100.0)]
    LeavesWorkspace {
        /// Fraction of the path, in `[0, 1]`.
        s: f64,
    },
    /// The straight line takes a joint outside its position limits.
    #[error("the straight line takes joint {} outside its position limits {:.1} % of the way along", joint + 1, s * 100.0)]
    LeavesLimits {
        /// The joint (from 0).
        joint: usize,
        /// Fraction of the path.
        s: f64,
    },
}

/// How a plan is scaled and sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    /// Fraction of the velocity limits the move may use, in `(0, 1]`.
    pub speed: f64,
    /// Fraction of the acceleration limits the move may use, in `(0, 1]`.
    pub accel: f64,
    /// The sample period (s).
    pub period: f64,
}

/// One sample of a planned move, in joint space.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PlanSample {
    /// Time from the start (s).
    pub t: f64,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations.
    pub qdd: Vec<f64>,
}

/// A planned move in joint space, sampled: a joint move ([`plan_joints`]), or the
/// joints along a straight line ([`LinePlan::joints`]).
#[derive(Clone, Debug, PartialEq)]
pub struct JointPlan {
    /// The duration (s): of the joint move, every joint starting at 0 and arriving
    /// together; of a line, its Cartesian time scaling.
    pub duration: f64,
    /// The sample period (s).
    pub period: f64,
    /// The joints' names.
    pub joint_names: Vec<String>,
    /// The limits the peaks are compared with, per joint: for a joint move the ones it
    /// was planned within (those given, scaled by `speed`/`accel`); for a line those
    /// given (not scaled).
    pub limits: Vec<AxisLimits<f64>>,
    /// Largest `|q̇|` per joint over the samples.
    pub peak_velocity: Vec<f64>,
    /// Largest `|q̈|` per joint over the samples.
    pub peak_acceleration: Vec<f64>,
    /// Samples every `period` from 0, and one at `duration` (a joint move's target, at
    /// rest).
    pub samples: Vec<PlanSample>,
}

impl JointPlan {
    /// The plan of `samples` over `n` joints, with its peaks.
    fn new(
        n: usize,
        (duration, period): (f64, f64),
        joint_names: &[String],
        limits: Vec<AxisLimits<f64>>,
        samples: Vec<PlanSample>,
    ) -> Self {
        let peak = |f: &dyn Fn(&PlanSample) -> &Vec<f64>| -> Vec<f64> {
            (0..n)
                .map(|j| {
                    samples
                        .iter()
                        .filter_map(|s| f(s).get(j))
                        .fold(0.0, |m: f64, x| m.max(x.abs()))
                })
                .collect()
        };
        Self {
            duration,
            period,
            joint_names: joint_names.to_vec(),
            limits,
            peak_velocity: peak(&|s| &s.qd),
            peak_acceleration: peak(&|s| &s.qdd),
            samples,
        }
    }
}

/// Most samples a plan may hold (a day at 1 ms would be 86 million).
pub const MAX_SAMPLES: f64 = 10_000_000.0;

/// The times a plan is sampled at: every `period` from 0 while before `duration`, and
/// `duration` itself.
///
/// # Errors
/// [`PlanError::TooManySamples`] past [`MAX_SAMPLES`], checked before any is built.
fn sample_times(duration: f64, period: f64) -> Result<Vec<f64>, PlanError> {
    let n = duration / period;
    if n.is_nan() || n > MAX_SAMPLES {
        return Err(PlanError::TooManySamples { duration, period });
    }
    let mut times = Vec::new();
    let mut k = 0u64;
    loop {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * period;
        if t >= duration {
            break;
        }
        times.push(t);
        k += 1;
    }
    times.push(duration);
    Ok(times)
}

/// Checks a plan's start or end `q` (`which`) as the device would: one finite value
/// per joint, within the position limits.
fn check_plan_joints(arm: &UrdfChain, which: &'static str, q: &[f64]) -> Result<(), PlanError> {
    check_joints(arm, q).map_err(|error| PlanError::Joints { which, error })?;
    match outside_limits(arm, q).first() {
        Some(&joint) => Err(PlanError::OutsideLimits { which, joint }),
        None => Ok(()),
    }
}

/// Checks a sample period: positive and finite.
fn check_period(period: f64) -> Result<(), PlanError> {
    if period.is_finite() && period > 0.0 {
        Ok(())
    } else {
        Err(PlanError::Period)
    }
}

/// The plan for the `N` of `c`, its joints named `joint_names`.
fn plan_for<const N: usize>(
    _c: &Chain<f64, N>,
    limits: &[JointLimits<f64>],
    (from, to): (&[f64], &[f64]),
    &Sampling {
        speed,
        accel,
        period,
    }: &Sampling,
    joint_names: &[String],
) -> Result<JointPlan, PlanError> {
    let start: [AxisState<f64>; N] = std::array::from_fn(|i| AxisState::at_rest(from[i]));
    let target: [f64; N] = std::array::from_fn(|i| to[i]);
    let lim: [AxisLimits<f64>; N] = std::array::from_fn(|i| AxisLimits::from(&limits[i]));
    let traj = JointTrajectory::plan_scaled(&start, &target, &lim, speed, accel)
        .map_err(PlanError::Trajectory)?;
    let mut scaled = Vec::with_capacity(N);
    for l in &lim {
        scaled.push(l.scaled(speed, accel).map_err(PlanError::Trajectory)?);
    }
    let duration = traj.duration();
    let samples = sample_times(duration, period)?
        .into_iter()
        .map(|t| {
            let s = traj.sample(t);
            PlanSample {
                t,
                q: s.iter().map(|a| a.position).collect(),
                qd: s.iter().map(|a| a.velocity).collect(),
                qdd: s.iter().map(|a| a.acceleration).collect(),
            }
        })
        .collect();
    Ok(JointPlan::new(
        N,
        (duration, period),
        joint_names,
        scaled,
        samples,
    ))
}

/// Plans the jerk-limited, time-synchronised joint move of `arm` from `from` (at rest)
/// to `to` with the core's [`JointTrajectory`] — the planner the controller runs —
/// within `limits` (one per joint: the chain's, or with a `joint_limits.yaml` applied)
/// scaled by `sampling.speed` and `.accel`, and samples it every `.period` seconds.
///
/// # Errors
/// [`PlanError`] for joint vectors that do not fit or lie outside the position limits,
/// a bad period, or what the planner refuses (bad limits or fractions).
pub fn plan_joints(
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    to: &[f64],
    sampling: &Sampling,
) -> Result<JointPlan, PlanError> {
    for (which, q) in [("from", from), ("to", to)] {
        check_plan_joints(arm, which, q)?;
    }
    check_period(sampling.period)?;
    if limits.len() != arm.dof() {
        return Err(PlanError::Joints {
            which: "limits",
            error: JointsError::Count {
                expected: arm.dof(),
                found: limits.len(),
            },
        });
    }
    with_chain!(&arm.chain, c => {
        plan_for(c, limits, (from, to), sampling, &arm.joint_names)
    })
}

/// Where the tool is at one sample of a straight-line plan.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePoint {
    /// Path parameter in `[0, 1]`.
    pub s: f64,
    /// Tool origin on the segment (m).
    pub xyz: [f64; 3],
}

/// A planned straight-line move ([`plan_line`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlan {
    /// The joints along the line, sampled every `period` from 0 and at the end of the
    /// Cartesian time scaling: positions reaching the pose at each sample, velocities
    /// the Jacobian's (pseudo-)inverse applied to the tool's velocity `rate(s) ṡ`,
    /// accelerations finite differences of those; compared with the given limits (not
    /// scaled).
    pub joints: JointPlan,
    /// The tool at each of `joints.samples`, index for index.
    pub points: Vec<LinePoint>,
    /// Length of the segment (m).
    pub length: f64,
    /// Rotation angle from start to end (rad).
    pub angle: f64,
    /// Limits on the path parameter `s` (1/s, 1/s², 1/s³) from the default Cartesian
    /// limits scaled by `speed`/`accel`.
    pub path_limits: AxisLimits<f64>,
    /// The largest of `|q̇|/v_max` and `|q̈|/a_max` over joints and samples: above 1
    /// the controller must slow the line down where it happens.
    pub joint_limit_ratio: f64,
}

fn line_for<const N: usize>(
    c: &Chain<f64, N>,
    path: &LinePath<f64>,
    profile: &Profile<f64>,
    from: &[f64],
    period: f64,
) -> Result<(Vec<LinePoint>, Vec<PlanSample>), PlanError> {
    let mut cfg = numeric_config();
    cfg.restarts = 0;
    let mut q = Joints::<f64, N>::from_column_slice(from);
    let times = sample_times(profile.duration(), period)?;
    let mut points = Vec::with_capacity(times.len());
    let mut out: Vec<PlanSample> = Vec::with_capacity(times.len());
    for t in times {
        let st = profile.sample(t);
        let s = st.position.clamp(0.0, 1.0);
        let g = path.pose(s);
        if t > 0.0 {
            let sol =
                solve_numeric(c, &g, &[q], &cfg).map_err(|_| PlanError::LeavesWorkspace { s })?;
            if !sol.converged {
                return Err(PlanError::LeavesWorkspace { s });
            }
            q = sol.q;
        }
        if let Some(joint) = q.iter().zip(c.limits()).position(|(x, l)| !l.contains(*x)) {
            return Err(PlanError::LeavesLimits { joint, s });
        }
        let j = c.kinematics(&q).jacobian_world_aligned();
        let v = (path.rate(s) * st.velocity).to_vector();
        let jt = j.transpose();
        // Least squares for N ≤ 6 (exact on the line), least norm for N > 6.
        let qd: Joints<f64, N> = if N <= 6 {
            (jt * j).try_inverse().map(|m| m * (jt * v))
        } else {
            (j * jt).try_inverse().map(|m| jt * (m * v))
        }
        .ok_or(PlanError::LeavesWorkspace { s })?;
        points.push(LinePoint {
            s,
            xyz: [g.translation.x, g.translation.y, g.translation.z],
        });
        out.push(PlanSample {
            t,
            q: q.iter().copied().collect(),
            qd: qd.iter().copied().collect(),
            qdd: vec![0.0; N],
        });
    }
    // q̈ by central differences (one-sided at the ends).
    let n = out.len();
    for i in 0..n {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let dt = out[b].t - out[a].t;
        if dt > 0.0 {
            let qdd: Vec<f64> = out[b]
                .qd
                .iter()
                .zip(&out[a].qd)
                .map(|(x, y)| (x - y) / dt)
                .collect();
            out[i].qdd = qdd;
        }
    }
    Ok((points, out))
}

/// Plans the straight-line move of `arm`'s tool from its pose at `from` to `target`
/// (the industrial `MoveL`, as the controller's `MoveLine`): the core's [`LinePath`]
/// (segment and slerp) on one jerk-limited time scaling within the default Cartesian
/// limits scaled by `sampling.speed` and `.accel`, sampled every `.period`, with the joints at
/// each sample by inverse kinematics continued from the one before and their
/// velocities from the Jacobian. The time scaling is not slowed for the joint limits
/// here: [`LinePlan::joint_limit_ratio`] says by how much they would be exceeded.
///
/// # Errors
/// [`PlanError`]: `from` does not fit or is outside the limits, a bad period, a bad
/// pose, or a line that leaves the workspace or the joint limits.
pub fn plan_line(
    arm: &UrdfChain,
    limits: &[JointLimits<f64>],
    from: &[f64],
    target: &Pose<f64>,
    &Sampling {
        speed,
        accel,
        period,
    }: &Sampling,
) -> Result<LinePlan, PlanError> {
    check_plan_joints(arm, "from", from)?;
    check_period(period)?;
    let start = fk(arm, from).map_err(|error| PlanError::Joints {
        which: "from",
        error,
    })?;
    let start = Pose::new(start.rotation(), start.translation());
    let path = LinePath::new(&start, target).map_err(PlanError::Path)?;
    let path_limits = path
        .scalar_limits(&CartesianLimits::default(), speed, accel)
        .map_err(PlanError::Path)?;
    let profile = if path_limits.velocity.is_finite() {
        Profile::plan(AxisState::at_rest(0.0), 1.0, &path_limits).map_err(PlanError::Trajectory)?
    } else {
        // Neither translates nor rotates: already there.
        Profile::at_rest(1.0)
    };
    let (points, samples) =
        with_chain!(&arm.chain, c => line_for(c, &path, &profile, from, period))?;
    let joints = JointPlan::new(
        arm.dof(),
        (profile.duration(), period),
        &arm.joint_names,
        limits.iter().map(AxisLimits::from).collect(),
        samples,
    );
    let joint_limit_ratio = joints
        .limits
        .iter()
        .zip(joints.peak_velocity.iter().zip(&joints.peak_acceleration))
        .map(|(l, (v, a))| (v / l.velocity).max(a / l.acceleration))
        .fold(0.0, f64::max);
    Ok(LinePlan {
        joints,
        points,
        length: path.length(),
        angle: path.angle(),
        path_limits,
        joint_limit_ratio,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::chain_from_str;

    const TWO_R: &str = r#"<robot name="r">
      <link name="a"/><link name="b"/><link name="c"/>
      <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint>
      <joint name="j2" type="continuous"><parent link="b"/><child link="c"/>
        <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
    </robot>"#;

    #[test]
    fn joint_checks() {
        let arm = chain_from_str(TWO_R, "a", "c").unwrap();
        assert_eq!(
            fk(&arm, &[0.0]),
            Err(JointsError::Count {
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            fk(&arm, &[0.0, f64::NAN]),
            Err(JointsError::NonFinite { index: 1 })
        );
        assert_eq!(outside_limits(&arm, &[1.5, 100.0]), vec![0]);
    }

    #[test]
    fn two_r_closed_form() {
        let arm = chain_from_str(TWO_R, "a", "c").unwrap();
        let r = fk(&arm, &[0.3, 0.5]).unwrap();
        assert!((r.pose[0][3] - 0.3f64.cos()).abs() < 1e-15);
        assert!((r.pose[1][3] - 0.3f64.sin()).abs() < 1e-15);
        assert!((r.rpy()[2] - 0.8).abs() < 1e-15);
        assert_eq!(r.jacobian_space.len(), 6);
        assert!(r.jacobian_space.iter().all(|row| row.len() == 2));
        assert_eq!(r.joint_names, ["j1", "j2"]);
        assert_eq!(r.manipulability.singular_values.len(), 2);
    }

    fn ur5_with_joint1_limits(lower: f64, upper: f64) -> UrdfChain {
        let xml = include_str!("../data/ur5.urdf").replacen(
            r#"<limit lower="-6.283185307179586" upper="6.283185307179586""#,
            &format!(r#"<limit lower="{lower}" upper="{upper}""#),
            1,
        );
        chain_from_str(&xml, "base_link", "tool0").unwrap()
    }

    fn pose_of(arm: &UrdfChain, q: &[f64]) -> Pose<f64> {
        let r = fk(arm, q).unwrap();
        Pose::new(r.rotation(), r.translation())
    }

    #[test]
    fn analytic_solutions_respect_limits() {
        // q1 = 3.7 lies outside (−π, π]: the closed form's −2.58 must come back as 3.7.
        let arm = ur5_with_joint1_limits(3.5, 4.0);
        let q = [3.7, -0.9, 1.2, 0.3, 0.8, -0.2];
        let r = ik(&arm, &pose_of(&arm, &q), None, Solver::Auto).unwrap();
        assert!(r.converged);
        assert_eq!(r.solver, "analytic");
        assert_eq!(
            r.solutions.len(),
            4,
            "the other shoulder branch is outside the limits"
        );
        for s in &r.solutions {
            assert!((s[0] - 3.7).abs() < 1e-9, "{s:?}");
            assert!(pose_of(&arm, s).max_abs_diff(&pose_of(&arm, &q)) < 1e-9);
        }
    }

    #[test]
    fn auto_falls_back_to_numeric_when_no_branch_fits() {
        // Joint 1 limited to a sliver that no closed-form branch hits exactly for this
        // pose: nothing within the limits reaches it; the report says so.
        let arm = ur5_with_joint1_limits(1.0, 1.1);
        let free = ur5_with_joint1_limits(-6.3, 6.3);
        let target = pose_of(&free, &[0.3, -0.9, 1.2, 0.3, 0.8, -0.2]);
        let r = ik(&arm, &target, None, Solver::Auto).unwrap();
        assert_eq!(r.solver, "analytic+numeric");
        assert!(!r.converged && r.solutions.is_empty());
        let closest = r.closest.unwrap();
        assert!((1.0..=1.1).contains(&closest[0]), "{closest:?}");
        assert!(r.position_error > 1e-3);
        let a = ik(&arm, &target, None, Solver::Analytic).unwrap();
        assert_eq!(a.solver, "analytic");
        assert!(!a.converged && a.closest.is_some());
    }

    #[test]
    fn analytic_needs_a_closed_form_chain() {
        let arm = chain_from_str(TWO_R, "a", "c").unwrap();
        let g = Pose::identity();
        assert_eq!(
            ik(&arm, &g, None, Solver::Analytic),
            Err(IkRequestError::AnalyticDof { dof: 2 })
        );
        assert_eq!(
            ik(&arm, &g, Some(&[0.0]), Solver::Auto),
            Err(IkRequestError::Seed(JointsError::Count {
                expected: 2,
                found: 1
            }))
        );
        // Auto on a 2R: numeric, and it reaches a reachable pose.
        let target = pose_of(&arm, &[0.5, -1.0]);
        let r = ik(&arm, &target, None, Solver::Auto).unwrap();
        assert!(r.converged, "{r:?}");
        assert_eq!(r.solver, "numeric");
        assert_eq!(r.joint_names, ["j1", "j2"]);
    }

    #[test]
    fn ik_nearest_picks_the_closest_branch_and_turn() {
        let arm = crate::urdf::load_chain(
            &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf"),
            "base_link",
            "tool0",
        )
        .unwrap();
        let q0 = [0.3, -1.1, 1.3, -0.4, 1.0, -0.5];
        let target = fk(&arm, &q0).unwrap();
        let g = Pose::new(target.rotation(), target.translation());
        // From near q0, q0 itself is the nearest solution (other branches are far).
        let near = [0.32, -1.12, 1.28, -0.41, 1.02, -0.47];
        let r = ik_nearest(&arm, &g, &near).unwrap();
        assert!(r.converged && r.solutions.len() > 1, "{r:?}");
        let d0 = r.solutions[0]
            .iter()
            .zip(q0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d0 < 1e-6, "{:?}", r.solutions[0]);
        // Seeded a turn away on the last joint, the answer follows the seed's turn.
        let mut far = near;
        far[5] += std::f64::consts::TAU;
        let r = ik_nearest(&arm, &g, &far).unwrap();
        assert!((r.solutions[0][5] - (q0[5] + std::f64::consts::TAU)).abs() < 1e-6);
        // Every solution reaches the pose.
        for q in &r.solutions {
            let f = fk(&arm, q).unwrap();
            assert!((f.translation() - g.translation).norm() < 1e-8);
        }
        // Sorted nearest first.
        let dist = |q: &Vec<f64>| q.iter().zip(far).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        assert!(r.solutions.windows(2).all(|w| dist(&w[0]) <= dist(&w[1])));
    }

    #[test]
    fn dynamics_of_the_bundled_ur5() {
        let d = crate::urdf::load_dynamics(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/ur5.urdf")),
            "base_link",
            "tool0",
        )
        .unwrap();
        let q = [0.1, -0.7, 1.2, 0.3, -0.5, 0.9];
        let r = dynamics(
            &d,
            &DynamicsInput {
                q: &q,
                ..DynamicsInput::default()
            },
        )
        .unwrap();
        // At rest, τ is the gravity torque and the Coriolis torques vanish.
        for (t, g) in r.tau.iter().zip(&r.gravity_torque) {
            assert!((t - g).abs() < 1e-12, "{t} vs {g}");
        }
        assert!(r.coriolis.iter().all(|x| *x == 0.0));
        assert!((r.total_mass - 16.9939).abs() < 1e-12);
        assert_eq!(r.mass_matrix.len(), 6);
        // Gravity about the vertical base joint: none.
        assert!(r.gravity_torque[0].abs() < 1e-12);
        let bad = dynamics(
            &d,
            &DynamicsInput {
                q: &q,
                qd: Some(&[0.0]),
                ..DynamicsInput::default()
            },
        );
        assert_eq!(
            bad,
            Err(DynamicsRequestError::Joints {
                which: "qd",
                error: JointsError::Count {
                    expected: 6,
                    found: 1
                }
            })
        );
        let nan = dynamics(
            &d,
            &DynamicsInput {
                q: &q,
                gravity: Some([0.0, f64::NAN, 0.0]),
                ..DynamicsInput::default()
            },
        );
        assert_eq!(
            nan,
            Err(DynamicsRequestError::NonFinite { which: "gravity" })
        );
    }
}
