//! `chasles config`, `chasles calibrate` and `chasles home` against the host simulator:
//! the configuration shown as JSON, commissioning refused with a clear message while the
//! drives are enabled, a backup restored over a changed configuration reading back
//! identical, a calibration at a reference pose setting the zero, and a homing whose
//! switch is never found ending on its fault (the simulator has no switches). The
//! end-to-end calibration against hidden raw offsets is the simulator's own test.

use chasles_tests::cli_harness::{scratch, serve, start_sim, ur5_urdf, Chasles};
use serde_json::Value;

fn json(port: &str, args: &[&str]) -> Value {
    Chasles::on(port, args).run().json()
}

fn ok(port: &str, args: &[&str]) -> String {
    Chasles::on(port, args).run().ok()
}

/// The configuration shown, without what only says where it came from.
fn shown(port: &str) -> Value {
    let mut v = json(port, &["config", "show", "--json"]);
    v.as_object_mut().unwrap().remove("source");
    v
}

#[test]
fn config_show_json_has_every_part_and_names_joints_by_the_urdf() {
    let sim = start_sim();
    let port = sim.port();
    let dof = json(port, &["info", "--json"])["dof"].as_u64().unwrap();
    let v = json(port, &["config", "show", "--json"]);
    assert_eq!(v["format"], 1, "{v}");
    assert_eq!(v["source"]["board"], "sim", "{v}");
    let joints = v["joint"].as_array().unwrap();
    assert_eq!(joints.len() as u64, dof, "{v}");
    for (i, j) in joints.iter().enumerate() {
        assert_eq!(j["name"], format!("q{}", i + 1), "{j}");
        let (hard, model) = (&j["hard"], &j["limits"]);
        assert!(hard["upper"].as_f64() >= model["upper"].as_f64(), "{j}");
        assert!(hard["lower"].as_f64() <= model["lower"].as_f64(), "{j}");
        assert!(
            j["drive"]["kind"].is_string() && j["homing"]["method"].is_string(),
            "{j}"
        );
        assert!(
            j["ready"].is_boolean() && j["calibrated"].is_boolean(),
            "{j}"
        );
    }
    let status = &v["status"];
    assert_eq!(status["configured"], true, "{v}");
    assert_eq!(status["hash"].as_str().unwrap().len(), 8, "{v}");
    assert!(v["gains"]["joint"].as_f64().unwrap() > 0.0, "{v}");

    let urdf = ur5_urdf();
    let named = json(
        port,
        &[
            "config",
            "show",
            "--json",
            "--urdf",
            urdf.to_str().unwrap(),
            "--base",
            "base_link",
            "--tip",
            "tool0",
        ],
    );
    assert_eq!(named["joint"][0]["name"], "shoulder_pan_joint", "{named}");
    assert_eq!(named["joint"][5]["name"], "wrist_3_joint", "{named}");
    let text = ok(port, &["config", "show"]);
    for needle in [
        "configuration  configured, hash",
        "hard limits",
        "model limits",
        "drive",
        "homing",
        "gains  linear",
    ] {
        assert!(text.contains(needle), "`{needle}` not in {text}");
    }
    sim.stop();
}

#[test]
fn commissioning_is_refused_while_the_drives_are_enabled_with_a_clear_message() {
    let sim = start_sim();
    let port = sim.port();
    let before = shown(port);
    Chasles::on(port, &["config", "set", "hard.q1.upper", "3"])
        .run()
        .fails(
            1,
            &[
                "refused the hard limits",
                "the drives are enabled",
                "chasles estop",
            ],
        );
    Chasles::on(port, &["config", "set", "joint.q2.zero", "5"])
        .run()
        .fails(1, &["refused the joint setup", "latch the e-stop"]);
    let storage = before["status"]["storage"] == true;
    let save = Chasles::on(port, &["config", "save"]).run();
    if storage {
        save.fails(1, &["the drives are enabled", "`chasles estop`"]);
    } else {
        save.fails(1, &["has no configuration storage", "config backup"]);
    }
    // Nothing changed.
    assert_eq!(shown(port), before);
    // A bad key or value is the user's to fix: exit 2, before anything is sent.
    Chasles::on(port, &["config", "set", "joint.q9.zero", "5"])
        .assert_usage_error(&["no joint `q9`", "q1, q2, q3, q4, q5, q6"]);
    Chasles::on(port, &["config", "set", "gains.joint"]).assert_usage_error(&["KEY VALUE"]);
    sim.stop();
}

