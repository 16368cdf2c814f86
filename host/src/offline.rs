//! The offline computations of the `chasles` tool (no device needed), as serialisable
//! reports whose JSON form is the contract of DESIGN.md §7.
//!
//! Each function takes a [`UrdfChain`] and runtime-sized joint vectors, checks them, and
//! runs the core's fixed-size code through [`with_chain!`](crate::with_chain).
//! Jacobians are reported as 6 rows of `N` numbers, rows ordered `(v, ω)` — linear
//! first (`"twist_order": "v_w"`).

use chasles_core::nalgebra::SMatrix;
use chasles_core::{manipulability, so3, Chain, Joints, Mat3, Vec3};
use serde::Serialize;

use crate::urdf::UrdfChain;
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
    let m = manipulability(&k.jacobian_body);
    FkReport {
        pose: core::array::from_fn(|i| core::array::from_fn(|j| h[(i, j)])),
        jacobian_space: rows(&k.jacobian_space),
        jacobian_body: rows(&k.jacobian_body),
        twist_order: TWIST_ORDER,
        joint_names: names.to_vec(),
        jacobian_base: rows(&k.jacobian_base()),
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
}
