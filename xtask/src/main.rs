//! `cargo xtask <task>`: build, test and demo orchestration for chasles.
//!
//! CI runs `cargo xtask test` and nothing else, so everything a test needs — Debian
//! packages, the Cortex-M cross toolchain, QEMU — is set up from here.

mod cross;
mod crosscheck;
mod crosscheck_bench;
mod demo;
mod exec;
mod firmware;
mod flash;
mod fuzz;
mod performance;
mod python;
mod robustness;
mod setup;
mod tasks;

use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "usage: cargo xtask <task>

tasks:
  demo        the main job: the bundled UR5 arm driven through moves on an emulated
              controller (QEMU, else the host simulator); summary + target/demo/run.svg;
              `demo -- --plant servo --payload 0.2`: the SO-101 on the simulator's
              servo plant; `demo --servo-plot`: that run's plot to docs/demo-servo.svg
  test        every test: host unit/property/CLI tests, the no_std cross build, QEMU,
              the Nucleo-F446RE image and its budget
  nostd       cross-build chasles-core for thumbv7em-none-eabihf (no_std proof)
  crosscheck  chasles fk/ik/dynamics against Pinocchio on real robots' URDFs and 40
              random URDF arms, and `import chasles` the same way (pip packages);
              --bench: Pinocchio's C++ kinematics timed beside chasles' (UR5 URDF)
  pytest      the Python package's tests alone (python/tests, as `test` runs them)
  wheel       the Python package's wheel (python/, maturin) in target/wheels
  bench-python
              `import chasles` batched and single-call kinematics against
              Pinocchio's Python API (pip packages in target/py-venv)
  bench-link  request round trip and telemetry throughput over the pty (sim, QEMU)
  firmware    cross-build the Cortex-M firmware image; print flash/RAM use
              (--board nucleo-f446re: the Nucleo-F446RE image instead of QEMU's)
  flash       flash a board with probe-rs (--board nucleo-f446re)
  runner      cargo's runner for the Cortex-M target: probe-rs or QEMU by the ELF
  qemu        boot the firmware under QEMU (mps2-an386); prints its serial pty
  bench-mcu   instruction counts of the control step under QEMU -icount + self-test
  clippy-firmware
              clippy, warnings denied, on the thumb build of every board
  fuzz        cargo-fuzz targets in fuzz/, each for --seconds N (default 60)
  performance docs/performance.md from the runs that check their figures (image
              budgets, the MCU bench, the demo, the link benchmark)
  robustness  docs/robustness.md from the robustness tests (sim + QEMU, images built
              here) and the last fuzz run (--fuzz-seconds N: fuzz first)
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    let result = match args.first().map(String::as_str) {
        Some("test") => tasks::test(&root, &args[1..]),
        Some("demo") => demo::demo(&root, &args[1..]),
        Some("bench-link") => demo::bench_link(&root, &args[1..]),
        Some("nostd") => tasks::nostd(&root),
        Some("crosscheck") if args.iter().any(|a| a == "--bench") => {
            crosscheck_bench::crosscheck_bench(&root)
        }
        Some("crosscheck") => {
            crosscheck::crosscheck(&root).and_then(|()| python::crosscheck(&root))
        }
        Some("wheel") => python::wheel(&root),
        Some("pytest") => python::pytest(&root),
        Some("bench-python") => python::bench(&root),
        Some("firmware") => firmware::firmware(&root, &args[1..]),
        Some("clippy-firmware") => firmware::clippy(&root),
        Some("flash") => flash::flash(&root, &args[1..]),
        Some("runner") => flash::runner(&args[1..]),
        Some("qemu") => firmware::qemu(&root),
        Some("bench-mcu") => firmware::bench_mcu(&root),
        Some("fuzz") => fuzz::fuzz(&root, &args[1..]),
        Some("performance") => performance::performance(&root, &args[1..]),
        Some("robustness") => robustness::robustness(&root, &args[1..]),
        Some("-h" | "--help" | "help") => {
            print!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Some(other) => {
            eprintln!("error: unknown task `{other}`\n\n{USAGE}");
            return ExitCode::from(2);
        }
        None => {
            eprint!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn workspace_root() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    dir.parent().map(PathBuf::from).unwrap_or(dir)
}
