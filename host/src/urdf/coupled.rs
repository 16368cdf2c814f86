//! A chain with coupled (mimic) joints: every movable joint of the path, and the
//! independent coordinates that move them (see the core's
//! [`coupling`](chasles_core::coupling) module for the math).

use chasles_core::coupling::{
    coordinate_limits_into, resolve, CouplingError, JointDrive, JointSource,
};
use chasles_core::{JointLimits, Pose};

use super::chain::{OnPathMimic, UrdfChain};
use super::error::UrdfError;

/// A URDF chain whose mimic joints follow other joints of the same chain: `M` joints
/// ([`CoupledArm::joints`], every movable joint of the path) moved by `N ≤ M`
/// coordinates (the independent joints, in chain order), each joint
/// `q = multiplier · x_coordinate + offset`. With no such mimic, `N = M` and the
/// coupling is the identity ([`CoupledArm::is_coupled`] is false).
#[derive(Clone, Debug, PartialEq)]
pub struct CoupledArm {
    /// The chain of all `M` joints, with their names and limits.
    pub joints: UrdfChain,
    /// Per joint of [`CoupledArm::joints`], how it follows the coordinates.
    pub drives: Vec<JointDrive<f64>>,
    /// The coordinates' names: their independent joints'.
    pub coordinate_names: Vec<String>,
    /// The coordinates' limits: the intersection over the joints each drives.
    pub limits: Vec<JointLimits<f64>>,
}

fn coupling_message(joint: &str, leader: &str, cause: &CouplingError) -> String {
    match cause {
        CouplingError::Cycle { .. } => format!(
            "joint `{joint}` mimics `{leader}`, and their mimic leaders form a loop: no independent joint drives them (remove one <mimic>)"
        ),
        CouplingError::NonFinite { .. } => format!(
            "joint `{joint}` mimics `{leader}` with a non-finite multiplier or offset (give finite numbers)"
        ),
        CouplingError::ZeroMultiplier { .. } => format!(
            "joint `{joint}` mimics `{leader}` with multiplier 0, which locks it (make it a fixed joint)"
        ),
        CouplingError::LeaderOutOfRange { .. } => format!(
            "joint `{joint}` mimics `{leader}`, which is not a movable joint of the chain (mimic a revolute, continuous or prismatic joint)"
        ),
        CouplingError::EmptyRange { .. } => format!(
            "joint `{joint}` follows `{leader}`, but no position of `{leader}` within its limits keeps `{joint}` within its own (widen one of the two ranges)"
        ),
        CouplingError::CoordinateCount { .. } | CouplingError::Length => {
            format!("joint `{joint}` mimics `{leader}`: {cause}")
        }
    }
}

/// A [`UrdfError::Coupling`] for `cause` at joint index `j` of `arm`.
fn coupling_error(
    arm: &UrdfChain,
    mimics: &[OnPathMimic],
    j: u8,
    cause: CouplingError,
) -> UrdfError {
    let j = usize::from(j);
    let joint = arm.joint_names.get(j).cloned().unwrap_or_default();
    let leader = mimics
        .get(j)
        .and_then(|m| m.as_ref().map(|m| m.0.clone()))
        .unwrap_or_else(|| joint.clone());
    UrdfError::Coupling {
        message: coupling_message(&joint, &leader, &cause),
        joint,
        leader,
        cause,
    }
}

impl CoupledArm {
    /// The coupling of `arm`'s joints that `mimics` (one per joint) describe.
    pub(super) fn new(arm: UrdfChain, mimics: &[OnPathMimic]) -> Result<Self, UrdfError> {
        let mut sources = Vec::with_capacity(mimics.len());
        for (j, m) in mimics.iter().enumerate() {
            sources.push(match m {
                None => JointSource::Independent,
                Some((leader, multiplier, offset)) => {
                    let Some(l) = arm.joint_names.iter().position(|n| n == leader) else {
                        return Err(coupling_error(
                            &arm,
                            mimics,
                            j as u8,
                            CouplingError::LeaderOutOfRange { joint: j as u8 },
                        ));
                    };
                    JointSource::Mimic {
                        leader: l as u8,
                        multiplier: *multiplier,
                        offset: *offset,
                    }
                }
            });
        }
        let mut drives = vec![
            JointDrive {
                coordinate: 0,
                multiplier: 1.0,
                offset: 0.0,
            };
            sources.len()
        ];
        let joint_of = |e: CouplingError| match e {
            CouplingError::LeaderOutOfRange { joint }
            | CouplingError::Cycle { joint }
            | CouplingError::NonFinite { joint }
            | CouplingError::ZeroMultiplier { joint }
            | CouplingError::EmptyRange { joint } => joint,
            CouplingError::CoordinateCount { .. } | CouplingError::Length => 0,
        };
        let n = resolve(&sources, &mut drives)
            .map_err(|e| coupling_error(&arm, mimics, joint_of(e), e))?;
        let mut limits = vec![JointLimits::unlimited(); n];
        coordinate_limits_into(&drives, arm.chain.limits(), &mut limits).map_err(|e| {
            // Name the joint whose range closed its coordinate's, and the coordinate.
            let j = usize::from(joint_of(e));
            let coordinate = drives.get(j).map_or(0, |d| usize::from(d.coordinate));
            let leader = sources
                .iter()
                .enumerate()
                .filter(|(_, s)| matches!(s, JointSource::Independent))
                .nth(coordinate)
                .map(|(i, _)| arm.joint_names[i].clone())
                .unwrap_or_default();
            let joint = arm.joint_names.get(j).cloned().unwrap_or_default();
            UrdfError::Coupling {
                message: coupling_message(&joint, &leader, &e),
                joint,
                leader,
                cause: e,
            }
        })?;
        let coordinate_names = sources
            .iter()
            .zip(&arm.joint_names)
            .filter(|(s, _)| matches!(s, JointSource::Independent))
            .map(|(_, n)| n.clone())
            .collect();
        Ok(Self {
            joints: arm,
            drives,
            coordinate_names,
            limits,
        })
    }

