//! Inverse dynamics at one state: joint torques, and the terms they are made of.

use chasles_core::{Chain, Joints, Pose, Vec3};
use serde::Serialize;

use super::{check_joints, rows, JointsError};
use crate::urdf::UrdfDynamics;
use crate::with_chain;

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
