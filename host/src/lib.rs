//! # chasles-host
//!
//! The host side of chasles: URDF import into the core's product-of-exponentials
//! chains, the offline computations behind the `chasles` command-line tool, and the
//! serial client that talks to the firmware.
//!
//! ```text
//!   urdf ──> any_chain (AnyChain, with_chain!) ──> offline (fk / ik reports)
//!                                                      │
//!   client (Client: link, requests, telemetry) ──> motion (moves with progress),
//!     │                                            record (CSV, plots), demo
//!   emulator (start QEMU / chasles-sim)                │
//!                                              bin `chasles` (src/main.rs, src/cli/)
//! ```
//!
//! ```
//! use chasles_host::{offline, urdf};
//!
//! let xml = r#"<robot name="r">
//!   <link name="a"/><link name="b"/>
//!   <joint name="j" type="continuous">
//!     <parent link="a"/><child link="b"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
//!   </joint></robot>"#;
//! let arm = urdf::chain_from_str(xml, "a", "b")?;
//! let fk = offline::fk(&arm, &[0.0])?;
//! assert_eq!(fk.pose[0][3], 1.0);
//! assert_eq!(fk.twist_order, "v_w");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]
// `deny`, not `forbid`: `accel` calls its AVX2 copy of the IK after checking the CPU
// (the crate's one `unsafe`, allowed there alone).
#![deny(unsafe_code)]

pub mod accel;
pub mod any_chain;
pub mod broker;
pub mod client;
pub mod dashboard;
pub mod demo;
pub mod emulator;
pub mod input_file;
pub mod joint_limits;
pub mod motion;
pub mod offline;
pub mod record;
pub mod text;
pub mod urdf;

pub use any_chain::{AnyChain, BuildError, Step, MAX_JOINTS};
pub use urdf::{UrdfChain, UrdfError};
