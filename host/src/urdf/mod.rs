//! URDF import: the serial chain between two links of a URDF robot, as a POE chain.
//!
//! The file is parsed by `urdf-rs`; the path from the base link to the tip link is then
//! walked with the core's [`ChainBuilder`](chasles_core::ChainBuilder) (through
//! [`AnyChain::from_steps`](crate::AnyChain::from_steps)), the same mechanism the DH tables use, so an arm described
//! both ways ends up with the same screws. Per joint on the path:
//! - the joint origin (`xyz`, `rpy` with `R = Rz(y) Ry(p) Rx(r)`) is a fixed transform
//!   from the parent link to the joint frame, which is the child link's frame at `q = 0`;
//! - `revolute` and `continuous` joints rotate, `prismatic` joints slide, along the
//!   joint's `axis` (normalised after dividing by its largest component, so that
//!   `1e300 0 0` and `1e-320 0 0` keep their direction; default `1 0 0` as in the URDF
//!   spec; a zero axis is an error) expressed in the joint frame;
//! - `fixed` joints are folded into their neighbours (a fixed transform only);
//! - `floating`, `planar` and `spherical` joints are rejected;
//! - a `mimic` joint whose leader is off the path (the Panda's right finger, following
//!   the left one) is a coordinate of the chain like any other, and one off the path
//!   is held at zero; one whose leader is on the path too is a *coupled* joint,
//!   `q = multiplier · q_leader + offset` (defaults 1 and 0, a mimic of a mimic
//!   following the root leader). [`load_coupled`] ([`CoupledArm`]) and
//!   [`load_coupled_dynamics`] read such a chain: its coordinates are its independent
//!   joints, each limited to the intersection of its own range with every coupled
//!   joint's mapped back (the core's [`coupling`](chasles_core::coupling) has the
//!   math; [`offline::coupled`](crate::offline::coupled) the `fk`, `ik` and `dynamics`
//!   reports). [`load_chain`] and [`load_dynamics`], for what needs independent joints
//!   (a device's model, the simulator, plans), refuse it with
//!   [`UrdfError::MimicJoint`] naming the joint and its leader; leaders in a loop, a
//!   multiplier 0 and a range no coordinate value meets are [`UrdfError::Coupling`].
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
//!
//! The files: `error` (every [`UrdfError`]), `parse` (reading the file, and the
//! numbers as it writes them), `chain` (the walk from base to tip: [`UrdfChain`]),
//! `coupled` (a chain with coupled joints: [`CoupledArm`]),
//! `dynamics` (the inertias lumped into bodies: [`UrdfDynamics`]) and `summary`
//! (`chasles urdf show`: [`UrdfSummary`]).

mod chain;
mod coupled;
mod dynamics;
mod error;
mod parse;
mod summary;
#[cfg(test)]
mod tests;

pub use chain::{
    chain_from_robot, chain_from_str, coupled_from_str, load_chain, load_coupled, UrdfChain,
};
pub use coupled::{CoupledArm, Mimic};
pub use dynamics::{
    coupled_dynamics_from_str, dynamics_from_robot, dynamics_from_str, load_coupled_dynamics,
    load_dynamics, CoupledDynamics, UrdfDynamics,
};
pub use error::UrdfError;
pub use summary::{summary, summary_from_str, ChainSummary, JointSummary, UrdfSummary};
