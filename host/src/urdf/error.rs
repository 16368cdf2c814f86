//! Why a URDF file does not give a supported serial chain: one [`UrdfError`] variant
//! per cause.

use std::path::PathBuf;

use chasles_core::{ChainError, InertiaError};

use crate::any_chain::MAX_JOINTS;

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
    /// A joint on the path mimics another joint on the path (a coupled joint, not an
    /// independent coordinate), where only independent joints can go: a model for the
    /// device or the simulator, a plan. (`chasles fk`, `ik`, `dynamics`, `urdf show` and
    /// Python's `Robot` take coupled chains: [`load_coupled`](super::load_coupled).)
    #[error("joint `{joint}` mimics `{leader}` on the same chain (a coupled joint): this needs independent joints only (`chasles fk`, `ik`, `dynamics` and `urdf show` take coupled chains)")]
    MimicJoint {
        /// The joint.
        joint: String,
        /// The joint it mimics (the independent joint it follows).
        leader: String,
    },
    /// The mimic joints of the path do not make a coupling: their leaders form a loop, a
    /// multiplier is 0 or not finite, a leader is not a movable joint of the chain, or
    /// no position of a coordinate keeps every joint it drives within its limits.
    #[error("{message}")]
    Coupling {
        /// The mimic joint.
        joint: String,
        /// The joint it follows (for a range that closed: the coordinate's joint).
        leader: String,
        /// The core's cause.
        cause: chasles_core::CouplingError,
        /// The one-line message.
        message: String,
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

pub(super) fn unsupported(j: &urdf_rs::Joint, kind: &'static str) -> UrdfError {
    UrdfError::UnsupportedJoint {
        joint: j.name.clone(),
        kind,
    }
}
