//! End-to-end tests of `chasles ik`: closed-form and numeric solutions checked by
//! running `chasles fk` on each, unreachable poses, singular and seedless cases.

mod util;

use serde_json::Value;
use util::{csv, data, matrix, numbers, ur5, ur5_fk, TestCommand, UR5_QS};

fn ik_cmd(
    urdf: &std::path::Path,
    base: &str,
    tip: &str,
    pose: &[f64],
    extra: &[&str],
) -> TestCommand {
    TestCommand::ik(urdf, base, tip, &csv(pose), extra)
}

/// The row-major 16 numbers of an `fk --json` pose.
fn flat_pose(v: &Value) -> Vec<f64> {
    matrix(&v["pose"], 4, 4).concat()
}

/// Checks the required keys of `ik --json` and returns the solutions.
fn check_ik_shape(v: &Value, n: usize) -> Vec<Vec<f64>> {
    let obj = v.as_object().expect("a JSON object");
    for key in [
        "solutions",
        "converged",
        "iterations",
        "position_error",
        "orientation_error",
    ] {
        assert!(obj.contains_key(key), "missing key {key}: {v}");
    }
    assert!(v["converged"].is_boolean(), "{v}");
    assert!(v["iterations"].is_u64(), "{v}");
    assert!(v["position_error"].as_f64().unwrap() >= 0.0, "{v}");
    assert!(v["orientation_error"].as_f64().unwrap() >= 0.0, "{v}");
    let sols = v["solutions"].as_array().expect("solutions is an array");
    sols.iter()
        .map(|s| {
            let q = numbers(s);
            assert_eq!(q.len(), n, "{v}");
            q
        })
        .collect()
}

/// Every solution's FK equals `target` (row-major 16) within `tol`.
fn assert_reaches(
    urdf: &std::path::Path,
    base: &str,
    tip: &str,
    sols: &[Vec<f64>],
    target: &[f64],
    tol: f64,
) {
    assert!(!sols.is_empty());
    for q in sols {
        let back = flat_pose(&TestCommand::fk(urdf, base, tip, q, &["--json"]).json());
        let err = back
            .iter()
            .zip(target)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < tol, "q = {q:?}: FK off by {err}");
    }
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[test]
fn ik_ur5_round_trip_closed_form() {
    // UR5_QS[4] has the elbow straight (θ₃ = 0): one of its elbow pairs is a double
    // root, so that pose has 7 distinct solutions; the third case here is the same
    // configuration with the elbow bent, which is generic (8).
    let bent = [2.0, -1.5, 0.4, 1.1, -2.2, 0.9];
    for (q, count) in [(UR5_QS[1], 8), (UR5_QS[2], 8), (bent, 8), (UR5_QS[4], 7)] {
        let target = flat_pose(&ur5_fk(&q));
        let v = ik_cmd(&ur5(), "base_link", "tool0", &target, &["--json"]).json();
        let sols = check_ik_shape(&v, 6);
        assert_eq!(v["converged"], true, "{v}");
        assert_eq!(v["solver"], "analytic", "{v}");
        assert_eq!(v["family"], "three_parallel", "{v}");
        assert_eq!(
            sols.len(),
            count,
            "{q:?} should have {count} distinct solutions: {v}"
        );
        assert!(v["position_error"].as_f64().unwrap() < 1e-9);
        assert!(v["orientation_error"].as_f64().unwrap() < 1e-9);
        assert_reaches(&ur5(), "base_link", "tool0", &sols, &target, 1e-9);
        // The configuration we started from is one of them (up to 2π).
        assert!(
            sols.iter()
                .any(|s| s.iter().zip(&q).all(|(a, b)| angle_diff(*a, *b) < 1e-7)),
            "{q:?} not among {sols:?}"
        );
        // With a seed, the nearest solution comes first.
        let seeded = ik_cmd(
            &ur5(),
            "base_link",
            "tool0",
            &target,
            &["--json", &format!("--seed={}", csv(&q))],
        )
        .json();
        let first = &check_ik_shape(&seeded, 6)[0];
        assert!(
            first.iter().zip(&q).all(|(a, b)| angle_diff(*a, *b) < 1e-7),
            "{first:?} vs {q:?}"
        );
    }
}

