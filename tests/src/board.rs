//! Helpers for the firmware end-to-end tests (`tests/firmware_*.rs`): start a board
//! (the host simulator `chasles-sim`, or the Cortex-M image under QEMU), open its
//! pseudo-terminal raw, and talk the wire protocol to it with a minimal client that
//! pings with retries on connect (QEMU's pty drops what is sent in its first second).
//!
//! This client is deliberately independent of `chasles-host`: the tests check the
//! firmware against the protocol definition itself.

use std::ffi::CString;
use std::io::{BufRead, BufReader};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use chasles_wire::{
    self as wire, Command, Decoder, DeviceMsg, Event, Info, JointVec, Refusal, Reply, Request,
    Telemetry, WirePose,
};

/// Which board a test runs against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `chasles-sim` on the host.
    Sim,
    /// The `thumbv7em-none-eabihf` image under `qemu-system-arm -machine mps2-an386`.
    Qemu,
}

/// QEMU boards of one test binary run one at a time: several emulated Cortex-Ms at
/// once on a 2-core machine miss ticks (`Overrun`) whatever the test does.
static QEMU_ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A running board; killed when dropped.
pub struct Board {
    child: Child,
    /// Held while a QEMU board runs (see [`QEMU_ONE_AT_A_TIME`]).
    _turn: Option<std::sync::MutexGuard<'static, ()>>,
    /// The pseudo-terminal to open.
    pub pty: PathBuf,
    /// Which board.
    pub kind: Kind,
}

impl Drop for Board {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Reads lines from `r` until `find` returns a path, or `timeout`.
fn wait_for_pty(
    r: impl std::io::Read + Send + 'static,
    find: fn(&str) -> Option<String>,
    timeout: Duration,
) -> Result<PathBuf, String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut sent = false;
        for line in BufReader::new(r).lines().map_while(Result::ok) {
            if !sent {
                if let Some(p) = find(&line) {
                    let _ = tx.send(p);
                    sent = true;
                    continue;
                }
            }
            eprintln!("[board] {line}");
        }
    });
    rx.recv_timeout(timeout)
        .map(PathBuf::from)
        .map_err(|_| "the board did not print its pseudo-terminal".to_string())
}

impl Board {
    /// Starts the host simulator (`sim_bin`), which exits when the test goes.
    ///
    /// # Panics
    /// When it cannot be started or prints no pty path.
    #[must_use]
    pub fn sim(sim_bin: &Path) -> Self {
        let mut child = Process::new(sim_bin)
            .arg("--exit-on-eof")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", sim_bin.display()));
        let out = child.stdout.take().expect("piped stdout");
        // Owned first, so a panic below still kills the process.
        let mut board = Self {
            _turn: None,
            child,
            pty: PathBuf::new(),
            kind: Kind::Sim,
        };
        board.pty = wait_for_pty(
            out,
            |l| {
                l.strip_prefix("chasles-sim: listening on ")
                    .map(str::to_owned)
            },
            Duration::from_secs(20),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        board
    }

    /// Boots `elf` under QEMU with UART0 on a pseudo-terminal.
    ///
    /// # Panics
    /// When QEMU cannot be started or prints no pty path.
    #[must_use]
    pub fn qemu(elf: &Path) -> Self {
        Self::qemu_with(elf, &[])
    }

    /// [`Board::qemu`] with more QEMU arguments (e.g. `-icount shift=0`).
    ///
    /// # Panics
    /// When QEMU cannot be started or prints no pty path.
    #[must_use]
    pub fn qemu_with(elf: &Path, extra: &[&str]) -> Self {
        let turn = QEMU_ONE_AT_A_TIME
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut child = Process::new("qemu-system-arm")
            .args(extra)
            .args([
                "-cpu",
                "cortex-m4",
                "-machine",
                "mps2-an386",
                "-nographic",
                "-monitor",
                "none",
                "-semihosting-config",
                "enable=on,target=native",
                "-serial",
                "pty",
                "-kernel",
            ])
            .arg(elf)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start qemu-system-arm: {e}"));
        // With `-monitor none`, QEMU prints `char device redirected to /dev/pts/N
        // (label serial0)` on stdout, followed by the firmware's semihosting output.
        let out = child.stdout.take().expect("piped stdout");
        let mut board = Self {
            _turn: Some(turn),
            child,
            pty: PathBuf::new(),
            kind: Kind::Qemu,
        };
        board.pty = wait_for_pty(
            out,
            |l| {
                l.split("redirected to ")
                    .nth(1)
                    .and_then(|r| r.split_whitespace().next())
                    .map(str::to_owned)
            },
            Duration::from_secs(20),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        board
    }

    /// Opens the board's port and connects (ping with retries).
    ///
    /// # Panics
    /// When the port cannot be opened or the board does not answer within 20 s.
    #[must_use]
    pub fn connect(&self) -> Client {
        let port = Port::open(&self.pty).unwrap_or_else(|e| panic!("{}: {e}", self.pty.display()));
        let mut c = Client::new(port);
        c.connect(Duration::from_secs(20))
            .unwrap_or_else(|e| panic!("connect to {:?} board: {e}", self.kind));
        c
    }

    /// Whether the board process is still running.
    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }
}

/// The QEMU image from `CHASLES_QEMU_ELF` (set by `cargo xtask test` and `cargo xtask
/// robustness`). Without it the QEMU tests are compiled ignored (`tests/build.rs`), so
/// they are reported as skipped, never as passed; a QEMU test that runs anyway (in CI,
/// or with `--ignored`) fails here.
///
/// # Panics
/// When the variable is unset, names no file, or `qemu-system-arm` is not installed.
#[must_use]
pub fn qemu_image() -> PathBuf {
    let Some(p) = std::env::var_os("CHASLES_QEMU_ELF").filter(|v| !v.is_empty()) else {
        panic!(
            "CHASLES_QEMU_ELF is unset: a QEMU test needs the image; run the tests through \
             `cargo xtask test` (or `cargo xtask robustness`), which build it and set it"
        )
    };
    let p = PathBuf::from(p);
    assert!(
        p.is_file(),
        "CHASLES_QEMU_ELF={} is not a file",
        p.display()
    );
    assert!(
        Process::new("qemu-system-arm")
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success()),
        "CHASLES_QEMU_ELF is set but qemu-system-arm does not run (apt-get install \
         qemu-system-arm)"
    );
    p
}

