//! The Cortex-M firmware: `cargo xtask firmware [--board nucleo-f446re]` (cross build +
//! flash/RAM report; the Nucleo image's vector table checked at 0x0800_0000),
//! `cargo xtask qemu` (boot it with UART0 on a pseudo-terminal) and
//! `cargo xtask bench-mcu` (instruction counts of the control step under
//! `-icount shift=0`, plus the on-target self-test).
//!
//! The image is built with `-p chasles-firmware --features qemu,paint-stack` alone
//! through [`Cross`], so no host feature (`std`) of a shared dependency can reach it.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::cross::{Cross, TARGET};
use crate::exec::run;
use crate::setup;

/// Flash budget of the QEMU image (text + data): the real board's (the image carries
/// the same controller, trajectory generation and dynamics included).
pub const FLASH_BUDGET: u64 = NUCLEO_FLASH_BUDGET;
/// Static RAM budget (data + bss + stack).
pub const RAM_BUDGET: u64 = 32 * 1024;
/// Stack reserved for the firmware. `bench-mcu` measures the deepest paths of the
/// loop: a tick serving a model upload and a state reply and sending telemetry (about
/// 6.6 KiB), and a tick that re-plans a streamed target from motion (about 5.8 KiB:
/// the request's decode, the command and the plan, written in place into the
/// trajectory the controller follows; it was 12.2 KiB while each frame held a copy of
/// the 1.1 KiB trajectory, with a 20 KiB budget). The last quarter covers the loop's
/// own frame, the exception frames (with FPU context) and the HardFault/panic
/// reporting path: `bench-mcu` fails when a tick takes more than three quarters.
/// (The budget was 12 KiB, half of it for a tick, while the probe missed the tick's
/// own frame and no re-plan was probed.)
pub const STACK_BUDGET: u64 = 16 * 1024;
/// What one controller tick may take of [`STACK_BUDGET`]: three quarters.
pub const TICK_STACK_BUDGET: u64 = STACK_BUDGET / 4 * 3;

/// Flash budget of the Nucleo-F446RE image (text + data): 160 KiB. The STM32F446RE has
/// 512 KiB: sectors 0-5 (256 KiB) are the image's, sectors 6-7 the configuration store;
/// the 96 KiB left of the image's part is for what the arm's application adds. (The
/// budget was 128 KiB until the streaming mode and the Feetech bus's lost-reply
/// tolerance took the image past it.)
pub const NUCLEO_FLASH_BUDGET: u64 = 160 * 1024;
/// Static RAM budget of the Nucleo-F446RE image (data + bss + stack).
pub const NUCLEO_RAM_BUDGET: u64 = 32 * 1024;

/// A firmware board the xtask builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Board {
    /// QEMU's mps2-an386 (the default).
    Qemu,
    /// ST's Nucleo-F446RE.
    NucleoF446re,
}

impl Board {
    /// `--board NAME` from the arguments (default QEMU).
    pub fn from_args(args: &[String]) -> Result<Self, String> {
        let mut board = Self::Qemu;
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let name = match a.as_str() {
                "--board" => it.next().ok_or("--board needs a name")?.as_str(),
                other => match other.strip_prefix("--board=") {
                    Some(n) => n,
                    None => return Err(format!("unknown argument `{other}`")),
                },
            };
            board = match name {
                "qemu" | "mps2-an386" => Self::Qemu,
                "nucleo-f446re" => Self::NucleoF446re,
                other => {
                    return Err(format!(
                        "unknown board `{other}` (known: qemu, nucleo-f446re)"
                    ))
                }
            };
        }
        Ok(board)
    }

    /// The budgets: (flash, static RAM).
    pub fn budgets(self) -> (u64, u64) {
        match self {
            Self::Qemu => (FLASH_BUDGET, RAM_BUDGET),
            Self::NucleoF446re => (NUCLEO_FLASH_BUDGET, NUCLEO_RAM_BUDGET),
        }
    }
}

/// Cross-builds the Nucleo-F446RE image (release, stack painted at reset); its path.
pub fn build_nucleo(root: &Path, features: &str) -> Result<PathBuf, String> {
    let board = format!("Nucleo-F446RE, features {features}");
    let elf =
        cross_build(root, features, &["--bin", "chasles-nucleo"], &board)?.join("chasles-nucleo");
    if !elf.is_file() {
        return Err(format!("{} was not built", elf.display()));
    }
    Ok(elf)
}