#[test]
fn a_backup_restored_over_a_changed_configuration_reads_back_identical() {
    let sim = start_sim();
    let port = sim.port();
    let dir = scratch("commissioning-backup");
    let file = dir.join("arm.toml");
    let f = file.to_str().unwrap();
    ok(port, &["estop"]);
    let before = shown(port);
    let out = ok(port, &["config", "backup", f]);
    assert!(out.starts_with(&format!("wrote {f}: 6 joints")), "{out}");
    let text = std::fs::read_to_string(&file).unwrap();
    for needle in [
        "format = 1",
        "board = \"sim\"",
        "firmware = \"chasles-firmware",
        "name = \"q6\"",
        "[joint.hard]",
        "kind = \"direct\"",
    ] {
        assert!(text.contains(needle), "`{needle}` not in {text}");
    }
    // Change every part: hard limits (narrowing the model), model limits, a joint's
    // drive and homing, the gains.
    let out = ok(
        port,
        &[
            "config",
            "set",
            "hard.q3.upper",
            "2",
            "limits.q4.velocity",
            "1",
            "gains.joint",
            "7",
            "joint.q1.kind",
            "absolute_encoder",
            "joint.q1.counts_per_unit",
            "651.8986",
            "joint.q1.counts_per_turn",
            "4096",
            "joint.q1.homing",
            "calibration",
            "hard.q1.lower",
            "-3",
            "hard.q1.upper",
            "3",
        ],
    );
    assert!(out.contains("hard.q3.upper = 2.0 (was 6.2831855)"), "{out}");
    assert!(
        out.contains("joint.q1.kind = absolute_encoder (was direct)"),
        "{out}"
    );
    let changed = shown(port);
    assert_ne!(changed["joint"], before["joint"]);
    assert_ne!(changed["gains"], before["gains"]);
    if before["status"]["storage"] == true {
        let r = ok(port, &["config", "reset", "--yes"]);
        assert!(r.starts_with("factory reset"), "{r}");
    }
    let out = ok(port, &["config", "restore", f]);
    assert!(out.starts_with(&format!("restored {f}: 6 joints")), "{out}");
    let after = shown(port);
    for part in ["format", "home", "gains", "joint"] {
        assert_eq!(
            after[part], before[part],
            "{part} differs after the restore"
        );
    }
    assert_eq!(after["status"]["hash"], before["status"]["hash"]);
    sim.stop();
}