#[test]
fn ik_ur5_numeric_from_a_nearby_seed() {
    let q = UR5_QS[2];
    let target = flat_pose(&ur5_fk(&q));
    let seed: Vec<f64> = q.iter().map(|x| x + 0.1).collect();
    let v = ik_cmd(
        &ur5(),
        "base_link",
        "tool0",
        &target,
        &[
            "--solver",
            "numeric",
            "--json",
            &format!("--seed={}", csv(&seed)),
        ],
    )
    .json();
    let sols = check_ik_shape(&v, 6);
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["solver"], "numeric");
    assert_eq!(sols.len(), 1);
    assert!(v["iterations"].as_u64().unwrap() > 0);
    assert_reaches(&ur5(), "base_link", "tool0", &sols, &target, 1e-8);
    assert!(
        sols[0]
            .iter()
            .zip(&q)
            .all(|(a, b)| angle_diff(*a, *b) < 1e-6),
        "{sols:?}"
    );
}

#[test]
fn ik_numeric_for_chains_without_closed_form() {
    // A general 6R, 7-DoF (redundant), 2R, prismatic: no --solver means numeric here.
    let cases: [(&str, &str, &str, Vec<f64>); 4] = [
        (
            "general_6r.urdf",
            "base",
            "tool",
            vec![0.3, -0.4, 0.2, -1.6, 0.4, 1.2],
        ),
        (
            "seven_dof.urdf",
            "link0",
            "flange",
            vec![0.3, -0.4, 0.2, -1.6, 0.4, 1.2, -0.5],
        ),
        ("planar_2r.urdf", "base", "tool", vec![0.4, 1.1]),
        ("prismatic.urdf", "base", "ram", vec![0.3, -1.2, -0.1]),
    ];
    for (file, base, tip, q) in cases {
        let target = flat_pose(&TestCommand::fk(&data(file), base, tip, &q, &["--json"]).json());
        let v = ik_cmd(&data(file), base, tip, &target, &["--json"]).json();
        let sols = check_ik_shape(&v, q.len());
        assert_eq!(v["converged"], true, "{file}: {v}");
        assert_eq!(v["solver"], "numeric", "{file}");
        assert_reaches(&data(file), base, tip, &sols, &target, 1e-8);
    }
}

#[test]
fn ik_unreachable_pose_is_not_an_error() {
    let mut far = flat_pose(&ur5_fk(&UR5_QS[1]));
    far[3] = 3.0; // x = 3 m: beyond the UR5's ~0.95 m reach
    for extra in [
        &["--json"][..],
        &["--json", "--solver", "numeric"],
        &["--json", "--solver", "analytic"],
    ] {
        let v = ik_cmd(&ur5(), "base_link", "tool0", &far, extra).json();
        let sols = check_ik_shape(&v, 6);
        assert_eq!(v["converged"], false, "{extra:?}: {v}");
        assert!(sols.is_empty(), "{v}");
        assert!(v["position_error"].as_f64().unwrap() > 1.0, "{v}");
        assert_eq!(numbers(&v["closest"]).len(), 6);
    }
    // A planar arm asked to leave its plane.
    // Reachable in the plane at q = (0, π/2), but 0.5 m above it.
    let up = [
        0.0, -1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.5, 0.0, 0.0, 0.0, 1.0,
    ];
    let v = ik_cmd(&data("planar_2r.urdf"), "base", "tool", &up, &["--json"]).json();
    check_ik_shape(&v, 2);
    assert_eq!(v["converged"], false, "{v}");
    assert!(
        (v["position_error"].as_f64().unwrap() - 0.5).abs() < 1e-6,
        "{v}"
    );
    // The text form says so too, and exits 0.
    let out = ik_cmd(&data("planar_2r.urdf"), "base", "tool", &up, &[]).stdout();
    assert!(out.contains("converged false"), "{out}");
}

#[test]
fn ik_human_readable_output() {
    let target = flat_pose(&ur5_fk(&UR5_QS[1]));
    let out = ik_cmd(&ur5(), "base_link", "tool0", &target, &[]).stdout();
    for needle in ["converged true", "analytic", "shoulder_pan_joint", "q6"] {
        assert!(out.contains(needle), "`{needle}` missing:\n{out}");
    }
}
#[test]
fn ik_spherical_wrist_round_trip() {
    let q = [0.3, -0.5, 0.4, 0.7, -0.9, 1.1];
    let puma = data("puma.urdf");
    let target = flat_pose(&TestCommand::fk(&puma, "base", "flange", &q, &["--json"]).json());
    let v = ik_cmd(
        &puma,
        "base",
        "flange",
        &target,
        &["--json", "--solver", "analytic"],
    )
    .json();
    let sols = check_ik_shape(&v, 6);
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["family"], "spherical_wrist_intersecting", "{v}");
    assert_eq!(sols.len(), 8, "{v}");
    assert_reaches(&puma, "base", "flange", &sols, &target, 1e-9);
}