/// Cross-builds `bins` (cargo's `--bin NAME` or `--bins`) of the firmware with
/// `features`, release, saying it is for `board`; the directory of the images.
fn cross_build(root: &Path, features: &str, bins: &[&str], board: &str) -> Result<PathBuf, String> {
    let cross = Cross::detect(root)?;
    let mut c = cross.cargo("build");
    c.args([
        "--release",
        "-p",
        "chasles-firmware",
        "--features",
        features,
    ]);
    c.args(bins);
    run(
        c,
        &format!(
            "firmware image for {TARGET} ({board}; {})",
            cross.describe()
        ),
    )?;
    Ok(cross.target_dir().join(TARGET).join("release"))
}

/// Clippy, warnings denied, on the thumb build of every board's feature set (the
/// boards' modules and binaries compile only there).
pub fn clippy(root: &Path) -> Result<(), String> {
    let cross = Cross::detect(root)?;
    for (features, bins) in [
        ("qemu", "--bins"),
        ("nucleo-f446re", "--bin=chasles-nucleo"),
        ("nucleo-f446re,feetech", "--bin=chasles-nucleo"),
    ] {
        let mut c = cross.clippy()?;
        c.args([
            "--release",
            "-p",
            "chasles-firmware",
            "--features",
            features,
            bins,
        ]);
        run(
            c,
            &format!("clippy -D warnings, firmware for {TARGET} ({features})"),
        )?;
    }
    Ok(())
}

/// The address the ELF's `.vector_table` section is linked at.
pub fn vector_table_address(path: &Path) -> Result<u32, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let shoff = u32_at(&b, 0x20)? as usize;
    let shentsize = usize::from(u16_at(&b, 0x2E)?);
    let shnum = usize::from(u16_at(&b, 0x30)?);
    let shstrndx = usize::from(u16_at(&b, 0x32)?);
    let strtab = u32_at(&b, shoff + shstrndx * shentsize + 16)? as usize;
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let name_off = u32_at(&b, h)? as usize;
        let name: Vec<u8> = b
            .get(strtab + name_off..)
            .unwrap_or(&[])
            .iter()
            .take_while(|c| **c != 0)
            .copied()
            .collect();
        if name == b".vector_table" {
            return u32_at(&b, h + 12);
        }
    }
    Err(format!("{}: no .vector_table section", path.display()))
}

/// Builds the Nucleo-F446RE image (steppers, and the Feetech variant), checks its
/// vector table is at the start of flash and its budget; the default image's path.
///
/// Both variants are the same cargo output, `release/chasles-nucleo`, which cargo
/// hard-links to the artifact of the last feature set it built. Each variant is
/// copied out to a name of its own (`target/cross/chasles-nucleo-steppers`,
/// `-feetech`) and sized there, and the default path gets the steppers image back
/// as a new file: copying onto the hard link would overwrite the Feetech artifact
/// in cargo's `deps/`, which a rerun (fresh, nothing rebuilt) would then size again
/// as the Feetech variant.
pub fn nucleo(root: &Path) -> Result<PathBuf, String> {
    let cross = root.join("target").join("cross");
    let steppers = cross.join("chasles-nucleo-steppers");
    let feetech = cross.join("chasles-nucleo-feetech");
    let elf = build_nucleo(root, "nucleo-f446re,paint-stack")?;
    replace_file(&elf, &steppers)?;
    let vt = vector_table_address(&steppers)?;
    if vt != 0x0800_0000 {
        return Err(format!(
            "{}: vector table at {vt:#010x}, not at the start of flash 0x08000000",
            steppers.display()
        ));
    }
    report_sizes_for(&steppers, Board::NucleoF446re)?;
    println!("  vector table at {vt:#010x} (flash start)");
    // The Feetech variant must build too (one drive type per image).
    let built = build_nucleo(root, "nucleo-f446re,feetech,paint-stack")?;
    replace_file(&built, &feetech)?;
    report_sizes_for(&feetech, Board::NucleoF446re)?;
    println!("  (Feetech bus-servo variant, features nucleo-f446re,feetech)");
    replace_file(&steppers, &elf)?;
    println!("firmware (steppers): {}", elf.display());
    Ok(elf)
}

