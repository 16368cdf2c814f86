//! The serial chain between two links: the walk from the base link down to the tip
//! link, joint by joint.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use chasles_core::{JointKind, JointLimits, Pose, Vec3};
use urdf_rs::JointType;

use super::coupled::CoupledArm;
use super::error::{unsupported, UrdfError};
use super::parse::{parse, read, shown, NonFiniteNumbers};
use crate::any_chain::{AnyChain, BuildError, Step};

/// A serial chain read from a URDF file, with the names of its movable joints.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfChain {
    /// The chain; its tool frame is the tip link's frame, its base frame the base link's.
    pub chain: AnyChain,
    /// The movable joints' names, base to tip (one per chain joint).
    pub joint_names: Vec<String>,
    /// The base link.
    pub base: String,
    /// The tip link.
    pub tip: String,
    /// The robot's name from the file.
    pub robot: String,
}

impl UrdfChain {
    /// The number of movable joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }
}

/// Reads the chain from `base` to `tip` out of a URDF file.
///
/// # Errors
/// [`UrdfError::Read`] / [`UrdfError::Parse`] for the file, otherwise as
/// [`chain_from_robot`].
pub fn load_chain(path: &Path, base: &str, tip: &str) -> Result<UrdfChain, UrdfError> {
    let (robot, numbers) = read(path)?;
    chain_from(&robot, &numbers, base, tip)
}

/// Reads the chain from `base` to `tip` out of a URDF file, mimic joints whose leader is
/// on the chain too included as coupled joints.
///
/// # Errors
/// As [`load_chain`], but for [`UrdfError::MimicJoint`]; [`UrdfError::Coupling`] when
/// the mimics do not make a coupling.
pub fn load_coupled(path: &Path, base: &str, tip: &str) -> Result<CoupledArm, UrdfError> {
    let (robot, numbers) = read(path)?;
    coupled_from(&robot, &numbers, base, tip)
}

/// [`load_coupled`] from URDF text.
///
/// # Errors
/// As [`load_coupled`].
pub fn coupled_from_str(urdf: &str, base: &str, tip: &str) -> Result<CoupledArm, UrdfError> {
    let (robot, numbers) = parse(urdf, "<string>")?;
    coupled_from(&robot, &numbers, base, tip)
}

pub(super) fn coupled_from(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
) -> Result<CoupledArm, UrdfError> {
    let (arm, mimics) = walk(robot, numbers, base, tip, true)?;
    CoupledArm::new(arm, &mimics)
}

/// Reads the chain from `base` to `tip` out of URDF text.
///
/// # Errors
/// [`UrdfError::Parse`], otherwise as [`chain_from_robot`].
pub fn chain_from_str(urdf: &str, base: &str, tip: &str) -> Result<UrdfChain, UrdfError> {
    let (robot, numbers) = parse(urdf, "<string>")?;
    chain_from(&robot, &numbers, base, tip)
}

/// The joints from `base` down to `tip`, base first.
pub(super) fn path<'r>(
    robot: &'r urdf_rs::Robot,
    base: &str,
    tip: &str,
) -> Result<Vec<&'r urdf_rs::Joint>, UrdfError> {
    let links: HashSet<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
    let known = || robot.links.iter().map(|l| l.name.clone()).collect();
    if !links.contains(base) {
        return Err(UrdfError::MissingBase {
            link: base.to_owned(),
            known: known(),
        });
    }
    if !links.contains(tip) {
        return Err(UrdfError::MissingTip {
            link: tip.to_owned(),
            known: known(),
        });
    }
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        if parent_joint.insert(j.child.link.as_str(), j).is_some() {
            return Err(UrdfError::MultipleParents {
                link: j.child.link.clone(),
            });
        }
    }
    match up(&parent_joint, tip, base, robot.joints.len())? {
        Some(mut joints) => {
            joints.reverse();
            Ok(joints)
        }
        None => Err(UrdfError::NotDescendant {
            base: base.to_owned(),
            tip: tip.to_owned(),
            reversed: matches!(
                up(&parent_joint, base, tip, robot.joints.len()),
                Ok(Some(_))
            ),
        }),
    }
}

/// The joints met going up from `from` to `to` (nearest first), or `None` when the
/// root is reached first. More than `max` steps means a loop.
fn up<'r>(
    parent_joint: &HashMap<&str, &'r urdf_rs::Joint>,
    from: &str,
    to: &str,
    max: usize,
) -> Result<Option<Vec<&'r urdf_rs::Joint>>, UrdfError> {
    let mut joints = Vec::new();
    let mut link = from;
    while link != to {
        let Some(j) = parent_joint.get(link) else {
            return Ok(None);
        };
        if joints.len() >= max {
            return Err(UrdfError::Cycle {
                link: from.to_owned(),
            });
        }
        joints.push(*j);
        link = j.parent.link.as_str();
    }
    Ok(Some(joints))
}

/// `lower`/`upper`/`velocity` of a movable joint, checked, with URDF's "missing" values
/// mapped to "unlimited" (see the module docs).
fn limits(j: &urdf_rs::Joint) -> Result<JointLimits<f64>, UrdfError> {
    let l = &j.limit;
    let joint = || j.name.clone();
    // (Non-finite numbers are refused before, by `NonFiniteNumbers`; an infinite value
    // left here is URDF 1.2's missing bound.)
    let (lower, upper) =
        if j.joint_type == JointType::Continuous || (l.lower == 0.0 && l.upper == 0.0) {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (l.lower, l.upper)
        };
    if lower > upper {
        return Err(UrdfError::LimitsOrder {
            joint: joint(),
            lower,
            upper,
        });
    }
    if l.velocity < 0.0 {
        return Err(UrdfError::NegativeVelocity {
            joint: joint(),
            velocity: l.velocity,
        });
    }
    let velocity = if l.velocity == 0.0 {
        f64::INFINITY
    } else {
        l.velocity
    };
    // URDF has no acceleration or jerk limits: the defaults (a MoveIt
    // joint_limits.yaml can set them).
    Ok(JointLimits::new(lower, upper, velocity))
}

