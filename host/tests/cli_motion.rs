//! End-to-end tests of the motion options of the `chasles` binary that need no device:
//! `--speed` / `--accel` / `--joint-space` usage errors of `move` and `record`, and
//! `model upload --joint-limits` refusing a bad MoveIt `joint_limits.yaml` before it
//! opens a port. (Against the simulator: `tests/tests/cli_device.rs`.)

mod util;

use std::path::PathBuf;

use util::{ur5, TestCommand};

/// A port that is never opened: every case here fails before connecting.
const PORT: &str = "/dev/chasles-never-opened";

fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("chasles-cli-motion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_speed_and_accel_are_usage_errors() {
    let joints = ["move", "joints", "0", "0", "0", "0", "0", "0"];
    let pose = ["move", "pose", "--xyz", "0.4,0.1,0.3", "--rpy", "3.14,0,0"];
    let record = [
        "record",
        "--seconds",
        "1",
        "--csv",
        "/tmp/chasles-never-written.csv",
        "--joints",
        "0,0,0,0,0,0",
    ];
    for base in [&joints[..], &pose[..], &record[..]] {
        for (flag, value, needle) in [
            (
                "--speed",
                "0",
                "--speed 0 is not a fraction of the limits in [0.01, 1]",
            ),
            (
                "--speed",
                "1.5",
                "--speed 1.5 is not a fraction of the limits in [0.01, 1]",
            ),
            (
                "--speed",
                "0.001",
                "--speed 0.001 is not a fraction of the limits in [0.01, 1]",
            ),
            ("--speed", "-0.5", "--speed -0.5 is not a fraction"),
            ("--speed", "nan", "--speed NaN is not a fraction"),
            ("--accel", "0", "--accel 0 is not a fraction"),
            ("--accel", "2", "--accel 2 is not a fraction"),
            ("--accel", "inf", "--accel inf is not a fraction"),
            ("--speed", "fast", "invalid value 'fast' for '--speed <F>'"),
            ("--accel", "", "--accel"),
        ] {
            let mut args: Vec<&str> = base.to_vec();
            args.extend([flag, value, "--port", PORT]);
            TestCommand::new(&args).assert_usage_error(&[needle]);
        }
    }
    // The boundaries are allowed: 1 is the whole limit, 0.01 the device's least (fails
    // later, at the port).
    let mut args: Vec<&str> = joints.to_vec();
    args.extend(["--speed", "1", "--accel", "0.01", "--port", PORT]);
    let out = TestCommand::new(&args).assert_exit_code(1);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(PORT), "{err}");
}

#[test]
fn joint_space_is_a_pose_option() {
    TestCommand::new([
        "move",
        "joints",
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
        "--joint-space",
        "--port",
        PORT,
    ])
    .assert_usage_error(&["--joint-space"]);
    // record --joint-space needs a pose move.
    TestCommand::new([
        "record",
        "--seconds",
        "1",
        "--csv",
        "/tmp/chasles-never-written.csv",
        "--joint-space",
        "--port",
        PORT,
    ])
    .assert_usage_error(&["--xyz"]);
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

#[test]
fn bad_joint_limits_files_are_refused_before_connecting() {
    let cases = [
        (
            "unknown.yaml",
            "joint_limits:\n  gripper_joint:\n    has_velocity_limits: true\n    max_velocity: 1.0\n",
            vec![
                "names joint `gripper_joint`",
                "not a movable joint of the chain",
                "shoulder_pan_joint",
                "wrist_3_joint",
            ],
        ),
        (
            "negative.yaml",
            "joint_limits:\n  elbow_joint:\n    has_acceleration_limits: true\n    max_acceleration: -3\n",
            vec!["`joint_limits.elbow_joint.max_acceleration` is -3", "positive"],
        ),
        (
            "zero.yaml",
            "joint_limits:\n  elbow_joint:\n    has_jerk_limits: true\n    max_jerk: 0\n",
            vec!["`joint_limits.elbow_joint.max_jerk` is 0", "positive"],
        ),
        (
            "text.yaml",
            "joint_limits:\n  wrist_1_joint:\n    has_velocity_limits: true\n    max_velocity: quick\n",
            vec!["`joint_limits.wrist_1_joint.max_velocity` is `quick`, not a number"],
        ),
        (
            "flag.yaml",
            "joint_limits:\n  wrist_1_joint:\n    has_velocity_limits: 2\n    max_velocity: 2\n",
            vec!["has_velocity_limits` is `2`, not true or false"],
        ),
        (
            "missing.yaml",
            "joint_limits:\n  wrist_1_joint:\n    has_jerk_limits: true\n",
            vec!["`joint_limits.wrist_1_joint.max_jerk` is missing"],
        ),
        (
            "typo.yaml",
            "joint_limits:\n  wrist_1_joint:\n    max_jerkk: 3\n",
            vec!["unknown key `joint_limits.wrist_1_joint.max_jerkk`"],
        ),
        ("empty.yaml", "", vec!["no `joint_limits:` mapping"]),
        ("broken.yaml", "joint_limits: [\n", vec!["is not valid YAML"]),
    ];
    for (name, text, needles) in cases {
        let p = scratch(name, text);
        upload(&p).assert_usage_error(&needles);
    }
    upload(std::path::Path::new("/nonexistent/joint_limits.yaml")).assert_usage_error(&[
        "cannot read /nonexistent/joint_limits.yaml",
        "--joint-limits",
    ]);
}

#[test]
fn a_good_joint_limits_file_gets_as_far_as_the_port() {
    // MoveIt's generated form: flags false with zero values are ignored, not refused.
    let p = scratch(
        "good.yaml",
        "default_velocity_scaling_factor: 0.1\ndefault_acceleration_scaling_factor: 0.1\njoint_limits:\n  shoulder_pan_joint:\n    has_velocity_limits: true\n    max_velocity: 2.0\n    has_acceleration_limits: true\n    max_acceleration: 5\n    has_jerk_limits: false\n    max_jerk: 0\n    has_position_limits: false\n  elbow_joint:\n    has_velocity_limits: false\n    max_velocity: 0\n    has_acceleration_limits: false\n    max_acceleration: 0\n    has_jerk_limits: true\n    max_jerk: 40\n",
    );
    let out = upload(&p).assert_exit_code(1);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(PORT), "{err}");
    assert!(!err.contains("joint_limits"), "{err}");
}
