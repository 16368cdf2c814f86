//! `cargo xtask flash --board nucleo-f446re`: builds the board's image and flashes it
//! with probe-rs through the Nucleo's on-board ST-LINK.
//!
//! probe-rs is installed with `cargo install probe-rs-tools --locked` when missing
//! (saying so). Without a probe attached, it ends with one line and exit status 1.

use std::path::Path;
use std::process::{Command, Stdio};

use crate::exec::run;
use crate::firmware::{self, Board};

/// The chip name probe-rs knows the Nucleo's MCU by.
pub const CHIP: &str = "STM32F446RETx";

fn probe_rs_present() -> bool {
    Command::new("probe-rs")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn ensure_probe_rs() -> Result<(), String> {
    if probe_rs_present() {
        return Ok(());
    }
    eprintln!(
        "xtask: probe-rs not found: installing it with `cargo install probe-rs-tools --locked` \
         (once; takes a few minutes)"
    );
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.args(["install", "probe-rs-tools", "--locked"]);
    run(c, "cargo install probe-rs-tools --locked")?;
    if probe_rs_present() {
        Ok(())
    } else {
        Err("probe-rs installed but not on PATH (add ~/.cargo/bin to PATH)".into())
    }
}

/// Probes probe-rs can see (its `list` output, one per line), or an error.
fn probes() -> Result<Vec<String>, String> {
    let out = Command::new("probe-rs")
        .arg("list")
        .output()
        .map_err(|e| format!("probe-rs list: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| l.starts_with('['))
        .map(String::from)
        .collect())
}

/// `cargo xtask flash --board nucleo-f446re`.
pub fn flash(root: &Path, args: &[String]) -> Result<(), String> {
    let board = Board::from_args(args)?;
    if board != Board::NucleoF446re {
        return Err(
            "flash needs a real board: `cargo xtask flash --board nucleo-f446re` \
             (the QEMU image runs with `cargo xtask qemu`)"
                .into(),
        );
    }
    ensure_probe_rs()?;
    let found = probes()?;
    if found.is_empty() {
        // One line, exit status 1 (main prints it with the `xtask: error:` prefix).
        return Err(
            "no debug probe found: connect the Nucleo-F446RE's ST-LINK USB port and retry".into(),
        );
    }
    eprintln!("xtask: probe: {}", found.join("; "));
    let elf = firmware::nucleo(root)?;
    let mut c = Command::new("probe-rs");
    c.args(["download", "--chip", CHIP]).arg(&elf);
    run(c, &format!("probe-rs download --chip {CHIP}"))?;
    let mut r = Command::new("probe-rs");
    r.args(["reset", "--chip", CHIP]);
    run(r, "probe-rs reset")?;
    println!(
        "flashed {}: the controller is on the ST-LINK virtual COM port (e.g. /dev/ttyACM0)",
        elf.display()
    );
    Ok(())
}

/// `cargo xtask runner ELF [ARGS]`: the `.cargo/config.toml` runner of the Cortex-M
/// target. Both images share the target triple, so it picks by where the ELF's vector
/// table is linked: at the STM32's flash (`0x0800_0000`) it runs `probe-rs run --chip
/// STM32F446RETx`, otherwise it boots QEMU's mps2-an386 (semihosting on the console).
pub fn runner(args: &[String]) -> Result<(), String> {
    let (elf, rest) = args
        .split_first()
        .ok_or("usage: cargo xtask runner ELF [ARGS]")?;
    let elf = Path::new(elf);
    let mut c = if firmware::vector_table_address(elf)? == 0x0800_0000 {
        ensure_probe_rs()?;
        let mut c = Command::new("probe-rs");
        c.args(["run", "--chip", CHIP]).arg(elf);
        c
    } else {
        crate::setup::ensure_qemu()?;
        firmware::qemu_command(elf)
    };
    c.args(rest);
    run(c, &format!("run {}", elf.display()))
}