    /// The number of coordinates, `N`.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.coordinate_names.len()
    }

    /// Whether some joint follows another (`N < M`).
    #[must_use]
    pub fn is_coupled(&self) -> bool {
        self.dof() < self.joints.dof()
    }

    /// The chain of independent joints, for a command that cannot take coupled ones:
    /// [`CoupledArm::joints`] when nothing is coupled.
    ///
    /// # Errors
    /// [`UrdfError::MimicJoint`] naming the first coupled joint and the joint it
    /// follows.
    pub fn independent(&self) -> Result<&UrdfChain, UrdfError> {
        match self.mimics().into_iter().next() {
            None => Ok(&self.joints),
            Some(m) => Err(UrdfError::MimicJoint {
                joint: m.joint,
                leader: m.coordinate,
            }),
        }
    }

    /// The coupled joints, base to tip.
    #[must_use]
    pub fn mimics(&self) -> Vec<Mimic> {
        self.drives
            .iter()
            .zip(&self.joints.joint_names)
            .filter(|(d, n)| **n != self.coordinate_names[usize::from(d.coordinate)])
            .map(|(d, n)| Mimic {
                joint: n.clone(),
                coordinate: self.coordinate_names[usize::from(d.coordinate)].clone(),
                multiplier: d.multiplier,
                offset: d.offset,
            })
            .collect()
    }

    /// The joint positions (`M`) at coordinates `x` (`N`): `q = C x + b`.
    #[must_use]
    pub fn joint_positions(&self, x: &[f64]) -> Vec<f64> {
        self.drives
            .iter()
            .map(|d| d.position(x[usize::from(d.coordinate)]))
            .collect()
    }

    /// The joint rates (velocities or accelerations) at coordinate rates `ẋ`: `C ẋ`.
    #[must_use]
    pub fn joint_rates(&self, xd: &[f64]) -> Vec<f64> {
        self.drives
            .iter()
            .map(|d| d.multiplier * xd[usize::from(d.coordinate)])
            .collect()
    }

    /// Joint forces or torques (`M`) on the coordinates: `Cᵀ τ`.
    #[must_use]
    pub fn coordinate_forces(&self, tau: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.dof()];
        for (d, t) in self.drives.iter().zip(tau) {
            out[usize::from(d.coordinate)] += d.multiplier * t;
        }
        out
    }

    /// A Jacobian given as rows of `M` numbers in the coordinates: rows of `N`, `J C`.
    #[must_use]
    pub fn coordinate_rows(&self, rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
        rows.iter()
            .map(|r| {
                let mut out = vec![0.0; self.dof()];
                for (d, x) in self.drives.iter().zip(r) {
                    out[usize::from(d.coordinate)] += d.multiplier * x;
                }
                out
            })
            .collect()
    }

    /// A joint-space mass matrix (`M` rows of `M`) in the coordinates: `Cᵀ M C`.
    #[must_use]
    pub fn coordinate_mass_matrix(&self, m: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let n = self.dof();
        let mut out = vec![vec![0.0; n]; n];
        for (di, row) in self.drives.iter().zip(m) {
            for (dj, x) in self.drives.iter().zip(row) {
                out[usize::from(di.coordinate)][usize::from(dj.coordinate)] +=
                    di.multiplier * dj.multiplier * x;
            }
        }
        out
    }

    /// Whether coordinate `i` is an angle modulo 2π: every joint it drives is a
    /// zero-pitch revolute joint, followed with a whole multiplier.
    #[must_use]
    pub fn turns_modulo_2pi(&self, i: usize) -> bool {
        let mut wraps = true;
        crate::with_chain!(&self.joints.chain, c => {
            for (j, d) in self.drives.iter().enumerate() {
                if usize::from(d.coordinate) == i
                    && !(c.turns_modulo_2pi(j) && d.multiplier == d.multiplier.round())
                {
                    wraps = false;
                }
            }
        });
        wraps && i < self.dof()
    }

    /// The tool pose at coordinates `x` (one value per coordinate).
    #[must_use]
    pub fn fk(&self, x: &[f64]) -> Pose<f64> {
        let q = self.joint_positions(x);
        crate::with_chain!(&self.joints.chain, c => c.fk(&chasles_core::Joints::from_column_slice(&q)))
    }
}

/// One coupled joint of a [`CoupledArm`]: `joint = multiplier · coordinate + offset`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Mimic {
    /// The coupled joint.
    pub joint: String,
    /// The independent joint (coordinate) it follows, mimics of mimics resolved.
    pub coordinate: String,
    /// `k`.
    pub multiplier: f64,
    /// `b`.
    pub offset: f64,
}
