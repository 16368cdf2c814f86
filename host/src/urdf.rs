//! URDF import: the serial chain between two links of a URDF robot, as a POE chain.
//!
//! The file is parsed by `urdf-rs`; the path from the base link to the tip link is then
//! walked with the core's [`ChainBuilder`](chasles_core::ChainBuilder) (through
//! [`AnyChain::from_steps`]), the same mechanism the DH tables use, so an arm described
//! both ways ends up with the same screws. Per joint on the path:
//! - the joint origin (`xyz`, `rpy` with `R = Rz(y) Ry(p) Rx(r)`) is a fixed transform
//!   from the parent link to the joint frame, which is the child link's frame at `q = 0`;
//! - `revolute` and `continuous` joints rotate, `prismatic` joints slide, along the
//!   joint's `axis` (normalised after dividing by its largest component, so that
//!   `1e300 0 0` and `1e-320 0 0` keep their direction; default `1 0 0` as in the URDF
//!   spec; a zero axis is an error) expressed in the joint frame;
//! - `fixed` joints are folded into their neighbours (a fixed transform only);
//! - `floating`, `planar` and `spherical` joints and `mimic` joints are rejected.
//!
//! Limits: `continuous` joints have no position limit. A revolute or prismatic joint
//! whose `lower` and `upper` are both 0 — what `urdf-rs` reports when `<limit>` or the
//! bounds are missing — is treated as having no position limit (such a joint could not
//! move at all otherwise). A velocity limit of 0 or none means no velocity limit. The
//! tool frame is the tip link's frame.
//!
//! Numbers: every number an import uses (the path's joint origins, axes and limits; for
//! dynamics, the inertials it lumps) must be finite as the file writes it — `inf`, `nan`
//! and `1e309` (which reads as infinity) are refused, naming the joint or link, the
//! attribute and the value. A bound URDF 1.2 leaves out (read as infinite) still means
//! none. Files are read by [`input_file`](crate::input_file): regular files of at most
//! 64 MiB.
//!
//! Inertias ([`load_dynamics`], `docs/design.md` §6): each link's `<inertial>` (mass, origin
//! `xyz`/`rpy`, and the tensor about the centre of mass in the origin's axes) is checked
//! as a physical body. The links below the base group into rigid bodies: body `i` is the
//! child link of the chain's `i`-th movable joint together with every link joined to it
//! by a fixed joint up to the next movable joint of the chain, and every subtree that
//! hangs off the base-to-tip path (fingers, cameras, links below the tip) with its joints
//! — movable or not — at zero. Links fixed to the base do not move and are left out, as
//! are links that are not below the base. Only the inertials that end up in a body are
//! checked, so a bad value elsewhere in the file does not stop an import. A link whose
//! pose the chain gives exactly (a joint's child link, and what is fixed to it) must have
//! a valid inertial. One that hangs off the chain by a joint of its own, only
//! approximated at zero anyway (a real robot's other arm, with CAD-exported moments that
//! violate the triangle inequality), does not stop the import: it is counted as a point
//! mass at its centre of mass — or left out when its mass is not sound — with a line in
//! [`UrdfDynamics::warnings`] naming it.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use chasles_core::{
    ChainError, InertiaError, JointKind, JointLimits, LinkInertia, Mat3, Pose, Vec3,
};
use urdf_rs::JointType;

use crate::any_chain::{AnyChain, BuildError, Step, MAX_JOINTS};

