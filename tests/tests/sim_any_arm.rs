//! `chasles sim --urdf`: the simulator runs any arm of 1 to 8 joints. For each of five
//! real arms (UR5, Panda, Kinova Jaco 2, SO-101, xArm 7, vendored in `tests/data/arms/`):
//! the simulator starts on the URDF, `model upload` of the same file succeeds,
//! `state --json` reports the arm's joints, and a small joint move is reached. Then
//! the physical drives (`--raw-offsets`, `--reversed`, `--steppers`, `--truth`), the
//! device configuration the host writes, and the MoveIt position limits.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use chasles_tests::cli_harness::{numbers, scratch, Chasles};
use chasles_wire::{DeviceConfig, DriveKind, HomingMethod};
use serde_json::Value;

/// A vendored test arm.
struct Arm {
    file: &'static str,
    base: &'static str,
    tip: &'static str,
    dof: usize,
}

const ARMS: [Arm; 5] = [
    Arm {
        file: "ur5.urdf",
        base: "base_link",
        tip: "tool0",
        dof: 6,
    },
    Arm {
        file: "panda.urdf",
        base: "panda_link0",
        tip: "panda_hand_tcp",
        dof: 7,
    },
    Arm {
        file: "kinova.urdf",
        base: "base",
        tip: "j2s6s200_end_effector",
        dof: 6,
    },
    Arm {
        file: "so101.urdf",
        base: "base_link",
        tip: "gripper_frame_link",
        dof: 5,
    },
    Arm {
        file: "xarm7.urdf",
        base: "link_base",
        tip: "link_eef",
        dof: 7,
    },
];

fn arm_path(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/arms")
        .join(file)
}

fn chain_args(a: &Arm) -> Vec<String> {
    vec![
        "--urdf".into(),
        arm_path(a.file).display().to_string(),
        "--base".into(),
        a.base.into(),
        "--tip".into(),
        a.tip.into(),
    ]
}

/// `chasles sim <args>` in the background, and the port it printed.
fn sim(args: &[String]) -> (chasles_testkit::cli::Background, String) {
    let mut v = vec!["sim".to_string()];
    v.extend(args.iter().cloned());
    let mut bg = Chasles::new(&v).spawn();
    let port = bg.first_line();
    assert!(port.starts_with("/dev/"), "chasles {v:?} printed {port:?}");
    (bg, port)
}

fn state(port: &str) -> Value {
    Chasles::on(port, &["state", "--json"]).run().json()
}

#[test]
fn five_real_arms_run_upload_report_and_move() {
    for a in &ARMS {
        let chain = chain_args(a);
        let (bg, port) = sim(&chain);
        let s = state(&port);
        let q0 = numbers(&s["positions"]);
        assert_eq!(q0.len(), a.dof, "{}: {s}", a.file);
        let info = Chasles::on(&port, &["info", "--json"]).run().json();
        assert_eq!(info["dof"].as_u64(), Some(a.dof as u64), "{}", a.file);
        // The same URDF uploads (the model equals the hard limits: nothing widens).
        let mut up: Vec<String> = vec!["model".into(), "upload".into()];
        up.extend(chain.iter().cloned());
        up.extend(["--port".into(), port.clone(), "--json".into()]);
        let r = Chasles::new(&up).run().json();
        assert_eq!(r["uploaded"], true, "{}: {r}", a.file);
        assert_eq!(r["dof"].as_u64(), Some(a.dof as u64));
        // A small move of every joint from where the arm starts, toward the middle of
        // its range (the Panda's q6 starts 0.0175 rad above its lower limit).
        let show = Chasles::on(&port, &["model", "show", "--json"])
            .run()
            .json();
        let target: Vec<String> = q0
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let l = &show["limits"][i];
                let (lo, hi) = (
                    l["lower"].as_f64().unwrap_or(f64::NEG_INFINITY),
                    l["upper"].as_f64().unwrap_or(f64::INFINITY),
                );
                let mid = if lo.is_finite() && hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    0.0
                };
                format!("{}", q + if mid < *q { -0.05 } else { 0.05 })
            })
            .collect();
        let mut mv: Vec<String> = vec!["move".into(), "joints".into()];
        mv.extend(target.iter().cloned());
        mv.extend(["--port".into(), port.clone(), "--json".into()]);
        let m = Chasles::new(&mv).run().json();
        assert_eq!(m["reached"], true, "{}: {m}", a.file);
        let q = numbers(&state(&port)["positions"]);
        for (i, (got, want)) in q.iter().zip(&target).enumerate() {
            let want: f64 = want.parse().unwrap();
            assert!(
                (got - want).abs() < 2e-3,
                "{} q{}: at {got}, target {want}",
                a.file,
                i + 1
            );
        }
        drop(bg);
    }
}

