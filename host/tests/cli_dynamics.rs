//! `chasles dynamics` through the binary: the JSON contract of `docs/design.md` §7 against the
//! planar 2R closed form (with a fixed-joint tool mass and an off-chain camera lumped
//! in), against `chasles fk`'s body Jacobian for the tool wrench, the identity
//! `τ = M q̈ + C q̇ + g` on the bundled UR5, the table form, and every usage error.

mod util;

use serde_json::Value;
use util::{csv, data, matrix, numbers, ur5, TestCommand};

fn dynamics(urdf: &std::path::Path, base: &str, tip: &str, args: &[String]) -> TestCommand {
    TestCommand::offline("dynamics", urdf, base, tip, args)
}

fn flag(name: &str, xs: &[f64]) -> String {
    format!("--{name}={}", csv(xs))
}

fn two_r(args: &[String]) -> TestCommand {
    dynamics(&data("planar_2r_inertial.urdf"), "base", "tool", args)
}

fn check_shape(v: &Value, n: usize) {
    let obj = v.as_object().expect("a JSON object");
    for key in [
        "tau",
        "gravity_torque",
        "coriolis",
        "mass_matrix",
        "total_mass",
    ] {
        assert!(obj.contains_key(key), "missing key {key}: {v}");
    }
    for key in ["tau", "gravity_torque", "coriolis"] {
        assert_eq!(numbers(&v[key]).len(), n, "{key}");
    }
    matrix(&v["mass_matrix"], n, n);
    assert!(v["total_mass"].as_f64().is_some());
}

/// Spong §7.4 with the lumped bodies of the test file.
struct TwoR {
    m1: f64,
    m2: f64,
    lc1: f64,
    lc2: f64,
    i1: f64,
    i2: f64,
}

fn two_r_params() -> TwoR {
    let m1: f64 = 2.0 + 0.25;
    let lc1 = (2.0 * 0.4 + 0.25 * 0.5) / m1;
    let i1 = 0.05 + 2.0 * (0.4 - lc1).powi(2) + 0.001 + 0.25 * (0.5 - lc1).powi(2);
    let m2: f64 = 1.0 + 0.5;
    let lc2 = (1.0 * 0.3 + 0.5 * 1.0) / m2;
    let i2 = 0.02 + 1.0 * (0.3 - lc2).powi(2) + 0.5 * (1.0 - lc2).powi(2);
    TwoR {
        m1,
        m2,
        lc1,
        lc2,
        i1,
        i2,
    }
}

#[test]
fn planar_2r_matches_the_closed_form() {
    let p = two_r_params();
    let (l1, g) = (1.0, 9.81);
    for (q, qd, qdd) in [
        ([0.3, -0.8], [1.2, -0.4], [0.5, 2.0]),
        ([-1.9, 2.4], [-2.0, 1.5], [-1.0, 0.3]),
    ] {
        let v = two_r(&[
            flag("q", &q),
            flag("qd", &qd),
            flag("qdd", &qdd),
            "--gravity=0,-9.81,0".into(),
            "--json".into(),
        ])
        .json();
        check_shape(&v, 2);
        let (c1, c2, s2) = (q[0].cos(), q[1].cos(), q[1].sin());
        let c12 = (q[0] + q[1]).cos();
        let m11 = p.m1 * p.lc1 * p.lc1
            + p.m2 * (l1 * l1 + p.lc2 * p.lc2 + 2.0 * l1 * p.lc2 * c2)
            + p.i1
            + p.i2;
        let m12 = p.m2 * (p.lc2 * p.lc2 + l1 * p.lc2 * c2) + p.i2;
        let m22 = p.m2 * p.lc2 * p.lc2 + p.i2;
        let h = p.m2 * l1 * p.lc2 * s2;
        let cor = [
            -h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            h * qd[0] * qd[0],
        ];
        let grav = [
            (p.m1 * p.lc1 + p.m2 * l1) * g * c1 + p.m2 * p.lc2 * g * c12,
            p.m2 * p.lc2 * g * c12,
        ];
        let tau = [
            m11 * qdd[0] + m12 * qdd[1] + cor[0] + grav[0],
            m12 * qdd[0] + m22 * qdd[1] + cor[1] + grav[1],
        ];
        let close = |a: &[f64], b: &[f64], what: &str| {
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() < 1e-12, "{what}: {a:?} vs {b:?}");
            }
        };
        close(&numbers(&v["tau"]), &tau, "tau");
        close(&numbers(&v["gravity_torque"]), &grav, "gravity");
        close(&numbers(&v["coriolis"]), &cor, "coriolis");
        let mm = matrix(&v["mass_matrix"], 2, 2);
        close(&mm.concat(), &[m11, m12, m12, m22], "mass matrix");
        // The base's 10 kg does not move; link 1, the camera, link 2 and the tool do.
        assert!((v["total_mass"].as_f64().unwrap() - 3.75).abs() < 1e-12);
        assert_eq!(v["joint_names"], serde_json::json!(["shoulder", "elbow"]));
    }
    // Default gravity is −z: vertical joint axes carry no weight.
    let v = two_r(&[flag("q", &[0.3, -0.8]), "--json".into()]).json();
    assert!(numbers(&v["gravity_torque"])
        .iter()
        .all(|x| x.abs() < 1e-12));
    assert_eq!(numbers(&v["gravity"]), [0.0, 0.0, -9.81]);
    // q̇ and q̈ default to zero.
    assert!(numbers(&v["tau"]).iter().all(|x| x.abs() < 1e-12));
}