/// Why a URDF file does not give a supported serial chain. One variant per cause.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UrdfError {
    /// The file could not be read.
    #[error("cannot read URDF file {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The text is not a URDF document `urdf-rs` can parse.
    #[error("cannot parse URDF {origin}: {source}")]
    Parse {
        /// Where the text came from (a file path, or `<string>`).
        origin: String,
        /// The parser's error.
        source: urdf_rs::UrdfError,
    },
    /// The text is XML, but not a URDF: a xacro macro file (to be expanded first), or
    /// another document (an SVG, a launch file, ...), or a `<robot>` without links.
    #[error("{origin} is {what}")]
    NotUrdf {
        /// Where the text came from (a file path, or `<string>`).
        origin: String,
        /// What it is instead, e.g. `a xacro file (xacro macros, not a URDF)`.
        what: String,
        /// True for a xacro file: `xacro FILE > robot.urdf` makes it a URDF.
        xacro: bool,
    },
    /// The base link is not a link of the robot.
    #[error("base link `{link}` is not in the URDF")]
    MissingBase {
        /// The requested base link.
        link: String,
        /// The links the robot has, in file order.
        known: Vec<String>,
    },
    /// The tip link is not a link of the robot.
    #[error("tip link `{link}` is not in the URDF")]
    MissingTip {
        /// The requested tip link.
        link: String,
        /// The links the robot has, in file order.
        known: Vec<String>,
    },
    /// The tip link is not below the base link in the kinematic tree.
    #[error("tip link `{tip}` is not a descendant of base link `{base}`{}", if *reversed { " (the base is below the tip)" } else { "" })]
    NotDescendant {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
        /// True when the base is a descendant of the tip: the two are swapped.
        reversed: bool,
    },
    /// A link is the child of more than one joint (not a tree).
    #[error("link `{link}` is the child of more than one joint")]
    MultipleParents {
        /// The link.
        link: String,
    },
    /// Following parent links from the tip never ends (the joints form a loop).
    #[error("the joints above link `{link}` form a loop")]
    Cycle {
        /// The link the walk started from.
        link: String,
    },
    /// A joint on the path is of a type a one-degree-of-freedom chain cannot hold.
    #[error("joint `{joint}` is of type {kind}, which is not supported (only revolute, continuous, prismatic and fixed)")]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type: `floating`, `planar` or `spherical`.
        kind: &'static str,
    },
    /// A joint on the path mimics another joint (not an independent coordinate).
    #[error("joint `{joint}` is a mimic joint, which is not supported")]
    MimicJoint {
        /// The joint.
        joint: String,
    },
    /// A movable joint's axis is zero.
    #[error(
        "joint `{joint}` has a zero axis (<axis xyz=\"{xyz}\">): a movable joint needs a direction"
    )]
    ZeroAxis {
        /// The joint.
        joint: String,
        /// The axis as read.
        xyz: String,
    },
    /// A number of a joint's `<origin>`, `<axis>` or `<limit>` that the chain needs is
    /// NaN or infinite (as written, or too large for a double: `1e309`).
    #[error("joint `{joint}` has a non-finite number: <{element} {attribute}=\"{value}\"> (a finite one is needed)")]
    NonFinite {
        /// The joint.
        joint: String,
        /// The element: `origin`, `axis` or `limit`.
        element: &'static str,
        /// The attribute: `xyz`, `upper`, ...
        attribute: &'static str,
        /// The attribute's value, as written.
        value: String,
    },
    /// A number of a link's `<inertial>` that the dynamics needs is NaN or infinite.
    #[error("link `{link}` has a non-finite number in its <inertial>: <{element} {attribute}=\"{value}\"> (a finite one is needed)")]
    NonFiniteInertial {
        /// The link.
        link: String,
        /// The element: `origin`, `mass` or `inertia`.
        element: &'static str,
        /// The attribute: `xyz`, `value`, `ixx`, ...
        attribute: &'static str,
        /// The attribute's value, as written.
        value: String,
    },
    /// A joint's lower position limit is above its upper limit.
    #[error("joint `{joint}` has lower limit {lower} above upper limit {upper}")]
    LimitsOrder {
        /// The joint.
        joint: String,
        /// `lower`.
        lower: f64,
        /// `upper`.
        upper: f64,
    },
    /// A joint's velocity limit is negative.
    #[error("joint `{joint}` has a negative velocity limit {velocity}")]
    NegativeVelocity {
        /// The joint.
        joint: String,
        /// The velocity limit.
        velocity: f64,
    },
    /// The path has no movable joint.
    #[error("there is no movable joint between `{base}` and `{tip}`")]
    NoJoints {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// The path has more movable joints than supported.
    #[error("the chain from `{base}` to `{tip}` has {found} movable joints, more than the {MAX_JOINTS} supported")]
    TooManyJoints {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
        /// The number of movable joints on the path.
        found: usize,
    },
    /// The core rejected the resulting chain (a check the import does not repeat).
    #[error("invalid chain: {source}")]
    Chain {
        /// The core's error.
        source: ChainError,
    },
    /// A link's `<inertial>` is not a physical body: a negative mass, a tensor that is
    /// not positive semi-definite or violates the triangle inequality, or a non-finite
    /// value (the cause says which).
    #[error("link `{link}` has an invalid <inertial>: {cause}{}", mass.map(|m| format!(" ({m} kg)")).unwrap_or_default())]
    Inertial {
        /// The link.
        link: String,
        /// What is wrong with it.
        cause: InertiaError,
        /// The mass, when the cause is [`InertiaError::NegativeMass`].
        mass: Option<f64>,
    },
    /// Dynamics was asked for, but no link that moves carries mass or inertia.
    #[error("no link moved by the chain from `{base}` to `{tip}` has an <inertial> with mass or inertia")]
    NoInertia {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
}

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

/// Reads the chain from `base` to `tip` out of URDF text.
///
/// # Errors
/// [`UrdfError::Parse`], otherwise as [`chain_from_robot`].
pub fn chain_from_str(urdf: &str, base: &str, tip: &str) -> Result<UrdfChain, UrdfError> {
    let (robot, numbers) = parse(urdf, "<string>")?;
    chain_from(&robot, &numbers, base, tip)
}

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
            let c = match chain_from(robot, numbers, root, leaf) {
                Ok(c) => ChainSummary {
                    base: root.clone(),
                    tip: (*leaf).clone(),
                    ik: Some(crate::offline::ik_family(&c.chain)),
                    joints: c.joint_names,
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

/// Reads and parses a URDF file (a regular file of at most
/// [`MAX_INPUT_BYTES`](crate::input_file::MAX_INPUT_BYTES)).
fn read(path: &Path) -> Result<(urdf_rs::Robot, NonFiniteNumbers), UrdfError> {
    let text = crate::input_file::read_text(path).map_err(|source| UrdfError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, &path.display().to_string())
}

fn parse(text: &str, origin: &str) -> Result<(urdf_rs::Robot, NonFiniteNumbers), UrdfError> {
    let not_urdf = |what: String, xacro: bool| UrdfError::NotUrdf {
        origin: origin.to_owned(),
        what,
        xacro,
    };
    if text.contains("xmlns:xacro") || text.contains("<xacro:") {
        return Err(not_urdf(
            "a xacro file (xacro macros, not a URDF)".to_owned(),
            true,
        ));
    }
    match root_element(text) {
        Some("robot") | None => {}
        Some("svg") => return Err(not_urdf("an SVG image, not a URDF".to_owned(), false)),
        Some(other) => {
            return Err(not_urdf(
                format!("an XML document with root element <{other}>, not a URDF (<robot>)"),
                false,
            ))
        }
    }
    let robot = urdf_rs::read_from_string(text).map_err(|source| UrdfError::Parse {
        origin: origin.to_owned(),
        source,
    })?;
    if robot.links.is_empty() {
        return Err(not_urdf(
            "a <robot> without any <link>, not a robot model".to_owned(),
            false,
        ));
    }
    let numbers = NonFiniteNumbers::of(&robot, Some(text));
    Ok((robot, numbers))
}

/// The name of the root element of XML text (after the declaration, comments and a
/// doctype), or `None` when the text does not start like XML.
fn root_element(text: &str) -> Option<&str> {
    let mut rest = text.trim_start_matches('\u{feff}').trim_start();
    loop {
        if let Some(r) = rest.strip_prefix("<?") {
            rest = r.split_once("?>")?.1.trim_start();
        } else if let Some(r) = rest.strip_prefix("<!--") {
            rest = r.split_once("-->")?.1.trim_start();
        } else if let Some(r) = rest.strip_prefix("<!") {
            rest = r.split_once('>')?.1.trim_start();
        } else {
            break;
        }
    }
    let r = rest.strip_prefix('<')?;
    let end = r
        .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
        .unwrap_or(r.len());
    let name = &r[..end];
    // A namespace prefix (`<svg:svg>`) names the same element.
    let name = name.rsplit(':').next().unwrap_or(name);
    (!name.is_empty()).then_some(name)
}

/// A number the file gives that is not finite: NaN, `inf`, or too large for a double
/// (`1e309` reads as infinity).
#[derive(Clone, Debug, PartialEq, Eq)]
struct Written {
    /// `origin`, `axis`, `limit`, `mass`, `inertia`.
    element: &'static str,
    /// `xyz`, `upper`, `value`, `ixx`, ...
    attribute: &'static str,
    /// The attribute's value.
    value: String,
}

/// The numbers of a joint that the chain reads: its origin, axis and limits.
const JOINT_NUMBERS: [(&str, &[&str]); 3] = [
    ("origin", &["xyz", "rpy", "quat_xyzw"]),
    ("axis", &["xyz"]),
    ("limit", &["lower", "upper", "velocity"]),
];

/// The numbers of a link's `<inertial>` that the dynamics reads.
const INERTIAL_NUMBERS: [(&str, &[&str]); 3] = [
    ("origin", &["xyz", "rpy", "quat_xyzw"]),
    ("mass", &["value"]),
    ("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]),
];

/// The non-finite numbers of each joint and each link's `<inertial>`, by name. Looked
/// up only for what an import uses: a bad number elsewhere in the file does not stop it.
#[derive(Debug, Default)]
struct NonFiniteNumbers {
    joints: HashMap<String, Vec<Written>>,
    links: HashMap<String, Vec<Written>>,
}

/// True when some number of `text` (one or more separated by whitespace) is not finite.
fn has_non_finite(text: &str) -> bool {
    text.split_whitespace()
        .any(|t| t.parse::<f64>().is_ok_and(|x| !x.is_finite()))
}

/// The numbers `xs` as a URDF attribute value.
fn shown(xs: &[f64]) -> String {
    xs.iter().map(f64::to_string).collect::<Vec<_>>().join(" ")
}

impl NonFiniteNumbers {
    /// The non-finite numbers of a parsed robot, and, given its text, those written
    /// there — what the parsed values cannot tell: `urdf-rs` reads a bound that a URDF
    /// 1.2 file leaves out as an infinite one, and the text shows the number as written.
    fn of(robot: &urdf_rs::Robot, text: Option<&str>) -> Self {
        let mut out = Self::from_robot(robot);
        if let Some(written) = text.and_then(Self::from_text) {
            out.joints.extend(written.joints);
            out.links.extend(written.links);
        }
        out
    }

    /// From the XML: every number of [`JOINT_NUMBERS`] and [`INERTIAL_NUMBERS`] the
    /// file writes. `None` when the text does not parse (`urdf-rs` parsed it already,
    /// with the same parser).
    fn from_text(text: &str) -> Option<Self> {
        let root: xml::Element = text.parse().ok()?;
        let mut out = Self::default();
        let scan = |e: &xml::Element, wanted: &[(&'static str, &'static [&'static str])]| {
            let mut found = Vec::new();
            for (element, attributes) in wanted {
                for c in e.get_children(element, None) {
                    for attribute in *attributes {
                        if let Some(v) = c.get_attribute(attribute, None) {
                            if has_non_finite(v) {
                                found.push(Written {
                                    element,
                                    attribute,
                                    value: v.trim().to_owned(),
                                });
                            }
                        }
                    }
                }
            }
            found
        };
        for c in &root.children {
            let xml::Xml::ElementNode(e) = c else {
                continue;
            };
            let Some(name) = e.get_attribute("name", None) else {
                continue;
            };
            let (map, found) = match e.name.as_str() {
                "joint" => (&mut out.joints, scan(e, &JOINT_NUMBERS)),
                "link" => (
                    &mut out.links,
                    e.get_children("inertial", None)
                        .flat_map(|i| scan(i, &INERTIAL_NUMBERS))
                        .collect(),
                ),
                _ => continue,
            };
            if !found.is_empty() {
                map.entry(name.to_owned()).or_default().extend(found);
            }
        }
        Some(out)
    }

    /// From the parsed values (for a robot given without its text). URDF 1.2 writes a
    /// missing bound or velocity limit as infinite: there, an infinite one is taken for
    /// a missing one.
    fn from_robot(robot: &urdf_rs::Robot) -> Self {
        let v1_2 = robot.version.as_deref().is_some_and(|v| {
            let mut p = v.trim().split('.').map(|x| x.parse::<u32>().unwrap_or(0));
            (p.next().unwrap_or(0), p.next().unwrap_or(0)) >= (1, 2)
        });
        let mut out = Self::default();
        let push = |found: &mut Vec<Written>, element, attribute, xs: &[f64]| {
            if xs.iter().any(|x| !x.is_finite()) {
                found.push(Written {
                    element,
                    attribute,
                    value: shown(xs),
                });
            }
        };
        for j in &robot.joints {
            let mut found = Vec::new();
            push(&mut found, "origin", "xyz", &j.origin.xyz.0);
            push(&mut found, "origin", "rpy", &j.origin.rpy.0);
            push(&mut found, "axis", "xyz", &j.axis.xyz.0);
            let l = &j.limit;
            for (attribute, x, missing) in [
                ("lower", l.lower, f64::NEG_INFINITY),
                ("upper", l.upper, f64::INFINITY),
                ("velocity", l.velocity, f64::INFINITY),
            ] {
                if !(v1_2 && x == missing) {
                    push(&mut found, "limit", attribute, &[x]);
                }
            }
            if !found.is_empty() {
                out.joints.entry(j.name.clone()).or_default().extend(found);
            }
        }
        for link in &robot.links {
            let i = &link.inertial;
            let t = &i.inertia;
            let mut found = Vec::new();
            push(&mut found, "origin", "xyz", &i.origin.xyz.0);
            push(&mut found, "origin", "rpy", &i.origin.rpy.0);
            push(&mut found, "mass", "value", &[i.mass.value]);
            for (attribute, x) in [
                ("ixx", t.ixx),
                ("ixy", t.ixy),
                ("ixz", t.ixz),
                ("iyy", t.iyy),
                ("iyz", t.iyz),
                ("izz", t.izz),
            ] {
                push(&mut found, "inertia", attribute, &[x]);
            }
            if !found.is_empty() {
                out.links
                    .entry(link.name.clone())
                    .or_default()
                    .extend(found);
            }
        }
        out
    }

    /// The first non-finite number of joint `j` in one of `elements`.
    fn joint(&self, j: &urdf_rs::Joint, elements: &[&str]) -> Option<UrdfError> {
        let w = self
            .joints
            .get(&j.name)?
            .iter()
            .find(|w| elements.contains(&w.element))?;
        Some(UrdfError::NonFinite {
            joint: j.name.clone(),
            element: w.element,
            attribute: w.attribute,
            value: w.value.clone(),
        })
    }

    /// The first non-finite number of link `l`'s `<inertial>`.
    fn inertial(&self, l: &urdf_rs::Link) -> Option<UrdfError> {
        let w = self.links.get(&l.name)?.first()?;
        Some(UrdfError::NonFiniteInertial {
            link: l.name.clone(),
            element: w.element,
            attribute: w.attribute,
            value: w.value.clone(),
        })
    }
}

/// The joints from `base` down to `tip`, base first.
fn path<'r>(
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

fn chain_from(
    robot: &urdf_rs::Robot,
    numbers: &NonFiniteNumbers,
    base: &str,
    tip: &str,
) -> Result<UrdfChain, UrdfError> {
    let joints = path(robot, base, tip)?;
    let mut steps = Vec::with_capacity(2 * joints.len());
    let mut names = Vec::new();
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
        if j.mimic.is_some() {
            return Err(UrdfError::MimicJoint { joint: name() });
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
    Ok(UrdfChain {
        chain,
        joint_names: names,
        base: base.to_owned(),
        tip: tip.to_owned(),
        robot: robot.name.clone(),
    })
}

/// A chain read from a URDF file with the inertia of each body its joints move.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfDynamics {
    /// The kinematic chain, as [`load_chain`] reads it.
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
fn link_inertia(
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
/// Every error of [`chain_from_robot`]; [`UrdfError::Inertial`] or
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

fn unsupported(j: &urdf_rs::Joint, kind: &'static str) -> UrdfError {
    UrdfError::UnsupportedJoint {
        joint: j.name.clone(),
        kind,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_core::{Chain, ChainBuilder, Joints};

    /// A robot from `body` (links and joints).
    fn robot(body: &str) -> String {
        format!(r#"<?xml version="1.0"?><robot name="t">{body}</robot>"#)
    }

    fn links(names: &[&str]) -> String {
        names
            .iter()
            .map(|n| format!(r#"<link name="{n}"/>"#))
            .collect()
    }

    fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
        format!(
            r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
        )
    }

    const LIM: &str = r#"<limit lower="-1" upper="2" effort="1" velocity="3"/>"#;

    fn err(xml: &str, base: &str, tip: &str) -> UrdfError {
        chain_from_str(xml, base, tip).expect_err("import should fail")
    }

    #[test]
    fn kinds_limits_and_names() {
        let xml = robot(&format!(
            "{}{}{}{}",
            links(&["a", "b", "c", "d"]),
            joint(
                "r",
                "revolute",
                "a",
                "b",
                &format!(r#"<axis xyz="0 0 1"/>{LIM}"#)
            ),
            joint(
                "c",
                "continuous",
                "b",
                "c",
                r#"<axis xyz="0 3 0"/><limit effort="1" velocity="0"/>"#
            ),
            joint(
                "p",
                "prismatic",
                "c",
                "d",
                r#"<limit lower="0" upper="0.5" effort="1" velocity="0.2"/>"#
            ),
        ));
        let arm = chain_from_str(&xml, "a", "d").unwrap();
        assert_eq!(arm.joint_names, ["r", "c", "p"]);
        assert_eq!(
            (arm.base.as_str(), arm.tip.as_str(), arm.robot.as_str()),
            ("a", "d", "t")
        );
        assert_eq!(
            arm.chain.kinds(),
            [
                JointKind::Revolute,
                JointKind::Revolute,
                JointKind::Prismatic
            ]
        );
        let l = arm.chain.limits();
        assert_eq!((l[0].lower, l[0].upper, l[0].velocity), (-1.0, 2.0, 3.0));
        // Continuous: no position limit; velocity 0 means none either; acceleration and
        // jerk take the defaults (URDF has none).
        assert_eq!(
            l[1],
            JointLimits::new(f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY)
        );
        assert_eq!((l[0].acceleration, l[0].jerk), (10.0, 100.0));
        assert_eq!((l[2].lower, l[2].upper, l[2].velocity), (0.0, 0.5, 0.2));
        // Axes normalised; the prismatic axis defaults to x.
        let s = arm.chain.space_screws();
        assert_eq!(s[1].angular(), Vec3::y());
        assert_eq!(s[2].linear(), Vec3::x());
    }

    #[test]
    fn missing_limit_bounds_mean_unlimited() {
        // URDF 1.0 without <limit>: urdf-rs reports 0/0/0.
        let xml = robot(&format!(
            "{}{}",
            links(&["a", "b"]),
            joint("r", "revolute", "a", "b", "")
        ));
        let arm = chain_from_str(&xml, "a", "b").unwrap();
        assert_eq!(
            arm.chain.limits()[0],
            JointLimits::new(f64::NEG_INFINITY, f64::INFINITY, f64::INFINITY)
        );
        // URDF 1.2: omitted attributes are infinite.
        let xml = format!(
            r#"<robot name="t" version="1.2">{}{}</robot>"#,
            links(&["a", "b"]),
            joint("r", "revolute", "a", "b", r#"<limit lower="-1"/>"#)
        );
        let arm = chain_from_str(&xml, "a", "b").unwrap();
        let l = arm.chain.limits()[0];
        assert_eq!(
            (l.lower, l.upper, l.velocity),
            (-1.0, f64::INFINITY, f64::INFINITY)
        );
    }

    /// The fixed-joint file, against a naive product of its transforms in URDF order
    /// (origin, then the joint's rotation about its axis) — no screws involved.
    #[test]
    fn fixed_joints_fold_into_neighbours() {
        use chasles_core::nalgebra::{Rotation3, Unit};
        let xml = include_str!("../tests/data/fixed_middle.urdf");
        let arm = chain_from_str(xml, "base", "tool").unwrap();
        assert_eq!(arm.joint_names, ["j1", "j2"]);
        let crate::AnyChain::C2(chain) = arm.chain else {
            panic!("expected a 2-joint chain")
        };
        let o = |xyz: [f64; 3], rpy: [f64; 3]| Pose::from_xyz_rpy(xyz, rpy);
        let rot = |axis: Vec3<f64>, q: f64| {
            let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), q);
            Pose::new(*r.matrix(), Vec3::zeros())
        };
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (q1, q2) in [(0.0, 0.0), (0.3, -1.1), (-2.0, 1.7)] {
            let expected = o([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
                * o([0.0, 0.0, 0.5], [0.0; 3])
                * rot(Vec3::z(), q1)
                * o([0.4, 0.0, 0.0], [half_pi, 0.0, 0.3])
                * o([0.0, 0.2, 0.0], [0.0, 0.5, 0.0])
                * rot(Vec3::new(1.0, 1.0, 0.0), q2)
                * o([0.0, 0.0, 0.1], [0.0, 0.0, -0.7]);
            let got = chain.fk(&Joints::<f64, 2>::new(q1, q2));
            assert!(got.max_abs_diff(&expected) < 1e-14, "{q1} {q2}");
        }
        // Mid-chain base and a branch tip work too.
        let arm = chain_from_str(xml, "link1", "finger").unwrap();
        assert_eq!(arm.joint_names, ["j2", "finger_joint"]);
        // And the same walk through the builder by hand gives identical screws.
        let mut b = ChainBuilder::<f64, 2>::new();
        b.fixed(&o([0.1, 0.2, 0.3], [0.1, 0.2, 0.3]))
            .fixed(&o([0.0, 0.0, 0.5], [0.0; 3]))
            .joint(
                JointKind::Revolute,
                &Vec3::z(),
                JointLimits::new(-2.0, 2.0, 1.5),
            )
            .fixed(&o([0.4, 0.0, 0.0], [half_pi, 0.0, 0.3]))
            .fixed(&o([0.0, 0.2, 0.0], [0.0, 0.5, 0.0]))
            .joint(
                JointKind::Revolute,
                &Vec3::new(1.0, 1.0, 0.0).normalize(),
                JointLimits::new(-2.0, 2.0, 1.5),
            )
            .fixed(&o([0.0, 0.0, 0.1], [0.0, 0.0, -0.7]));
        let by_hand: Chain<f64, 2> = b.build().unwrap();
        assert_eq!(by_hand, chain);
    }

    #[test]
    fn missing_links() {
        let xml = robot(&format!(
            "{}{}",
            links(&["a", "b"]),
            joint("j", "revolute", "a", "b", LIM)
        ));
        match err(&xml, "x", "b") {
            UrdfError::MissingBase { link, known } => {
                assert_eq!(link, "x");
                assert_eq!(known, ["a", "b"]);
            }
            e => panic!("{e}"),
        }
        assert!(matches!(err(&xml, "a", "y"), UrdfError::MissingTip { link, .. } if link == "y"));
    }

    #[test]
    fn not_descendant() {
        let xml = robot(&format!(
            "{}{}{}",
            links(&["a", "b", "c"]),
            joint("j1", "revolute", "a", "b", LIM),
            joint("j2", "revolute", "a", "c", LIM),
        ));
        assert!(matches!(
            err(&xml, "b", "a"),
            UrdfError::NotDescendant { reversed: true, .. }
        ));
        let e = err(&xml, "b", "c");
        assert!(matches!(
            e,
            UrdfError::NotDescendant {
                reversed: false,
                ..
            }
        ));
        assert_eq!(
            e.to_string(),
            "tip link `c` is not a descendant of base link `b`"
        );
    }

    #[test]
    fn broken_trees() {
        let two_parents = robot(&format!(
            "{}{}{}",
            links(&["a", "b", "c"]),
            joint("j1", "revolute", "a", "c", LIM),
            joint("j2", "revolute", "b", "c", LIM),
        ));
        assert!(
            matches!(err(&two_parents, "a", "c"), UrdfError::MultipleParents { link } if link == "c")
        );
        let cycle = robot(&format!(
            "{}{}{}",
            links(&["a", "b", "c"]),
            joint("j1", "revolute", "a", "b", LIM),
            joint("j2", "revolute", "b", "a", LIM),
        ));
        assert!(matches!(err(&cycle, "c", "b"), UrdfError::Cycle { .. }));
    }

    #[test]
    fn unsupported_joints_are_named() {
        for kind in ["floating", "planar", "spherical"] {
            let xml = robot(&format!(
                "{}{}{}",
                links(&["a", "b", "c"]),
                joint("ok", "revolute", "a", "b", LIM),
                joint("odd", kind, "b", "c", ""),
            ));
            match err(&xml, "a", "c") {
                UrdfError::UnsupportedJoint { joint, kind: k } => {
                    assert_eq!((joint.as_str(), k), ("odd", kind));
                }
                e => panic!("{e}"),
            }
            // Off the chain it does not matter.
            assert_eq!(chain_from_str(&xml, "a", "b").unwrap().dof(), 1);
        }
        let mimic = robot(&format!(
            "{}{}{}",
            links(&["a", "b", "c"]),
            joint("j1", "revolute", "a", "b", LIM),
            joint(
                "m",
                "revolute",
                "b",
                "c",
                &format!(r#"{LIM}<mimic joint="j1"/>"#)
            ),
        ));
        assert!(matches!(err(&mimic, "a", "c"), UrdfError::MimicJoint { joint } if joint == "m"));
    }

    #[test]
    fn bad_joint_values() {
        let one = |extra: &str| {
            robot(&format!(
                "{}{}",
                links(&["a", "b"]),
                joint("j", "revolute", "a", "b", extra)
            ))
        };
        assert!(matches!(
            err(&one(&format!(r#"<axis xyz="0 0 0"/>{LIM}"#)), "a", "b"),
            UrdfError::ZeroAxis { joint, .. } if joint == "j"
        ));
        assert!(matches!(
            err(&one(&format!(r#"<origin xyz="0 nan 0"/>{LIM}"#)), "a", "b"),
            UrdfError::NonFinite { .. }
        ));
        assert!(matches!(
            err(&one(&format!(r#"<axis xyz="0 inf 0"/>{LIM}"#)), "a", "b"),
            UrdfError::NonFinite { .. }
        ));
        assert!(matches!(
            err(&one(r#"<limit lower="1" upper="-1" effort="1" velocity="1"/>"#), "a", "b"),
            UrdfError::LimitsOrder { lower, upper, .. } if lower == 1.0 && upper == -1.0
        ));
        assert!(matches!(
            err(&one(r#"<limit lower="-1" upper="1" effort="1" velocity="-2"/>"#), "a", "b"),
            UrdfError::NegativeVelocity { velocity, .. } if velocity == -2.0
        ));
    }

    /// Every number the chain reads must be finite as written: `1e309` (infinite once
    /// parsed) and `inf` are refused, naming the joint, the attribute and the value —
    /// in URDF 1.2 too, where a bound left out reads as infinite and still means none.
    #[test]
    fn non_finite_numbers_are_refused_as_written() {
        let with = |version: &str, extra: &str| {
            format!(
                r#"<robot name="t"{version}>{}{}{}</robot>"#,
                links(&["a", "b", "c"]),
                joint("j", "revolute", "a", "b", extra),
                // Off the chain a-b: does not matter.
                joint(
                    "off",
                    "revolute",
                    "a",
                    "c",
                    r#"<origin xyz="1e309 0 0"/><limit lower="-1" upper="inf" effort="1" velocity="1e400"/>"#
                ),
            )
        };
        let cases = [
            (
                r#"<limit lower="-1" upper="1e309" effort="1" velocity="1"/>"#,
                ("limit", "upper", "1e309"),
            ),
            (
                r#"<limit lower="-1e309" upper="1" effort="1" velocity="1"/>"#,
                ("limit", "lower", "-1e309"),
            ),
            (
                r#"<limit lower="-1" upper="1" effort="1" velocity="inf"/>"#,
                ("limit", "velocity", "inf"),
            ),
            (
                r#"<origin xyz="0 0 1" rpy="0 1e309 0"/>"#,
                ("origin", "rpy", "0 1e309 0"),
            ),
            (r#"<axis xyz="0 0 -1e999"/>"#, ("axis", "xyz", "0 0 -1e999")),
        ];
        for version in ["", r#" version="1.2""#] {
            for (extra, (element, attribute, value)) in cases {
                let e = err(&with(version, extra), "a", "b");
                assert!(
                    matches!(&e, UrdfError::NonFinite { joint, element: el, attribute: at, value: v }
                        if joint == "j" && *el == element && *at == attribute && v == value),
                    "{version} {extra}: {e:?}"
                );
                assert_eq!(
                    e.to_string(),
                    format!("joint `j` has a non-finite number: <{element} {attribute}=\"{value}\"> (a finite one is needed)")
                );
            }
            // The finite chain beside the bad joint imports.
            assert!(chain_from_str(&with(version, LIM), "a", "b").is_ok());
        }
        // A fixed joint's origin is read too.
        let fixed = robot(&format!(
            "{}{}{}",
            links(&["a", "b", "c"]),
            joint("f", "fixed", "a", "b", r#"<origin xyz="1e309 0 0"/>"#),
            joint("j", "revolute", "b", "c", LIM),
        ));
        assert!(
            matches!(err(&fixed, "a", "c"), UrdfError::NonFinite { joint, .. } if joint == "f")
        );
        // Without the text (a parsed robot): what the values show.
        let parsed = urdf_rs::read_from_string(&with("", cases[0].0)).unwrap();
        let e = chain_from_robot(&parsed, "a", "b").unwrap_err();
        assert!(
            matches!(&e, UrdfError::NonFinite { attribute: "upper", value, .. } if value == "inf"),
            "{e:?}"
        );
    }

    /// An axis is normalised after scaling by its largest component: a huge or a tiny
    /// one keeps its direction (its norm would overflow or underflow), a zero one is
    /// refused.
    #[test]
    fn huge_and_tiny_axes_keep_their_direction() {
        let one = |axis: &str| {
            robot(&format!(
                "{}{}",
                links(&["a", "b"]),
                joint(
                    "j",
                    "revolute",
                    "a",
                    "b",
                    &format!(r#"<origin xyz="0.1 0.2 0.3"/><axis xyz="{axis}"/>{LIM}"#)
                )
            ))
        };
        let screws = |axis: &str| {
            chain_from_str(&one(axis), "a", "b")
                .unwrap_or_else(|e| panic!("{axis}: {e}"))
                .chain
                .space_screws()[0]
        };
        for (huge, plain) in [
            ("1e300 0 0", "1 0 0"),
            ("1e200 1e200 0", "1 1 0"),
            ("0 -1.7e308 1.7e308", "0 -1 1"),
            ("1e-320 0 0", "1 0 0"),
            ("3e-310 0 3e-310", "1 0 1"),
        ] {
            assert_eq!(screws(huge), screws(plain), "{huge}");
        }
        let e = err(&one("0 0 0"), "a", "b");
        assert_eq!(
            e.to_string(),
            "joint `j` has a zero axis (<axis xyz=\"0 0 0\">): a movable joint needs a direction"
        );
    }

    #[test]
    fn joint_counts() {
        let fixed_only = robot(&format!(
            "{}{}",
            links(&["a", "b"]),
            joint("f", "fixed", "a", "b", "")
        ));
        assert!(matches!(
            err(&fixed_only, "a", "b"),
            UrdfError::NoJoints { .. }
        ));
        assert!(matches!(
            err(&fixed_only, "a", "a"),
            UrdfError::NoJoints { .. }
        ));
        let nine = include_str!("../tests/data/nine_joints.urdf");
        assert!(matches!(
            err(nine, "l0", "l9"),
            UrdfError::TooManyJoints { found: 9, .. }
        ));
        assert_eq!(chain_from_str(nine, "l0", "l8").unwrap().dof(), 8);
        assert_eq!(chain_from_str(nine, "l1", "l9").unwrap().dof(), 8);
    }

    #[test]
    fn file_errors() {
        let missing = Path::new("/nonexistent/robot.urdf");
        assert!(matches!(
            load_chain(missing, "a", "b"),
            Err(UrdfError::Read { .. })
        ));
        assert!(matches!(
            chain_from_str("<robot name=\"x\"><link name=", "a", "b"),
            Err(UrdfError::Parse { .. })
        ));
        assert!(matches!(
            chain_from_str("not xml at all", "a", "b"),
            Err(UrdfError::Parse { .. })
        ));
    }

    #[test]
    fn root_elements() {
        assert_eq!(root_element("<robot name=\"r\"/>"), Some("robot"));
        assert_eq!(
            root_element("\u{feff}<?xml version=\"1.0\"?>\n<!-- c -->\n<!DOCTYPE svg>\n<svg:svg>"),
            Some("svg")
        );
        assert_eq!(root_element("<launch>"), Some("launch"));
        assert_eq!(root_element("not xml"), None);
        assert!(matches!(
            chain_from_str("<svg xmlns=\"http://www.w3.org/2000/svg\"/>", "a", "b"),
            Err(UrdfError::NotUrdf { xacro: false, .. })
        ));
        assert!(matches!(
            chain_from_str(
                "<robot name=\"r\"><xacro:macro name=\"m\"/></robot>",
                "a",
                "b"
            ),
            Err(UrdfError::NotUrdf { xacro: true, .. })
        ));
    }

    // ---- inertias ----

    fn inertial_link(name: &str, inertial: &str) -> String {
        format!(r#"<link name="{name}"><inertial>{inertial}</inertial></link>"#)
    }

    fn inertial(xyz: &str, rpy: &str, m: f64, d: [f64; 3]) -> String {
        format!(
            r#"<origin xyz="{xyz}" rpy="{rpy}"/><mass value="{m}"/><inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/>"#,
            d[0], d[1], d[2]
        )
    }

    fn dyn_err(xml: &str, base: &str, tip: &str) -> UrdfError {
        dynamics_from_str(xml, base, tip).expect_err("dynamics import should fail")
    }

    /// The inertia tensor is given in the inertial origin's rotated axes: the body's
    /// tensor in the link frame is `R diag Rᵀ`, its centre of mass the origin's xyz.
    #[test]
    fn inertial_with_a_rotated_origin() {
        let xml = robot(&format!(
            "{}{}{}",
            links(&["a"]),
            inertial_link(
                "b",
                &inertial("0.1 0.2 0.3", "0.4 -0.5 0.6", 2.0, [0.01, 0.02, 0.025])
            ),
            joint(
                "j",
                "revolute",
                "a",
                "b",
                &format!(r#"<origin xyz="0 0 1" rpy="0.3 0 0"/><axis xyz="0 1 0"/>{LIM}"#)
            ),
        ));
        let d = dynamics_from_str(&xml, "a", "b").unwrap();
        assert_eq!(d.bodies.len(), 1);
        assert_eq!(d.body_links, [vec!["b".to_owned()]]);
        let r = chasles_core::so3::from_rpy(0.4, -0.5, 0.6);
        let expected = r * Mat3::from_diagonal(&Vec3::new(0.01, 0.02, 0.025)) * r.transpose();
        let b = d.bodies[0];
        assert_eq!(b.mass(), 2.0);
        assert!((b.com() - Vec3::new(0.1, 0.2, 0.3)).amax() < 1e-15);
        assert!((b.inertia() - expected).amax() < 1e-15);
        // The body frame is the joint frame.
        let f = Pose::from_xyz_rpy([0.0, 0.0, 1.0], [0.3, 0.0, 0.0]);
        assert!(d.frames[0].max_abs_diff(&f) < 1e-15);
        assert_eq!(d.total_mass(), 2.0);
    }

    /// A link joined by a fixed joint is part of the body before it: spatial inertias
    /// add once moved into the body's frame (`G' = Ad_{g⁻¹}ᵀ G Ad_{g⁻¹}`). Links fixed
    /// to the base are left out, and so is a bad inertial there.
    #[test]
    fn fixed_joint_links_fold_into_one_body() {
        let xml = robot(&format!(
            "{}{}{}{}{}{}{}",
            links(&["a"]),
            inertial_link("a2", &inertial("0 0 0", "0 0 0", -5.0, [1.0, 1.0, 1.0])),
            inertial_link("b", &inertial("0 0 0.1", "0 0 0", 1.0, [0.01, 0.01, 0.01])),
            inertial_link(
                "c",
                &inertial("0.2 0 0", "0 0.3 0", 0.5, [0.002, 0.003, 0.004])
            ),
            joint("fa", "fixed", "a", "a2", r#"<origin xyz="0 0 0.5"/>"#),
            joint(
                "j",
                "revolute",
                "a2",
                "b",
                &format!(r#"<axis xyz="0 0 1"/>{LIM}"#)
            ),
            joint(
                "f",
                "fixed",
                "b",
                "c",
                r#"<origin xyz="0.3 0 0" rpy="0 0 1.0"/>"#
            ),
        ));
        let d = dynamics_from_str(&xml, "a", "c").unwrap();
        assert_eq!(d.body_links, [vec!["b".to_owned(), "c".to_owned()]]);
        assert_eq!(d.total_mass(), 1.5);
        let none = NonFiniteNumbers::default();
        let lb = link_inertia(&urdf_rs::read_from_string(&xml).unwrap().links[2], &none).unwrap();
        let lc = link_inertia(&urdf_rs::read_from_string(&xml).unwrap().links[3], &none).unwrap();
        let g = Pose::from_xyz_rpy([0.3, 0.0, 0.0], [0.0, 0.0, 1.0]);
        let adi = g.adjoint_inverse();
        let expected = lb.spatial() + adi.transpose() * lc.spatial() * adi;
        assert!((d.bodies[0].spatial() - expected).amax() < 1e-15);
    }

    /// Subtrees off the base-to-tip path — a finger on a prismatic joint below the tip,
    /// a camera on a revolute joint off a middle link — are lumped into the link they
    /// hang from, with their joints at zero: the axes do not matter, the origins do.
    #[test]
    fn off_chain_subtrees_are_lumped_at_zero() {
        let build = |finger_axis: &str, cam_origin: &str| {
            robot(&format!(
                "{}{}{}{}{}{}{}{}{}",
                links(&["a"]),
                inertial_link("b", &inertial("0 0 0.2", "0 0 0", 1.0, [0.01, 0.01, 0.01])),
                inertial_link("c", &inertial("0.3 0 0", "0 0 0", 2.0, [0.01, 0.02, 0.02])),
                inertial_link(
                    "finger",
                    &inertial("0 0.05 0", "0 0 0", 0.1, [1e-4, 1e-4, 1e-4])
                ),
                inertial_link("cam", &inertial("0 0 0", "0 0 0", 0.3, [1e-3, 1e-3, 1e-3])),
                joint(
                    "j1",
                    "revolute",
                    "a",
                    "b",
                    &format!(r#"<axis xyz="0 0 1"/>{LIM}"#)
                ),
                joint(
                    "j2",
                    "revolute",
                    "b",
                    "c",
                    &format!(r#"<origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>{LIM}"#)
                ),
                joint(
                    "fj",
                    "prismatic",
                    "c",
                    "finger",
                    &format!(r#"<origin xyz="0.5 0 0"/><axis xyz="{finger_axis}"/>{LIM}"#)
                ),
                joint(
                    "cj",
                    "revolute",
                    "b",
                    "cam",
                    &format!(r#"<origin xyz="{cam_origin}"/><axis xyz="1 0 0"/>{LIM}"#)
                ),
            ))
        };
        let d = dynamics_from_str(&build("0 1 0", "0.1 0 0"), "a", "c").unwrap();
        assert_eq!(d.arm.joint_names, ["j1", "j2"]);
        assert_eq!(d.body_links[0], ["b", "cam"]);
        assert_eq!(d.body_links[1], ["c", "finger"]);
        // Body 1: b (1 kg at z 0.2) + cam (0.3 kg at x 0.1).
        let b1 = d.bodies[0];
        assert!((b1.mass() - 1.3).abs() < 1e-15);
        assert!((b1.com() - Vec3::new(0.03, 0.0, 0.2) / 1.3).amax() < 1e-15);
        // Body 2 in c's frame: c (2 kg at x 0.3) + finger (0.1 kg at (0.5, 0.05, 0)).
        let b2 = d.bodies[1];
        assert!((b2.com() - Vec3::new(0.65, 0.005, 0.0) / 2.1).amax() < 1e-15);
        let other = dynamics_from_str(&build("1 0 0", "0.1 0 0"), "a", "c").unwrap();
        assert_eq!(other.bodies, d.bodies);
        let moved = dynamics_from_str(&build("0 1 0", "0 0 0"), "a", "c").unwrap();
        assert_ne!(moved.bodies[0], d.bodies[0]);
        // A tip in the middle: the finger's link c is then the tip and j2 the last joint.
        let up_to_b = dynamics_from_str(&build("0 1 0", "0.1 0 0"), "a", "b").unwrap();
        assert_eq!(up_to_b.body_links[0], ["b", "cam", "c", "finger"]);
        assert!((up_to_b.total_mass() - 3.4).abs() < 1e-15);
    }

    #[test]
    fn inertial_errors_each_cause() {
        let one = |m: f64, d: [f64; 3], extra: &str| {
            let b = format!(
                r#"<link name="b"><inertial><mass value="{m}"/><inertia ixx="{}" ixy="{extra}" ixz="0" iyy="{}" iyz="0" izz="{}"/></inertial></link>"#,
                d[0], d[1], d[2]
            );
            robot(&format!(
                "{}{b}{}",
                links(&["a"]),
                joint("j", "revolute", "a", "b", LIM),
            ))
        };
        let e = dyn_err(&one(-1.5, [1.0, 1.0, 1.0], "0"), "a", "b");
        assert!(
            matches!(&e, UrdfError::Inertial { link, cause: InertiaError::NegativeMass, mass: Some(m) } if link == "b" && *m == -1.5),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "link `b` has an invalid <inertial>: mass is negative (-1.5 kg)"
        );
        let e = dyn_err(&one(1.0, [1.0, 1.0, 1.0], "2"), "a", "b");
        assert!(matches!(
            e,
            UrdfError::Inertial {
                cause: InertiaError::NotPositiveSemiDefinite,
                mass: None,
                ..
            }
        ));
        let e = dyn_err(&one(1.0, [1.0, 1.0, 3.0], "0"), "a", "b");
        assert!(matches!(
            e,
            UrdfError::Inertial {
                cause: InertiaError::TriangleInequality,
                ..
            }
        ));
        assert!(e.to_string().contains("triangle inequality"), "{e}");
        let e = dyn_err(&one(1.0, [f64::NAN, 1.0, 1.0], "0"), "a", "b");
        assert!(
            matches!(&e, UrdfError::NonFiniteInertial { link, element: "inertia", attribute: "ixx", value } if link == "b" && value == "NaN"),
            "{e:?}"
        );
        let e = dyn_err(&one(f64::INFINITY, [1.0, 1.0, 1.0], "0"), "a", "b");
        assert_eq!(
            e.to_string(),
            "link `b` has a non-finite number in its <inertial>: <mass value=\"inf\"> (a finite one is needed)"
        );
        // No inertial anywhere: an error for dynamics, not for kinematics.
        let bare = robot(&format!(
            "{}{}",
            links(&["a", "b"]),
            joint("j", "revolute", "a", "b", LIM)
        ));
        assert!(matches!(
            dyn_err(&bare, "a", "b"),
            UrdfError::NoInertia { .. }
        ));
        assert!(chain_from_str(&bare, "a", "b").is_ok());
        // Kinematic errors come first.
        assert!(matches!(
            dyn_err(&bare, "b", "a"),
            UrdfError::NotDescendant { .. }
        ));
    }

    /// Two arms on a turning torso. A link of the right arm with an impossible
    /// inertia (principal moments 1, 1, 3) does not stop the left arm's dynamics: it
    /// hangs off that chain, so it is counted as a point mass, with a warning; on the
    /// right arm's own chain it is refused.
    #[test]
    fn invalid_inertials_off_the_chain_warn_on_it_refuse() {
        let xml = include_str!("../tests/data/two_arms.urdf");
        let left = dynamics_from_str(xml, "base", "l_hand").unwrap();
        assert_eq!(left.arm.joint_names, ["torso_yaw", "l_shoulder", "l_elbow"]);
        assert_eq!(left.warnings.len(), 1, "{:?}", left.warnings);
        let w = &left.warnings[0];
        assert!(w.contains("link `r_upper`"), "{w}");
        assert!(w.contains("triangle inequality"), "{w}");
        assert!(w.contains("below joint `r_shoulder`"), "{w}");
        assert!(w.contains("point mass of 1.5 kg"), "{w}");
        assert!(!w.contains('\n'));
        // The torso carries the right arm (torso 4 kg + r_upper 1.5 + r_lower 1).
        assert_eq!(
            left.body_links[0],
            ["torso", "r_upper", "r_lower", "r_hand"]
        );
        assert!((left.bodies[0].mass() - 6.5).abs() < 1e-12);
        // From the torso the right arm is fixed to the base: nothing to say.
        let from_torso = dynamics_from_str(xml, "torso", "l_hand").unwrap();
        assert!(from_torso.warnings.is_empty(), "{:?}", from_torso.warnings);
        let e = dyn_err(xml, "base", "r_hand");
        assert!(
            matches!(&e, UrdfError::Inertial { link, cause: InertiaError::TriangleInequality, .. } if link == "r_upper"),
            "{e:?}"
        );
        // Off the chain, a negative mass leaves the link out; a joint origin that is
        // not finite, the links below it.
        let worse = xml
            .replace(r#"<mass value="1.5"/>"#, r#"<mass value="-1.5"/>"#)
            .replace(r#"xyz="0 -0.2 0.3""#, r#"xyz="0 -0.2 1e309""#);
        let left = dynamics_from_str(&worse, "base", "l_hand").unwrap();
        assert_eq!(left.warnings.len(), 1, "{:?}", left.warnings);
        assert!(
            left.warnings[0].contains("joint `r_shoulder`"),
            "{:?}",
            left.warnings
        );
        assert_eq!(left.body_links[0], ["torso"]);
        let worse = xml.replace(r#"<mass value="1.5"/>"#, r#"<mass value="-1.5"/>"#);
        let left = dynamics_from_str(&worse, "base", "l_hand").unwrap();
        assert!(left.warnings[0].contains("left out"), "{:?}", left.warnings);
        assert_eq!(left.body_links[0], ["torso", "r_lower", "r_hand"]);
    }

    /// The bundled UR5's inertias give UR's published masses, and its dynamic model.
    #[test]
    fn bundled_ur5_has_inertias() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf");
        let d = load_dynamics(&path, "base_link", "tool0").unwrap();
        let masses: Vec<f64> = d.bodies.iter().map(LinkInertia::mass).collect();
        assert_eq!(masses, [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]);
        assert_eq!(d.body_links[5], ["wrist_3_link", "tool0"]);
        // Centre of mass of the upper arm halfway along it, as in UR's table.
        assert!((d.bodies[1].com() - Vec3::new(-0.2125, 0.0, 0.11336)).amax() < 1e-15);
    }

    #[test]
    fn bundled_ur5_loads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf");
        let arm = load_chain(&path, "base_link", "tool0").unwrap();
        assert_eq!(arm.dof(), 6);
        assert_eq!(arm.joint_names[0], "shoulder_pan_joint");
        assert_eq!(arm.joint_names[5], "wrist_3_joint");
        for l in arm.chain.limits() {
            assert_eq!(
                (l.lower, l.upper, l.velocity),
                (-std::f64::consts::TAU, std::f64::consts::TAU, 3.15)
            );
        }
    }
}
