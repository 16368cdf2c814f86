//! Starting an emulated controller as a child process — the firmware image under QEMU
//! (`mps2-an386`, UART0 on a pseudo-terminal) or the host simulator `chasles-sim` —
//! and finding the port it serves. The host never links firmware code; it only runs it.
//!
//! ```no_run
//! use chasles_host::emulator::{Emulator, EmulatorOptions};
//!
//! let emu = Emulator::start(&EmulatorOptions::default())?;
//! println!("{} on {}", emu.kind(), emu.port());
//! emu.stop();
//! # Ok::<(), chasles_host::emulator::EmulatorError>(())
//! ```

use std::ffi::OsString;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use chasles_wire::{
    DeviceConfig, DriveCal, DriveKind, Gains, Homing, HomingMethod, JointSetup, Model, WireInertia,
    CONFIG_FORMAT, MAX_CONFIG_RECORD, MAX_JOINTS,
};

/// Which emulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmulatorKind {
    /// The Cortex-M firmware image under `qemu-system-arm`.
    Qemu,
    /// The host simulator binary `chasles-sim`.
    Host,
}

impl std::fmt::Display for EmulatorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Qemu => "QEMU mps2-an386 firmware image",
            Self::Host => "host simulator (chasles-sim)",
        })
    }
}

/// How to start an emulator.
#[derive(Clone, Debug, Default)]
#[non_exhaustive]
pub struct EmulatorOptions {
    /// `None`: QEMU when the image is built and `qemu-system-arm` is installed, else
    /// the host simulator.
    pub kind: Option<EmulatorKind>,
    /// The `chasles-sim` binary (default: `$CHASLES_SIM`, beside this program, or on
    /// `PATH`).
    pub sim_bin: Option<PathBuf>,
    /// The firmware ELF for QEMU (default: `$CHASLES_QEMU_ELF`, or the cross build's
    /// `target/cross/thumbv7em-none-eabihf/release/chasles-qemu`).
    pub qemu_elf: Option<PathBuf>,
    /// Also make this path a symbolic link to the port, so that a restarted emulator
    /// is found at the same place (clients reconnect to it).
    pub link: Option<PathBuf>,
    /// How long to wait for the emulator to announce its port.
    pub start_timeout: Option<Duration>,
    /// More arguments for the host simulator (`--arm FILE`, the drive options:
    /// [`SimDrives::args`]); QEMU takes none.
    pub sim_args: Vec<OsString>,
    /// The emulator's working directory (default: ours). The QEMU image's
    /// configuration flash is `chasles-flash.bin` there, when that file exists.
    pub dir: Option<PathBuf>,
    /// The host simulator's plant, its physics, its faults and its speed
    /// ([`SimPlant::args`]); QEMU takes none.
    pub plant: SimPlant,
}

/// The host simulator's plant: `chasles-sim --plant`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum PlantKind {
    /// Velocity-commanded joints integrated per tick (the default).
    #[default]
    Ideal,
    /// The rigid-body arm (its inertias) on current-controlled drives fed by the
    /// firmware's torque feed-forward.
    Torque,
    /// The rigid-body arm (its inertias) on STS3215 bus servos on an emulated bus,
    /// read and driven by the firmware's Feetech driver (an arm given with `--arm`).
    Servo,
    /// The rigid-body arm (its inertias) on geared NEMA 17 steppers, driven by the
    /// firmware's step generator and stepper driver (an arm given with `--arm`).
    Stepper,
}

impl PlantKind {
    /// The `--plant` value.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Ideal => "ideal",
            Self::Torque => "torque",
            Self::Servo => "servo",
            Self::Stepper => "stepper",
        }
    }
}

impl std::fmt::Display for PlantKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How fast the host simulator's time runs: `chasles-sim --speed-up`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpeedUp {
    /// This many times real time.
    Factor(f64),
    /// As fast as the host can.
    Max,
}

/// The host simulator's plant and its options (`chasles-sim --plant --payload
/// --gravity --speed-up --obstacle --brownout --encoder-noise --unplug
/// --bus-corruption --fault-seed`); joints are numbered from 1 (`q1`). The physics and
/// the faults need a physical plant (the simulator refuses them on the ideal plant);
/// `unplug` and `bus_corruption` the servo plant, `encoder_noise` the torque plant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimPlant {
    /// The plant.
    pub kind: PlantKind,
    /// A payload at the tool (kg).
    pub payload_kg: Option<f64>,
    /// Gravity on or off (default on).
    pub gravity: Option<bool>,
    /// Simulated time's speed (default real time).
    pub speed_up: Option<SpeedUp>,
    /// Stiff obstacles: (joint from 1, position in rad or m).
    pub obstacles: Vec<(usize, f64)>,
    /// A brown-out: (from this simulated time in s, the fraction of the torque limit
    /// left).
    pub brownout: Option<(f64, f64)>,
    /// Gaussian reading noise of this standard deviation (rad or m).
    pub encoder_noise: Option<f64>,
    /// Servos that stop answering: (joint from 1, from this simulated time in s).
    pub unplug: Vec<(usize, f64)>,
    /// The fraction of the servos' replies corrupted on the bus.
    pub bus_corruption: Option<f64>,
    /// The seed of the encoder noise and the bus corruption.
    pub fault_seed: Option<u64>,
    /// Stepper plant: an encoder on every joint, read by the driver (its lost-step
    /// check); else open loop.
    pub stepper_encoder: bool,
}

