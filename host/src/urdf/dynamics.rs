//! The inertias of a chain: each link's `<inertial>` checked, and lumped into the
//! bodies the joints move.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use chasles_core::{InertiaError, LinkInertia, Mat3, Pose, Vec3};
use urdf_rs::JointType;

use super::chain::{chain_from, coupled_from, path, UrdfChain};
use super::coupled::CoupledArm;
use super::error::UrdfError;
use super::parse::{parse, read, NonFiniteNumbers};

/// A chain read from a URDF file with the inertia of each body its joints move.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfDynamics {
    /// The kinematic chain, as [`load_chain`](super::load_chain) reads it.
    pub arm: UrdfChain,
    /// Per movable joint (base to tip), the home frame `M_i` of the body it moves: the
    /// joint's child link frame in base coordinates at `q = 0`.
    pub frames: Vec<Pose<f64>>,
    /// Per movable joint, the lumped inertia of the body it moves, in that body's frame.
    pub bodies: Vec<LinkInertia<f64>>,
    /// Per movable joint, the links lumped into its body, child link first.
    pub body_links: Vec<Vec<String>>,
    /// What was approximated or left out because a link off the chain (one that hangs
    /// from it by a joint of its own, taken at zero) has an invalid `<inertial>` or
    /// joint origin, one line each, naming the link or joint.
    pub warnings: Vec<String>,
}

impl UrdfDynamics {
    /// The mass the joints carry (kg): the sum over the bodies.
    #[must_use]
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(LinkInertia::mass).sum()
    }
}

/// Reads the chain from `base` to `tip` and the inertias of the bodies it moves out of a
/// URDF file.
///
/// # Errors
/// [`UrdfError::Read`] / [`UrdfError::Parse`] for the file, otherwise as
/// [`dynamics_from_robot`].
pub fn load_dynamics(path: &Path, base: &str, tip: &str) -> Result<UrdfDynamics, UrdfError> {
    let (robot, numbers) = read(path)?;
    dynamics_from(&robot, &numbers, base, tip)
}

/// Reads the chain and its bodies' inertias out of URDF text.
///
/// # Errors
/// [`UrdfError::Parse`], otherwise as [`dynamics_from_robot`].
pub fn dynamics_from_str(urdf: &str, base: &str, tip: &str) -> Result<UrdfDynamics, UrdfError> {
    let (robot, numbers) = parse(urdf, "<string>")?;
    dynamics_from(&robot, &numbers, base, tip)
}

/// A link's `<inertial>` in the link's frame, checked.
pub(super) fn link_inertia(
    link: &urdf_rs::Link,
    numbers: &NonFiniteNumbers,
) -> Result<LinkInertia<f64>, UrdfError> {
    if let Some(e) = numbers.inertial(link) {
        return Err(e);
    }
    let i = &link.inertial;
    let t = &i.inertia;
    let tensor = Mat3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let err = |cause| UrdfError::Inertial {
        link: link.name.clone(),
        cause,
        mass: (cause == InertiaError::NegativeMass).then_some(i.mass.value),
    };
    let (xyz, rpy) = (i.origin.xyz.0, i.origin.rpy.0);
    if !xyz.iter().chain(rpy.iter()).all(|x| x.is_finite()) {
        return Err(err(InertiaError::NonFinite));
    }
    // The tensor is given in the inertial origin's axes, about the centre of mass.
    let body = LinkInertia::new(i.mass.value, Vec3::zeros(), tensor).map_err(err)?;
    Ok(body.expressed_in(&Pose::from_xyz_rpy(xyz, rpy)))
}

/// What is left of an invalid `<inertial>` off the chain: its mass at its centre of
/// mass, when those two are sound.
fn point_mass(link: &urdf_rs::Link) -> Option<LinkInertia<f64>> {
    let i = &link.inertial;
    LinkInertia::point_mass(i.mass.value, Vec3::from(i.origin.xyz.0)).ok()
}

/// The chain from `base` to `tip` and the lumped inertia of each body it moves (see the
/// module docs for how links group into bodies).
///
/// A link whose pose the chain gives exactly (a child link of the chain's joints, and
/// the links fixed to one) must have a valid `<inertial>`. A link that hangs off the
/// chain by a joint of its own (taken at zero) with an invalid one is counted as a
/// point mass when its mass and centre of mass are sound, else left out, with a line in
/// [`UrdfDynamics::warnings`]; so is a subtree below such a joint whose origin is not
/// finite.
///
/// # Errors
/// Every error of [`chain_from_robot`](super::chain_from_robot); [`UrdfError::Inertial`] or
/// [`UrdfError::NonFiniteInertial`] naming the first link of the chain whose
/// `<inertial>` is not physical; [`UrdfError::NoInertia`] when no body has mass or
/// inertia.
pub fn dynamics_from_robot(
    robot: &urdf_rs::Robot,
    base: &str,
    tip: &str,
) -> Result<UrdfDynamics, UrdfError> {
    dynamics_from(robot, &NonFiniteNumbers::of(robot, None), base, tip)
}

fn dynamics_from(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
) -> Result<UrdfDynamics, UrdfError> {
    let arm = chain_from(robot, numbers, base, tip)?;
    bodies_of(robot, numbers, base, tip, arm)
}