/// Copies `from` to `to` as a new file (`to` removed first, so a hard link at `to`
/// is replaced, not written through).
fn replace_file(from: &Path, to: &Path) -> Result<(), String> {
    match std::fs::remove_file(to) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("{}: {e}", to.display())),
    }
    std::fs::copy(from, to)
        .map(|_| ())
        .map_err(|e| format!("{} -> {}: {e}", from.display(), to.display()))
}

/// The built images.
pub struct Images {
    /// The firmware (`chasles-qemu`).
    pub elf: PathBuf,
    /// The bench / self-test image (`chasles-qemu-bench`).
    pub bench: PathBuf,
    /// The image whose loop stalls (`chasles-qemu-stall`), for the receive-ring
    /// overrun test; beside `elf`, where the tests look for it.
    pub stall: PathBuf,
    /// The image that spins instead of sleeping (`chasles-qemu-spin`), for the
    /// `-icount` flood test; beside `elf`.
    pub spin: PathBuf,
}

/// Cross-builds both images (release).
pub fn build(root: &Path) -> Result<Images, String> {
    let dir = cross_build(root, "qemu,paint-stack", &["--bins"], "QEMU mps2-an386")?;
    let images = Images {
        elf: dir.join("chasles-qemu"),
        bench: dir.join("chasles-qemu-bench"),
        stall: dir.join("chasles-qemu-stall"),
        spin: dir.join("chasles-qemu-spin"),
    };
    for p in [&images.elf, &images.bench, &images.stall, &images.spin] {
        if !p.is_file() {
            return Err(format!("{} was not built", p.display()));
        }
    }
    Ok(images)
}

/// Berkeley-style sizes of an ELF image.
#[derive(Debug, Default, Clone, Copy)]
pub struct Sizes {
    /// Read-only allocated sections (code, constants, vector table): flash.
    pub text: u64,
    /// Initialised writable data: flash (its initial values) and RAM.
    pub data: u64,
    /// Zero-initialised / uninitialised RAM.
    pub bss: u64,
}

fn u16_at(b: &[u8], at: usize) -> Result<u16, String> {
    b.get(at..at + 2)
        .map(|s| u16::from_le_bytes([s[0], s[1]]))
        .ok_or_else(|| "ELF truncated".to_string())
}

fn u32_at(b: &[u8], at: usize) -> Result<u32, String> {
    b.get(at..at + 4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
        .ok_or_else(|| "ELF truncated".to_string())
}

/// text/data/bss of a 32-bit little-endian ELF, from its section headers (what
/// `size` prints), without external tools.
pub fn elf_sizes(path: &Path) -> Result<Sizes, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if b.get(..4) != Some(b"\x7fELF") || b.get(4) != Some(&1) || b.get(5) != Some(&1) {
        return Err(format!(
            "{}: not a 32-bit little-endian ELF",
            path.display()
        ));
    }
    let shoff = u32_at(&b, 0x20)? as usize;
    let shentsize = usize::from(u16_at(&b, 0x2E)?);
    let shnum = usize::from(u16_at(&b, 0x30)?);
    const SHF_WRITE: u32 = 1;
    const SHF_ALLOC: u32 = 2;
    const SHT_NOBITS: u32 = 8;
    let mut s = Sizes::default();
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let ty = u32_at(&b, h + 4)?;
        let flags = u32_at(&b, h + 8)?;
        let size = u64::from(u32_at(&b, h + 20)?);
        if flags & SHF_ALLOC == 0 {
            continue;
        }
        if flags & SHF_WRITE == 0 {
            s.text += size;
        } else if ty == SHT_NOBITS {
            s.bss += size;
        } else {
            s.data += size;
        }
    }
    Ok(s)
}

fn kib(n: u64) -> String {
    format!("{:.1} KiB", n as f64 / 1024.0)
}

/// Prints flash and RAM use against the QEMU image's budgets; fails when over.
pub fn report_sizes(elf: &Path) -> Result<Sizes, String> {
    report_sizes_for(elf, Board::Qemu)
}