/// The configuration `chasles sim --urdf` writes, as `chasles-sim` reads it: built by
/// the host library from the same URDF the test uploads.
fn config_of(a: &Arm, drives: &chasles_host::emulator::SimDrives) -> DeviceConfig {
    let arm = chasles_host::urdf::load_chain(&arm_path(a.file), a.base, a.tip).unwrap();
    let model = chasles_host::client::model_from_chain(&arm.chain).unwrap();
    chasles_host::emulator::sim_arm_config(&model, &[], drives).unwrap()
}

#[test]
fn the_hosts_default_gains_are_the_firmwares() {
    assert_eq!(
        chasles_host::emulator::FIRMWARE_DEFAULT_GAINS,
        chasles_firmware::Config::default().gains
    );
    assert_eq!(
        chasles_host::emulator::NOMINAL_STEPS_PER_RAD,
        chasles_firmware::board::sim_drives::NOMINAL_STEPS_PER_RAD
    );
    assert_eq!(
        chasles_host::emulator::ENCODER_COUNTS,
        chasles_firmware::board::sim_drives::ENCODER_COUNTS
    );
    assert_eq!(
        chasles_host::emulator::default_switch(-1.0, 3.0),
        chasles_firmware::board::sim::default_switch(-1.0, 3.0)
    );
}

#[test]
fn the_configuration_holds_the_urdfs_hard_limits_and_the_nominal_hardware() {
    let so101 = &ARMS[3];
    let mut drives = chasles_host::emulator::SimDrives::default();
    let ideal = config_of(so101, &drives);
    assert_eq!(ideal.hard_limits, ideal.model.limits);
    assert!((ideal.hard_limits[0].upper - 1.91986).abs() < 1e-6);
    assert_eq!(ideal.hard_limits[0].acceleration, 10.0);
    assert_eq!(ideal.hard_limits[0].jerk, 100.0);
    assert!(ideal
        .joints
        .iter()
        .all(|j| j.drive.kind == DriveKind::Direct));
    drives.steppers = vec![2];
    drives.seed = Some(3);
    let c = config_of(so101, &drives);
    for (i, j) in c.joints.iter().enumerate() {
        if i == 1 {
            assert_eq!(j.drive.kind, DriveKind::Stepper);
            assert_eq!(j.homing.method, HomingMethod::LimitSwitch);
            let l = c.hard_limits[1];
            let range = l.upper - l.lower;
            assert!((j.homing.switch_position - (l.upper - 0.05 * range)).abs() < 1e-6);
            assert!((j.homing.seek_speed - 0.05 * l.velocity).abs() < 1e-6);
            assert!((j.homing.slow_speed - 0.01 * l.velocity).abs() < 1e-6);
            assert!((j.homing.travel_limit - (range + 0.2)).abs() < 1e-5);
            assert_eq!(j.homing.timeout_ms, 60_000);
        } else {
            assert_eq!(j.drive.kind, DriveKind::AbsoluteEncoder);
            assert_eq!((j.drive.zero, j.drive.counts_per_turn), (2048, 4096));
            assert!(!j.drive.reversed);
            assert_eq!(j.homing.method, HomingMethod::Calibration);
        }
        assert!(!j.calibrated);
    }
    // The record chasles-sim reads round-trips.
    let mut buf = [0u8; chasles_wire::MAX_CONFIG_RECORD];
    let bytes = c.encode(&mut buf).unwrap();
    assert_eq!(DeviceConfig::decode(bytes).unwrap(), c);
    // The UR5's ±2π joints cannot be absolute encoders.
    let e = chasles_host::emulator::sim_arm_config(
        &chasles_host::client::model_from_chain(
            &chasles_host::urdf::load_chain(&arm_path("ur5.urdf"), "base_link", "tool0")
                .unwrap()
                .chain,
        )
        .unwrap(),
        &[],
        &drives,
    )
    .unwrap_err();
    assert!(e.to_string().contains("joint 1's range"), "{e}");
}

