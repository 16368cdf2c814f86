//! End-to-end tests of the `chasles` binary: the JSON contract of DESIGN.md §7 checked
//! against independently derived values, and every error path's exit code and message.

mod util;

use chasles_core::nalgebra::{Matrix4, Rotation3, Unit, Vector3};
use chasles_core::{chain_from_dh, DhConvention, DhRow, Joints, Limits, Pose};
use serde_json::Value;
use std::f64::consts::{FRAC_PI_2, PI};
use util::{csv, data, matrix, max_diff, numbers, ur5, TestCommand};

const UR5_A: [f64; 6] = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0];
const UR5_ALPHA: [f64; 6] = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];
const UR5_D: [f64; 6] = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823];

/// UR5 configurations: home, generic, wrist singular (q5 = 0), elbow stretched
/// (q3 = 0), near the ±2π limits.
const UR5_QS: [[f64; 6]; 6] = [
    [0.0; 6],
    [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
    [-1.2, -0.7, 1.9, -2.4, 0.8, 3.0],
    [0.5, -1.0, 1.0, 0.3, 0.0, -0.4],
    [2.0, -1.5, 0.0, 1.1, -2.2, 0.9],
    [6.0, -6.0, 3.1, -3.1, 5.5, -5.9],
];

/// Standard DH forward kinematics as a plain product of 4×4 matrices
/// `Rz(θ) Tz(d) Tx(a) Rx(α)` — no screws, no chasles code.
fn dh_product(a: &[f64], alpha: &[f64], d: &[f64], q: &[f64]) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    for i in 0..q.len() {
        let (st, ct) = q[i].sin_cos();
        let (sa, ca) = alpha[i].sin_cos();
        #[rustfmt::skip]
        let m = Matrix4::new(
            ct, -st * ca,  st * sa, a[i] * ct,
            st,  ct * ca, -ct * sa, a[i] * st,
            0.0,      sa,       ca,      d[i],
            0.0,     0.0,      0.0,       1.0,
        );
        t *= m;
    }
    t
}

fn ur5_fk(q: &[f64]) -> Value {
    TestCommand::fk(&ur5(), "base_link", "tool0", q, &["--json"]).json()
}

fn pose_of(v: &Value) -> Matrix4<f64> {
    let m = matrix(&v["pose"], 4, 4);
    Matrix4::from_fn(|i, j| m[i][j])
}

/// The JSON keys the contract requires, with the right shapes; returns J^s and J^b.
fn check_fk_shape(v: &Value, n: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let obj = v.as_object().expect("a JSON object");
    for key in ["pose", "jacobian_space", "jacobian_body", "twist_order"] {
        assert!(obj.contains_key(key), "missing key {key}: {v}");
    }
    assert_eq!(v["twist_order"], "v_w");
    let pose = matrix(&v["pose"], 4, 4);
    assert_eq!(pose[3], [0.0, 0.0, 0.0, 1.0]);
    (
        matrix(&v["jacobian_space"], 6, n),
        matrix(&v["jacobian_body"], 6, n),
    )
}

#[test]
fn ur5_fk_matches_dh_table() {
    let rows: [DhRow<f64>; 6] =
        core::array::from_fn(|i| DhRow::revolute(UR5_A[i], UR5_ALPHA[i], UR5_D[i], 0.0));
    let dh = chain_from_dh(
        &rows,
        DhConvention::Standard,
        &Pose::identity(),
        [Limits::unlimited(); 6],
    )
    .unwrap();
    for q in UR5_QS {
        let v = ur5_fk(&q);
        let (js, jb) = check_fk_shape(&v, 6);
        // Against the plain DH matrix product: the URDF's frames are the DH frames.
        let naive = dh_product(&UR5_A, &UR5_ALPHA, &UR5_D, &q);
        let got = pose_of(&v);
        assert!((got - naive).amax() < 1e-12, "q = {q:?}\n{got}\n{naive}");
        // Against the same arm built from its DH table by the core.
        let k = dh.kinematics(&Joints::<f64, 6>::from_column_slice(&q));
        assert!((got - k.pose.to_homogeneous()).amax() < 1e-12);
        let rows6 = |m: &chasles_core::Jacobian<f64, 6>| -> Vec<Vec<f64>> {
            (0..6)
                .map(|i| (0..6).map(|j| m[(i, j)]).collect())
                .collect()
        };
        assert!(
            max_diff(&js, &rows6(&k.jacobian_space)) < 1e-12,
            "J^s at {q:?}"
        );
        assert!(
            max_diff(&jb, &rows6(&k.jacobian_body)) < 1e-12,
            "J^b at {q:?}"
        );
        assert!(
            max_diff(
                &matrix(&v["jacobian_base"], 6, 6),
                &rows6(&k.jacobian_world_aligned())
            ) < 1e-12
        );
    }
}