/// Prints flash and RAM use against `board`'s budgets; fails when over.
pub fn report_sizes_for(elf: &Path, board: Board) -> Result<Sizes, String> {
    let (flash_budget, ram_budget) = board.budgets();
    let s = elf_sizes(elf)?;
    let flash = s.text + s.data;
    let ram = s.data + s.bss + STACK_BUDGET;
    println!("firmware: {}", elf.display());
    println!("  text {} B, data {} B, bss {} B", s.text, s.data, s.bss);
    println!(
        "  flash (text + data): {} B = {} of {} budget",
        flash,
        kib(flash),
        kib(flash_budget)
    );
    println!(
        "  static RAM (data + bss + {} stack budget): {} B = {} of {} budget",
        kib(STACK_BUDGET),
        ram,
        kib(ram),
        kib(ram_budget)
    );
    let mut over = Vec::new();
    if flash > flash_budget {
        over.push(format!("flash {} > {}", kib(flash), kib(flash_budget)));
    }
    if ram > ram_budget {
        over.push(format!("RAM {} > {}", kib(ram), kib(ram_budget)));
    }
    if over.is_empty() {
        Ok(s)
    } else {
        Err(format!("firmware over budget: {}", over.join(", ")))
    }
}

/// `cargo xtask firmware [--board qemu|nucleo-f446re]`: build and report sizes.
pub fn firmware(root: &Path, args: &[String]) -> Result<(), String> {
    if Board::from_args(args)? == Board::NucleoF446re {
        nucleo(root)?;
        return Ok(());
    }
    let images = build(root)?;
    report_sizes(&images.elf)?;
    println!("  bench/self-test image: {}", images.bench.display());
    Ok(())
}

/// The QEMU command line for `elf` on the mps2-an386 with semihosting.
pub fn qemu_command(elf: &Path) -> Command {
    let mut c = Command::new("qemu-system-arm");
    c.args([
        "-cpu",
        "cortex-m4",
        "-machine",
        "mps2-an386",
        "-nographic",
        "-semihosting-config",
        "enable=on,target=native",
    ]);
    c.arg("-kernel").arg(elf);
    c
}

/// `cargo xtask qemu`: boots the firmware with UART0 on a pseudo-terminal and prints
/// its path (`chasles-qemu: listening on /dev/pts/N`); runs until QEMU exits.
pub fn qemu(root: &Path) -> Result<(), String> {
    setup::ensure_qemu()?;
    let images = build(root)?;
    let mut c = qemu_command(&images.elf);
    c.args(["-serial", "pty", "-monitor", "none"]);
    // With `-monitor none` QEMU prints the pty line on stdout, followed by the
    // firmware's semihosting output.
    c.stdin(Stdio::null()).stdout(Stdio::piped());
    eprintln!("xtask: booting {} under QEMU", images.elf.display());
    let mut child = c
        .spawn()
        .map_err(|e| format!("qemu-system-arm: cannot start: {e}"))?;
    if let Some(out) = child.stdout.take() {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            match pty_of(&line) {
                Some(p) => println!("chasles-qemu: listening on {p}"),
                None => println!("{line}"),
            }
        }
    }
    let st = child.wait().map_err(|e| format!("qemu: {e}"))?;
    if st.success() {
        Ok(())
    } else {
        Err(format!("qemu exited with {st}"))
    }
}

/// The pty path in QEMU's `char device redirected to /dev/pts/N (label serial0)`.
pub fn pty_of(line: &str) -> Option<&str> {
    let rest = line.split("redirected to ").nth(1)?;
    rest.split_whitespace().next()
}

/// One measured figure of the bench.
#[derive(Debug, Clone)]
pub struct Figure {
    /// What was measured.
    pub name: String,
    /// Instructions (or bytes for the stack).
    pub value: u64,
}

/// The deepest of the bench's probed controller ticks (bytes of stack).
pub fn deepest_tick_stack(figures: &[Figure]) -> Option<u64> {
    figures
        .iter()
        .filter(|f| f.name.starts_with("controller tick stack"))
        .map(|f| f.value)
        .max()
}