/// The chain from `base` to `tip` of a parsed robot.
///
/// # Errors
/// [`UrdfError::MissingBase`], [`UrdfError::MissingTip`], [`UrdfError::NotDescendant`],
/// [`UrdfError::MultipleParents`], [`UrdfError::Cycle`] for the tree;
/// [`UrdfError::UnsupportedJoint`], [`UrdfError::MimicJoint`], [`UrdfError::ZeroAxis`],
/// [`UrdfError::NonFinite`], [`UrdfError::LimitsOrder`], [`UrdfError::NegativeVelocity`]
/// naming the first bad joint on the path; [`UrdfError::NoJoints`] or
/// [`UrdfError::TooManyJoints`] for the joint count. (Without the file's text, an
/// infinite bound of a URDF 1.2 robot is taken for a missing one.)
pub fn chain_from_robot(
    robot: &urdf_rs::Robot,
    base: &str,
    tip: &str,
) -> Result<UrdfChain, UrdfError> {
    chain_from(robot, &NonFiniteNumbers::of(robot, None), base, tip)
}

/// The unit vector along `a`, or `None` for a zero vector. Scaled by the largest
/// component first, so that neither `1e300` (whose square overflows) nor `1e-320`
/// (whose square is zero) loses the direction.
fn unit_axis(a: Vec3<f64>) -> Option<Vec3<f64>> {
    let m = a.amax();
    if !(m > 0.0 && m.is_finite()) {
        return None;
    }
    let s = a / m;
    Some(s / s.norm())
}

pub(super) fn chain_from(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
) -> Result<UrdfChain, UrdfError> {
    walk(robot, numbers, base, tip, false).map(|(arm, _)| arm)
}

/// A mimic joint of the path whose leader is on the path too: its leader's name and
/// `(multiplier, offset)` (URDF's defaults 1 and 0).
pub(super) type OnPathMimic = Option<(String, f64, f64)>;

/// The walk from `base` to `tip`: the chain of every movable joint on the path and, per
/// movable joint, its mimic of a joint on the path (always `None` unless `coupled`:
/// without it such a joint is refused with [`UrdfError::MimicJoint`]).
pub(super) fn walk(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
    coupled: bool,
) -> Result<(UrdfChain, Vec<OnPathMimic>), UrdfError> {
    let joints = path(robot, base, tip)?;
    let on_path: HashSet<&str> = joints.iter().map(|j| j.name.as_str()).collect();
    let mut steps = Vec::with_capacity(2 * joints.len());
    let mut names = Vec::new();
    let mut mimics = Vec::new();
    for j in joints {
        let name = || j.name.clone();
        if let Some(e) = numbers.joint(j, &["origin"]) {
            return Err(e);
        }
        steps.push(Step::Fixed(Pose::from_xyz_rpy(
            j.origin.xyz.0,
            j.origin.rpy.0,
        )));
        let kind = match j.joint_type {
            JointType::Fixed => continue,
            JointType::Revolute | JointType::Continuous => JointKind::Revolute,
            JointType::Prismatic => JointKind::Prismatic,
            JointType::Floating => return Err(unsupported(j, "floating")),
            JointType::Planar => return Err(unsupported(j, "planar")),
            JointType::Spherical => return Err(unsupported(j, "spherical")),
        };
        // A mimic joint whose leader is off the path (the Panda's right finger follows
        // the left one) is a coordinate of this chain like any other: nothing on the
        // chain depends on the leader. One whose leader is on the path too is a
        // coupled joint: `q = multiplier · q_leader + offset`.
        let mimic = j
            .mimic
            .as_ref()
            .filter(|m| on_path.contains(m.joint.as_str()));
        let mut coupling = None;
        if let Some(m) = mimic {
            if !coupled {
                return Err(UrdfError::MimicJoint {
                    joint: name(),
                    leader: m.joint.clone(),
                });
            }
            coupling = Some((
                m.joint.clone(),
                m.multiplier.unwrap_or(1.0),
                m.offset.unwrap_or(0.0),
            ));
        }
        if let Some(e) = numbers.joint(j, &["axis", "limit"]) {
            return Err(e);
        }
        let axis = unit_axis(Vec3::from(j.axis.xyz.0)).ok_or_else(|| UrdfError::ZeroAxis {
            joint: name(),
            xyz: shown(&j.axis.xyz.0),
        })?;
        steps.push(Step::Joint {
            kind,
            axis,
            limits: limits(j)?,
        });
        names.push(j.name.clone());
        mimics.push(coupling);
    }
    let chain = AnyChain::from_steps(&steps).map_err(|e| match e {
        BuildError::NoJoints => UrdfError::NoJoints {
            base: base.to_owned(),
            tip: tip.to_owned(),
        },
        BuildError::TooManyJoints { found } => UrdfError::TooManyJoints {
            base: base.to_owned(),
            tip: tip.to_owned(),
            found,
        },
        BuildError::Chain(source) => UrdfError::Chain { source },
    })?;
    let arm = UrdfChain {
        chain,
        joint_names: names,
        base: base.to_owned(),
        tip: tip.to_owned(),
        robot: robot.name.clone(),
    };
    Ok((arm, mimics))
}
