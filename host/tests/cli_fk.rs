//! End-to-end tests of `chasles fk`: the JSON contract of `docs/design.md` §7 checked against
//! independently derived values (plain DH matrix products, finite differences, closed
//! forms) and the core's example arms, and its output formats.

mod util;

use chasles_core::nalgebra::{Matrix4, Rotation3, Unit, Vector3};
use chasles_core::{robots, Joints, Pose};
use serde_json::Value;
use std::f64::consts::{FRAC_PI_2, PI};
use util::{csv, data, matrix, max_diff, numbers, ur5, ur5_fk, TestCommand, UR5_QS};

/// Standard DH forward kinematics as a plain product of 4×4 matrices
/// `Rz(θ) Tz(d) Tx(a) Rx(α)` — no screws, no chasles code.
fn dh_product(table: &[robots::DhLengths], q: &[f64]) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    for (&(a, alpha, d), theta) in table.iter().zip(q) {
        let (st, ct) = theta.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        #[rustfmt::skip]
        let m = Matrix4::new(
            ct, -st * ca,  st * sa, a * ct,
            st,  ct * ca, -ct * sa, a * st,
            0.0,      sa,       ca,      d,
            0.0,     0.0,      0.0,    1.0,
        );
        t *= m;
    }
    t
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
    let dh = robots::ur5::<f64>().unwrap();
    for q in UR5_QS {
        let v = ur5_fk(&q);
        let (js, jb) = check_fk_shape(&v, 6);
        // Against the plain DH matrix product: the URDF's frames are the DH frames.
        let naive = dh_product(&robots::UR5_DH, &q);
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
    // The seven_dof.urdf arm is the Panda (modified DH, flange 0.107 m).
    let dh = robots::panda::<f64>().unwrap();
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
/// The test data helpers themselves: `csv` prints full precision.
#[test]
fn csv_round_trips() {
    let xs = [PI, -1e-300, 0.1];
    let back: Vec<f64> = csv(&xs).split(',').map(|s| s.parse().unwrap()).collect();
    assert_eq!(back, xs);
}