#[test]
fn calibrate_with_yes_sets_the_zero_at_the_reference_pose() {
    let sim = start_sim();
    let port = sim.port();
    // Stdin closed and no --yes: no confirmation, nothing sent (checked below).
    ok(port, &["estop"]);
    ok(
        port,
        &[
            "config",
            "set",
            "hard.q1.lower",
            "-3",
            "hard.q1.upper",
            "3",
            "joint.q1.kind",
            "absolute_encoder",
            "joint.q1.counts_per_unit",
            "651.8986",
            "joint.q1.counts_per_turn",
            "4096",
            "joint.q1.homing",
            "calibration",
            "joint.q1.calibrated",
            "false",
        ],
    );
    let v = json(port, &["config", "show", "--json"]);
    assert_eq!(v["joint"][0]["calibrated"], false, "{v}");
    assert_eq!(v["joint"][0]["ready"], false, "{v}");
    Chasles::on(port, &["calibrate"])
        .run()
        .fails(2, &["no confirmation", "--yes"]);
    // The e-stop released: refused before the user is asked to hold the arm.
    ok(port, &["clear"]);
    Chasles::on(port, &["calibrate", "--yes"])
        .run()
        .fails(1, &["the drives are enabled", "chasles estop"]);
    ok(port, &["estop"]);
    let out = ok(port, &["calibrate", "--pose", "0.5,0,0,0,0,0", "--yes"]);
    // `q1: zero A -> B (raw R at 0.5), calibrated`: R − B is 0.5 rad in counts, modulo
    // the encoder's turn.
    let line = out
        .lines()
        .find(|l| l.starts_with("q1: zero "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.ends_with("calibrated"), "{line}");
    let nums: Vec<i64> = line
        .replace(['(', ')', ','], " ")
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let (zero, raw) = (nums[1], nums[2]);
    assert_eq!((raw - zero - 326).rem_euclid(4096), 0, "{line}");
    let v = json(port, &["config", "show", "--json"]);
    assert_eq!(v["joint"][0]["drive"]["zero"], zero, "{v}");
    assert_eq!(v["joint"][0]["calibrated"], true, "{v}");
    assert_eq!(v["joint"][0]["ready"], true, "{v}");
    // Only absolute encoders are calibrated; a pose outside the limits is refused.
    Chasles::on(port, &["calibrate", "--joint", "q2", "--yes"])
        .assert_usage_error(&["q2 does not have an absolute encoder", "direct"]);
    Chasles::on(port, &["calibrate", "--pose", "4,0,0,0,0,0", "--yes"])
        .assert_usage_error(&["--pose puts q1 at 4, outside its limits -3 .. 3"]);
    // An assumed-pose joint takes its position from the pose the user confirms.
    ok(
        port,
        &[
            "config",
            "set",
            "hard.q3.lower",
            "-3",
            "hard.q3.upper",
            "3",
            "joint.q3.kind",
            "absolute_encoder",
            "joint.q3.counts_per_unit",
            "651.8986",
            "joint.q3.counts_per_turn",
            "4096",
            "joint.q3.homing",
            "assumed_pose",
        ],
    );
    let out = ok(
        port,
        &[
            "calibrate",
            "--assume-pose",
            "--pose",
            "0,0,1.2,0,0,0",
            "--yes",
        ],
    );
    assert!(out.starts_with("q3: assumed at "), "{out}");
    let v = json(port, &["config", "show", "--json"]);
    assert_eq!(v["joint"][2]["assumed"], true, "{v}");
    assert_eq!(v["joint"][0]["assumed"], false, "{v}");
    // A sweep reports the raw range of the encoder joint.
    let out = ok(
        port,
        &["calibrate", "--sweep", "--for", "0.3", "--joint", "q1"],
    );
    assert!(out.starts_with("q1: raw "), "{out}");
    assert!(out.contains("the wrap"), "{out}");
    sim.stop();
}

#[test]
fn a_homing_whose_switch_is_never_found_ends_on_its_fault() {
    let sim = start_sim();
    let port = sim.port();
    Chasles::on(port, &["home"])
        .run()
        .fails(1, &["no joint homes by a limit switch"]);
    ok(port, &["estop"]);
    ok(
        port,
        &[
            "config",
            "set",
            "joint.q2.kind",
            "stepper",
            "joint.q2.counts_per_unit",
            "2546.5",
            "joint.q2.homing",
            "limit_switch",
            "joint.q2.toward_upper",
            "true",
            "joint.q2.switch_position",
            "1",
            "joint.q2.seek_speed",
            "0.2",
            "joint.q2.slow_speed",
            "0.05",
            "joint.q2.backoff",
            "0.05",
            "joint.q2.travel_limit",
            "0.3",
            "joint.q2.timeout_ms",
            "5000",
            "joint.q2.calibrated",
            "false",
        ],
    );
    ok(port, &["clear"]);
    let r = Chasles::on(port, &["home", "--joint", "q2", "--json"]).run();
    let v: Value = serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("{e}: {r:?}"));
    assert_eq!(v["joints"][0]["name"], "q2", "{v}");
    assert_eq!(v["joints"][0]["homed"], false, "{v}");
    assert_eq!(v["fault"], "homing failed on q2", "{v}");
    r.fails(1, &["homing failed on q2", "chasles clear"]);
    Chasles::on(port, &["home", "--joint", "q1"])
        .assert_usage_error(&["q1 does not home by a limit switch"]);
    sim.stop();
}