/// The tool wrench adds `J^bᵀ F`, with `J^b` from `chasles fk`.
#[test]
fn tool_wrench_adds_the_statics_of_fk_s_jacobian() {
    let q = [0.1, -0.7, 1.2, 0.3, -0.5, 0.9];
    let f = [1.0, -2.0, 15.0, 0.3, -0.2, 0.5];
    let state = [flag("q", &q), flag("qd", &[0.5, -0.3, 0.2, 1.0, -1.0, 0.4])];
    let run = |extra: &[String]| {
        let args: Vec<String> = state.iter().chain(extra).cloned().collect();
        dynamics(&ur5(), "base_link", "tool0", &args).json()
    };
    let without = run(&["--json".into()]);
    let with = run(&[flag("wrench", &f), "--json".into()]);
    assert_eq!(numbers(&with["wrench"]), f);
    let jb = matrix(
        &TestCommand::fk(&ur5(), "base_link", "tool0", &q, &["--json"]).json()["jacobian_body"],
        6,
        6,
    );
    let (a, b) = (numbers(&with["tau"]), numbers(&without["tau"]));
    for j in 0..6 {
        let statics: f64 = (0..6).map(|r| jb[r][j] * f[r]).sum();
        assert!((a[j] - b[j] - statics).abs() < 1e-12, "joint {j}");
    }
}

/// On the bundled UR5: `τ = M q̈ + C q̇ + g`, M symmetric, UR's total mass.
#[test]
fn ur5_identity_through_the_json() {
    let q = [0.4, -1.1, 0.9, -0.6, 1.3, -2.0];
    let qd = [0.7, -0.2, 1.1, 0.5, -0.9, 2.0];
    let qdd = [-1.0, 2.0, 0.5, -0.3, 1.5, 0.8];
    let v = dynamics(
        &ur5(),
        "base_link",
        "tool0",
        &[
            flag("q", &q),
            flag("qd", &qd),
            flag("qdd", &qdd),
            "--json".into(),
        ],
    )
    .json();
    check_shape(&v, 6);
    let mm = matrix(&v["mass_matrix"], 6, 6);
    let (tau, c, g) = (
        numbers(&v["tau"]),
        numbers(&v["coriolis"]),
        numbers(&v["gravity_torque"]),
    );
    for i in 0..6 {
        let m_qdd: f64 = (0..6).map(|j| mm[i][j] * qdd[j]).sum();
        assert!((tau[i] - (m_qdd + c[i] + g[i])).abs() < 1e-10, "joint {i}");
        for (j, row) in mm.iter().enumerate() {
            assert_eq!(mm[i][j], row[i]);
        }
    }
    let total: f64 = [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879].iter().sum();
    assert!((v["total_mass"].as_f64().unwrap() - total).abs() < 1e-12);
}

#[test]
fn table_without_json() {
    let out = two_r(&[
        flag("q", &[0.3, -0.8]),
        flag("wrench", &[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]),
    ])
    .stdout();
    for needle in [
        "planar_2r_inertial",
        "shoulder",
        "elbow",
        "mass matrix M(q):",
        "tool wrench",
        "3.750000 kg",
    ] {
        assert!(out.contains(needle), "`{needle}` not in:\n{out}");
    }
}