#[test]
fn ur5_home_pose_is_the_published_one() {
    // x = a2 + a3, y = −(d4 + d6), z = d1 − d5; tool z along base −y... as DH frame 6.
    let v = ur5_fk(&[0.0; 6]);
    let expected = [
        [1.0, 0.0, 0.0, -0.81725],
        [0.0, 0.0, -1.0, -0.19145],
        [0.0, 1.0, 0.0, 0.089159 - 0.09465],
        [0.0, 0.0, 0.0, 1.0],
    ];
    let e: Vec<Vec<f64>> = expected.iter().map(|r| r.to_vec()).collect();
    assert!(max_diff(&matrix(&v["pose"], 4, 4), &e) < 1e-12);
}

/// `(ġ g⁻¹)^∨` or `(g⁻¹ ġ)^∨` as `(v, ω)`.
fn vee(s: &Matrix4<f64>) -> [f64; 6] {
    [
        s[(0, 3)],
        s[(1, 3)],
        s[(2, 3)],
        s[(2, 1)],
        s[(0, 2)],
        s[(1, 0)],
    ]
}

#[test]
fn ur5_jacobians_match_finite_differences_of_the_pose() {
    let h = 1e-6;
    for q in [UR5_QS[1], UR5_QS[2], UR5_QS[3]] {
        let v = ur5_fk(&q);
        let (js, jb) = check_fk_shape(&v, 6);
        let g = pose_of(&v);
        let g_inv = g.try_inverse().unwrap();
        for i in 0..6 {
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let gdot = (pose_of(&ur5_fk(&qp)) - pose_of(&ur5_fk(&qm))) / (2.0 * h);
            let vs = vee(&(gdot * g_inv));
            let vb = vee(&(g_inv * gdot));
            for r in 0..6 {
                assert!((js[r][i] - vs[r]).abs() < 1e-7, "J^s[{r}][{i}] at {q:?}");
                assert!((jb[r][i] - vb[r]).abs() < 1e-7, "J^b[{r}][{i}] at {q:?}");
            }
        }
    }
}

#[test]
fn json_keeps_full_f64_precision() {
    // The printed numbers parse back to exactly what the library computes.
    let q = [0.123456789012345, -1.1, 2.2, 0.3, -0.7, 1e-9];
    let arm = chasles_host::urdf::load_chain(&ur5(), "base_link", "tool0").unwrap();
    let lib = chasles_host::offline::fk(&arm, &q).unwrap();
    let v = ur5_fk(&q);
    for i in 0..4 {
        assert_eq!(numbers(&v["pose"][i]), lib.pose[i]);
    }
    assert_eq!(matrix(&v["jacobian_space"], 6, 6), lib.jacobian_space);
    assert_eq!(matrix(&v["jacobian_body"], 6, 6), lib.jacobian_body);
    // The extra keys.
    let names: Vec<&str> = v["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint"
        ]
    );
    let m = &v["manipulability"];
    assert_eq!(m["jacobian"], "body");
    assert_eq!(numbers(&m["singular_values"]).len(), 6);
    assert!(m["sigma_min"].as_f64().unwrap() > 0.0);
}

#[test]
fn ur5_wrist_singularity_shows_in_manipulability() {
    let v = ur5_fk(&UR5_QS[3]); // q5 = 0: joints 4 and 6 aligned
    let m = &v["manipulability"];
    assert!(m["sigma_min"].as_f64().unwrap() < 1e-12, "{m}");
    assert!(m["yoshikawa"].as_f64().unwrap() < 1e-12, "{m}");
}