/// Limits narrowed past where a joint is: the command says so, and the joint stays
/// where it is (the hold does not pull it to the new limit).
#[test]
fn limits_narrowed_past_a_joint_are_named_and_it_stays_where_it_is() {
    let sim = start_sim();
    let port = sim.port();
    let q1 = |port: &str| -> f64 {
        Chasles::on(port, &["state", "--json"]).run().json()["positions"][0]
            .as_f64()
            .unwrap()
    };
    let at = q1(port);
    let upper = format!("{:.3}", at - 0.3);
    let out = ok(port, &["config", "set", "limits.q1.upper", &upper]);
    assert!(
        out.contains(&format!(
            "note: q1 is at {at:.4}, above its upper limit {upper}"
        )),
        "{out}"
    );
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!((q1(port) - at).abs() < 1e-3, "q1 moved from {at}");
    sim.stop();
}

/// The encoder setup an assumed-pose joint `j` (`q2`, `q3`, ...) of the UR5 sim gets.
fn assumed_pose_setup(port: &str, j: &str) {
    let keys: Vec<String> = [
        ("kind", "absolute_encoder"),
        ("counts_per_unit", "651.8986"),
        ("counts_per_turn", "4096"),
        ("homing", "assumed_pose"),
    ]
    .iter()
    .flat_map(|(k, v)| [format!("joint.{j}.{k}"), (*v).to_owned()])
    .chain([
        format!("hard.{j}.lower"),
        "-3".into(),
        format!("hard.{j}.upper"),
        "3".into(),
    ])
    .collect();
    let mut args = vec!["config", "set"];
    args.extend(keys.iter().map(String::as_str));
    ok(port, &args);
}

/// `--assume-pose --joint J` cannot confirm one joint alone (the device takes the pose
/// for every assumed-pose joint): refused naming them, nothing assumed; without it,
/// every one is. A sweep by hand ends when someone releases the e-stop meanwhile.
#[test]
fn an_assumed_pose_is_confirmed_for_all_its_joints_and_a_sweep_ends_if_the_drives_come_on() {
    let sim = start_sim();
    let port = sim.port();
    ok(port, &["estop"]);
    assumed_pose_setup(port, "q2");
    assumed_pose_setup(port, "q3");
    Chasles::on(
        port,
        &[
            "calibrate",
            "--assume-pose",
            "--joint",
            "q2",
            "--pose",
            "0,-0.5,1.2,0,0,0",
            "--yes",
        ],
    )
    .assert_usage_error(&[
        "every assumed-pose joint at once (q2, q3)",
        "leave --joint out",
    ]);
    let v = json(port, &["config", "show", "--json"]);
    assert_eq!(v["joint"][1]["assumed"], false, "{v}");
    let out = ok(
        port,
        &[
            "calibrate",
            "--assume-pose",
            "--pose",
            "0,-0.5,1.2,0,0,0",
            "--yes",
        ],
    );
    assert!(out.contains("q2: assumed at "), "{out}");
    assert!(out.contains("q3: assumed at "), "{out}");
    let v = json(port, &["config", "show", "--json"]);
    assert_eq!(v["joint"][1]["assumed"], true, "{v}");
    assert_eq!(v["joint"][2]["assumed"], true, "{v}");
    // A sweep with the e-stop latched, released from another terminal after 0.5 s
    // (both through the port's broker).
    let (broker, socket) = serve(port, "sweep-broker");
    let socket = format!("unix:{socket}");
    let mut sweep = Chasles::on(
        &socket,
        &["calibrate", "--sweep", "--for", "3", "--joint", "q2"],
    )
    .spawn();
    std::thread::sleep(std::time::Duration::from_millis(500));
    ok(&socket, &["clear"]);
    let r = sweep.wait().code(1);
    assert!(
        r.stderr
            .contains("the drives were enabled during the sweep"),
        "{}",
        r.stderr
    );
    assert!(
        r.elapsed < std::time::Duration::from_secs(2),
        "{:?}",
        r.elapsed
    );
    drop(broker);
    sim.stop();
}