#[test]
fn usage_errors() {
    let q = flag("q", &[0.3, -0.8]);
    two_r(&[flag("q", &[0.3])]).assert_usage_error(&[
        "--q has 1 value",
        "2 joints",
        "shoulder, elbow",
    ]);
    two_r(&[q.clone(), flag("qd", &[1.0, 2.0, 3.0])]).assert_usage_error(&["--qd has 3 values"]);
    two_r(&[q.clone(), flag("qdd", &[1.0])]).assert_usage_error(&["--qdd has 1 value"]);
    two_r(&[q.clone(), "--qd=1,x".into()]).assert_usage_error(&["value 2 of --qd is `x`"]);
    two_r(&[q.clone(), "--gravity=0,-9.81".into()])
        .assert_usage_error(&["--gravity has 2 values, not 3", "--gravity 0,0,-9.81"]);
    two_r(&[q.clone(), "--wrench=1,2,3,4,5".into()])
        .assert_usage_error(&["--wrench has 5 values, not 6"]);
    two_r(&[q.clone(), "--gravity=0,nan,0".into()]).assert_usage_error(&["not a finite number"]);
    // A URDF without inertials: kinematics works, dynamics says why not.
    dynamics(
        &data("planar_2r.urdf"),
        "base",
        "tool",
        std::slice::from_ref(&q),
    )
    .assert_usage_error(&["no link moved by the chain", "<inertial>"]);
    dynamics(
        &data("planar_2r_inertial.urdf"),
        "nope",
        "tool",
        std::slice::from_ref(&q),
    )
    .assert_usage_error(&["base link `nope` is not in the URDF", "--base"]);
    dynamics(
        &data("missing.urdf"),
        "base",
        "tool",
        std::slice::from_ref(&q),
    )
    .assert_usage_error(&["cannot read URDF file", "--urdf"]);
    dynamics(&data("planar_2r_inertial.urdf"), "base", "tool", &[]).assert_usage_error(&["--q"]);
}

/// Each bad `<inertial>` is a usage error naming the link and the cause.
#[test]
fn bad_inertials_are_usage_errors() {
    let text = std::fs::read_to_string(data("planar_2r_inertial.urdf")).unwrap();
    let dir = std::env::temp_dir().join(format!("chasles-cli-dynamics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            r#"<mass value="1.0"/>"#,
            r#"<mass value="-1.0"/>"#,
            "mass is negative (-1 kg)",
        ),
        (
            r#"ixx="0.004" ixy="0""#,
            r#"ixx="0.004" ixy="0.5""#,
            "not positive semi-definite",
        ),
        (r#"izz="0.02""#, r#"izz="0.5""#, "triangle inequality"),
    ];
    for (i, (from, to, needle)) in cases.iter().enumerate() {
        assert!(text.contains(from), "{from}");
        let path = dir.join(format!("bad{i}.urdf"));
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        dynamics(&path, "base", "tool", &[flag("q", &[0.0, 0.0])]).assert_usage_error(&[
            "link `link2` has an invalid <inertial>",
            needle,
            "fix that link",
        ]);
        // fk does not read inertias.
        TestCommand::fk(&path, "base", "tool", &[0.0, 0.0], &["--json"]).json();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A link off the chain with an impossible inertia (the right arm of a two-armed
/// robot, as in Romeo's URDF) does not stop the left arm's dynamics: one warning line
/// names it. On the right arm's chain, where its inertia is used as written, it is
/// refused.
#[test]
fn an_invalid_inertia_off_the_chain_is_a_warning() {
    let urdf = data("two_arms.urdf");
    let out = dynamics(
        &urdf,
        "base",
        "l_hand",
        &[flag("q", &[0.1, 0.2, 0.3]), "--json".into()],
    )
    .assert_exit_code(0);
    let stderr = String::from_utf8(out.stderr).unwrap();
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{stderr}");
    assert!(
        lines[0].starts_with("chasles: warning: link `r_upper` has an invalid <inertial>"),
        "{stderr}"
    );
    assert!(lines[0].contains("triangle inequality"), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    check_shape(&v, 3);
    // torso 4 + right arm 1.5 + 1 (taken at zero), left arm 1.2 + 1.
    assert!(
        (v["total_mass"].as_f64().unwrap() - 8.7).abs() < 1e-12,
        "{v}"
    );
    dynamics(&urdf, "base", "r_hand", &[flag("q", &[0.1, 0.2, 0.3])]).assert_usage_error(&[
        "link `r_upper` has an invalid <inertial>",
        "triangle inequality",
        "fix that link",
    ]);
}