#[test]
fn seven_dof_matches_modified_dh_table() {
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let alpha = [
        0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2,
    ];
    let rows: [DhRow<f64>; 7] =
        core::array::from_fn(|i| DhRow::revolute(a[i], alpha[i], d[i], 0.0));
    let flange = Pose::from_translation(chasles_core::Vec3::new(0.0, 0.0, 0.107));
    let dh = chain_from_dh(
        &rows,
        DhConvention::Modified,
        &flange,
        [Limits::unlimited(); 7],
    )
    .unwrap();
    for q in [
        [0.0; 7],
        [0.1, -0.2, 0.3, -1.4, 0.5, 1.6, -0.7],
        [2.5, 1.5, -2.5, -2.9, 2.0, 3.5, 2.8],
    ] {
        let v = TestCommand::fk(&data("seven_dof.urdf"), "link0", "flange", &q, &["--json"]).json();
        let (js, jb) = check_fk_shape(&v, 7);
        let k = dh.kinematics(&Joints::<f64, 7>::from_column_slice(&q));
        assert!(
            (pose_of(&v) - k.pose.to_homogeneous()).amax() < 1e-12,
            "{q:?}"
        );
        let rows7 = |m: &chasles_core::Jacobian<f64, 7>| -> Vec<Vec<f64>> {
            (0..6)
                .map(|i| (0..7).map(|j| m[(i, j)]).collect())
                .collect()
        };
        assert!(max_diff(&js, &rows7(&k.jacobian_space)) < 1e-12);
        assert!(max_diff(&jb, &rows7(&k.jacobian_body)) < 1e-12);
    }
}

#[test]
fn planar_2r_closed_form() {
    for (q1, q2) in [(0.0, 0.0), (0.3, 0.5), (-2.0, 2.9), (1.0, -3.0)] {
        let v = TestCommand::fk(
            &data("planar_2r.urdf"),
            "base",
            "tool",
            &[q1, q2],
            &["--json"],
        )
        .json();
        let (js, _) = check_fk_shape(&v, 2);
        let (s1, c1) = f64::sin_cos(q1);
        let (s12, c12) = f64::sin_cos(q1 + q2);
        let expected = vec![
            vec![c12, -s12, 0.0, c1 + c12],
            vec![s12, c12, 0.0, s1 + s12],
            vec![0.0, 0.0, 1.0, 0.0],
            vec![0.0, 0.0, 0.0, 1.0],
        ];
        assert!(max_diff(&matrix(&v["pose"], 4, 4), &expected) < 1e-14);
        // Space screws: joint 1 about z through 0, joint 2 about z through (cos q1, sin q1).
        let expected_js = vec![
            vec![0.0, s1],
            vec![0.0, -c1],
            vec![0.0, 0.0],
            vec![0.0, 0.0],
            vec![0.0, 0.0],
            vec![1.0, 1.0],
        ];
        assert!(max_diff(&js, &expected_js) < 1e-14);
    }
}