#[test]
fn ik_at_a_wrist_singularity() {
    // q5 = 0: joints 4 and 6 aligned, a one-parameter family of solutions.
    let target = flat_pose(&ur5_fk(&UR5_QS[3]));
    for solver in ["analytic", "numeric"] {
        let v = ik_cmd(
            &ur5(),
            "base_link",
            "tool0",
            &target,
            &["--json", "--solver", solver],
        )
        .json();
        let sols = check_ik_shape(&v, 6);
        assert_eq!(v["converged"], true, "{solver}: {v}");
        assert_reaches(&ur5(), "base_link", "tool0", &sols, &target, 1e-8);
    }
}

#[test]
fn ik_numeric_without_seed_is_deterministic() {
    for q in [UR5_QS[1], UR5_QS[2], UR5_QS[4]] {
        let target = flat_pose(&ur5_fk(&q));
        let run = || {
            ik_cmd(
                &ur5(),
                "base_link",
                "tool0",
                &target,
                &["--json", "--solver", "numeric"],
            )
            .stdout()
        };
        let first = run();
        assert_eq!(first, run(), "same input, same output");
        let v: Value = serde_json::from_str(&first).unwrap();
        let sols = check_ik_shape(&v, 6);
        assert_eq!(v["converged"], true, "{q:?}: {v}");
        assert_reaches(&ur5(), "base_link", "tool0", &sols, &target, 1e-8);
    }
}

/// The SO-101 from its URDF, base to the gripper frame (5 joints).
fn so101() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/arms/so101.urdf")
}

fn so101_ik(extra: &[&str]) -> TestCommand {
    TestCommand::offline("ik", &so101(), "base_link", "gripper_frame_link", extra)
}

#[test]
fn ik_so101_position_and_approach_axis() {
    // A configuration with the approach axis (the tool's z) pointing straight down:
    // shoulder, elbow and wrist pitches summing to π/2.
    let q = [0.3, -0.8, 1.2, std::f64::consts::FRAC_PI_2 - 0.4, 0.2];
    let fk = TestCommand::fk(&so101(), "base_link", "gripper_frame_link", &q, &["--json"]).json();
    let g = matrix(&fk["pose"], 4, 4);
    let xyz = format!("--xyz={},{},{}", g[0][3], g[1][3], g[2][3]);
    let down = [g[0][2], g[1][2], g[2][2]];
    assert!((down[2] + 1.0).abs() < 1e-4, "{down:?}");
    // The axis the tool has there: exact.
    let exact = format!("--axis={}", csv(&down));
    let v = so101_ik(&[&xyz, &exact, "--json"]).json();
    let sols = check_ik_shape(&v, 5);
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["constraint"], "axis", "{v}");
    assert_eq!(numbers(&v["tool_axis"]), vec![0.0, 0.0, 1.0], "{v}");
    let back = matrix(
        &TestCommand::fk(
            &so101(),
            "base_link",
            "gripper_frame_link",
            &sols[0],
            &["--json"],
        )
        .json()["pose"],
        4,
        4,
    );
    for i in 0..3 {
        assert!((back[i][3] - g[i][3]).abs() < 1e-9, "{back:?}");
        assert!((back[i][2] - down[i]).abs() < 1e-8, "{back:?}");
    }
    // Straight down, 0,0,-1: the URDF's rounded angles (3.14159 for π) put the wrist
    // roll axis 3e-6 rad off the tool's z, so exactly vertical is a few microradians
    // out of reach; within --tol it converges.
    let v = so101_ik(&[&xyz, "--axis=0,0,-1", "--json"]).json();
    assert_eq!(v["converged"], false, "{v}");
    assert!(v["orientation_error"].as_f64().unwrap() < 1e-5, "{v}");
    assert!(v["position_error"].as_f64().unwrap() < 1e-9, "{v}");
    let v = so101_ik(&[&xyz, "--axis=0,0,-1", "--tol=1e-6,1e-5", "--json"]).json();
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(numbers(&v["axis"]), vec![0.0, 0.0, -1.0], "{v}");
    // Position only: any orientation, the position within 1e-9 m.
    let v = so101_ik(&[&xyz, "--position-only", "--json"]).json();
    let sols = check_ik_shape(&v, 5);
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["constraint"], "position-only", "{v}");
    assert_eq!(v["orientation_error"], 0.0, "{v}");
    let back = matrix(
        &TestCommand::fk(
            &so101(),
            "base_link",
            "gripper_frame_link",
            &sols[0],
            &["--json"],
        )
        .json()["pose"],
        4,
        4,
    );
    assert!(
        (0..3).all(|i| (back[i][3] - g[i][3]).abs() < 1e-9),
        "{back:?}"
    );
    // The text form names the goal.
    let text = so101_ik(&[&xyz, &exact]).stdout();
    assert!(
        text.contains("goal axis") && text.contains("axis error"),
        "{text}"
    );
}