/// A pseudo-terminal (or serial device) opened raw and non-blocking.
pub struct Port {
    fd: OwnedFd,
}

fn cvt(r: libc::c_int) -> std::io::Result<libc::c_int> {
    if r < 0 {
        Err(std::io::Error::last_os_error())
    } else {
        Ok(r)
    }
}

impl Port {
    /// Opens `path` raw (no echo, no line editing, no CR/LF mapping), discarding
    /// whatever was waiting in it.
    ///
    /// # Errors
    /// Any OS error.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        let c = CString::new(path.as_os_str().as_encoded_bytes())
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        // SAFETY: plain libc calls on a descriptor this function owns.
        unsafe {
            let fd = cvt(libc::open(
                c.as_ptr(),
                libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC,
            ))?;
            let fd = OwnedFd::from_raw_fd(fd);
            let mut t: libc::termios = std::mem::zeroed();
            cvt(libc::tcgetattr(fd.as_raw_fd(), &mut t))?;
            libc::cfmakeraw(&mut t);
            cvt(libc::tcsetattr(fd.as_raw_fd(), libc::TCSANOW, &t))?;
            cvt(libc::tcflush(fd.as_raw_fd(), libc::TCIOFLUSH))?;
            Ok(Self { fd })
        }
    }

    /// Writes everything (waiting while the line is full).
    ///
    /// # Errors
    /// Any OS error but "would block".
    pub fn write_all(&mut self, mut bytes: &[u8]) -> std::io::Result<()> {
        let deadline = Instant::now() + Duration::from_secs(5);
        while !bytes.is_empty() {
            // SAFETY: `bytes` is valid for its length.
            let n = unsafe { libc::write(self.fd.as_raw_fd(), bytes.as_ptr().cast(), bytes.len()) };
            if n < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() != std::io::ErrorKind::WouldBlock || Instant::now() > deadline {
                    return Err(e);
                }
                std::thread::sleep(Duration::from_millis(1));
                continue;
            }
            bytes = bytes.get(usize::try_from(n).unwrap_or(0)..).unwrap_or(&[]);
        }
        Ok(())
    }

    /// Reads what is there, waiting up to `timeout` for the first byte.
    ///
    /// # Errors
    /// Any OS error but "would block" / "no one on the other side".
    pub fn read(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize> {
        let mut pfd = libc::pollfd {
            fd: self.fd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        let ms = libc::c_int::try_from(timeout.as_millis()).unwrap_or(libc::c_int::MAX);
        // SAFETY: one valid pollfd.
        let r = unsafe { libc::poll(&mut pfd, 1, ms) };
        if r <= 0 {
            return Ok(0);
        }
        // SAFETY: `buf` is valid for its length.
        let n = unsafe { libc::read(self.fd.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            return match e.raw_os_error() {
                Some(libc::EAGAIN | libc::EIO) => {
                    std::thread::sleep(Duration::from_millis(1));
                    Ok(0)
                }
                _ => Err(e),
            };
        }
        Ok(usize::try_from(n).unwrap_or(0))
    }
}

/// Why a request got no good answer.
#[derive(Debug)]
pub enum ClientError {
    /// No reply with the request's sequence number in time.
    Timeout,
    /// The device refused it.
    Refused(Refusal),
    /// The link failed.
    Io(std::io::Error),
}

impl std::fmt::Display for ClientError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Timeout => f.write_str("no reply in time"),
            Self::Refused(e) => write!(f, "refused: {e}"),
            Self::Io(e) => write!(f, "link: {e}"),
        }
    }
}

