//! The host simulator on its physical plants (`--plant torque|servo|stepper`),
//! through the host library's launcher ([`EmulatorOptions::plant`]) and the CLI:
//! simulated time in lockstep keeps every telemetry frame of a 1 kHz recording on a
//! loaded machine; the demo runs the SO-101 with a payload on STS3215 servos behind
//! the firmware's Feetech driver; a servo that stops answering and a brown-out of the
//! servos end in the faults they must; the SO-101 on steppers behind the firmware's
//! step generator reaches its moves, and an overload past pull-out loses steps, which
//! the driver's encoder check catches and an open-loop arm never sees; and the
//! plants' options are checked as usage errors.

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
        .fails(2, &["--plant stepper", "--urdf"]);
    Chasles::new(["sim", "--plant", "torque", "--stepper-encoder"])
        .run()
        .fails(2, &["--stepper-encoder", "--plant stepper"]);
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
    let mut stepper = vec!["sim".to_string()];
    stepper.extend(so101());
    stepper.extend(["--plant".into(), "stepper".into()]);
    stepper.extend(["--encoder-noise".into(), "0.001".into()]);
    Chasles::new(&stepper)
        .run()
        .fails(2, &["--encoder-noise", "--plant torque"]);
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

/// `chasles sim` of the SO-101 on the stepper plant with `extra`, writing the true
/// joints to `truth`: the simulator and its port.
fn stepper_sim(
    truth: &std::path::Path,
    extra: &[&str],
) -> (chasles_testkit::cli::Background, String) {
    let mut v = vec!["sim".to_string()];
    v.extend(so101());
    v.extend(["--plant".into(), "stepper".into()]);
    v.extend(["--truth".into(), truth.display().to_string()]);
    v.extend(extra.iter().map(|s| (*s).to_string()));
    let mut bg = Chasles::new(&v).spawn();
    let port = bg.first_line();
    assert!(port.starts_with("/dev/"), "chasles {v:?} printed {port:?}");
    (bg, port)
}

/// The truth file's rows: (simulated time s, true joints).
fn truth_rows(path: &std::path::Path) -> Vec<(f64, Vec<f64>)> {
    std::fs::read_to_string(path)
        .expect("the truth file")
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().ok())
                .collect::<Option<_>>()?;
            let (t, q) = v.split_first()?;
            Some((*t, q.to_vec()))
        })
        .collect()
}

/// The true joints at simulated time `t`, interpolated between the truth file's
/// rows (10 ms apart).
fn truth_at(rows: &[(f64, Vec<f64>)], t: f64) -> Vec<f64> {
    let k = rows
        .partition_point(|(ti, _)| *ti < t)
        .clamp(1, rows.len() - 1);
    let ((t0, q0), (t1, q1)) = (&rows[k - 1], &rows[k]);
    let w = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    q0.iter().zip(q1).map(|(a, b)| a + w * (b - a)).collect()
}

