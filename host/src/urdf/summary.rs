//! A URDF file at a glance (`chasles urdf show`): its links, joints and chains.

use std::collections::HashSet;
use std::path::Path;

use urdf_rs::JointType;

use super::chain::coupled_from;
use super::coupled::Mimic;
use super::error::UrdfError;
use super::parse::{parse, read, NonFiniteNumbers};

/// A URDF file at a glance (`chasles urdf show`): its links, its joints, and the serial
/// chains from each root link to each leaf link, with what the tool makes of them.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct UrdfSummary {
    /// The robot's name.
    pub robot: String,
    /// The links, in file order.
    pub links: Vec<String>,
    /// The joints, in file order.
    pub joints: Vec<JointSummary>,
    /// One per (root, leaf) pair, in link order.
    pub chains: Vec<ChainSummary>,
}

/// One joint of a [`UrdfSummary`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct JointSummary {
    /// The joint's name.
    pub name: String,
    /// `revolute`, `continuous`, `prismatic`, `fixed`, `floating`, `planar`, `spherical`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// The parent link.
    pub parent: String,
    /// The child link.
    pub child: String,
    /// The axis, in the joint frame (movable joints).
    pub axis: Option<[f64; 3]>,
    /// Lower position limit (rad or m), when bounded.
    pub lower: Option<f64>,
    /// Upper position limit, when bounded.
    pub upper: Option<f64>,
    /// Velocity limit (rad/s or m/s), when given.
    pub velocity: Option<f64>,
    /// Effort limit (N m or N), when given.
    pub effort: Option<f64>,
    /// The joint it mimics, if any.
    pub mimics: Option<String>,
}

/// One root-to-leaf chain of a [`UrdfSummary`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChainSummary {
    /// The root link.
    pub base: String,
    /// The leaf link.
    pub tip: String,
    /// Its movable joints, base to tip (empty when it cannot be imported).
    pub joints: Vec<String>,
    /// How `chasles ik` solves it: `closed form (FAMILY)` or `numeric`; `None` when
    /// the chain cannot be imported.
    pub ik: Option<String>,
    /// Why the chain cannot be used, when it cannot.
    pub problem: Option<String>,
    /// The joints of `joints` that follow another of them (mimic joints whose leader is
    /// on the chain): `fk`, `ik` and `dynamics` take one value per other joint.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub coupled: Vec<Mimic>,
}

fn kind_name(k: &JointType) -> &'static str {
    match k {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

/// Reads a URDF file and sums it up: links, joints, and the chains from each root to
/// each leaf with their IK family.
///
/// # Errors
/// [`UrdfError::Read`], [`UrdfError::Parse`] or [`UrdfError::NotUrdf`] for the file.
pub fn summary(path: &Path) -> Result<UrdfSummary, UrdfError> {
    let (robot, numbers) = read(path)?;
    Ok(summarize(&robot, &numbers))
}

/// [`summary`] of URDF text.
///
/// # Errors
/// [`UrdfError::Parse`] or [`UrdfError::NotUrdf`].
pub fn summary_from_str(text: &str) -> Result<UrdfSummary, UrdfError> {
    let (robot, numbers) = parse(text, "<string>")?;
    Ok(summarize(&robot, &numbers))
}

fn summarize(robot: &urdf_rs::Robot, numbers: &NonFiniteNumbers) -> UrdfSummary {
    let finite = |x: f64| x.is_finite().then_some(x);
    let joints = robot
        .joints
        .iter()
        .map(|j| {
            let movable = matches!(
                j.joint_type,
                JointType::Revolute | JointType::Continuous | JointType::Prismatic
            );
            let bounded = matches!(j.joint_type, JointType::Revolute | JointType::Prismatic);
            JointSummary {
                name: j.name.clone(),
                kind: kind_name(&j.joint_type),
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                axis: movable.then_some(j.axis.xyz.0),
                lower: if bounded { finite(j.limit.lower) } else { None },
                upper: if bounded { finite(j.limit.upper) } else { None },
                velocity: if movable && j.limit.velocity > 0.0 {
                    finite(j.limit.velocity)
                } else {
                    None
                },
                effort: if movable && j.limit.effort > 0.0 {
                    finite(j.limit.effort)
                } else {
                    None
                },
                mimics: j.mimic.as_ref().map(|m| m.joint.clone()),
            }
        })
        .collect();
    let is_child: HashSet<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let is_parent: HashSet<&str> = robot
        .joints
        .iter()
        .map(|j| j.parent.link.as_str())
        .collect();
    let links: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
    let roots = links.iter().filter(|l| !is_child.contains(l.as_str()));
    let leaves: Vec<&String> = links
        .iter()
        .filter(|l| !is_parent.contains(l.as_str()) && is_child.contains(l.as_str()))
        .collect();
    let mut chains = Vec::new();
    for root in roots {
        for leaf in &leaves {
            let c = match coupled_from(robot, numbers, root, leaf) {
                Ok(c) => ChainSummary {
                    base: root.clone(),
                    tip: (*leaf).clone(),
                    ik: Some(if c.is_coupled() {
                        "numeric".to_owned()
                    } else {
                        crate::any_chain::ik_family(&c.joints.chain)
                    }),
                    coupled: c.mimics(),
                    joints: c.joints.joint_names,
                    problem: None,
                },
                // A leaf under another root.
                Err(UrdfError::NotDescendant { .. }) => continue,
                Err(e) => ChainSummary {
                    base: root.clone(),
                    tip: (*leaf).clone(),
                    joints: Vec::new(),
                    ik: None,
                    problem: Some(e.to_string()),
                    coupled: Vec::new(),
                },
            };
            chains.push(c);
        }
    }
    UrdfSummary {
        robot: robot.name.clone(),
        links,
        joints,
        chains,
    }
}
