//! Forward kinematics: the pose, the Jacobians and their manipulability at one
//! configuration.

use chasles_core::{so3, Chain, Joints, Mat3, Vec3};
use serde::Serialize;

use super::{check_joints, rows, JointsError, TWIST_ORDER};
use crate::urdf::UrdfChain;
use crate::with_chain;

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
    /// On a chain with coupled (mimic) joints, whose values and columns are its
    /// independent joints': every movable joint of the chain and its value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chain_joints: Option<ChainJoints>,
}

/// Every movable joint of a chain with coupled joints, with its value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChainJoints {
    /// The joints, base to tip.
    pub names: Vec<String>,
    /// Their positions (rad or m).
    pub q: Vec<f64>,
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
        chain_joints: None,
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
