//! A new user's first hour, with the tool alone and no source edits: an SO-101 from its
//! URDF on the simulator with an empty flash file, encoders whose zeros and directions
//! the firmware does not know (two of them across the raw wrap) and a stepper with a
//! home switch. Unconfigured, then commissioned (directions), calibrated at the zero
//! pose, saved, homed, moving: the TRUE joints (`--truth`) land on the targets within
//! one encoder count. After a SIGKILL and a restart on the same flash the calibration
//! is still there and only the stepper must be homed again.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use chasles_tests::cli_harness::{scratch, serve, Chasles};
use serde_json::Value;

/// One encoder count of a 4096-count servo (rad).
const COUNT: f64 = std::f64::consts::TAU / 4096.0;

fn so101() -> Vec<String> {
    let urdf = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/arms/so101.urdf");
    vec![
        "--urdf".into(),
        urdf.display().to_string(),
        "--base".into(),
        "base_link".into(),
        "--tip".into(),
        "gripper_frame_link".into(),
    ]
}

/// `chasles sim` on the SO-101 with hidden drives, the truth log and the flash file.
fn sim(dir: &Path) -> (chasles_testkit::cli::Background, String) {
    let mut v = vec!["sim".to_string()];
    v.extend(so101());
    v.extend(
        [
            "--raw-offsets",
            "4000,100,2048,3990,700",
            "--reversed",
            "2,4",
            "--steppers",
            "5",
        ]
        .map(String::from),
    );
    v.extend([
        "--truth".into(),
        dir.join("truth.csv").display().to_string(),
        "--flash".into(),
        dir.join("flash.bin").display().to_string(),
    ]);
    let mut bg = Chasles::new(&v).spawn();
    let port = bg.first_line();
    assert!(port.starts_with("/dev/"), "chasles {v:?} printed {port:?}");
    (bg, port)
}

fn on(port: &str, args: &[&str]) -> String {
    Chasles::on(port, args).run().ok()
}

fn named(port: &str, args: &[&str]) -> String {
    let mut v: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    v.extend(so101());
    v.extend(["--port".into(), port.into()]);
    Chasles::new(&v).run().ok()
}

fn state(port: &str) -> Value {
    Chasles::on(port, &["state", "--json"]).run().json()
}

/// The true joint positions of the last line logged at or after `t_min` s.
fn truth_after(path: &Path, t_min: f64) -> Vec<f64> {
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        if let Some(last) = text.lines().skip(1).last() {
            let v: Vec<f64> = last.split(',').filter_map(|x| x.parse().ok()).collect();
            if v.first().is_some_and(|t| *t >= t_min) {
                return v[1..].to_vec();
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "no truth after {t_min} s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn lands(port: &str, dir: &Path, target: &[f64]) {
    let q: Vec<String> = target.iter().map(f64::to_string).collect();
    let mut args = vec!["move", "joints"];
    args.extend(q.iter().map(String::as_str));
    args.push("--json");
    let m = Chasles::on(port, &args).run().json();
    assert_eq!(m["reached"], true, "{m}");
    let t = state(port)["time_s"].as_f64().unwrap();
    let truth = truth_after(&dir.join("truth.csv"), t + 0.02);
    for (i, (got, want)) in truth.iter().zip(target).enumerate() {
        assert!(
            (got - want).abs() <= COUNT,
            "q{}: the true joint is at {got}, the target {want} ({} counts off)",
            i + 1,
            (got - want).abs() / COUNT
        );
    }
}

#[test]
fn from_an_empty_flash_to_a_calibrated_homed_moving_arm_with_the_tool_alone() {
    let dir = scratch("bring-up");
    let (bg, port) = sim(&dir);
    let p = port.as_str();
    // Unconfigured: every motion is refused, with what to do.
    Chasles::on(p, &["move", "joints", "0.3,0,0,0,0"])
        .run()
        .fails(1, &["not configured", "chasles config"]);
    // The operator saw joints 2 and 4 move against their commands: their directions.
    named(
        p,
        &[
            "config",
            "set",
            "joint.shoulder_lift.reversed",
            "true",
            "joint.wrist_flex.reversed",
            "true",
        ],
    );
    // The arm held at its zero pose (the simulated arm starts there): calibrate.
    let cal = named(p, &["calibrate", "--pose", "zero", "--yes"]);
    assert!(cal.contains("shoulder_pan: zero 2048 -> 4000"), "{cal}");
    assert!(cal.contains("wrist_flex: zero 2048 -> 3990"), "{cal}");
    let saved = on(p, &["config", "save"]);
    assert!(saved.contains("saved the configuration"), "{saved}");
    // Four encoders ready, the stepper not: moves are refused naming it.
    assert_eq!(
        state(p)["ready"],
        serde_json::json!([true, true, true, true, false])
    );
    Chasles::on(p, &["move", "joints", "0.3,0,0,0,0"])
        .run()
        .fails(1, &["q5 not homed"]);
    let homed = named(p, &["home"]);
    assert!(homed.contains("wrist_roll: homed"), "{homed}");
    // Joints 1 and 4 cross their raw wrap (zeros 4000 and 3990) on the way.
    lands(p, &dir, &[0.3, -0.5, 0.8, -0.4, 1.2]);
    lands(p, &dir, &[-0.6, 0.4, -0.3, 0.7, -1.0]);

    // A power cut (SIGKILL), then the same flash: calibrated, the stepper to home again.
    let pid = bg.pid();
    // SAFETY: a plain kill(2) of our own child.
    assert_eq!(unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) }, 0);
    drop(bg);
    let (bg, port) = sim(&dir);
    let p = port.as_str();
    let s = state(p);
    assert_eq!(
        s["ready"],
        serde_json::json!([true, true, true, true, false]),
        "{s}"
    );
    named(p, &["home"]);
    lands(p, &dir, &[0.2, 0.3, -0.2, 0.5, 0.8]);
    // Homed again (suspected lost steps), and someone stops it on the way: the stepper
    // keeps its ready bit and its old zero, and the command says the homing did not
    // finish instead of reporting it homed.
    let (broker, socket) = serve(p, "bring-up-broker");
    let socket = format!("unix:{socket}");
    let mut v: Vec<String> = vec!["home".into()];
    v.extend(so101());
    v.extend(["--port".into(), socket.clone()]);
    let mut again = Chasles::new(&v).spawn();
    std::thread::sleep(Duration::from_millis(400));
    on(&socket, &["stop"]);
    let r = again.wait().code(1);
    assert!(
        r.stderr.contains("ended stopped before it finished"),
        "{}",
        r.stderr
    );
    drop(broker);
    drop(bg);
}
