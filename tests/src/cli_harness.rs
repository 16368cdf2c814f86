//! Harness for the `chasles` command-line end-to-end tests (`tests/cli_*.rs`), after
//! ripgrep's `tests/util.rs`: the real binaries (built once, on first use), emulated
//! controllers to run them against, and fakes for the failure paths — a bare
//! pseudo-terminal nobody serves, and a tiny device speaking the framing with another
//! protocol version.

use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use chasles_host::emulator::{Emulator, EmulatorKind, EmulatorOptions};
use chasles_wire::{
    self as wire, Command as WireCommand, CostUnit, Decoder, DeviceMsg, Info, Reply, Response,
};
use serialport::{SerialPort, TTYPort};

pub use chasles_testkit::cli::{
    chasles_bin, numbers, scratch, sim_bin, Background, Invocation as Chasles, Run,
};
pub use chasles_testkit::fixtures::{root, ur5_urdf};

/// `chasles serve` on `port` with a broker directory of its own (`name` for the
/// scratch directory): the broker and the socket's path (`unix:PATH` reaches it as a
/// port). Two commands at once on one port need it: the port itself is exclusive.
pub fn serve(port: &str, name: &str) -> (Background, String) {
    let dir = scratch(name);
    std::fs::set_permissions(&dir, std::os::unix::fs::PermissionsExt::from_mode(0o700))
        .expect("the broker directory is private");
    let mut b = Chasles::on(port, &["serve"])
        .env("CHASLES_BROKER_DIR", &dir)
        .spawn();
    let socket = b.first_line();
    assert!(socket.ends_with(".sock"), "serve printed {socket:?}");
    (b, socket)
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
                            config: Default::default(),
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
