//! `cargo xtask demo` and `cargo xtask bench-link`: build the host tool and the
//! emulated controller, then hand over to the host library (`chasles demo`, the
//! `latency` example), which starts the emulator, drives it and stops it. The logic
//! lives in `chasles-host`; this only builds and chooses.
//!
//! The emulator is the firmware image under QEMU when QEMU can be had (installed, or
//! installable as root on Debian) and the image builds (`cargo xtask firmware`),
//! else the host simulator `chasles-sim`.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::exec::{build_chasles_release, cargo, run};
use crate::setup;

/// What to run against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Want {
    Auto,
    Qemu,
    Host,
}

fn parse_want(args: &[String]) -> Result<(Want, Vec<String>), String> {
    if args.iter().any(|a| a == "--qemu") && args.iter().any(|a| a == "--host") {
        return Err("give --qemu or --host, not both".into());
    }
    let mut want = Want::Auto;
    let mut rest = Vec::new();
    for a in args {
        match a.as_str() {
            "--qemu" => want = Want::Qemu,
            "--host" => want = Want::Host,
            // `cargo xtask demo -- --plant servo`: the separator is not an option.
            "--" => {}
            _ => rest.push(a.clone()),
        }
    }
    // A physical plant (`--plant torque|servo`) is the host simulator's.
    let physical = rest
        .windows(2)
        .any(|w| w[0] == "--plant" && w[1] != "ideal")
        || rest
            .iter()
            .any(|a| a.starts_with("--plant=") && a != "--plant=ideal");
    if physical {
        if want == Want::Qemu {
            return Err("--plant runs on the host simulator; drop --qemu".into());
        }
        want = Want::Host;
    }
    Ok((want, rest))
}

/// Builds `chasles` and `chasles-sim` (release); their directory.
pub fn build_host_tools(root: &Path) -> Result<PathBuf, String> {
    let mut c = build_chasles_release(root);
    c.args([
        "-p",
        "chasles-firmware",
        "--features",
        "chasles-firmware/sim",
    ]);
    c.args(["--bin", "chasles-sim"]);
    run(c, "building chasles and chasles-sim (release)")?;
    Ok(root.join("target/release"))
}

/// `cargo build --release` of the link benchmark (`host/examples/latency.rs`), into
/// `target/release/examples/latency`.
pub fn build_latency(root: &Path) -> Result<(), String> {
    let mut b = cargo(root);
    b.args([
        "build",
        "--release",
        "-p",
        "chasles-host",
        "--example",
        "latency",
    ]);
    run(b, "building the latency example (release)")
}

/// The QEMU firmware image, built through `cargo xtask firmware`, if QEMU and the
/// cross toolchain can be had; `None` (with the reason) otherwise.
fn qemu_image(root: &Path) -> Result<PathBuf, String> {
    setup::ensure_qemu()?;
    let me = std::env::current_exe().map_err(|e| format!("xtask path: {e}"))?;
    let mut c = Command::new(me);
    c.current_dir(root).arg("firmware");
    run(c, "building the QEMU firmware image (cargo xtask firmware)")?;
    let elf = root.join("target/cross/thumbv7em-none-eabihf/release/chasles-qemu");
    if elf.is_file() {
        Ok(elf)
    } else {
        Err(format!("{} was not built", elf.display()))
    }
}

/// Sets up the emulator choice on `cmd`: `--qemu` with the image, or `--host`.
fn choose(root: &Path, want: Want, bin: &Path, cmd: &mut Command) -> Result<&'static str, String> {
    cmd.env("CHASLES_SIM", bin.join("chasles-sim"));
    if want != Want::Host {
        match qemu_image(root) {
            Ok(elf) => {
                cmd.env("CHASLES_QEMU_ELF", elf).arg("--qemu");
                return Ok("QEMU");
            }
            Err(e) if want == Want::Qemu => return Err(e),
            Err(e) => eprintln!("xtask: no QEMU image ({e}); using the host simulator"),
        }
    }
    cmd.arg("--host");
    Ok("host simulator")
}

