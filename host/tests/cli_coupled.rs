//! `chasles fk`, `ik` and `dynamics` on a URDF chain with a coupled (mimic) joint
//! (`tests/data/coupled_arm.urdf`: the wrist follows the elbow as `0.1 − elbow`), in
//! its independent joints, against a plain product of 4×4 matrices written from the
//! file's numbers, finite differences of it, and the core's coupled dynamics; and the
//! commands that need independent joints refusing the chain in one line.

mod util;

use chasles_core::nalgebra::{Matrix4, Rotation3, Vector3};
use chasles_core::{
    CoupledDynamics, Coupling, DynamicChain, JointSource, Joints, LinkInertia, Pose,
};
use serde_json::Value;
use util::{csv, data, matrix, TestCommand};

fn urdf() -> std::path::PathBuf {
    data("coupled_arm.urdf")
}

fn tr(x: f64, y: f64, z: f64) -> Matrix4<f64> {
    Matrix4::new_translation(&Vector3::new(x, y, z))
}

fn rot(axis: Vector3<f64>, a: f64) -> Matrix4<f64> {
    Rotation3::from_axis_angle(&chasles_core::nalgebra::Unit::new_normalize(axis), a)
        .to_homogeneous()
}

/// The tool pose at (yaw, shoulder, elbow), the wrist at `0.1 − elbow`: the file's
/// joints as matrices, no chasles code.
fn by_hand(x: &[f64]) -> Matrix4<f64> {
    let (z, y) = (Vector3::z(), Vector3::y());
    rot(z, x[0])
        * tr(0.0, 0.0, 0.2)
        * rot(y, x[1])
        * tr(0.3, 0.0, 0.0)
        * rot(y, x[2])
        * tr(0.25, 0.0, 0.0)
        * rot(y, 0.1 - x[2])
        * tr(0.08, 0.0, 0.02)
}

fn pose_of(v: &Value) -> Matrix4<f64> {
    let m = matrix(&v["pose"], 4, 4);
    Matrix4::from_fn(|i, j| m[i][j])
}

fn fk(x: &[f64]) -> Value {
    TestCommand::fk(&urdf(), "base_link", "tool0", x, &["--json"]).json()
}

/// Deterministic configurations within the coordinates' limits (elbow in [−0.9, 1.1]).
const XS: [[f64; 3]; 5] = [
    [0.0, 0.0, 0.0],
    [0.3, -0.4, 0.7],
    [-1.2, 0.9, -0.85],
    [2.4, -2.0, 1.05],
    [-0.5, 1.3, 0.2],
];