/// The largest per-joint distance of `a` from `b`.
fn max_off(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

const STEPPER_TARGET: [f64; 5] = [0.3, -0.6, 0.9, 0.5, 0.2];

fn target_arg() -> String {
    STEPPER_TARGET.map(|x| x.to_string()).join(",")
}

/// A five-joint move of the SO-101 with 0.2 kg at the tool on the stepper plant (NEMA
/// 17s at 10:1 behind the firmware's step generator at 200 kHz), open loop and with
/// encoders, four times real time: reached, and the true joints (the truth file)
/// where the firmware believes them: within 4 mrad of the target (a held rotor lags
/// at most one full step, 3.14 mrad, behind its field; the gravity loads here lag it
/// well under that), no fault.
#[test]
fn a_move_on_the_stepper_plant_is_reached_and_the_true_joints_are_on_target() {
    for extra in [&[][..], &["--stepper-encoder"][..]] {
        let dir = scratch("sim-physical-stepper-move");
        let truth = dir.join("truth.csv");
        let mut args = vec!["--payload", "0.2", "--speed-up", "4"];
        args.extend_from_slice(extra);
        let (bg, port) = stepper_sim(&truth, &args);
        let r = Chasles::on(&port, &["move", "joints", &target_arg(), "--json"])
            .within(Duration::from_secs(60))
            .run()
            .json();
        assert_eq!(r["reached"], true, "{extra:?}: {r}");
        let joint_error = r["joint_error"].as_f64().unwrap();
        std::thread::sleep(Duration::from_millis(300));
        let s = state(&port);
        assert_ne!(s["mode"], "Faulted", "{extra:?}: {s}");
        drop(bg);
        let rows = truth_rows(&truth);
        let (t, q) = rows.last().unwrap();
        let off = max_off(q, &STEPPER_TARGET);
        eprintln!(
            "stepper plant {extra:?}: reached in {} s, joint error (as read) {joint_error:.2e} rad, true joints {:.2} mrad from the target at {t} s",
            r["seconds"], off * 1e3
        );
        assert!(
            off < 4e-3,
            "{extra:?}: true joints {q:?} at {t} s, {off} rad off"
        );
        assert!(joint_error < 2e-3, "{extra:?}: {r}");
    }
}

/// The SO-101 with 0.2 kg held at a pose on steppers with encoders, then a brown-out
/// of the drivers (from 5 s of simulated time, 10 % of the current: 0.45 N·m at the
/// joint, below the ~1 N·m the shoulder and the elbow carry): the rotor slips, the
/// driver's encoder check sees the steps and the encoder part, and the controller
/// faults with `SensorFault` on that joint. Bound: at detection the true joint is at
/// most 19 mrad from where it was held (the check's 2 full steps, one slipped
/// electrical turn of 4, a count; the truth interpolated over its 10 ms rows).
#[test]
fn a_stepper_overload_with_encoders_is_caught_as_lost_steps_within_a_bound() {
    let dir = scratch("sim-physical-stepper-encoder");
    let truth = dir.join("truth.csv");
    let csv = dir.join("rec.csv");
    let (bg, port) = stepper_sim(
        &truth,
        &[
            "--stepper-encoder",
            "--payload",
            "0.2",
            "--brownout",
            "5:0.1",
            "--speed-up",
            "2",
        ],
    );
    let r = Chasles::on(&port, &["move", "joints", &target_arg(), "--json"])
        .within(Duration::from_secs(60))
        .run()
        .json();
    assert_eq!(r["reached"], true, "{r}");
    let held = state(&port);
    let t_held = held["time_s"].as_f64().unwrap();
    assert!(t_held < 4.5, "the move took until {t_held} s: {held}");
    let q_held: Vec<f64> = held["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let rec = Chasles::on(
        &port,
        &[
            "record",
            "--seconds",
            "6",
            "--period",
            "1",
            "--csv",
            csv.to_str().unwrap(),
            "--json",
        ],
    )
    .within(Duration::from_secs(30))
    .run();
    drop(rec);
    let s = faulted_within(&port, Duration::from_secs(10));
    drop(bg);
    let fault = s["fault"].as_str().unwrap_or_default().to_owned();
    assert!(
        fault == "SensorFault { joint: 1 }" || fault == "SensorFault { joint: 2 }",
        "{s}"
    );
    let j: usize = if fault.contains("joint: 1") { 1 } else { 2 };
    // The first faulted frame: its tick is the detection's.
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (ti, mi) = (
        head.iter().position(|h| *h == "tick").unwrap(),
        head.iter().position(|h| *h == "mode").unwrap(),
    );
    let tick: f64 = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .find(|c| c[mi] == "Faulted")
        .map(|c| c[ti].parse().unwrap())
        .expect("a faulted frame in the recording");
    let t_fault = tick / 1000.0;
    assert!((5.0..5.5).contains(&t_fault), "detected at {t_fault} s");
    let rows = truth_rows(&truth);
    let at = truth_at(&rows, t_fault);
    let err = (at[j] - q_held[j]).abs();
    let full_step = std::f64::consts::TAU / 2000.0;
    let bound = 6.0 * full_step + std::f64::consts::TAU / 40_000.0;
    // And the joint went on falling after it: steps were lost, not a reading glitch.
    let later = truth_at(&rows, t_fault + 0.5);
    eprintln!(
        "stepper overload with encoders: {fault} at {t_fault:.3} s (brown-out at 5 s), joint {} {:.2} mrad from where it was held at detection (bound {:.1}), {:.0} mrad 0.5 s later",
        j + 1,
        err * 1e3,
        bound * 1e3,
        (later[j] - q_held[j]).abs() * 1e3
    );
    assert!(err <= bound, "error at detection {err} rad > {bound}");
    assert!(err > 2.0 * full_step * 0.5, "{err}");
}

/// The same overload without encoders, during the move this time (from 1 s): the
/// driver reads its own step count, so the move "reaches" its target and nothing is
/// faulted, while the true joints (the truth file) have fallen away from it: the
/// steps were lost unseen, the hazard an encoder removes.
#[test]
fn an_open_loop_stepper_overload_reaches_its_target_while_the_true_joints_are_off() {
    let dir = scratch("sim-physical-stepper-blind");
    let truth = dir.join("truth.csv");
    let (bg, port) = stepper_sim(
        &truth,
        &["--payload", "0.2", "--brownout", "1:0.1", "--speed-up", "4"],
    );
    let r = Chasles::on(&port, &["move", "joints", &target_arg(), "--json"])
        .within(Duration::from_secs(60))
        .run()
        .json();
    assert_eq!(r["reached"], true, "{r}");
    std::thread::sleep(Duration::from_millis(300));
    let s = state(&port);
    assert_ne!(s["mode"], "Faulted", "{s}");
    let believed: Vec<f64> = s["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    drop(bg);
    assert!(max_off(&believed, &STEPPER_TARGET) < 2e-3, "{s}");
    let rows = truth_rows(&truth);
    let (t, q) = rows.last().unwrap();
    let off = max_off(q, &STEPPER_TARGET);
    eprintln!(
        "open-loop stepper overload: move reached, no fault, the firmware reads {believed:?}; the true joints at {t} s are {q:?}, {off:.3} rad off"
    );
    assert!(off > 0.1, "true joints {q:?}, {off} rad off the target");
}

/// The demo's six moves of the SO-101 with 0.2 kg on the stepper plant (open loop: the
/// firmware reads its step counts, so the tracking figures are the step generator's
/// against the plan), four times real time: all reached, the tracking error at most
/// 2 mrad (measured 0.59; a microstep is 0.39 mrad), no frame lost.
#[test]
fn the_demo_on_the_stepper_plant_reaches_every_move() {
    let dir = scratch("sim-physical-stepper-demo");
    let out = Chasles::new([
        "demo",
        "--plant",
        "stepper",
        "--payload",
        "0.2",
        "--speed-up",
        "4",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ])
    .within(Duration::from_secs(120))
    .run()
    .json();
    eprintln!("{out}");
    assert_eq!(out["all_reached"], true, "{out}");
    assert_eq!(out["plant"], "stepper");
    assert_eq!(out["steps"].as_array().unwrap().len(), 6, "{out}");
    let max = out["tracking_error_max"].as_f64().unwrap();
    assert!(max > 0.0 && max < 2e-3, "tracking error max {max} rad");
    assert_eq!(out["missed"], 0, "{out}");
}
