//! Harness for the `chasles` command-line end-to-end tests (`tests/cli_*.rs`), after
//! ripgrep's `tests/util.rs`: the real binaries (built once, on first use), emulated
//! controllers to run them against, and fakes for the failure paths — a bare
//! pseudo-terminal nobody serves, and a tiny device speaking the framing with another
//! protocol version.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};
use chasles_wire::{
    self as wire, Command as WireCommand, CostUnit, Decoder, DeviceMsg, Info, Reply, Response,
};
use serde_json::Value;
use serialport::{SerialPort, TTYPort};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// The bundled UR5-class URDF.
pub fn ur5_urdf() -> PathBuf {
    root().join("host/data/ur5.urdf")
}

/// Where the binaries are: `$CHASLES_BIN` / `$CHASLES_SIM` when set, else built here
/// once (`cargo build --profile test`, the profile this test is built with, so the
/// dependencies are shared) into the target directory this test runs from.
fn bins() -> &'static (PathBuf, PathBuf) {
    static BINS: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    BINS.get_or_init(|| {
        if let (Some(b), Some(s)) = (
            std::env::var_os("CHASLES_BIN"),
            std::env::var_os("CHASLES_SIM"),
        ) {
            return (PathBuf::from(b), PathBuf::from(s));
        }
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let st = Command::new(cargo)
            .current_dir(root())
            .args(["build", "--quiet", "--profile", "test"])
            .args(["-p", "chasles-host", "--bin", "chasles"])
            .args([
                "-p",
                "chasles-firmware",
                "--features",
                "chasles-firmware/sim",
            ])
            .args(["--bin", "chasles-sim"])
            .status()
            .expect("cargo runs");
        assert!(st.success(), "building chasles and chasles-sim failed");
        // target/<dir>/deps/cli_x-hash -> target/<dir>
        let exe = std::env::current_exe().expect("test executable path");
        let dir = exe
            .parent()
            .and_then(Path::parent)
            .expect("target directory")
            .to_path_buf();
        (dir.join("chasles"), dir.join("chasles-sim"))
    })
}

/// The `chasles` binary.
pub fn chasles_bin() -> &'static Path {
    &bins().0
}

/// The `chasles-sim` binary.
pub fn sim_bin() -> &'static Path {
    &bins().1
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root()
        .join("target/cli-tests")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

/// What a finished `chasles` run printed.
#[derive(Debug)]
pub struct Run {
    /// The command line, for messages.
    pub shown: String,
    /// Exit code.
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Wall-clock time.
    pub elapsed: Duration,
}

impl Run {
    fn from(shown: String, out: Output, elapsed: Duration) -> Self {
        Self {
            shown,
            code: out.status.code(),
            stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
            elapsed,
        }
    }

    /// Asserts the exit code, and that nothing panicked.
    pub fn code(self, code: i32) -> Self {
        assert_eq!(
            self.code,
            Some(code),
            "{}\nstdout: {}\nstderr: {}",
            self.shown,
            self.stdout,
            self.stderr
        );
        assert!(
            !self.stderr.contains("panicked"),
            "{}: {}",
            self.shown,
            self.stderr
        );
        self
    }

    /// Asserts success; returns stdout.
    pub fn ok(self) -> String {
        self.code(0).stdout
    }

    /// Asserts success and parses stdout as one JSON document.
    pub fn json(self) -> Value {
        let shown = self.shown.clone();
        let out = self.ok();
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{shown}: bad JSON ({e}): {out}"))
    }

    /// Asserts exit code `code` and a one-line `error: ...` on stderr containing every
    /// needle; returns that line.
    pub fn fails(self, code: i32, needles: &[&str]) -> String {
        let r = self.code(code);
        let line = r
            .stderr
            .lines()
            .rev()
            .find(|l| l.starts_with("error: "))
            .unwrap_or_else(|| panic!("{}: no `error:` line in {:?}", r.shown, r.stderr))
            .to_owned();
        for n in needles {
            assert!(line.contains(n), "{}: `{n}` not in: {line}", r.shown);
        }
        line
    }
}