/// The arguments of the servo plant's demo whose plot is `docs/demo-servo.svg`.
pub const SERVO_DEMO: [&str; 7] = [
    "--plant",
    "servo",
    "--payload",
    "0.2",
    "--speed-up",
    "2",
    "--json",
];

/// `cargo xtask demo [--qemu|--host] [chasles demo options]`: the bundled UR5 model
/// uploaded to an emulated controller and driven through joint and pose moves;
/// summary on stdout, the run's telemetry in `target/demo/run.{csv,svg,png}`. The
/// other options go to `chasles demo` (`--plant servo --payload 0.2`: the SO-101 on
/// the host simulator's servo plant). `--servo-plot`: the servo plant's demo
/// ([`SERVO_DEMO`]), its plot copied to `docs/demo-servo.svg`.
pub fn demo(root: &Path, args: &[String]) -> Result<(), String> {
    if args.iter().any(|a| a == "--servo-plot") {
        if args.iter().any(|a| a != "--servo-plot" && a != "--") {
            return Err("--servo-plot takes no other option".into());
        }
        let bin = build_host_tools(root)?;
        let mut c = Command::new(bin.join("chasles"));
        c.current_dir(root)
            .env("CHASLES_SIM", bin.join("chasles-sim"))
            .arg("demo")
            .args(SERVO_DEMO)
            .arg("--out")
            .arg(root.join("target/demo-servo"));
        run(c, "chasles demo on the host simulator's servo plant")?;
        let plot = root.join("target/demo-servo/run.svg");
        let docs = root.join("docs/demo-servo.svg");
        std::fs::copy(&plot, &docs)
            .map_err(|e| format!("{} -> {}: {e}", plot.display(), docs.display()))?;
        eprintln!("xtask: wrote {}", docs.display());
        return Ok(());
    }
    let (want, rest) = parse_want(args)?;
    let bin = build_host_tools(root)?;
    let mut c = Command::new(bin.join("chasles"));
    c.current_dir(root).arg("demo");
    let what = choose(root, want, &bin, &mut c)?;
    c.arg("--out").arg(root.join("target/demo")).args(rest);
    run(c, &format!("chasles demo on the {what}"))
}

/// `cargo xtask bench-link [--qemu|--host] [latency args]`: request round trips and
/// telemetry throughput over the pseudo-terminal (host/examples/latency.rs), against
/// the host simulator and, when it can be had, QEMU.
pub fn bench_link(root: &Path, args: &[String]) -> Result<(), String> {
    let (want, rest) = parse_want(args)?;
    let bin = build_host_tools(root)?;
    build_latency(root)?;
    let latency = || {
        let mut c = Command::new(root.join("target/release/examples/latency"));
        c.current_dir(root)
            .env("CHASLES_SIM", bin.join("chasles-sim"));
        c
    };
    if want != Want::Qemu {
        let mut c = latency();
        c.arg("--host").args(&rest);
        run(c, "link benchmark on the host simulator")?;
    }
    if want != Want::Host {
        match qemu_image(root) {
            Ok(elf) => {
                let mut c = latency();
                c.env("CHASLES_QEMU_ELF", elf).arg("--qemu").args(&rest);
                run(c, "link benchmark on QEMU")?;
            }
            Err(e) if want == Want::Qemu => return Err(e),
            Err(e) => eprintln!("xtask: no QEMU image ({e}); QEMU not benchmarked"),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| (*s).to_string()).collect()
    }

    #[test]
    fn a_physical_plant_runs_on_the_host_simulator_and_its_options_pass_through() {
        let (want, rest) = parse_want(&strings(&["--plant", "servo", "--payload", "0.2"])).unwrap();
        assert!(want == Want::Host);
        assert_eq!(rest, strings(&["--plant", "servo", "--payload", "0.2"]));
        let (want, _) = parse_want(&strings(&["--plant", "ideal"])).unwrap();
        assert!(want == Want::Auto);
        let (want, rest) = parse_want(&strings(&["--", "--plant=torque"])).unwrap();
        assert!(want == Want::Host);
        assert_eq!(rest, strings(&["--plant=torque"]));
        let e = parse_want(&strings(&["--qemu", "--plant", "servo"])).unwrap_err();
        assert!(e.contains("drop --qemu"), "{e}");
    }
}