#[test]
fn ik_xyz_with_rpy_or_quat_is_the_pose() {
    // The same UR5 pose as --pose, --xyz --rpy and --xyz --quat (scalar first).
    let q = UR5_QS[1];
    let fk = ur5_fk(&q);
    let target = flat_pose(&fk);
    let g = matrix(&fk["pose"], 4, 4);
    // R = Rz(yaw) Ry(pitch) Rx(roll).
    let rpy = [
        g[2][1].atan2(g[2][2]),
        (-g[2][0]).asin(),
        g[1][0].atan2(g[0][0]),
    ];
    let xyz = format!("--xyz={},{},{}", g[0][3], g[1][3], g[2][3]);
    // The quaternion of R (Shepperd; trace > 0 here is not assumed).
    let r = |i: usize, j: usize| g[i][j];
    let t = r(0, 0) + r(1, 1) + r(2, 2);
    let w = (1.0 + t).max(0.0).sqrt() / 2.0;
    let quat = if w > 0.1 {
        [
            w,
            (r(2, 1) - r(1, 2)) / (4.0 * w),
            (r(0, 2) - r(2, 0)) / (4.0 * w),
            (r(1, 0) - r(0, 1)) / (4.0 * w),
        ]
    } else {
        panic!("pick a pose with a larger quaternion w: {w}")
    };
    for extra in [
        format!("--rpy={}", csv(&rpy)),
        format!("--quat={}", csv(&quat)),
    ] {
        let v = TestCommand::offline("ik", &ur5(), "base_link", "tool0", [&xyz, &extra, "--json"])
            .json();
        let sols = check_ik_shape(&v, 6);
        assert_eq!(v["converged"], true, "{extra}: {v}");
        assert_eq!(v["constraint"], "pose", "{v}");
        assert_reaches(&ur5(), "base_link", "tool0", &sols, &target, 1e-8);
    }
    // Weights that leave z free: x and y (and the rotation) met.
    let v = TestCommand::offline(
        "ik",
        &ur5(),
        "base_link",
        "tool0",
        [
            xyz.as_str(),
            &format!("--rpy={}", csv(&rpy)),
            "--weights=1,1,0,1,1,1",
            "--json",
        ],
    )
    .json();
    assert_eq!(v["converged"], true, "{v}");
    assert_eq!(v["constraint"], "weights", "{v}");
    assert_eq!(numbers(&v["weights"]), vec![1.0, 1.0, 0.0, 1.0, 1.0, 1.0]);
}

#[test]
fn ik_goal_options_usage_errors() {
    let xyz = "--xyz=0.2,0,0.05";
    for (args, needles) in [
        (
            vec![xyz, "--rpy=0,0,0", "--quat=1,0,0,0"],
            vec!["--rpy", "--quat"],
        ),
        (
            vec![xyz, "--axis=0,0,-1", "--rpy=0,0,0"],
            vec!["--axis", "--rpy"],
        ),
        (
            vec![xyz, "--position-only", "--weights=1,1,1,0,0,0"],
            vec!["--position-only", "--weights"],
        ),
        (
            vec![xyz, "--axis=0,0,0"],
            vec!["--axis is 0,0,0", "non-zero"],
        ),
        (vec![xyz, "--axis=0,1"], vec!["--axis has 2 values, not 3"]),
        (
            vec![xyz],
            vec!["--xyz without an orientation", "--position-only"],
        ),
        (vec!["--rpy=0,0,0"], vec!["no target given", "--xyz"]),
        (
            vec![xyz, "--quat=0,0,0,0"],
            vec!["--quat", "norm", "W,X,Y,Z"],
        ),
        (
            vec![xyz, "--weights=1,1,1,0,0,1"],
            vec!["--weights", "no orientation", "--rpy"],
        ),
        (
            vec![xyz, "--weights=1,-1,1,0,0,0"],
            vec!["--weights 1,-1,1,0,0,0", ">= 0"],
        ),
        (
            vec![xyz, "--position-only", "--solver=analytic"],
            vec!["--solver analytic", "position-only"],
        ),
        (
            vec![xyz, "--position-only", "--tol=0,1"],
            vec!["--tol 0,1", "positive"],
        ),
        (vec![xyz, "--tool-axis=1,0,0"], vec!["--axis"]),
    ] {
        so101_ik(&args).assert_usage_error(&needles);
    }
}