/// A chain with coupled (mimic) joints and the inertias of the bodies its joints move:
/// [`CoupledArm`] with [`UrdfDynamics`] of all its joints (`dynamics.arm` is
/// `arm.joints`).
#[derive(Clone, Debug, PartialEq)]
pub struct CoupledDynamics {
    /// The coupling and the chain of all joints.
    pub arm: CoupledArm,
    /// The inertias, one body per joint of the chain (mimic joints included).
    pub dynamics: UrdfDynamics,
}

/// Reads the chain from `base` to `tip` with its coupled joints (as
/// [`load_coupled`](super::load_coupled)) and the inertias of the bodies it moves.
///
/// # Errors
/// As [`load_coupled`](super::load_coupled) and [`load_dynamics`].
pub fn load_coupled_dynamics(
    path: &Path,
    base: &str,
    tip: &str,
) -> Result<CoupledDynamics, UrdfError> {
    let (robot, numbers) = read(path)?;
    coupled_dynamics_from(&robot, &numbers, base, tip)
}

/// [`load_coupled_dynamics`] from URDF text.
///
/// # Errors
/// As [`load_coupled_dynamics`].
pub fn coupled_dynamics_from_str(
    urdf: &str,
    base: &str,
    tip: &str,
) -> Result<CoupledDynamics, UrdfError> {
    let (robot, numbers) = parse(urdf, "<string>")?;
    coupled_dynamics_from(&robot, &numbers, base, tip)
}

fn coupled_dynamics_from(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
) -> Result<CoupledDynamics, UrdfError> {
    let arm = coupled_from(robot, numbers, base, tip)?;
    let dynamics = bodies_of(robot, numbers, base, tip, arm.joints.clone())?;
    Ok(CoupledDynamics { arm, dynamics })
}

/// The bodies of `arm`, the chain of every movable joint from `base` to `tip`.
fn bodies_of(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
    arm: UrdfChain,
) -> Result<UrdfDynamics, UrdfError> {
    let on_path: HashSet<&str> = path(robot, base, tip)?
        .iter()
        .map(|j| j.name.as_str())
        .collect();
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &robot.joints {
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    let n = arm.dof();
    let mut frames = vec![Pose::identity(); n];
    let mut base_inertia = vec![LinkInertia::<f64>::zero(); n];
    let mut body_links: Vec<Vec<String>> = vec![Vec::new(); n];
    let mut warnings = Vec::new();
    // Depth first from the base with every joint at zero: (link, home pose in base
    // coordinates, body: 0 = fixed to the base, k = moved by the chain's k-th joint,
    // and the first joint off the chain above it, if any).
    let mut stack: Vec<(&str, Pose<f64>, usize, Option<&str>)> =
        vec![(base, Pose::identity(), 0, None)];
    let mut seen: HashSet<&str> = HashSet::new();
    while let Some((name, pose, body, off)) = stack.pop() {
        if !seen.insert(name) {
            continue;
        }
        if body > 0 {
            if let Some(link) = links.get(name) {
                let l = match (link_inertia(link, numbers), off) {
                    (Ok(l), _) => Some(l),
                    (Err(e), None) => return Err(e),
                    (Err(e), Some(joint)) => {
                        let kept = point_mass(link);
                        warnings.push(format!(
                            "{e}; it hangs off the chain below joint `{joint}` (taken at zero) and is {}",
                            kept.map_or_else(
                                || "left out".to_owned(),
                                |p| format!("counted as a point mass of {} kg at its centre of mass", p.mass())
                            )
                        ));
                        kept
                    }
                };
                if let Some(l) = l {
                    let l = l.expressed_in(&pose);
                    base_inertia[body - 1] = base_inertia[body - 1].combined(&l);
                    body_links[body - 1].push(name.to_owned());
                }
            }
        }
        for j in children.get(name).into_iter().flatten() {
            let on = on_path.contains(j.name.as_str());
            let moves = on && j.joint_type != JointType::Fixed;
            let child_body = if moves { body + 1 } else { body };
            if child_body == 0 && !on {
                // Fixed to the base, off the chain: nothing of it is used.
                continue;
            }
            let child_off =
                off.or((!on && j.joint_type != JointType::Fixed).then_some(j.name.as_str()));
            if let Some(e) = numbers.joint(j, &["origin"]) {
                match child_off {
                    None => return Err(e),
                    Some(_) => {
                        warnings.push(format!(
                            "{e}; it hangs off the chain: the links below it are left out"
                        ));
                        continue;
                    }
                }
            }
            let child_pose = pose.compose(&Pose::from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0));
            if moves {
                if let Some(f) = frames.get_mut(child_body - 1) {
                    *f = child_pose;
                }
            }
            stack.push((j.child.link.as_str(), child_pose, child_body, child_off));
        }
    }
    if base_inertia.iter().all(LinkInertia::is_zero) {
        return Err(UrdfError::NoInertia {
            base: base.to_owned(),
            tip: tip.to_owned(),
        });
    }
    let bodies = base_inertia
        .iter()
        .zip(&frames)
        .map(|(b, f)| b.expressed_in(&f.inverse()))
        .collect();
    Ok(UrdfDynamics {
        arm,
        frames,
        bodies,
        body_links,
        warnings,
    })
}