/// Reads the truth CSV until it has a line at or after `t_min` seconds; its last line.
fn truth_after(path: &std::path::Path, t_min: f64) -> Vec<f64> {
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        if let Some(last) = text.lines().skip(1).last() {
            let v: Vec<f64> = last.split(',').map(|x| x.parse().unwrap()).collect();
            if v[0] >= t_min {
                return v[1..].to_vec();
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no truth line after {t_min} s in {}: {text}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn the_true_positions_are_logged_and_follow_an_ideal_arm() {
    let d = scratch("sim-any-arm-truth");
    let truth = d.join("truth.csv");
    let mut args = chain_args(&ARMS[3]);
    args.extend(["--truth".into(), truth.display().to_string()]);
    let (bg, port) = sim(&args);
    let header = std::fs::read_to_string(&truth).unwrap();
    assert!(header.starts_with("t,q1,q2,q3,q4,q5\n"), "{header}");
    assert_eq!(numbers(&state(&port)["positions"]), vec![0.0; 5]);
    let mut mv = vec!["move", "joints", "0.2", "-0.3", "0.1", "0.4", "-0.2"];
    mv.extend(["--port", &port, "--json"]);
    let m = Chasles::new(&mv).run().json();
    assert_eq!(m["reached"], true, "{m}");
    let s = state(&port);
    let fw = numbers(&s["positions"]);
    let q_true = truth_after(&truth, s["time_s"].as_f64().unwrap());
    for (i, (f, q)) in fw.iter().zip(&q_true).enumerate() {
        assert!((f - q).abs() < 1e-4, "q{}: firmware {f}, true {q}", i + 1);
    }
    drop(bg);
    // Flushed line by line: every line is complete after the simulator is gone.
    let text = std::fs::read_to_string(&truth).unwrap();
    assert!(text.lines().count() > 10);
    assert!(text.lines().skip(1).all(|l| l.split(',').count() == 6));
}

#[test]
fn a_firmware_on_unknown_drives_must_be_calibrated_and_moves_the_arm_as_a_real_one() {
    use chasles_host::client::Client;
    use chasles_wire::{Command, Fault, Reply};
    let d = scratch("sim-any-arm-physical");
    let truth = d.join("truth.csv");
    let mut args = chain_args(&ARMS[3]);
    // Encoders whose zeros are not the nominal 2048, joint 2 counting backwards.
    args.extend([
        "--raw-offsets".into(),
        "100,4000,2048,17,3000".into(),
        "--reversed".into(),
        "2".into(),
        "--truth".into(),
        truth.display().to_string(),
    ]);
    let (bg, port) = sim(&args);
    assert_eq!(truth_after(&truth, 0.05), vec![0.0; 5]);
    {
        let mut c = Client::connect(&port).expect("connects");
        // Nothing is calibrated: no joint is ready, and the raw counts are the truth's.
        assert_eq!(c.state().unwrap().ready, 0);
        match c.request(Command::GetRaw).unwrap() {
            Reply::Raw { counts } => assert_eq!(counts.as_slice(), &[100, 4000, 2048, 17, 3000]),
            r => panic!("{r:?}"),
        }
        // Calibrate at the reference pose (the true zero), drives disabled.
        c.request(Command::EStop).unwrap();
        for joint in 0..5 {
            c.request(Command::CalibrateZero {
                joint,
                position: 0.0,
            })
            .unwrap_or_else(|e| panic!("CalibrateZero {joint}: {e}"));
        }
        c.request(Command::ClearFault {
            fault: Fault::EStop,
        })
        .unwrap();
        // The new zeros are read from the next tick on.
        let start = Instant::now();
        loop {
            let s = c.state().unwrap();
            let at_zero = s.positions.iter().all(|q| q.abs() < 2e-3);
            if s.ready == 0b11111 && at_zero {
                break;
            }
            assert!(
                start.elapsed() < Duration::from_secs(2),
                "not ready at the reference pose: {s:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let mut mv = vec!["move", "joints", "0.2", "-0.3", "0.1", "0.4", "-0.2"];
    mv.extend(["--port", &port, "--json"]);
    let m = Chasles::new(&mv).run().json();
    assert_eq!(m["reached"], true, "{m}");
    let s = state(&port);
    let q_true = truth_after(&truth, s["time_s"].as_f64().unwrap());
    // The firmware thinks joint 2 counts forwards: the true joint went the other way.
    let want = [0.2, 0.3, 0.1, 0.4, -0.2];
    for (i, (t, w)) in q_true.iter().zip(want).enumerate() {
        assert!((t - w).abs() < 3e-3, "q{}: true {t}, expected {w}", i + 1);
    }
    drop(bg);
}

#[test]
fn bad_drive_options_are_usage_errors() {
    let so101 = &ARMS[3];
    let with = |extra: &[&str]| {
        let mut v = vec!["sim".to_string()];
        v.extend(chain_args(so101));
        v.extend(extra.iter().map(|s| s.to_string()));
        Chasles::new(&v).run()
    };
    with(&["--steppers", "9"]).fails(2, &["--steppers names joint 9", "1 to 5"]);
    with(&["--raw-offsets", "1,2"]).fails(2, &["--raw-offsets has 2 values for 5 joints"]);
    with(&["--raw-offsets", "1,2,3,4,5000"]).fails(2, &["joint 5 offset 5000", "0..4095"]);
    with(&["--steppers", "1", "--switches", "1,2"])
        .fails(2, &["--switches has 2 values for 1 steppers"]);
    let mut v = vec!["sim".to_string()];
    v.extend(chain_args(&ARMS[0]));
    v.extend(["--seed".into(), "4".into()]);
    Chasles::new(&v)
        .run()
        .fails(2, &["joint 1's range", "--steppers 1"]);
}

#[test]
fn moveit_position_limits_narrow_the_uploaded_model() {
    let d = scratch("sim-any-arm-position-limits");
    let yaml = d.join("joint_limits.yaml");
    std::fs::write(
        &yaml,
        "joint_limits:\n  elbow_joint:\n    has_position_limits: true\n    min_position: -1.0\n    max_position: 2.0\n",
    )
    .unwrap();
    let ur5 = &ARMS[0];
    let (bg, port) = sim(&chain_args(ur5));
    let mut up: Vec<String> = vec!["model".into(), "upload".into()];
    up.extend(chain_args(ur5));
    up.extend([
        "--joint-limits".into(),
        yaml.display().to_string(),
        "--port".into(),
        port.clone(),
    ]);
    Chasles::new(&up).run().ok();
    let show = Chasles::on(&port, &["model", "show", "--json"])
        .run()
        .json();
    let l = &show["limits"][2];
    assert_eq!(l["lower"].as_f64(), Some(-1.0), "{show}");
    assert_eq!(l["upper"].as_f64(), Some(2.0), "{show}");
    // A move past the narrowed limit is refused.
    Chasles::on(&port, &["move", "joints", "0", "0", "2.5", "0", "0", "0"])
        .run()
        .fails(1, &["q3", "outside its limits"]);
    drop(bg);
}