impl SimPlant {
    /// True when nothing differs from the simulator's defaults.
    #[must_use]
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// The `chasles-sim` arguments that say the same.
    #[must_use]
    pub fn args(&self) -> Vec<OsString> {
        let mut a: Vec<OsString> = Vec::new();
        let mut put = |flag: &str, v: String| {
            a.push(flag.into());
            a.push(v.into());
        };
        if self.kind != PlantKind::Ideal {
            put("--plant", self.kind.to_string());
        }
        if let Some(m) = self.payload_kg {
            put("--payload", m.to_string());
        }
        if let Some(g) = self.gravity {
            put("--gravity", if g { "on" } else { "off" }.into());
        }
        match self.speed_up {
            Some(SpeedUp::Factor(k)) => put("--speed-up", k.to_string()),
            Some(SpeedUp::Max) => put("--speed-up", "max".into()),
            None => {}
        }
        for (j, p) in &self.obstacles {
            put("--obstacle", format!("{j}:{p}"));
        }
        if let Some((t, f)) = self.brownout {
            put("--brownout", format!("{t}:{f}"));
        }
        if let Some(n) = self.encoder_noise {
            put("--encoder-noise", n.to_string());
        }
        for (j, t) in &self.unplug {
            put("--unplug", format!("{j}:{t}"));
        }
        if let Some(f) = self.bus_corruption {
            put("--bus-corruption", f.to_string());
        }
        if let Some(s) = self.fault_seed {
            put("--fault-seed", s.to_string());
        }
        if self.stepper_encoder {
            a.push("--stepper-encoder".into());
        }
        a
    }
}

/// Why an emulator could not be started.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EmulatorError {
    /// The host simulator binary is not there.
    #[error("the host simulator `chasles-sim` was not found (looked in $CHASLES_SIM, beside {exe}, and on PATH); build it with `cargo build -p chasles-firmware --features sim --bin chasles-sim`")]
    NoSim {
        /// This program's directory.
        exe: String,
    },
    /// QEMU was asked for but cannot run.
    #[error("cannot run the QEMU image: {why}")]
    NoQemu {
        /// What is missing.
        why: String,
    },
    /// The process did not start.
    #[error("cannot start {program}: {source}")]
    Spawn {
        /// The program.
        program: String,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The process ran but never said which port it serves.
    #[error("{kind} did not announce its port within {secs:.1} s{}", output_note(.output))]
    NoPort {
        /// Which emulator.
        kind: EmulatorKind,
        /// The time allowed.
        secs: f64,
        /// What it printed.
        output: String,
    },
    /// The process exited before it said which port it serves (the host simulator
    /// exits with code 2 for arguments it refuses, having printed why).
    #[error("{kind} exited before announcing its port ({status}){}", output_note(.output))]
    Exited {
        /// Which emulator.
        kind: EmulatorKind,
        /// Its exit code, if it exited (not killed by a signal).
        code: Option<i32>,
        /// The exit status, as the OS says it.
        status: String,
        /// What it printed.
        output: String,
    },
    /// Something else than an emulator's link is at the `link` path; it is left as it is.
    #[error("will not replace {link} by a link to the port: it is {what}, not a link to a pseudo-terminal an emulator made; remove it or choose another path")]
    SymlinkTaken {
        /// The path.
        link: String,
        /// What is there: "a regular file", "a directory", "a symbolic link to ...".
        what: String,
    },
    /// The `link` path could not be made.
    #[error("cannot link {link} to the port: {source}")]
    Symlink {
        /// The path.
        link: String,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
}

fn output_note(out: &str) -> String {
    let t = out.trim();
    if t.is_empty() {
        String::new()
    } else {
        format!(
            "; it printed: {}",
            t.lines().take(5).collect::<Vec<_>>().join(" | ")
        )
    }
}

/// A running emulator; stopped (and its link removed) when dropped.
#[derive(Debug)]
pub struct Emulator {
    child: Child,
    /// QEMU: the pty's slave side held open (never read), so QEMU never sees the line
    /// hang up between clients; otherwise it drops what is sent for about a second
    /// after each open.
    _hold: Option<std::fs::File>,
    stdin: Option<ChildStdin>,
    port: String,
    kind: EmulatorKind,
    link: Option<PathBuf>,
    /// What it printed before announcing its port.
    preamble: String,
}

fn on_path(bin: &str) -> Option<PathBuf> {
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(bin))
            .find(|p| p.is_file())
    })
}