#[test]
fn fixed_joints_are_folded() {
    let rot = |axis: Vector3<f64>, q: f64| {
        Rotation3::from_axis_angle(&Unit::new_normalize(axis), q).to_homogeneous()
    };
    let o = |xyz: [f64; 3], rpy: [f64; 3]| Pose::from_xyz_rpy(xyz, rpy).to_homogeneous();
    let q = [0.7, -1.3];
    let v = TestCommand::fk(&data("fixed_middle.urdf"), "base", "tool", &q, &["--json"]).json();
    check_fk_shape(&v, 2);
    let expected = o([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
        * o([0.0, 0.0, 0.5], [0.0; 3])
        * rot(Vector3::z(), q[0])
        * o([0.4, 0.0, 0.0], [FRAC_PI_2, 0.0, 0.3])
        * o([0.0, 0.2, 0.0], [0.0, 0.5, 0.0])
        * rot(Vector3::new(1.0, 1.0, 0.0), q[1])
        * o([0.0, 0.0, 0.1], [0.0, 0.0, -0.7]);
    assert!((pose_of(&v) - expected).amax() < 1e-14);
    assert_eq!(v["joint_names"], serde_json::json!(["j1", "j2"]));
    // A base in the middle of the chain and a tip on a side branch.
    let v = TestCommand::fk(
        &data("fixed_middle.urdf"),
        "bracket",
        "finger",
        &[0.2, 0.01],
        &["--json"],
    )
    .json();
    check_fk_shape(&v, 2);
    assert_eq!(v["joint_names"], serde_json::json!(["j2", "finger_joint"]));
}

#[test]
fn prismatic_chain() {
    let q = [0.1, 0.7, -0.25];
    let v = TestCommand::fk(&data("prismatic.urdf"), "base", "ram", &q, &["--json"]).json();
    let (js, jb) = check_fk_shape(&v, 3);
    let (s, c) = q[1].sin_cos();
    let reach = 0.3 - q[2]; // the ram slides along −x
    let expected = vec![
        vec![c, -s, 0.0, c * reach],
        vec![s, c, 0.0, s * reach],
        vec![0.0, 0.0, 1.0, 0.2 + q[0]],
        vec![0.0, 0.0, 0.0, 1.0],
    ];
    assert!(max_diff(&matrix(&v["pose"], 4, 4), &expected) < 1e-14);
    let col = |m: &[Vec<f64>], j: usize| -> Vec<f64> { m.iter().map(|r| r[j]).collect() };
    assert_eq!(col(&js, 0), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]); // lift: (z, 0)
    let ram = col(&js, 2); // reach: (−x rotated by q2, 0)
    let e = [-c, -s, 0.0, 0.0, 0.0, 0.0];
    assert!(
        ram.iter().zip(e).all(|(a, b)| (a - b).abs() < 1e-15),
        "{ram:?}"
    );
    let body_ram = col(&jb, 2); // (−x, 0) in the ram's own frame
    let e = [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert!(
        body_ram.iter().zip(e).all(|(a, b)| (a - b).abs() < 1e-15),
        "{body_ram:?}"
    );
}

#[test]
fn eight_joints_is_the_largest_chain() {
    let v = TestCommand::fk(
        &data("nine_joints.urdf"),
        "l0",
        "l8",
        &[0.1; 8],
        &["--json"],
    )
    .json();
    check_fk_shape(&v, 8);
}

#[test]
fn human_readable_output() {
    let out = TestCommand::fk(&ur5(), "base_link", "tool0", &UR5_QS[1], &[]).stdout();
    for needle in [
        "base_link -> tool0",
        "shoulder_pan_joint",
        "pose",
        "xyz",
        "rpy",
        "J^s",
        "J^b",
        "sigma_min",
        "inverse condition",
        "Yoshikawa",
    ] {
        assert!(out.contains(needle), "`{needle}` missing:\n{out}");
    }
    // Out-of-limit values are computed but flagged.
    let out = TestCommand::fk(&data("planar_2r.urdf"), "base", "tool", &[4.0, 0.0], &[]).stdout();
    assert!(out.contains("outside"), "{out}");
}

#[test]
fn negative_values_after_a_space() {
    // `--q -0.5,...` must not be taken for a flag.
    let v = TestCommand::new([
        "fk",
        "--urdf",
        &data("planar_2r.urdf").display().to_string(),
        "--base",
        "base",
        "--tip",
        "tool",
        "--q",
        "-0.5, 0.25",
        "--json",
    ])
    .json();
    let p = matrix(&v["pose"], 4, 4);
    assert!((p[0][3] - ((-0.5f64).cos() + (-0.25f64).cos())).abs() < 1e-14);
}

#[test]
fn closed_stdout_is_not_a_panic() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_chasles"))
        .args(["fk", "--urdf"])
        .arg(ur5())
        .args([
            "--base",
            "base_link",
            "--tip",
            "tool0",
            "--q",
            "0,0,0,0,0,0",
        ])
        .stdout(writer)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

// ---- error paths: exit code 2 and one line `error: ...; ...` ----

fn fk_err(urdf: &std::path::Path, base: &str, tip: &str, q: &str, needles: &[&str]) -> String {
    TestCommand::new([
        "fk",
        "--urdf",
        &urdf.display().to_string(),
        "--base",
        base,
        "--tip",
        tip,
        &format!("--q={q}"),
        "--json",
    ])
    .assert_usage_error(needles)
}

#[test]
fn error_wrong_joint_count() {
    fk_err(
        &ur5(),
        "base_link",
        "tool0",
        "0,0,0,0,0",
        &["--q has 5 values", "6 joints", "shoulder_pan_joint"],
    );
    fk_err(
        &ur5(),
        "base_link",
        "tool0",
        "0,0,0,0,0,0,0",
        &["--q has 7 values"],
    );
}

#[test]
fn error_non_numeric_value() {
    fk_err(
        &ur5(),
        "base_link",
        "tool0",
        "0,0,abc,0,0,0",
        &["value 3 of --q", "`abc`", "not a number"],
    );
    fk_err(
        &ur5(),
        "base_link",
        "tool0",
        "0,0,0,nan,0,0",
        &["value 4 of --q", "not a finite number"],
    );
    fk_err(
        &ur5(),
        "base_link",
        "tool0",
        "0,,0,0,0,0",
        &["value 2 of --q is empty"],
    );
    fk_err(&ur5(), "base_link", "tool0", "", &["--q is empty"]);
}

#[test]
fn error_missing_file() {
    fk_err(
        &data("no_such_robot.urdf"),
        "a",
        "b",
        "0",
        &["cannot read URDF file", "no_such_robot.urdf", "--urdf"],
    );
}

#[test]
fn error_unparsable_file() {
    fk_err(
        &data("unparsable.urdf"),
        "base",
        "tool",
        "0",
        &["cannot parse URDF", "unparsable.urdf"],
    );
}

#[test]
fn error_unknown_links() {
    fk_err(
        &ur5(),
        "nope",
        "tool0",
        "0,0,0,0,0,0",
        &["base link `nope` is not in the URDF", "--base", "base_link"],
    );
    fk_err(
        &ur5(),
        "base_link",
        "tool9",
        "0,0,0,0,0,0",
        &[
            "tip link `tool9` is not in the URDF",
            "--tip",
            "wrist_3_link",
        ],
    );
}

#[test]
fn error_tip_not_descendant() {
    fk_err(
        &ur5(),
        "tool0",
        "base_link",
        "0",
        &[
            "`base_link` is not a descendant of base link `tool0`",
            "swap --base and --tip",
        ],
    );
    fk_err(
        &data("fixed_middle.urdf"),
        "camera",
        "tool",
        "0,0",
        &["`tool` is not a descendant of base link `camera`"],
    );
}

#[test]
fn error_unsupported_joint_types() {
    fk_err(
        &data("planar_joint.urdf"),
        "base",
        "tool",
        "0,0",
        &["joint `table`", "planar"],
    );
    fk_err(
        &data("floating_joint.urdf"),
        "world",
        "tool",
        "0",
        &["joint `free_flyer`", "floating"],
    );
}

#[test]
fn error_too_many_joints() {
    fk_err(
        &data("nine_joints.urdf"),
        "l0",
        "l9",
        "0,0,0,0,0,0,0,0,0",
        &["9 movable joints", "8 supported"],
    );
}

#[test]
fn error_no_joints() {
    fk_err(
        &data("fixed_middle.urdf"),
        "link1",
        "camera",
        "0",
        &["no movable joint between `link1` and `camera`"],
    );
    fk_err(&ur5(), "tool0", "tool0", "0", &["no movable joint"]);
}

#[test]
fn error_zero_axis() {
    fk_err(
        &data("zero_axis.urdf"),
        "base",
        "tool",
        "0",
        &["joint `bad_axis` has a zero axis"],
    );
}

#[test]
fn error_bad_command_line() {
    TestCommand::new(["fk", "--urdf", "x.urdf"]).assert_usage_error(&["--base", "--tip", "--q"]);
    TestCommand::new([
        "fk", "--urdf", "x", "--base", "a", "--tip", "b", "--q", "0", "--bogus",
    ])
    .assert_usage_error(&["--bogus"]);
    TestCommand::new(["frobnicate"]).assert_usage_error(&["frobnicate"]);
    TestCommand::new(Vec::<String>::new()).assert_usage_error(&[]);
}

#[test]
fn help_and_version_succeed() {
    let help = TestCommand::new(["--help"]).stdout();
    assert!(help.contains("fk") && help.contains("ik"), "{help}");
    let help = TestCommand::new(["fk", "--help"]).stdout();
    assert!(help.contains("--urdf") && help.contains("--json"), "{help}");
    let version = TestCommand::new(["--version"]).stdout();
    assert!(
        version.starts_with("chasles ") && version.ends_with('\n'),
        "{version:?}"
    );
}

/// The test data helpers themselves: `csv` prints full precision.
#[test]
fn csv_round_trips() {
    let xs = [PI, -1e-300, 0.1];
    let back: Vec<f64> = csv(&xs).split(',').map(|s| s.parse().unwrap()).collect();
    assert_eq!(back, xs);
}

// ---- ik ----

fn ik_cmd(
    urdf: &std::path::Path,
    base: &str,
    tip: &str,
    pose: &[f64],
    extra: &[&str],
) -> TestCommand {
    let mut args: Vec<String> = vec![
        "ik".into(),
        "--urdf".into(),
        urdf.display().to_string(),
        "--base".into(),
        base.into(),
        "--tip".into(),
        tip.into(),
        format!("--pose={}", csv(pose)),
    ];
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    TestCommand::new(args)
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

fn ik_err(
    urdf: &std::path::Path,
    base: &str,
    tip: &str,
    pose: &str,
    extra: &[&str],
    needles: &[&str],
) -> String {
    let mut args: Vec<String> = vec![
        "ik".into(),
        "--urdf".into(),
        urdf.display().to_string(),
        "--base".into(),
        base.into(),
        "--tip".into(),
        tip.into(),
        format!("--pose={pose}"),
    ];
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    TestCommand::new(args).assert_usage_error(needles)
}

const IDENTITY: &str = "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1";

#[test]
fn ik_error_bad_pose() {
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0",
        &[],
        &["--pose has 15 values, not 16"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        "2,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1",
        &[],
        &["--pose is not a rigid transform", "orthonormal"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        "1,0,0,0,0,1,0,0,0,0,1,0,0,0,1,1",
        &[],
        &["--pose is not a rigid transform", "bottom row"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        "-1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1",
        &[],
        &["det"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        "1,0,0,0,0,1,0,0,0,0,1,x,0,0,0,1",
        &[],
        &["value 12 of --pose", "`x`"],
    );
}

#[test]
fn ik_error_bad_seed() {
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        IDENTITY,
        &["--seed=0,0"],
        &["--seed has 2 values", "6 joints"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        IDENTITY,
        &["--seed=0,0,0,0,0,zz"],
        &["value 6 of --seed"],
    );
}

#[test]
fn ik_error_analytic_on_a_chain_without_closed_form() {
    ik_err(
        &data("planar_2r.urdf"),
        "base",
        "tool",
        IDENTITY,
        &["--solver", "analytic"],
        &["no closed-form IK", "6 joints", "--solver numeric"],
    );
    ik_err(
        &data("seven_dof.urdf"),
        "link0",
        "flange",
        IDENTITY,
        &["--solver", "analytic"],
        &["no closed-form IK", "7"],
    );
    ik_err(
        &data("general_6r.urdf"),
        "base",
        "tool",
        IDENTITY,
        &["--solver", "analytic"],
        &["no closed-form IK", "not solvable in closed form"],
    );
    ik_err(
        &data("prismatic.urdf"),
        "base",
        "ram",
        IDENTITY,
        &["--solver", "analytic"],
        &["no closed-form IK"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "tool0",
        IDENTITY,
        &["--solver", "magic"],
        &["magic"],
    );
}

#[test]
fn ik_error_paths_shared_with_fk() {
    ik_err(
        &data("no_such_robot.urdf"),
        "a",
        "b",
        IDENTITY,
        &[],
        &["cannot read URDF file"],
    );
    ik_err(
        &ur5(),
        "base_link",
        "nowhere",
        IDENTITY,
        &[],
        &["tip link `nowhere`"],
    );
    ik_err(
        &data("nine_joints.urdf"),
        "l0",
        "l9",
        IDENTITY,
        &[],
        &["9 movable joints"],
    );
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

#[test]
fn dashboard_usage_errors() {
    let ur5 = ur5();
    let ur5 = ur5.to_str().unwrap();
    TestCommand::new(["dashboard"])
        .without_env("CHASLES_PORT")
        .assert_usage_error(&[
            "no device port and no URDF given",
            "--urdf F --base L --tip L",
        ]);
    TestCommand::new(["dashboard", "--base", "base_link"]).assert_usage_error(&["--urdf"]);
    TestCommand::new([
        "dashboard",
        "--urdf",
        "missing.urdf",
        "--base",
        "a",
        "--tip",
        "b",
    ])
    .without_env("CHASLES_PORT")
    .assert_usage_error(&["missing.urdf", "check the --urdf path"]);
    TestCommand::new([
        "dashboard",
        "--listen",
        "localhost",
        "--urdf",
        ur5,
        "--base",
        "base_link",
        "--tip",
        "tool0",
    ])
    .without_env("CHASLES_PORT")
    .assert_usage_error(&["--listen localhost is not an address and port"]);
    // An address another program serves.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    TestCommand::new([
        "dashboard",
        "--listen",
        &addr,
        "--urdf",
        ur5,
        "--base",
        "base_link",
        "--tip",
        "tool0",
    ])
    .without_env("CHASLES_PORT")
    .assert_usage_error(&["cannot listen on", "choose another --listen"]);
}
