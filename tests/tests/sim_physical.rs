//! The host simulator on its physical plant (`--plant torque`), through the host
//! library's launcher ([`EmulatorOptions::plant`]) and the CLI: simulated time in
//! lockstep keeps every telemetry frame of a 1 kHz recording on a loaded machine, and
//! the plant's options are checked as usage errors.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions, PlantKind, SimPlant};
use chasles_tests::cli_harness::{scratch, sim_bin, Chasles};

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
        .fails(2, &["servo"]);
}