fn exe_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Ok(exe) = std::env::current_exe() {
        let mut d = exe.parent().map(Path::to_path_buf);
        // Test and example binaries live one level down (target/debug/deps, /examples).
        for _ in 0..2 {
            if let Some(dir) = d {
                d = dir.parent().map(Path::to_path_buf);
                dirs.push(dir);
            }
        }
    }
    dirs
}

/// Where `chasles-sim` is, if anywhere.
#[must_use]
pub fn find_sim() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHASLES_SIM").map(PathBuf::from) {
        return p.is_file().then_some(p);
    }
    exe_dirs()
        .into_iter()
        .map(|d| d.join("chasles-sim"))
        .find(|p| p.is_file())
        .or_else(|| on_path("chasles-sim"))
}

/// Where the QEMU firmware image is, if built.
#[must_use]
pub fn find_qemu_elf() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHASLES_QEMU_ELF").filter(|s| !s.is_empty()) {
        return Some(PathBuf::from(p)).filter(|p| p.is_file());
    }
    // <root>/target/{debug,release}/chasles → <root>/target/cross/...
    exe_dirs()
        .into_iter()
        .filter_map(|d| d.parent().map(Path::to_path_buf))
        .map(|t| t.join("cross/thumbv7em-none-eabihf/release/chasles-qemu"))
        .find(|p| p.is_file())
}

/// True when `qemu-system-arm` is installed.
#[must_use]
pub fn qemu_installed() -> bool {
    on_path("qemu-system-arm").is_some()
}