#[test]
fn fk_takes_the_independent_joints_and_moves_the_mimic_with_them() {
    for x in XS {
        let v = fk(&x);
        let got = pose_of(&v);
        let want = by_hand(&x);
        assert!((got - want).amax() < 1e-12, "x = {x:?}\n{got}\n{want}");
        let names: Vec<&str> = v["joint_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap())
            .collect();
        assert_eq!(names, ["yaw", "shoulder", "elbow"]);
        // Every joint of the chain, the wrist at 0.1 − elbow.
        let cj = &v["chain_joints"];
        assert_eq!(cj["names"][3], "wrist");
        let q: Vec<f64> = (0..4).map(|i| cj["q"][i].as_f64().unwrap()).collect();
        assert_eq!(q, [x[0], x[1], x[2], 0.1 - x[2]]);
        // J^b column i = (g⁻¹ ∂g/∂x_i)^∨ by central differences of the matrix product.
        let jb = matrix(&v["jacobian_body"], 6, 3);
        let js = matrix(&v["jacobian_space"], 6, 3);
        let gi = want.try_inverse().unwrap();
        for i in 0..3 {
            let h = 1e-6;
            let (mut xp, mut xm) = (x, x);
            xp[i] += h;
            xm[i] -= h;
            let d = (by_hand(&xp) - by_hand(&xm)) / (2.0 * h);
            let vee = |a: Matrix4<f64>| {
                [
                    a[(0, 3)],
                    a[(1, 3)],
                    a[(2, 3)],
                    a[(2, 1)],
                    a[(0, 2)],
                    a[(1, 0)],
                ]
            };
            let (b, s) = (vee(gi * d), vee(d * gi));
            for r in 0..6 {
                assert!((jb[r][i] - b[r]).abs() < 1e-8, "J^b[{r}][{i}] at {x:?}");
                assert!((js[r][i] - s[r]).abs() < 1e-8, "J^s[{r}][{i}] at {x:?}");
            }
        }
    }
    // The coupling keeps the tool's pitch at shoulder + 0.1, whatever the elbow.
    let pitch = |x: [f64; 3]| {
        let g = pose_of(&fk(&x));
        (-g[(2, 0)]).atan2(g[(0, 0)])
    };
    assert!((pitch([0.0, 0.3, -0.6]) - 0.4).abs() < 1e-12);
    assert!((pitch([0.0, 0.3, 0.9]) - 0.4).abs() < 1e-12);
}

#[test]
fn fk_text_names_the_coupled_joint() {
    let mut run = TestCommand::fk(&urdf(), "base_link", "tool0", &[0.1, 0.2, 0.3], &[]);
    let out = run.stdout();
    assert!(out.contains("3 coordinates of 4 joints"), "{out}");
    assert!(out.contains("coupled  wrist = -1 * elbow + 0.1"), "{out}");
}

#[test]
fn fk_asks_for_one_value_per_independent_joint() {
    let line = TestCommand::fk(&urdf(), "base_link", "tool0", &[0.1, 0.2, 0.3, 0.4], &[])
        .assert_usage_error(&["4 values", "3 independent joints", "yaw, shoulder, elbow"]);
    assert!(
        line.contains("give one value per independent joint"),
        "{line}"
    );
}

#[test]
fn a_mimic_off_the_chain_is_a_coordinate_of_its_own_chain() {
    // base_link -> finger_right: the wrist is coupled, finger_right_joint (which mimics
    // finger_left_joint, off this chain) is a coordinate.
    let v = TestCommand::fk(
        &urdf(),
        "base_link",
        "finger_right",
        &[0.0, 0.0, 0.0, 0.02],
        &["--json"],
    )
    .json();
    let names = v["joint_names"].as_array().unwrap();
    assert_eq!(names.len(), 4);
    assert_eq!(names[3], "finger_right_joint");
    let g = pose_of(&v);
    let want = by_hand(&[0.0, 0.0, 0.0]) * tr(-0.08, 0.0, -0.02) * tr(0.06, -0.01 - 0.02, 0.0);
    assert!((g - want).amax() < 1e-12, "{g}\n{want}");
}

/// `chasles ik` with `args`, JSON.
fn ik(args: &[String]) -> Value {
    let mut v: Vec<String> = vec!["--json".into()];
    v.extend(args.iter().cloned());
    TestCommand::offline("ik", &urdf(), "base_link", "tool0", v).json()
}

fn solution(v: &Value) -> [f64; 3] {
    let s = &v["solutions"][0];
    core::array::from_fn(|i| s[i].as_f64().unwrap())
}

#[test]
fn ik_solves_in_the_independent_joints_within_every_joints_limits() {
    for x in XS {
        let g = by_hand(&x);
        // A whole pose the arm reaches (the 16 numbers, row-major).
        let pose: Vec<f64> = (0..16).map(|k| g[(k / 4, k % 4)]).collect();
        let v = ik(&[format!("--pose={}", csv(&pose))]);
        assert_eq!(v["converged"], true, "{x:?}: {v}");
        assert_eq!(v["solver"], "numeric");
        let s = solution(&v);
        assert!((by_hand(&s) - g).amax() < 1e-6, "{x:?}: {s:?}");
        // The wrist 0.1 − elbow within its [−1, 1].
        assert!((0.1 - s[2]).abs() <= 1.0 + 1e-12, "{s:?}");
        // Position only.
        let p = [g[(0, 3)], g[(1, 3)], g[(2, 3)]];
        let v = ik(&[format!("--xyz={}", csv(&p)), "--position-only".into()]);
        assert_eq!(v["converged"], true, "{x:?}: {v}");
        assert_eq!(v["constraint"], "position-only");
        let s = solution(&v);
        let h = by_hand(&s);
        let err =
            ((h[(0, 3)] - p[0]).powi(2) + (h[(1, 3)] - p[1]).powi(2) + (h[(2, 3)] - p[2]).powi(2))
                .sqrt();
        assert!(err < 1e-6, "{x:?}: {err:e}");
        assert!((0.1 - s[2]).abs() <= 1.0 + 1e-12, "{s:?}");
    }
}

#[test]
fn ik_refuses_the_closed_form_and_a_seed_of_the_wrong_length() {
    let g = by_hand(&[0.1, 0.2, 0.3]);
    let pose: Vec<f64> = (0..16).map(|k| g[(k / 4, k % 4)]).collect();
    TestCommand::ik(
        &urdf(),
        "base_link",
        "tool0",
        &csv(&pose),
        &["--solver", "analytic"],
    )
    .assert_usage_error(&["coupled joints", "--solver numeric"]);
    TestCommand::ik(
        &urdf(),
        "base_link",
        "tool0",
        &csv(&pose),
        &["--seed", "0,0,0,0"],
    )
    .assert_usage_error(&["--seed has 4 values", "3 independent joints"]);
}

#[test]
fn dynamics_in_the_independent_joints_is_ct_m_c_of_the_full_chain() {
    let x = [0.3, -0.4, 0.7];
    let (xd, xdd) = ([0.5, -0.2, 0.8], [1.0, 0.3, -0.7]);
    let v = TestCommand::offline(
        "dynamics",
        &urdf(),
        "base_link",
        "tool0",
        [
            format!("--q={}", csv(&x)),
            format!("--qd={}", csv(&xd)),
            format!("--qdd={}", csv(&xdd)),
            "--json".to_owned(),
        ],
    )
    .json();
    let m = matrix(&v["mass_matrix"], 3, 3);
    let tau = matrix(&Value::Array(vec![v["tau"].clone()]), 1, 3)[0].clone();
    // The core's coupled model of the same bodies, built here from the host's import.
    let d = chasles_host::urdf::load_coupled_dynamics(&urdf(), "base_link", "tool0").unwrap();
    let chasles_host::AnyChain::C4(chain) = d.dynamics.arm.chain else {
        panic!("four joints")
    };
    let frames: [Pose<f64>; 4] = core::array::from_fn(|i| d.dynamics.frames[i]);
    let bodies: [LinkInertia<f64>; 4] = core::array::from_fn(|i| d.dynamics.bodies[i]);
    let full = DynamicChain::new(chain, &frames, &bodies).unwrap();
    let coupling = Coupling::<f64, 4, 3>::new(&[
        JointSource::Independent,
        JointSource::Independent,
        JointSource::Independent,
        JointSource::Mimic {
            leader: 2,
            multiplier: -1.0,
            offset: 0.1,
        },
    ])
    .unwrap();
    let cd = CoupledDynamics::new(full, coupling);
    let j = |a: [f64; 3]| Joints::<f64, 3>::from_column_slice(&a);
    let want_m = cd.mass_matrix(&j(x));
    let want_tau = cd.inverse_dynamics(&j(x), &j(xd), &j(xdd), None);
    for r in 0..3 {
        assert!(
            (tau[r] - want_tau[r]).abs() < 1e-10,
            "tau {tau:?} vs {want_tau}"
        );
        for c in 0..3 {
            assert!((m[r][c] - want_m[(r, c)]).abs() < 1e-12);
            assert!((m[r][c] - m[c][r]).abs() < 1e-12);
        }
    }
    assert!(want_m.symmetric_eigenvalues().min() > 0.0);
    // τ = M ẍ + Coriolis + gravity, as the report gives them.
    for r in 0..3 {
        let mx: f64 = (0..3).map(|c| m[r][c] * xdd[c]).sum();
        let h = v["coriolis"][r].as_f64().unwrap() + v["gravity_torque"][r].as_f64().unwrap();
        assert!((tau[r] - mx - h).abs() < 1e-10);
    }
}

#[test]
fn commands_that_need_independent_joints_refuse_the_chain_in_one_line() {
    TestCommand::offline(
        "plan joints",
        &urdf(),
        "base_link",
        "tool0",
        ["--from", "0,0,0,0", "--to", "0,0,0.1,0"],
    )
    .assert_usage_error(&["joint `wrist` mimics `elbow`", "independent joints"]);
    // The simulator's plant and a model for the device: before any port is opened.
    let u = urdf();
    let u = u.to_str().unwrap();
    for args in [
        vec!["sim", "--urdf", u, "--base", "base_link", "--tip", "tool0"],
        vec![
            "model",
            "upload",
            "--urdf",
            u,
            "--base",
            "base_link",
            "--tip",
            "tool0",
            "--port",
            "/nonexistent/port",
        ],
    ] {
        TestCommand::new(args).assert_usage_error(&["joint `wrist` mimics `elbow`", "--tip"]);
    }
}

#[test]
fn urdf_show_lists_the_coupled_joint_of_each_chain() {
    let v = TestCommand::new([
        "urdf".as_ref(),
        "show".as_ref(),
        urdf().as_os_str(),
        "--json".as_ref(),
    ])
    .json();
    let chains = v["chains"].as_array().unwrap();
    let tool = chains.iter().find(|c| c["tip"] == "tool0").unwrap();
    assert_eq!(tool["ik"], "numeric");
    assert_eq!(tool["joints"].as_array().unwrap().len(), 4);
    let c = &tool["coupled"][0];
    assert_eq!(
        (c["joint"].as_str(), c["coordinate"].as_str()),
        (Some("wrist"), Some("elbow"))
    );
    assert_eq!(
        (c["multiplier"].as_f64(), c["offset"].as_f64()),
        (Some(-1.0), Some(0.1))
    );
    assert!(tool["problem"].is_null());
}
