//! The host simulator on its physical plants (`--plant torque`, `--plant servo`),
//! through the host library's launcher ([`EmulatorOptions::plant`]) and the CLI:
//! simulated time in lockstep keeps every telemetry frame of a 1 kHz recording on a
//! loaded machine; the demo runs the SO-101 with a payload on STS3215 servos behind
//! the firmware's Feetech driver; a servo that stops answering and a brown-out of the
//! servos end in the faults they must; and the plants' options are checked as usage
//! errors.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions, PlantKind, SimPlant};
use chasles_tests::cli_harness::{scratch, sim_bin, Chasles};
use serde_json::Value;

fn start(plant: SimPlant) -> Emulator {
    let mut o = EmulatorOptions::default();
    o.kind = Some(EmulatorKind::Host);
    o.sim_bin = Some(sim_bin().to_path_buf());
    o.plant = plant;
    Emulator::start(&o).expect("chasles-sim starts")
}

/// Two threads spinning until dropped: a machine busy with something else.
struct Busy {
    stop: Arc<AtomicBool>,
    threads: Vec<std::thread::JoinHandle<u64>>,
}

impl Busy {
    fn new(n: usize) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let threads = (0..n)
            .map(|_| {
                let stop = Arc::clone(&stop);
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(
                            x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1),
                        );
                    }
                    x
                })
            })
            .collect();
        Self { stop, threads }
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// 10 s of telemetry at the control rate (every tick, 1 kHz) from the UR5 on the
/// torque plant while it moves, with two busy loops competing for the machine's
/// cores: not one tick is missing from the recording, and the controller counted no
/// missed tick. (Before lockstep time, a busy host made the simulator skip ticks.)
#[test]
fn a_1khz_recording_on_a_loaded_machine_has_no_gaps() {
    let emu = start(SimPlant {
        kind: PlantKind::Torque,
        ..SimPlant::default()
    });
    let dir = scratch("sim-physical-record");
    let csv = dir.join("rec.csv");
    let busy = Busy::new(2);
    let out = Chasles::on(
        emu.port(),
        &[
            "record",
            "--seconds",
            "10",
            "--period",
            "1",
            "--csv",
            csv.to_str().unwrap(),
            "--joints",
            "0.6,-1.4,1.6,-0.6,1.3,0.6",
            "--json",
        ],
    )
    .within(Duration::from_secs(60))
    .run()
    .json();
    drop(busy);
    eprintln!("{out}");
    let frames = out["frames"].as_u64().unwrap();
    assert!(frames >= 9_000, "{frames} frames in 10 s at 1 kHz: {out}");
    assert_eq!(out["missed"], 0, "{out}");
    assert_eq!(out["gaps"], 0, "{out}");
    assert_eq!(out["telemetry_period_ticks"], 1, "{out}");
    let st = Chasles::on(emu.port(), &["state", "--json"]).run().json();
    let c = &st["counters"];
    assert_eq!(c["loop_overruns"], 0, "{st}");
}

#[test]
fn the_physical_plants_options_are_usage_errors_where_they_do_not_apply() {
    Chasles::new(["sim", "--payload", "1"])
        .run()
        .fails(2, &["--plant"]);
    Chasles::new(["sim", "--plant", "torque", "--brownout", "1"])
        .run()
        .fails(2, &["--brownout 1", "TIME:FRACTION"]);
    Chasles::new([
        "sim",
        "--plant",
        "torque",
        "--obstacle",
        "9:0.5",
        "--for",
        "1",
    ])
    .run()
    .fails(2, &["--obstacle 9:0.5", "1 to 6"]);
    Chasles::new(["sim", "--speed-up", "0", "--for", "1"])
        .run()
        .fails(2, &["--speed-up 0"]);
    Chasles::new(["sim", "--plant", "servo"])
        .run()
        .fails(2, &["--plant servo", "--urdf"]);
    Chasles::new(["sim", "--plant", "stepper"])
        .run()
        .fails(2, &["stepper"]);
    Chasles::new(["sim", "--plant", "torque", "--unplug", "2:1"])
        .run()
        .fails(2, &["--unplug", "--plant servo"]);
    let mut servo = vec!["sim".to_string()];
    servo.extend(so101());
    servo.extend(["--plant".into(), "servo".into()]);
    let with = |extra: &[&str]| {
        let mut v = servo.clone();
        v.extend(extra.iter().map(|s| (*s).to_string()));
        v
    };
    Chasles::new(with(&["--encoder-noise", "0.001"]))
        .run()
        .fails(2, &["--encoder-noise", "--plant torque"]);
    Chasles::new(with(&["--bus-corruption", "2"]))
        .run()
        .fails(2, &["--bus-corruption 2", "0..1"]);
    Chasles::new(with(&["--unplug", "9:1", "--for", "1"]))
        .run()
        .fails(2, &["--unplug 9:1", "1 to 5"]);
    Chasles::new(with(&["--steppers", "1"]))
        .run()
        .fails(2, &["--plant servo", "--steppers"]);
}

/// `--urdf --base --tip` of the SO-101.
fn so101() -> Vec<String> {
    let urdf = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/arms/so101.urdf");
    vec![
        "--urdf".into(),
        urdf.display().to_string(),
        "--base".into(),
        "base_link".into(),
        "--tip".into(),
        "gripper_frame_link".into(),
    ]
}