/// One `chasles` invocation.
#[derive(Debug)]
pub struct Chasles {
    cmd: Command,
    shown: String,
}

impl Chasles {
    /// `chasles <args>`, with `CHASLES_PORT` cleared (tests say which port).
    pub fn new<S: AsRef<std::ffi::OsStr>>(args: impl IntoIterator<Item = S>) -> Self {
        let mut cmd = Command::new(chasles_bin());
        let mut shown = String::from("chasles");
        for a in args {
            shown.push(' ');
            shown.push_str(&a.as_ref().to_string_lossy());
            cmd.arg(a);
        }
        cmd.env_remove("CHASLES_PORT")
            .env("CHASLES_SIM", sim_bin())
            .stdin(Stdio::null());
        Self { cmd, shown }
    }

    /// `chasles <args> --port PORT`.
    pub fn on(port: &str, args: &[&str]) -> Self {
        let mut v: Vec<&str> = args.to_vec();
        v.extend(["--port", port]);
        Self::new(v)
    }

    /// Sets an environment variable.
    pub fn env(mut self, k: &str, v: impl AsRef<std::ffi::OsStr>) -> Self {
        self.cmd.env(k, v);
        self
    }

    /// Runs to completion.
    pub fn run(mut self) -> Run {
        let t = Instant::now();
        let out = self
            .cmd
            .output()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", self.shown));
        Run::from(self.shown, out, t.elapsed())
    }

    /// Starts it in the background.
    pub fn spawn(mut self) -> Background {
        let child = self
            .cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot run {}: {e}", self.shown));
        Background {
            child: Some(child),
            shown: self.shown,
        }
    }
}

/// A `chasles` process running in the background; killed when dropped.
#[derive(Debug)]
pub struct Background {
    child: Option<Child>,
    shown: String,
}

impl Background {
    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Reads the first line of its stdout (e.g. the port `chasles sim` prints).
    pub fn first_line(&mut self) -> String {
        let out = self
            .child
            .as_mut()
            .and_then(|c| c.stdout.as_mut())
            .expect("stdout piped");
        let mut line = Vec::new();
        let mut b = [0u8; 1];
        while out.read(&mut b).map(|n| n == 1).unwrap_or(false) && b[0] != b'\n' {
            line.push(b[0]);
        }
        String::from_utf8_lossy(&line).into_owned()
    }

    /// Sends a signal (`INT` is Ctrl-C) and waits for the result.
    pub fn signal(mut self, sig: &str) -> Run {
        let pid = self.pid();
        let st = Command::new("kill")
            .args([&format!("-{sig}"), &pid.to_string()])
            .status()
            .expect("kill runs");
        assert!(st.success());
        self.wait()
    }

    /// Sends SIGTERM (what Ctrl-C's handler also handles) and waits for the result.
    pub fn terminate(self) -> Run {
        self.signal("TERM")
    }

    /// Waits for it to end (at most 60 s).
    pub fn wait(&mut self) -> Run {
        self.wait_within(Duration::from_secs(60))
    }

