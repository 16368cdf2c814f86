//! The host's CLI tests' fixtures; the harness itself is the test kit's
//! ([`chasles_testkit::cli`]).

#![allow(dead_code, unused_imports)] // Not every test binary uses every helper.

use std::path::PathBuf;

pub use chasles_testkit::cli::{csv, matrix, max_diff, numbers, Invocation as TestCommand};
use serde_json::Value;

/// The bundled UR5-class URDF.
pub fn ur5() -> PathBuf {
    chasles_testkit::fixtures::ur5_urdf()
}

/// A test URDF from `host/tests/data/`.
pub fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// UR5 configurations: home, generic, wrist singular (q5 = 0), elbow stretched
/// (q3 = 0), near the ±2π limits.
pub const UR5_QS: [[f64; 6]; 6] = [
    [0.0; 6],
    [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
    [-1.2, -0.7, 1.9, -2.4, 0.8, 3.0],
    [0.5, -1.0, 1.0, 0.3, 0.0, -0.4],
    [2.0, -1.5, 0.0, 1.1, -2.2, 0.9],
    [6.0, -6.0, 3.1, -3.1, 5.5, -5.9],
];

/// `chasles fk --json` on the bundled UR5 (`base_link` to `tool0`) at `q`.
pub fn ur5_fk(q: &[f64]) -> Value {
    TestCommand::fk(&ur5(), "base_link", "tool0", q, &["--json"]).json()
}
