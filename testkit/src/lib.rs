//! # chasles-testkit
//!
//! What the workspace's tests share, defined once (a dev-dependency only; nothing here
//! ships):
//!
//! - [`rng`]: the tests' fixed-seed pseudo-random generators;
//! - [`fixtures`]: the workspace root, the bundled UR5 URDF, and the core's example
//!   arms with other limits;
//! - [`cli`]: the harness that runs the real `chasles` binary (after ripgrep's
//!   `tests/util.rs`) and asserts on its exit code, output and one-line errors, and
//!   the JSON helpers its tests read results with.

pub mod cli;
pub mod fixtures;
pub mod rng;