    /// Waits for it to end, at most `max`: then it is killed (and its [`Run::code`]
    /// is `None`).
    pub fn wait_within(&mut self, max: Duration) -> Run {
        let mut child = self.child.take().expect("running");
        let t = Instant::now();
        loop {
            if child.try_wait().ok().flatten().is_some() {
                break;
            }
            if t.elapsed() > max {
                let _ = child.kill();
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().expect("output");
        Run::from(self.shown.clone(), out, t.elapsed())
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The host simulator, started through the host library's launcher.
pub fn start_sim() -> Emulator {
    let mut o = EmulatorOptions::default();
    o.kind = Some(EmulatorKind::Host);
    o.sim_bin = Some(sim_bin().to_path_buf());
    Emulator::start(&o).expect("chasles-sim starts")
}

/// The QEMU image (`CHASLES_QEMU_ELF`, set by `cargo xtask test`), started through the
/// host library's launcher. The QEMU tests are compiled ignored without the variable
/// (`tests/build.rs`); one that runs anyway fails here.
///
/// # Panics
/// When the variable is unset or names no file, or QEMU is not installed.
pub fn start_qemu() -> Emulator {
    let elf = crate::board::qemu_image();
    let mut o = EmulatorOptions::default();
    o.kind = Some(EmulatorKind::Qemu);
    o.qemu_elf = Some(elf);
    Emulator::start(&o).expect("QEMU starts")
}

/// A pseudo-terminal pair nobody serves: the path of its slave side (the master is
/// held open, so writes are accepted and never answered).
pub fn bare_pty() -> (TTYPort, String) {
    let (master, slave) = TTYPort::pair().expect("a pty pair");
    let path = slave.name().expect("slave path");
    drop(slave);
    (master, path)
}

/// A tiny device on a pseudo-terminal: answers `Ping` and `GetInfo` (with the
/// protocol version it is given) and nothing else.
pub struct FakeDevice {
    path: String,
    /// The commands received, in order (their `Debug` names).
    received: Arc<std::sync::Mutex<Vec<String>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl FakeDevice {
    /// The names of the commands received so far, in order.
    pub fn received(&self) -> Vec<String> {
        self.received.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Serves a fake device of `protocol_version`.
    pub fn start(protocol_version: u16) -> Self {
        let (mut master, slave) = TTYPort::pair().expect("a pty pair");
        let path = slave.name().expect("slave path");
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let received = Arc::new(std::sync::Mutex::new(Vec::new()));
        let log = received.clone();
        let thread = std::thread::spawn(move || {
            let _slave = slave; // keep the line up between host opens
            let _ = master.set_timeout(Duration::from_millis(20));
            let mut rx = Decoder::new();
            let mut buf = [0u8; 256];
            while !s.load(Ordering::SeqCst) {
                let n = match master.read(&mut buf) {
                    Ok(n) => n,
                    Err(_) => {
                        std::thread::sleep(Duration::from_millis(5));
                        continue;
                    }
                };
                for &b in &buf[..n] {
                    let Some(Ok(p)) = rx.push(b) else { continue };
                    let Ok(req) = wire::decode_request(p) else {
                        continue;
                    };
                    if let Ok(mut l) = log.lock() {
                        let name = format!("{:?}", req.command);
                        l.push(name.split([' ', '{', '(']).next().unwrap_or("").to_owned());
                    }
                    let reply = match req.command {
                        WireCommand::EStop => Reply::Done,
                        WireCommand::Ping { nonce } => Reply::Pong { nonce },
                        WireCommand::GetInfo => Reply::Info(Info {
                            protocol_version,
                            firmware: "fake-firmware".try_into().expect("fits"),
                            version: [0, 0, 1],
                            board: "fake".try_into().expect("fits"),
                            dof: 6,
                            tick_hz: 1000,
                            max_payload: 512,
                            telemetry_period: 0,
                            watchdog_ms: 500,
                            cost_unit: CostUnit::Nanoseconds,
                        }),
                        _ => continue,
                    };
                    let msg = DeviceMsg::Response(Response {
                        seq: req.seq,
                        result: Ok(reply),
                    });
                    let frame = wire::encode(&msg).expect("encodes");
                    let _ = master.write_all(&frame);
                }
            }
        });
        Self {
            path,
            received,
            stop,
            thread: Some(thread),
        }
    }

    /// The port to connect to.
    pub fn path(&self) -> &str {
        &self.path
    }
}

impl Drop for FakeDevice {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A JSON array of numbers.
pub fn numbers(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}
