//! # chasles-host
//!
//! The host side of chasles: URDF import into the core's product-of-exponentials
//! chains, the offline computations behind the `chasles` command-line tool, and the
//! serial client that talks to the firmware.
//!
//! Every module, one row per layer, with the modules it uses (`→`). A module uses only
//! modules in the rows below its own; the one exception is `client` and `text`, which
//! use each other (a client error reads with the words of `text`, and `text` words
//! client errors). Keep it so: what two modules of one row both need goes a row down
//! (as `socket` does for `client` and `broker`), and this table changes with the code.
//!
//! ```text
//!  bin `chasles` (src/main.rs; src/cli/: a file per subcommand) → any module below
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  dashboard     browser view of the arm (HTTP, page, viewer) → motion client text offline urdf
//!  demo          `chasles demo`: upload, moves, recording     → motion record client urdf
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  motion        a move from start to finish, with progress   → record client
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  broker        `chasles serve`: one port, many programs     → client socket
//!  record        telemetry recordings: CSV, plots             → client
//!  emulator      QEMU / chasles-sim as a child process        → client
//!  config_file   configuration backups (TOML) and their checks → client text
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  client        Client: links, requests, telemetry           → text offline urdf any_chain socket
//!  text          device messages in words, joints by name     → client
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  offline       fk, ik, dynamics, plan, line reports         → accel urdf any_chain
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  urdf          URDF → chain, inertias, `urdf show` summary  → any_chain input_file
//!  joint_limits  MoveIt joint_limits.yaml                     → input_file
//! ─────────────────────────────────────────────────────────────────────────────────────
//!  any_chain     AnyChain, with_chain! (N known at run time)
//!  accel         the closed-form IK built for AVX2 + FMA
//!  socket        where a port's broker listens; trust checks
//!  input_file    bounded reads of the files the user names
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
pub mod config_file;
pub mod dashboard;
pub mod demo;
pub mod emulator;
pub mod input_file;
pub mod joint_limits;
pub mod motion;
pub mod offline;
pub mod record;
pub mod socket;
pub mod teleop;
pub mod text;
pub mod urdf;

pub use any_chain::{AnyChain, BuildError, Step, MAX_JOINTS};
pub use urdf::{UrdfChain, UrdfError};