/// Runs the bench image under `-icount shift=0`; its figures. Fails when the image
/// reports a failed check or exits non-zero.
pub fn run_bench(bench: &Path) -> Result<Vec<Figure>, String> {
    setup::ensure_qemu()?;
    let mut c = qemu_command(bench);
    c.args(["-icount", "shift=0", "-serial", "none", "-monitor", "none"]);
    c.stdin(Stdio::null());
    eprintln!("xtask: on-target bench/self-test under QEMU -icount shift=0");
    let out = c
        .output()
        .map_err(|e| format!("qemu-system-arm: cannot start: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut figures = Vec::new();
    for line in text.lines() {
        println!("{line}");
        let Some(rest) = line.strip_prefix("bench: ") else {
            continue;
        };
        if let Some((name, value)) = rest.rsplit_once(' ') {
            if let Ok(v) = value.trim().parse::<u64>() {
                figures.push(Figure {
                    name: name.to_string(),
                    value: v,
                });
            }
        }
    }
    if !out.status.success() || text.contains("FAILED") {
        return Err(format!(
            "on-target bench/self-test failed ({}){}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(figures)
}

/// Goal for the 6-DoF `f32` control step on the Cortex-M4F, in instructions: the
/// controller's whole tick in a straight-line move, its costliest mode (sensor read,
/// link polled, safety checks, the line's law, the output guard; no telemetry, no
/// inertias); `bench-mcu` fails above it.
pub const STEP_GOAL: u64 = 10_000;
/// Goal for the 6-DoF `f32` forward kinematics alone, in instructions.
pub const FK_GOAL: u64 = 800;
/// Goal for one 6-joint jerk-limited plan from a moving state, by value and in place
/// (the controller's re-plan), in instructions: a new streamed target is planned
/// within the tick it arrives.
pub const REPLAN_GOAL: u64 = 40_000;
/// The bench's figures held to [`REPLAN_GOAL`] (name prefixes).
pub const REPLAN_FIGURES: [&str; 2] = [
    "trajectory plan (6 joints, jerk-limited, synchronised, from a moving state)",
    "trajectory re-plan in place",
];

/// The re-plan figures over [`REPLAN_GOAL`] (or missing), as the goals missed.
pub fn replan_missed(figures: &[Figure]) -> Vec<String> {
    REPLAN_FIGURES
        .iter()
        .filter_map(|p| {
            match figures
                .iter()
                .find(|f| f.name.starts_with(p))
                .map(|f| f.value)
            {
                None => Some(format!("the bench printed no `{p}` figure")),
                Some(v) if v > REPLAN_GOAL => {
                    Some(format!("{p}: {v} > {REPLAN_GOAL} instructions"))
                }
                Some(_) => None,
            }
        })
        .collect()
}

/// `cargo xtask bench-mcu`: build, run the bench, summarise against the goals; fails
/// when the control step, FK or the 6-joint plan is over its goal.
pub fn bench_mcu(root: &Path) -> Result<(), String> {
    let images = build(root)?;
    let figures = run_bench(&images.bench)?;
    let find = |prefix: &str| {
        figures
            .iter()
            .find(|f| f.name.starts_with(prefix))
            .map(|f| f.value)
    };
    println!();
    let step =
        find("control step: controller tick").ok_or("the bench printed no control-step figure")?;
    let fk = figures
        .iter()
        .find(|f| f.name == "fk")
        .map(|f| f.value)
        .ok_or("the bench printed no FK figure")?;
    println!(
        "control step (6-DoF f32, the controller's tick in a straight-line move: sensor, \
         link, safety checks, line law, guard): {step} instructions (goal <= {STEP_GOAL})"
    );
    println!("FK alone: {fk} instructions (goal <= {FK_GOAL})");
    let mut missed = Vec::new();
    if step > STEP_GOAL {
        missed.push(format!("control step {step} > {STEP_GOAL} instructions"));
    }
    if fk > FK_GOAL {
        missed.push(format!("FK {fk} > {FK_GOAL} instructions"));
    }
    println!("6-joint plan from a moving state, by value and in place: goal <= {REPLAN_GOAL}");
    missed.extend(replan_missed(&figures));
    if !missed.is_empty() {
        return Err(format!("MCU goals missed: {}", missed.join(", ")));
    }
    if let Some(stack) = deepest_tick_stack(&figures) {
        println!(
            "stack of the deepest controller tick: {stack} B (stack budget {} B)",
            STACK_BUDGET
        );
        if stack > TICK_STACK_BUDGET {
            return Err(format!(
                "controller tick uses {stack} B of stack, over the {TICK_STACK_BUDGET} B of the {STACK_BUDGET} B budget a tick may take"
            ));
        }
    }
    report_sizes(&images.elf)?;
    Ok(())
}