/// Collects a child's output lines on a channel (both streams).
fn forward_lines(r: impl Read + Send + 'static, tx: mpsc::Sender<String>) {
    std::thread::spawn(move || {
        for line in BufReader::new(r).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
}

/// The pty path in an emulator's announcement line.
fn port_in(line: &str) -> Option<String> {
    let at = line.find("/dev/")?;
    let rest = &line[at..];
    let end = rest
        .find(|c: char| c.is_whitespace() || c == ')' || c == ',')
        .unwrap_or(rest.len());
    Some(rest[..end].to_owned())
}

/// Opens the slave side of `port` in raw mode and keeps a plain descriptor of it that
/// is never read (so it takes no bytes from the clients) and holds no lock (so clients
/// can still open the port exclusively).
fn hold_open(port: &str) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    /// Linux `O_NOCTTY`: do not become our controlling terminal.
    const O_NOCTTY: i32 = 0o400;
    let mut raw = serialport::new(port, crate::client::DEFAULT_BAUD)
        .open_native()
        .map_err(std::io::Error::from)?;
    let _ = serialport::SerialPort::clear(&raw, serialport::ClearBuffer::All);
    let file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .custom_flags(O_NOCTTY)
        .open(port)?;
    let _ = raw.set_exclusive(false);
    drop(raw);
    Ok(file)
}

/// True for a pseudo-terminal's path, which is what an emulator's link points to:
/// `/dev/pts/N` (Linux) or `/dev/ttysN` (macOS).
fn is_pty_path(p: &Path) -> bool {
    let Some(s) = p.to_str() else { return false };
    ["/dev/pts/", "/dev/ttys"].iter().any(|pre| {
        s.strip_prefix(pre)
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// Checks that `link` may be made the emulator's link: nothing is there, or a symbolic
/// link to a pseudo-terminal — an earlier emulator's (left behind if it was killed;
/// the pseudo-terminal it names may be gone). Anything else is the user's and is not
/// touched.
fn check_link_path(link: &Path) -> Result<(), EmulatorError> {
    let meta = match std::fs::symlink_metadata(link) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(source) => {
            return Err(EmulatorError::Symlink {
                link: link.display().to_string(),
                source,
            })
        }
    };
    let t = meta.file_type();
    let what = if t.is_symlink() {
        match std::fs::read_link(link) {
            Ok(target) if is_pty_path(&target) => return Ok(()),
            Ok(target) => format!("a symbolic link to {}", target.display()),
            Err(_) => "a symbolic link".to_owned(),
        }
    } else if t.is_dir() {
        "a directory".to_owned()
    } else if t.is_file() {
        "a regular file".to_owned()
    } else {
        "a special file".to_owned()
    };
    Err(EmulatorError::SymlinkTaken {
        link: link.display().to_string(),
        what,
    })
}

/// Makes `link` a symbolic link to `port`, replacing an earlier emulator's link in one
/// step (a client reconnecting through it never finds the path missing): the new link
/// is made beside it and renamed over it.
fn make_symlink(link: &Path, port: &str) -> Result<(), EmulatorError> {
    let err = |source| EmulatorError::Symlink {
        link: link.display().to_string(),
        source,
    };
    let name = link.file_name().ok_or_else(|| {
        err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a file name",
        ))
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = link.with_file_name(tmp_name);
    let _ = std::fs::remove_file(&tmp);
    std::os::unix::fs::symlink(port, &tmp).map_err(err)?;
    // Checked again just before: the path may have changed while the emulator started.
    if let Err(e) = check_link_path(link) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, link).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}

impl Emulator {
    /// Starts the emulator `opts` asks for and waits until it announces its port.
    ///
    /// With [`EmulatorOptions::link`], the path must be free or hold an earlier
    /// emulator's link (a symbolic link to a pseudo-terminal): anything else there is
    /// left alone, and [`EmulatorError::SymlinkTaken`] returned before the emulator starts.
    ///
    /// # Errors
    /// [`EmulatorError`] saying what is missing or what went wrong.
    pub fn start(opts: &EmulatorOptions) -> Result<Self, EmulatorError> {
        if let Some(link) = &opts.link {
            check_link_path(link)?;
        }
        let elf = opts.qemu_elf.clone().or_else(find_qemu_elf);
        let kind = match opts.kind {
            Some(k) => k,
            None if elf.is_some() && qemu_installed() => EmulatorKind::Qemu,
            None => EmulatorKind::Host,
        };
        let (mut cmd, program) = match kind {
            EmulatorKind::Qemu => {
                let elf = elf.ok_or_else(|| EmulatorError::NoQemu {
                    why: "the firmware image is not built (run `cargo xtask firmware`, or set CHASLES_QEMU_ELF)".into(),
                })?;
                if !qemu_installed() {
                    return Err(EmulatorError::NoQemu {
                        why: "qemu-system-arm is not installed (apt-get install qemu-system-arm)"
                            .into(),
                    });
                }
                let mut c = Command::new("qemu-system-arm");
                c.args(["-cpu", "cortex-m4", "-machine", "mps2-an386"])
                    .args(["-display", "none", "-monitor", "none", "-serial", "pty"])
                    .args(["-semihosting-config", "enable=on,target=native"])
                    .arg("-kernel")
                    .arg(&elf);
                (c, "qemu-system-arm".to_owned())
            }
            EmulatorKind::Host => {
                let sim =
                    opts.sim_bin
                        .clone()
                        .or_else(find_sim)
                        .ok_or_else(|| EmulatorError::NoSim {
                            exe: exe_dirs()
                                .first()
                                .map(|d| d.display().to_string())
                                .unwrap_or_default(),
                        })?;
                let mut c = Command::new(&sim);
                c.arg("--exit-on-eof")
                    .args(&opts.sim_args)
                    .args(opts.plant.args());
                (c, sim.display().to_string())
            }
        };
        if let Some(d) = &opts.dir {
            cmd.current_dir(d);
        }
        cmd.stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        // A process group of its own: Ctrl-C in a terminal reaches only us, and we stop
        // the arm and then the emulator in that order (the simulator also exits when
        // our end of its stdin closes, however we end).
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        let mut child = cmd.spawn().map_err(|source| EmulatorError::Spawn {
            program: program.clone(),
            source,
        })?;
        let (tx, rx) = mpsc::channel();
        if let Some(out) = child.stdout.take() {
            forward_lines(out, tx.clone());
        }
        if let Some(err) = child.stderr.take() {
            forward_lines(err, tx);
        }
        let stdin = child.stdin.take();
        let timeout = opts.start_timeout.unwrap_or(Duration::from_secs(10));
        let start = Instant::now();
        let mut said = String::new();
        let port = loop {
            let left = timeout.saturating_sub(start.elapsed());
            match rx.recv_timeout(left.min(Duration::from_millis(100))) {
                Ok(line) => {
                    if let Some(p) = port_in(&line) {
                        break p;
                    }
                    said.push_str(&line);
                    said.push('\n');
                }
                Err(mpsc::RecvTimeoutError::Timeout) if !left.is_zero() => {
                    if let Ok(Some(status)) = child.try_wait() {
                        return Err(EmulatorError::Exited {
                            kind,
                            code: status.code(),
                            status: status.to_string(),
                            output: said,
                        });
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    // Both output streams closed: it has exited (or is about to).
                    let status = child.wait().ok();
                    return Err(EmulatorError::Exited {
                        kind,
                        code: status.and_then(|s| s.code()),
                        status: status.map_or_else(|| "gone".to_owned(), |s| s.to_string()),
                        output: said,
                    });
                }
                Err(_) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(EmulatorError::NoPort {
                        kind,
                        secs: timeout.as_secs_f64(),
                        output: said,
                    });
                }
            }
        };
        // Keep draining the child's output so it never blocks on a full pipe.
        std::thread::spawn(move || while rx.recv().is_ok() {});
        let hold = match kind {
            EmulatorKind::Qemu => hold_open(&port).ok(),
            EmulatorKind::Host => None, // chasles-sim holds its own slave open
        };
        let mut emu = Self {
            child,
            _hold: hold,
            stdin,
            port,
            kind,
            link: None,
            preamble: said,
        };
        if let Some(link) = &opts.link {
            make_symlink(link, &emu.port)?;
            emu.link = Some(link.clone());
        }
        Ok(emu)
    }

    /// The port it serves (the pty path, not the link).
    #[must_use]
    pub fn port(&self) -> &str {
        &self.port
    }

    /// What the emulator printed before it announced its port (notes of the host
    /// simulator, QEMU's warnings), one line each.
    #[must_use]
    pub fn preamble(&self) -> &str {
        &self.preamble
    }

    /// Which emulator this is.
    #[must_use]
    pub fn kind(&self) -> EmulatorKind {
        self.kind
    }

    /// The child's process id.
    #[must_use]
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether the process is still running (else its exit status).
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child.try_wait().ok().flatten()
    }

    /// Stops the emulator: closes its standard input (the simulator exits on that),
    /// then kills it if it is still there after a moment.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        drop(self.stdin.take());
        let t = Instant::now();
        while t.elapsed() < Duration::from_millis(500) {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
        if let Some(link) = self.link.take() {
            // Only our own link: a newer emulator may have taken the path over.
            if std::fs::read_link(&link).is_ok_and(|p| p == Path::new(&self.port)) {
                let _ = std::fs::remove_file(link);
            }
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The firmware's default gains (its `Config::default().gains`): what a simulated arm
/// of `chasles sim --urdf` runs with. The host does not link the firmware; the
/// emulation tests check that the two agree.
pub const FIRMWARE_DEFAULT_GAINS: Gains = Gains {
    linear: 4.0,
    angular: 4.0,
    joint: 5.0,
    damping: 0.05,
    sigma_threshold: 0.05,
    deceleration: 10.0,
};

/// Counts per turn of the simulator's absolute encoders (a Feetech STS).
pub const ENCODER_COUNTS: u32 = 4096;
/// Counts per radian of the simulator's absolute encoders, `4096 / 2π`.
pub const ENCODER_COUNTS_PER_RAD: f32 = 4096.0 / std::f32::consts::TAU;
/// Steps per radian of the simulator's nominal stepper, `3200 / 2π` (200 full steps ×
/// 16 microsteps per turn, no gearing).
pub const NOMINAL_STEPS_PER_RAD: f32 = 3200.0 / std::f32::consts::TAU;
/// The raw count the nominal encoder setup takes for joint position 0 (mid-turn).
pub const NOMINAL_ENCODER_ZERO: i32 = 2048;

/// The simulator's physical drives (`chasles sim --raw-offsets/--reversed/--seed/
/// --steppers/--switches/--truth`): the hardware the firmware must be calibrated or
/// homed on. Joints are numbered from 1 (`q1`). Without any of the first four the
/// joints are ideal; with any, the joints not in `steppers` are absolute encoders.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimDrives {
    /// Each joint's encoder count at true position 0 (`0..4096`, one per joint).
    pub raw_offsets: Option<Vec<i32>>,
    /// The joints whose count runs against them.
    pub reversed: Option<Vec<usize>>,
    /// Draws the offsets, directions and stepper start counts left open.
    pub seed: Option<u64>,
    /// The joints that are steppers with a home switch.
    pub steppers: Vec<usize>,
    /// The steppers' switch positions (rad or m), in `steppers`' order (default:
    /// [`default_switch`]).
    pub switches: Option<Vec<f32>>,
    /// Where the simulator writes the true joint positions (CSV `t,q1..qN`, every
    /// 10 ms).
    pub truth: Option<PathBuf>,
}

fn joined<T: ToString>(v: &[T]) -> String {
    v.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(",")
}

impl SimDrives {
    /// True when the joints are encoders and steppers rather than ideal.
    #[must_use]
    pub fn physical(&self) -> bool {
        self.raw_offsets.is_some()
            || self.reversed.is_some()
            || self.seed.is_some()
            || !self.steppers.is_empty()
    }

    /// The `chasles-sim` arguments that say the same.
    #[must_use]
    pub fn args(&self) -> Vec<OsString> {
        let mut a: Vec<OsString> = Vec::new();
        let mut put = |flag: &str, v: String| {
            a.push(flag.into());
            a.push(v.into());
        };
        if let Some(o) = &self.raw_offsets {
            put("--raw-offsets", joined(o));
        }
        if let Some(r) = &self.reversed {
            put("--reversed", joined(r));
        }
        if let Some(s) = self.seed {
            put("--seed", s.to_string());
        }
        if !self.steppers.is_empty() {
            put("--steppers", joined(&self.steppers));
        }
        if let Some(s) = &self.switches {
            put("--switches", joined(s));
        }
        if let Some(t) = &self.truth {
            a.push("--truth".into());
            a.push(t.clone().into_os_string());
        }
        a
    }
}

/// Where a stepper's home switch is by default: 5 % of the joint's range below its
/// upper limit (as the simulator places it).
#[must_use]
pub fn default_switch(lower: f32, upper: f32) -> f32 {
    upper - 0.05 * (upper - lower)
}

/// Why a simulated arm's configuration could not be made.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum SimArmError {
    /// Not 1 to 8 joints.
    #[error("the arm has {dof} joints; the simulator runs 1 to {MAX_JOINTS}")]
    JointCount {
        /// The model's joints.
        dof: usize,
    },
    /// A joint number outside the arm.
    #[error("{flag} names joint {joint}; the arm's joints are 1 to {dof} (q1..q{dof})")]
    NoSuchJoint {
        /// The option.
        flag: &'static str,
        /// The number given.
        joint: usize,
        /// The arm's joints.
        dof: usize,
    },
    /// A list of the wrong length.
    #[error("{flag} has {got} values for {want} {what}")]
    Count {
        /// The option.
        flag: &'static str,
        /// Values given.
        got: usize,
        /// Values wanted.
        want: usize,
        /// Of what ("joints", "steppers").
        what: &'static str,
    },
    /// A raw offset outside one encoder turn.
    #[error("--raw-offsets: joint {joint} offset {value} is outside 0..{ENCODER_COUNTS}")]
    Offset {
        /// The joint (1-based).
        joint: usize,
        /// The offset given.
        value: i32,
    },
    /// An encoder joint whose range is a turn or more.
    #[error("joint {joint}'s range [{lower}, {upper}] is a turn (2π rad) or more, which an absolute encoder cannot read")]
    EncoderRange {
        /// The joint (1-based).
        joint: usize,
        /// Its lower limit.
        lower: f32,
        /// Its upper limit.
        upper: f32,
    },
    /// A stepper without finite limits and no switch position given.
    #[error("joint {joint} has no finite position limits, so its switch has no default position")]
    NoSwitchDefault {
        /// The joint (1-based).
        joint: usize,
    },
    /// A switch position that is not finite.
    #[error("--switches: joint {joint} switch position {value} is not a number")]
    Switch {
        /// The joint (1-based).
        joint: usize,
        /// The position given.
        value: f32,
    },
    /// The configuration does not fit a device's record.
    #[error("the arm's configuration is over {MAX_CONFIG_RECORD} bytes")]
    TooLarge,
}

impl SimArmError {
    /// What the user can do about it.
    #[must_use]
    pub fn todo(&self) -> String {
        match self {
            Self::JointCount { .. } => "choose --base and --tip spanning 1 to 8 joints".into(),
            Self::NoSuchJoint { .. } => "number joints from 1 (q1 is joint 1)".into(),
            Self::Count { flag, what, .. } => format!(
                "give {flag} one value per {}, comma-separated",
                if *what == "joints" {
                    "joint"
                } else {
                    "--steppers joint, in its order"
                }
            ),
            Self::Offset { .. } => "give encoder counts in 0..4095".into(),
            Self::EncoderRange { joint, .. } => format!("make it a stepper (--steppers {joint})"),
            Self::NoSwitchDefault { .. } | Self::Switch { .. } => {
                "give each stepper's switch position with --switches".into()
            }
            Self::TooLarge => "choose a chain with fewer joints or no inertias".into(),
        }
    }
}

/// The simulator's configuration of an arm: `model` (from a URDF, with the
/// acceleration and jerk defaults of an upload) as the model and as the **hard
/// limits** (the physical arm's), the links' `inertias` (or none), the firmware's
/// default gains, and one joint setup per joint for the nominal hardware of `drives`:
/// ideal joints are [`DriveKind::Direct`]; with physical drives, an encoder joint is an
/// [`DriveKind::AbsoluteEncoder`] of 4096 counts per turn with zero 2048, not reversed,
/// homed by [`HomingMethod::Calibration`] and not calibrated yet, and a stepper is a
/// [`DriveKind::Stepper`] of [`NOMINAL_STEPS_PER_RAD`] homed on its
/// [`HomingMethod::LimitSwitch`] at the given (or [`default_switch`]) position toward
/// the upper end: seek at 5 % of the velocity limit, re-seek at 1 %, back off
/// 0.05 rad, travel at most the joint's range + 0.2, within 60 s.
///
/// # Errors
/// A [`SimArmError`] naming the option, the joint and the value.
pub fn sim_arm_config(
    model: &Model,
    inertias: &[WireInertia],
    drives: &SimDrives,
) -> Result<DeviceConfig, SimArmError> {
    let dof = model.limits.len();
    if !(1..=MAX_JOINTS).contains(&dof) || model.screws.len() != dof {
        return Err(SimArmError::JointCount { dof });
    }
    let check = |flag: &'static str, js: &[usize]| {
        js.iter()
            .find(|&&j| !(1..=dof).contains(&j))
            .map_or(Ok(()), |&joint| {
                Err(SimArmError::NoSuchJoint { flag, joint, dof })
            })
    };
    check("--steppers", &drives.steppers)?;
    check("--reversed", drives.reversed.as_deref().unwrap_or(&[]))?;
    if let Some(o) = &drives.raw_offsets {
        if o.len() != dof {
            return Err(SimArmError::Count {
                flag: "--raw-offsets",
                got: o.len(),
                want: dof,
                what: "joints",
            });
        }
        if let Some((i, &value)) = o.iter().enumerate().find(|(_, v)| !(0..4096).contains(*v)) {
            return Err(SimArmError::Offset {
                joint: i + 1,
                value,
            });
        }
    }
    if let Some(s) = &drives.switches {
        if s.len() != drives.steppers.len() {
            return Err(SimArmError::Count {
                flag: "--switches",
                got: s.len(),
                want: drives.steppers.len(),
                what: "steppers",
            });
        }
    }
    let physical = drives.physical();
    if inertias.len() > MAX_JOINTS {
        return Err(SimArmError::JointCount {
            dof: inertias.len(),
        });
    }
    let mut joints = Vec::with_capacity(dof);
    for (i, l) in model.limits.iter().enumerate() {
        let j = i + 1;
        let setup = if !physical {
            JointSetup::DIRECT
        } else if let Some(k) = drives.steppers.iter().position(|&s| s == j) {
            let switch = match &drives.switches {
                Some(s) => s[k],
                None if l.lower.is_finite() && l.upper.is_finite() => {
                    default_switch(l.lower, l.upper)
                }
                None => return Err(SimArmError::NoSwitchDefault { joint: j }),
            };
            if !switch.is_finite() {
                return Err(SimArmError::Switch {
                    joint: j,
                    value: switch,
                });
            }
            let range = l.upper - l.lower;
            JointSetup {
                drive: DriveCal {
                    kind: DriveKind::Stepper,
                    id: 0,
                    counts_per_unit: NOMINAL_STEPS_PER_RAD,
                    counts_per_turn: 0,
                    reversed: false,
                    zero: 0,
                },
                homing: Homing {
                    method: HomingMethod::LimitSwitch,
                    toward_upper: true,
                    switch_position: switch,
                    seek_speed: 0.05 * l.velocity,
                    slow_speed: 0.01 * l.velocity,
                    backoff: 0.05,
                    travel_limit: if range.is_finite() {
                        range + 0.2
                    } else {
                        std::f32::consts::TAU + 0.2
                    },
                    timeout_ms: 60_000,
                },
                calibrated: false,
            }
        } else {
            #[allow(clippy::cast_precision_loss)]
            let turn = ENCODER_COUNTS as f32;
            let fits = (l.upper - l.lower) * ENCODER_COUNTS_PER_RAD < turn;
            if !fits {
                return Err(SimArmError::EncoderRange {
                    joint: j,
                    lower: l.lower,
                    upper: l.upper,
                });
            }
            JointSetup {
                drive: DriveCal {
                    kind: DriveKind::AbsoluteEncoder,
                    id: u8::try_from(j).unwrap_or(u8::MAX),
                    counts_per_unit: ENCODER_COUNTS_PER_RAD,
                    counts_per_turn: ENCODER_COUNTS,
                    reversed: false,
                    zero: NOMINAL_ENCODER_ZERO,
                },
                homing: Homing {
                    method: HomingMethod::Calibration,
                    ..Homing::NONE
                },
                calibrated: false,
            }
        };
        joints.push(setup);
    }
    let dc = DeviceConfig {
        format: CONFIG_FORMAT,
        model: model.clone(),
        inertias: inertias.iter().copied().collect(),
        hard_limits: model.limits.clone(),
        // At most MAX_JOINTS of each, checked above.
        joints: joints.into_iter().collect(),
        gains: FIRMWARE_DEFAULT_GAINS,
    };
    let mut buf = [0u8; MAX_CONFIG_RECORD];
    dc.encode(&mut buf).map_err(|_| SimArmError::TooLarge)?;
    Ok(dc)
}

/// Writes `dc` as a record `chasles-sim --arm` reads (postcard,
/// [`DeviceConfig::encode`]).
///
/// # Errors
/// The file could not be written, or the record is over [`MAX_CONFIG_RECORD`] bytes.
pub fn write_arm_config(dc: &DeviceConfig, path: &Path) -> std::io::Result<()> {
    let mut buf = [0u8; MAX_CONFIG_RECORD];
    let bytes = dc
        .encode(&mut buf)
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    std::fs::write(path, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_an_emulators_link_is_replaced() {
        let d = std::env::temp_dir().join(format!("chasles-emu-link-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let link = d.join("port");
        check_link_path(&link).unwrap();
        make_symlink(&link, "/dev/pts/4242").unwrap();
        assert_eq!(
            std::fs::read_link(&link).unwrap(),
            Path::new("/dev/pts/4242")
        );
        // An earlier (here: dangling) link to a pty is replaced in place.
        make_symlink(&link, "/dev/pts/7").unwrap();
        assert_eq!(std::fs::read_link(&link).unwrap(), Path::new("/dev/pts/7"));
        let file = d.join("notes.txt");
        std::fs::write(&file, "keep me").unwrap();
        let other = d.join("other");
        std::os::unix::fs::symlink(&file, &other).unwrap();
        for (p, what) in [
            (file.clone(), "a regular file".to_owned()),
            (d.clone(), "a directory".to_owned()),
            (
                other.clone(),
                format!("a symbolic link to {}", file.display()),
            ),
        ] {
            match make_symlink(&p, "/dev/pts/7") {
                Err(EmulatorError::SymlinkTaken { what: w, .. }) => assert_eq!(w, what),
                r => panic!("{}: {r:?}", p.display()),
            }
        }
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
        assert_eq!(std::fs::read_link(&other).unwrap(), file);
        // No temporary link is left behind.
        let names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 3, "{names:?}");
        assert!(is_pty_path(Path::new("/dev/pts/12")));
        assert!(is_pty_path(Path::new("/dev/ttys003")));
        assert!(!is_pty_path(Path::new("/dev/pts/")));
        assert!(!is_pty_path(Path::new("/dev/pts/1/../../sda")));
        assert!(!is_pty_path(Path::new("/home/me/port")));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn plant_options_pass_through_as_simulator_arguments() {
        assert!(SimPlant::default().is_default());
        assert!(SimPlant::default().args().is_empty());
        let p = SimPlant {
            kind: PlantKind::Torque,
            payload_kg: Some(0.5),
            gravity: Some(false),
            speed_up: Some(SpeedUp::Factor(10.0)),
            obstacles: vec![(2, -0.5), (1, 1.25)],
            brownout: Some((2.5, 0.3)),
            encoder_noise: Some(0.001),
            ..SimPlant::default()
        };
        let args: Vec<String> = p
            .args()
            .into_iter()
            .map(|a| a.into_string().unwrap())
            .collect();
        assert_eq!(
            args,
            [
                "--plant",
                "torque",
                "--payload",
                "0.5",
                "--gravity",
                "off",
                "--speed-up",
                "10",
                "--obstacle",
                "2:-0.5",
                "--obstacle",
                "1:1.25",
                "--brownout",
                "2.5:0.3",
                "--encoder-noise",
                "0.001"
            ]
        );
        let max = SimPlant {
            speed_up: Some(SpeedUp::Max),
            ..SimPlant::default()
        };
        assert_eq!(max.args(), ["--speed-up", "max"]);
        let servo = SimPlant {
            kind: PlantKind::Servo,
            unplug: vec![(3, 1.5)],
            bus_corruption: Some(0.01),
            fault_seed: Some(7),
            ..SimPlant::default()
        };
        assert_eq!(
            servo.args(),
            [
                "--plant",
                "servo",
                "--unplug",
                "3:1.5",
                "--bus-corruption",
                "0.01",
                "--fault-seed",
                "7"
            ]
        );
        let stepper = SimPlant {
            kind: PlantKind::Stepper,
            brownout: Some((5.0, 0.1)),
            stepper_encoder: true,
            ..SimPlant::default()
        };
        assert_eq!(
            stepper.args(),
            [
                "--plant",
                "stepper",
                "--brownout",
                "5:0.1",
                "--stepper-encoder"
            ]
        );
    }

    #[test]
    fn drive_options_pass_through_as_simulator_arguments() {
        let none = SimDrives::default();
        assert!(!none.physical());
        assert!(none.args().is_empty());
        let d = SimDrives {
            raw_offsets: Some(vec![100, 4000]),
            reversed: Some(vec![2]),
            seed: Some(9),
            steppers: vec![1],
            switches: Some(vec![-0.5]),
            truth: Some(PathBuf::from("/tmp/t.csv")),
        };
        assert!(d.physical());
        let args: Vec<String> = d
            .args()
            .into_iter()
            .map(|a| a.into_string().unwrap())
            .collect();
        assert_eq!(
            args,
            [
                "--raw-offsets",
                "100,4000",
                "--reversed",
                "2",
                "--seed",
                "9",
                "--steppers",
                "1",
                "--switches",
                "-0.5",
                "--truth",
                "/tmp/t.csv"
            ]
        );
        // The truth file alone keeps the joints ideal.
        let t = SimDrives {
            truth: Some(PathBuf::from("/tmp/t.csv")),
            ..SimDrives::default()
        };
        assert!(!t.physical());
    }

    #[test]
    fn finds_the_port_in_announcements() {
        assert_eq!(
            port_in("chasles-sim: listening on /dev/pts/7").as_deref(),
            Some("/dev/pts/7")
        );
        assert_eq!(
            port_in("char device redirected to /dev/pts/12 (label serial0)").as_deref(),
            Some("/dev/pts/12")
        );
        assert_eq!(port_in("booting"), None);
    }
}