/// A minimal protocol client: requests matched to replies by sequence number;
/// telemetry and events collected on the way.
pub struct Client {
    port: Port,
    rx: Decoder,
    seq: u32,
    /// Telemetry frames received (oldest first).
    pub telemetry: Vec<Telemetry>,
    /// Events received.
    pub events: Vec<Event>,
    /// Frame errors the device reported.
    pub frame_errors: Vec<wire::ChannelError>,
    responses: Vec<wire::Response>,
}

impl Client {
    /// A client on an open port.
    #[must_use]
    pub fn new(port: Port) -> Self {
        Self {
            port,
            rx: Decoder::new(),
            seq: 0,
            telemetry: Vec::new(),
            events: Vec::new(),
            frame_errors: Vec::new(),
            responses: Vec::new(),
        }
    }

    /// Pings until the device answers (every 200 ms, up to `timeout`), then checks
    /// the protocol version.
    ///
    /// # Errors
    /// [`ClientError::Timeout`] when nothing answered; `Refused` for a version
    /// mismatch (reported as `UnknownCommand`).
    pub fn connect(&mut self, timeout: Duration) -> Result<Info, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            match self.request_with(
                Command::Ping {
                    nonce: 0xC0FF_EE00 ^ self.seq,
                },
                Duration::from_millis(200),
            ) {
                Ok(Reply::Pong { .. }) => break,
                Ok(_) | Err(ClientError::Refused(_)) | Err(ClientError::Timeout) => {}
                Err(e) => return Err(e),
            }
            if Instant::now() > deadline {
                return Err(ClientError::Timeout);
            }
        }
        let info = self.request(Command::GetInfo);
        // Replies to the pings that timed out arrive late (the device answers in order,
        // so before the ones waited for): they are not the test's.
        self.responses.clear();
        match info? {
            Reply::Info(i) if i.protocol_version == wire::PROTOCOL_VERSION => Ok(i),
            Reply::Info(_) => Err(ClientError::Refused(Refusal::UnknownCommand)),
            _ => Err(ClientError::Timeout),
        }
    }

    /// Sends raw bytes (garbage tests).
    ///
    /// # Errors
    /// The link failed.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), ClientError> {
        self.port.write_all(bytes).map_err(ClientError::Io)
    }

    /// Sends a request; its sequence number.
    ///
    /// # Errors
    /// The link failed.
    pub fn send(&mut self, command: Command) -> Result<u32, ClientError> {
        self.seq = self.seq.wrapping_add(1);
        let frame = wire::encode(&Request {
            seq: self.seq,
            command,
        })
        .map_err(|e| ClientError::Io(std::io::Error::other(e.to_string())))?;
        // A delimiter first: it ends any noise the device may be holding.
        let mut bytes = vec![0u8];
        bytes.extend_from_slice(&frame);
        self.port.write_all(&bytes).map_err(ClientError::Io)?;
        Ok(self.seq)
    }

    /// Takes the reply with sequence number `seq`, if it has arrived (for tests that
    /// keep several requests in flight).
    pub fn take_response(&mut self, seq: u32) -> Option<wire::Response> {
        let i = self.responses.iter().position(|r| r.seq == seq)?;
        Some(self.responses.remove(i))
    }

    /// Takes every reply received so far (oldest first).
    pub fn take_responses(&mut self) -> Vec<wire::Response> {
        std::mem::take(&mut self.responses)
    }

    /// Sends a request with a sequence number of the caller's choosing (duplicate and
    /// reordered sequence numbers); the client's own numbering is left as it is.
    ///
    /// # Errors
    /// The link failed.
    pub fn send_with_seq(&mut self, seq: u32, command: Command) -> Result<(), ClientError> {
        let frame = wire::encode(&Request { seq, command })
            .map_err(|e| ClientError::Io(std::io::Error::other(e.to_string())))?;
        let mut bytes = vec![0u8];
        bytes.extend_from_slice(&frame);
        self.port.write_all(&bytes).map_err(ClientError::Io)
    }

    /// Reads and sorts whatever arrives within `timeout`.
    ///
    /// # Errors
    /// The link failed.
    pub fn pump(&mut self, timeout: Duration) -> Result<(), ClientError> {
        let mut buf = [0u8; 512];
        let n = self.port.read(&mut buf, timeout).map_err(ClientError::Io)?;
        for &b in buf.get(..n).unwrap_or(&[]) {
            if let Some(Ok(p)) = self.rx.push(b) {
                match wire::decode::<DeviceMsg>(p) {
                    Ok(DeviceMsg::Response(r)) => self.responses.push(r),
                    Ok(DeviceMsg::Telemetry(t)) => self.telemetry.push(t),
                    Ok(DeviceMsg::Event(e)) => self.events.push(e),
                    Ok(DeviceMsg::FrameDropped(e)) => self.frame_errors.push(e),
                    Err(_) => {}
                }
            }
        }
        Ok(())
    }

    /// Sends `command` and waits up to `timeout` for its reply.
    ///
    /// # Errors
    /// [`ClientError`].
    pub fn request_with(
        &mut self,
        command: Command,
        timeout: Duration,
    ) -> Result<Reply, ClientError> {
        let seq = self.send(command)?;
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(i) = self.responses.iter().position(|r| r.seq == seq) {
                let r = self.responses.remove(i);
                return r.result.map_err(ClientError::Refused);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(ClientError::Timeout);
            }
            self.pump((deadline - now).min(Duration::from_millis(20)))?;
        }
    }

    /// [`Client::request_with`] with a 2 s timeout.
    ///
    /// # Errors
    /// [`ClientError`].
    pub fn request(&mut self, command: Command) -> Result<Reply, ClientError> {
        self.request_with(command, Duration::from_secs(2))
    }

    /// The device's state.
    ///
    /// # Panics
    /// When it does not answer with one.
    pub fn state(&mut self) -> Telemetry {
        match self.request(Command::GetState) {
            Ok(Reply::State(t)) => t,
            r => panic!("GetState: {r:?}"),
        }
    }

    /// Tool pose of the active model at `q`, computed on the device.
    ///
    /// # Panics
    /// When it does not answer with one.
    pub fn fk(&mut self, q: &[f32]) -> WirePose {
        let joints = JointVec::from_slice(q).expect("≤ 8 joints");
        match self.request(Command::ComputeFk { joints }) {
            Ok(Reply::Fk(p)) => p,
            r => panic!("ComputeFk: {r:?}"),
        }
    }

    /// Waits (a heartbeat every 100 ms to feed the watchdog) until the latest telemetry
    /// satisfies `done`; that telemetry.
    ///
    /// # Errors
    /// [`ClientError::Timeout`] after `timeout`.
    pub fn watch_until(
        &mut self,
        timeout: Duration,
        mut done: impl FnMut(&Telemetry) -> bool,
    ) -> Result<Telemetry, ClientError> {
        let deadline = Instant::now() + timeout;
        let mut next_ping = Instant::now();
        let mut seen = self.telemetry.len();
        loop {
            if let Some(t) = self
                .telemetry
                .get(seen..)
                .and_then(|n| n.iter().find(|t| done(t)))
            {
                return Ok(t.clone());
            }
            seen = self.telemetry.len();
            let now = Instant::now();
            if now >= deadline {
                return Err(ClientError::Timeout);
            }
            if now >= next_ping {
                // The controlling host's heartbeat: queries would not feed the watchdog.
                self.send(Command::Heartbeat)?;
                next_ping = now + Duration::from_millis(100);
            }
            self.pump(Duration::from_millis(20))?;
        }
    }
}
