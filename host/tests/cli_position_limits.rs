//! MoveIt `joint_limits.yaml` position limits (`has_position_limits`, `min_position`,
//! `max_position`): they narrow the URDF's, and a file that would widen them is refused
//! before anything is sent, naming the joint, the key and both values. (That the
//! device then holds the narrowed limits — `model show`, a refused move — is an
//! emulation test: `tests/tests/sim_any_arm.rs`.)

mod util;

use util::{ur5, TestCommand};

/// A port nobody serves: an upload whose file is accepted fails at the connection.
const PORT: &str = "/nonexistent/chasles-position-limits-port";

fn yaml(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("chasles-position-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn upload(limits: &std::path::Path) -> TestCommand {
    let urdf = ur5();
    TestCommand::new([
        "model",
        "upload",
        "--urdf",
        urdf.to_str().unwrap(),
        "--base",
        "base_link",
        "--tip",
        "tool0",
        "--joint-limits",
        limits.to_str().unwrap(),
        "--port",
        PORT,
    ])
}

fn position(joint: &str, min: f64, max: f64) -> String {
    format!("joint_limits:\n  {joint}:\n    has_position_limits: true\n    min_position: {min}\n    max_position: {max}\n")
}

#[test]
fn a_widening_position_limit_is_a_usage_error_before_connecting() {
    // The bundled UR5's joints are limited to ±2π.
    let p = yaml("wide_lower.yaml", &position("elbow_joint", -7.0, 1.0));
    upload(&p).assert_usage_error(&[
        "`joint_limits.elbow_joint.min_position` -7",
        "below the URDF's lower limit -6.28318",
        "joint `elbow_joint`",
        "may only narrow",
    ]);
    let p = yaml("wide_upper.yaml", &position("wrist_1_joint", 0.0, 7.0));
    upload(&p).assert_usage_error(&[
        "`joint_limits.wrist_1_joint.max_position` 7",
        "above the URDF's upper limit 6.28318",
    ]);
    let p = yaml("reversed.yaml", &position("elbow_joint", 1.0, -1.0));
    upload(&p).assert_usage_error(&["min_position 1 above max_position -1"]);
}

#[test]
fn a_narrowing_position_limit_is_accepted() {
    let p = yaml("narrow.yaml", &position("elbow_joint", -1.0, 2.0));
    // Accepted: the upload gets as far as the (missing) port.
    upload(&p).run().fails(1, &["cannot open", PORT]);
}