/// `chasles sim` of the SO-101 on the servo plant with `extra`: the simulator and its
/// port.
fn servo_sim(extra: &[&str]) -> (chasles_testkit::cli::Background, String) {
    let mut v = vec!["sim".to_string()];
    v.extend(so101());
    v.extend(["--plant".into(), "servo".into()]);
    v.extend(extra.iter().map(|s| (*s).to_string()));
    let mut bg = Chasles::new(&v).spawn();
    let port = bg.first_line();
    assert!(port.starts_with("/dev/"), "chasles {v:?} printed {port:?}");
    (bg, port)
}

fn state(port: &str) -> Value {
    Chasles::on(port, &["state", "--json"]).run().json()
}

/// Polls the state until the controller is faulted (or `within` passes).
fn faulted_within(port: &str, within: Duration) -> Value {
    let t0 = std::time::Instant::now();
    loop {
        let s = state(port);
        if s["mode"] == "Faulted" || t0.elapsed() > within {
            return s;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The demo on the servo plant: the SO-101 (its URDF inertias) with 0.2 kg at the
/// tool on five STS3215 models, the firmware's Feetech driver on the emulated 1 Mbaud
/// bus doing one SYNC READ and one SYNC WRITE a tick; twice real time. All six moves
/// are reached; bounds: tracking error `|θ_ref − θ|` at most 0.12 rad (measured 66
/// mrad; the servo's soft position loop lets the shoulder sag 0.1 rad under the
/// payload) and 50 mrad RMS (measured 27), commanded jerk at most 150 rad/s³ over 10
/// ms (the planner's jerk limit is 100; measured 98); no telemetry frame lost at the
/// control rate.
#[test]
fn the_demo_on_the_servo_plant_reaches_every_move_of_the_so101_with_a_payload() {
    let dir = scratch("sim-physical-servo-demo");
    let out = Chasles::new([
        "demo",
        "--plant",
        "servo",
        "--payload",
        "0.2",
        "--speed-up",
        "2",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ])
    .within(Duration::from_secs(240))
    .run()
    .json();
    eprintln!("{out}");
    assert_eq!(out["all_reached"], true, "{out}");
    let steps = out["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 6, "{out}");
    assert_eq!(out["plant"], "servo");
    assert_eq!(out["payload_kg"], 0.2);
    let max = out["tracking_error_max"].as_f64().unwrap();
    let rms = out["tracking_error_rms"].as_f64().unwrap();
    let jerk = out["commanded_jerk_peak"].as_f64().unwrap();
    assert!(max > 1e-3 && max < 0.12, "tracking error max {max} rad");
    assert!(rms < 0.05 && rms <= max, "tracking error RMS {rms} rad");
    assert!(
        jerk > 10.0 && jerk < 150.0,
        "commanded jerk peak {jerk} rad/s³"
    );
    assert!(
        out["tracking_frames"].as_u64().unwrap() > 5_000,
        "telemetry at every tick while following: {out}"
    );
    assert_eq!(out["missed"], 0, "{out}");
    let svg = std::fs::read_to_string(dir.join("run.svg")).unwrap();
    assert!(
        svg.contains("commanded to the drives") && svg.contains("tracking error"),
        "the plot is the tracking plot"
    );
}

/// A servo that stops answering in the middle of a move (joint 3's, from 1.5 s of
/// simulated time): the driver's lost replies become the joint's `SensorFault` and
/// the controller ends faulted on joint 3 (index 2). (How soon: 3 ticks, in
/// firmware/tests/drive_models.rs.)
#[test]
fn an_unplugged_servo_faults_its_joint_with_a_sensor_fault() {
    let (bg, port) = servo_sim(&["--unplug", "3:1.5"]);
    let before = state(&port);
    assert_ne!(before["mode"], "Faulted", "{before}");
    let r = Chasles::on(
        &port,
        &[
            "move",
            "joints",
            "0.3,-0.3,0.5,0.5,0.2",
            "--speed",
            "0.05",
            "--json",
        ],
    )
    .within(Duration::from_secs(60))
    .run();
    drop(r);
    let s = faulted_within(&port, Duration::from_secs(10));
    assert_eq!(s["fault"], "SensorFault { joint: 2 }", "{s}");
    assert!(s["time_s"].as_f64().unwrap() >= 1.5, "{s}");
    drop(bg);
}

/// A brown-out of the servos in the middle of a slow move with 0.2 kg at the tool:
/// from 2 s of simulated time their torque limit register is 10 % of full (0.19
/// N·m), the arm drops under its weight, and the firmware faults with
/// `TrackingError` on a joint that carries it: the shoulder or the elbow (joint 2 or
/// 3, index 1 or 2; which one lags past the bound first depends on where the move
/// is when the supply sags).
#[test]
fn a_servo_brownout_during_a_move_ends_in_a_tracking_error_of_a_carrying_joint() {
    let (bg, port) = servo_sim(&["--payload", "0.2", "--brownout", "2:0.1"]);
    let r = Chasles::on(
        &port,
        &[
            "move",
            "joints",
            "0,-0.6,0.9,0.7,0",
            "--speed",
            "0.05",
            "--accel",
            "0.3",
            "--json",
        ],
    )
    .within(Duration::from_secs(60))
    .run();
    drop(r);
    let s = faulted_within(&port, Duration::from_secs(10));
    assert!(
        s["fault"] == "TrackingError { joint: 1 }" || s["fault"] == "TrackingError { joint: 2 }",
        "{s}"
    );
    assert!(s["time_s"].as_f64().unwrap() >= 2.0, "{s}");
    drop(bg);
}
