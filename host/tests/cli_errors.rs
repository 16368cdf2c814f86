//! Every usage error of the offline commands (`fk`, `ik`, `dashboard`) through the
//! binary: exit code 2, nothing on stdout, one line `error: <what>; <what to do>`.

mod util;

use util::{data, ur5, TestCommand};

fn fk_err(urdf: &std::path::Path, base: &str, tip: &str, q: &str, needles: &[&str]) -> String {
    TestCommand::offline("fk", urdf, base, tip, [format!("--q={q}"), "--json".into()])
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
fn ik_err(
    urdf: &std::path::Path,
    base: &str,
    tip: &str,
    pose: &str,
    extra: &[&str],
    needles: &[&str],
) -> String {
    TestCommand::ik(urdf, base, tip, pose, extra).assert_usage_error(needles)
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
fn dashboard_usage_errors() {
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
    let viewer_at = |listen: &str| {
        TestCommand::offline(
            "dashboard",
            &ur5(),
            "base_link",
            "tool0",
            ["--listen", listen],
        )
        .without_env("CHASLES_PORT")
    };
    viewer_at("localhost").assert_usage_error(&["--listen localhost is not an address and port"]);
    // An address another program serves.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    viewer_at(&addr).assert_usage_error(&["cannot listen on", "choose another --listen"]);
}
