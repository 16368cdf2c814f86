//! The broker itself: one thread that owns the serial port and the listening socket and
//! moves frames between them (see [`super`] for the rules it keeps).
//!
//! ```text
//!            ┌───────────── poll(2): the socket, the port, every session ─────────────┐
//!  session ──┤ read ≤ READ_BUDGET (in turn) ─ decode ─┬─ EStop ──▶ e-stop lane ─┐      │
//!  session ──┤                                        ├─ window full ─▶ Busy     ├─▶ port (non-blocking,
//!  session ──┤                                        └─ request ──▶ queue ──────┘      │  e-stop lane first)
//!            │  ◀── replies to their session, telemetry and events to all ◀── port      │
//!            └────────────────────────────────────────────────────────────────────────┘
//! ```
//!
//! Nothing in the loop blocks but `poll`: frames for the device wait in the broker's
//! queues and are written as the port takes them, output for a session waits in its
//! backlog. So one session's burst delays nobody's e-stop: the e-stop is written the
//! moment it is decoded, ahead of every queued frame.
//!
//! One file, ~900 lines: the broker is one poll loop over one state (sessions, the
//! device queue, the sequence map) that each of its steps reads and writes; in pieces,
//! every piece would reach into the others' fields.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::io::{self, Read, Write};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::os::unix::io::{AsRawFd, RawFd};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use chasles_wire::{
    self as wire, ChannelError, Command, Decoder, DeviceMsg, Refusal, Reply, Request, Response,
    RETRY_WINDOW_MS,
};
use nix::poll::{poll, PollFd, PollFlags};

use super::{CONTROL_LEASE, MAX_IN_FLIGHT};
use crate::client::{Channel, SerialChannel};
use crate::socket::trust;

/// Why a broker could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BrokerError {
    /// The serial port could not be opened.
    #[error("cannot open {port}: {cause}")]
    Open {
        /// The port.
        port: String,
        /// What the OS said.
        cause: io::Error,
    },
    /// Another broker answers on the socket already.
    #[error("a broker already serves {port} at {}", socket.display())]
    AlreadyServed {
        /// The port.
        port: String,
        /// Its socket.
        socket: PathBuf,
    },
    /// The socket's directory is not private to this user (see [`super`]).
    #[error("will not listen on {}: {cause}", socket.display())]
    Untrusted {
        /// The socket's path.
        socket: PathBuf,
        /// What is wrong with its directory.
        cause: io::Error,
    },
    /// Something that is not a socket is at the socket's path; it is left alone.
    #[error("will not listen on {}: it is {what}, not a socket, and is left as it is; choose another --socket", socket.display())]
    NotASocket {
        /// The path.
        socket: PathBuf,
        /// What is there (`a regular file`, `a directory`, `a symbolic link`, ...).
        what: &'static str,
    },
    /// The socket could not be created.
    #[error("cannot listen on {}: {cause}", socket.display())]
    Listen {
        /// The socket's path.
        socket: PathBuf,
        /// What the OS said.
        cause: io::Error,
    },
}

/// State-changing requests a session's retries are recognised among (its latest
/// ones), and for how long; a retry later than [`RETRY_WINDOW_MS`] after the first
/// copy is refused, not forwarded.
const SEQ_MEMORY: usize = 1024;
const SEQ_MEMORY_TTL: Duration = Duration::from_secs(60);
/// Bytes read from one session per turn: sessions are served in turn, so a burst from
/// one is read a slice at a time between the others'.
const READ_BUDGET: usize = 4096;
/// Output queued for a session beyond which it is not read until it catches up (its
/// requests wait in its socket: the sender slows down instead of the broker queueing).
const PAUSE_BACKLOG: usize = 256 << 10;
/// Output queued for a session that does not read (a stalled observer) beyond which it
/// is dropped rather than holding up the others.
const MAX_BACKLOG: usize = 1 << 20;
/// How long a forwarded request waits for its reply before the broker forgets it (and
/// the slot in its session's window is free again).
const PENDING_TTL: Duration = Duration::from_secs(5);
/// How often to try reopening the port after it hung up.
const REOPEN_EVERY: Duration = Duration::from_millis(200);
/// Longest wait in `poll` when nothing happens (how soon a stop request is seen).
const IDLE_WAIT: Duration = Duration::from_millis(50);
/// Bytes read from the port per turn.
const DEVICE_READ: usize = 16 << 10;

fn retry_window() -> Duration {
    Duration::from_millis(u64::from(RETRY_WINDOW_MS))
}

/// A state-changing request a session sent, kept for its retries.
struct Sent {
    seq: u32,
    digest: u32,
    line: u32,
    first: Instant,
}

/// Bytes waiting to be written to a session.
#[derive(Default)]
struct Backlog {
    buf: Vec<u8>,
    start: usize,
}

impl Backlog {
    fn len(&self) -> usize {
        self.buf.len() - self.start
    }

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn push(&mut self, bytes: &[u8]) {
        if self.start > 0 && self.start >= self.buf.len() / 2 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    fn pending(&self) -> &[u8] {
        self.buf.get(self.start..).unwrap_or(&[])
    }

    fn consume(&mut self, n: usize) {
        self.start = (self.start + n).min(self.buf.len());
        if self.start == self.buf.len() {
            self.buf.clear();
            self.start = 0;
        }
    }
}

/// One connected program.
struct Session {
    stream: UnixStream,
    rx: Decoder,
    /// Its recent state-changing requests, oldest first.
    sent: VecDeque<Sent>,
    /// Its requests forwarded and not answered yet (its window).
    in_flight: usize,
    out: Backlog,
    gone: bool,
}

/// A request forwarded to the device, waiting for its reply.
struct Pending {
    /// Who gets the reply: `(session, its seq)`; several for e-stops that shared one
    /// frame.
    waiters: Vec<(u64, u32)>,
    /// Counted in its session's window (every request but the e-stop).
    windowed: bool,
    at: Instant,
}

/// What a queued frame is, as far as the e-stop lane cares.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Lane {
    Normal,
    /// A `ClearFault`: an e-stop that overtakes it is repeated behind it.
    Clears,
    /// Such a repeated e-stop.
    EStopAgain,
}

/// A frame queued for the device.
struct Queued {
    frame: Vec<u8>,
    lane: Lane,
}

/// Frames for the device, written as the port takes them.
#[derive(Default)]
struct ToDevice {
    /// The frame being written and how much of it is out (it is finished first: a
    /// frame is never cut).
    current: Option<(Vec<u8>, usize)>,
    /// The e-stop lane: one frame, written before anything queued; e-stops that arrive
    /// while it waits share it (`estop_line` is its sequence number).
    estop: Option<Vec<u8>>,
    estop_line: Option<u32>,
    queue: VecDeque<Queued>,
}

impl ToDevice {
    fn is_empty(&self) -> bool {
        self.current.is_none() && self.estop.is_none() && self.queue.is_empty()
    }

    fn clear(&mut self) {
        *self = Self::default();
    }
}

/// A port broker: the serial port, the socket, and the sessions.
pub struct Broker {
    port: String,
    socket: PathBuf,
    /// The socket file's device and inode: only that file is removed on drop.
    socket_id: (u64, u64),
    uid: u32,
    listener: UnixListener,
    link: SerialChannel,
    link_up: bool,
    last_reopen: Instant,
    rx: Decoder,
    to_device: ToDevice,
    sessions: BTreeMap<u64, Session>,
    next_session: u64,
    /// Which session is read first this turn.
    turn: usize,
    pending: HashMap<u32, Pending>,
    next_seq: u32,
    /// The controlling session and when it last sent a control command.
    controller: Option<(u64, Instant)>,
    /// The device's current waypoint program and the session that opened it: only
    /// that session appends to it or runs it.
    program: Option<(u32, u64)>,
}

impl std::fmt::Debug for Broker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Broker")
            .field("port", &self.port)
            .field("socket", &self.socket)
            .field("sessions", &self.sessions.len())
            .finish_non_exhaustive()
    }
}

/// What is at a path that is not a socket, for [`BrokerError::NotASocket`].
fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_file() {
        "a regular file"
    } else if t.is_fifo() {
        "a named pipe"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else {
        "not a socket"
    }
}

/// Makes the port's reads and writes return at once (`EAGAIN`) instead of waiting.
fn set_nonblocking(fd: RawFd) -> io::Result<()> {
    use nix::fcntl::{fcntl, FcntlArg, OFlag};
    let flags = OFlag::from_bits_truncate(fcntl(fd, FcntlArg::F_GETFL)?);
    fcntl(fd, FcntlArg::F_SETFL(flags | OFlag::O_NONBLOCK))?;
    Ok(())
}

impl Broker {
    /// Opens `port` and listens on `socket` (default: [`socket_for`](super::socket_for)
    /// the port), in a directory private to this user (created `0700` when missing),
    /// on a socket file of mode `0600`. A stale socket (no broker answers on it) is
    /// replaced; anything else at that path is left alone and refused.
    ///
    /// # Errors
    /// [`BrokerError::Untrusted`], [`BrokerError::NotASocket`],
    /// [`BrokerError::AlreadyServed`], [`BrokerError::Open`], [`BrokerError::Listen`].
    pub fn bind(port: &str, socket: Option<PathBuf>, baud: u32) -> Result<Self, BrokerError> {
        let socket = socket.unwrap_or_else(|| super::socket_for(port));
        let listen = |cause| BrokerError::Listen {
            socket: socket.clone(),
            cause,
        };
        trust::private_dir(&trust::dir_of(&socket)).map_err(|cause| {
            if trust::is_untrusted(&cause) {
                BrokerError::Untrusted {
                    socket: socket.clone(),
                    cause,
                }
            } else {
                listen(cause)
            }
        })?;
        let stale = match std::fs::symlink_metadata(&socket) {
            Ok(m) if m.file_type().is_socket() => true,
            Ok(m) => {
                return Err(BrokerError::NotASocket {
                    socket,
                    what: kind_of(m.file_type()),
                })
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => false,
            Err(e) => return Err(listen(e)),
        };
        if stale && super::answers(&socket) {
            return Err(BrokerError::AlreadyServed {
                port: port.to_owned(),
                socket,
            });
        }
        let open = |cause| BrokerError::Open {
            port: port.to_owned(),
            cause,
        };
        let link = SerialChannel::open(port, baud).map_err(open)?;
        set_nonblocking(link.raw_fd().map_err(open)?).map_err(open)?;
        if stale {
            // Not answering (checked above): a leftover of a broker that died. Checked
            // again: only a socket is ever removed.
            if std::fs::symlink_metadata(&socket).is_ok_and(|m| m.file_type().is_socket()) {
                std::fs::remove_file(&socket).map_err(listen)?;
            }
        }
        let listener = UnixListener::bind(&socket).map_err(listen)?;
        // Whatever the umask made of it: this user's only (the directory is already).
        std::fs::set_permissions(&socket, std::fs::Permissions::from_mode(0o600))
            .map_err(listen)?;
        let m = std::fs::symlink_metadata(&socket).map_err(listen)?;
        listener.set_nonblocking(true).map_err(listen)?;
        Ok(Self {
            port: port.to_owned(),
            socket_id: (m.dev(), m.ino()),
            socket,
            uid: trust::my_uid(),
            listener,
            link,
            link_up: true,
            last_reopen: Instant::now(),
            rx: Decoder::new(),
            to_device: ToDevice::default(),
            sessions: BTreeMap::new(),
            next_session: 1,
            turn: 0,
            pending: HashMap::new(),
            next_seq: seed(),
            controller: None,
            program: None,
        })
    }

    /// The socket sessions connect to.
    #[must_use]
    pub fn socket(&self) -> &Path {
        &self.socket
    }

    /// Serves until `stop` becomes true.
    ///
    /// # Errors
    /// Accepting on the socket failed for a reason other than "nothing to accept".
    pub fn run(&mut self, stop: &AtomicBool) -> io::Result<()> {
        while !stop.load(Ordering::SeqCst) {
            self.wait();
            self.accept()?;
            self.read_device();
            self.read_sessions();
            self.write_device();
            self.write_sessions();
            self.drop_gone();
            self.expire();
        }
        Ok(())
    }

    /// Sleeps in `poll` until a session, the socket or the port has something (or can
    /// take what is queued for it).
    fn wait(&mut self) {
        let device = if self.link_up {
            self.link.raw_fd().ok()
        } else {
            None
        };
        let mut fds = Vec::with_capacity(self.sessions.len() + 2);
        fds.push(PollFd::new(self.listener.as_raw_fd(), PollFlags::POLLIN));
        if let Some(fd) = device {
            let mut ev = PollFlags::POLLIN;
            if !self.to_device.is_empty() {
                ev |= PollFlags::POLLOUT;
            }
            fds.push(PollFd::new(fd, ev));
        }
        for s in self.sessions.values() {
            let mut ev = PollFlags::empty();
            if s.out.len() <= PAUSE_BACKLOG {
                ev |= PollFlags::POLLIN;
            }
            if !s.out.is_empty() {
                ev |= PollFlags::POLLOUT;
            }
            fds.push(PollFd::new(s.stream.as_raw_fd(), ev));
        }
        let wait = if self.link_up {
            IDLE_WAIT
        } else {
            REOPEN_EVERY
                .saturating_sub(self.last_reopen.elapsed())
                .min(IDLE_WAIT)
        };
        let ms = i32::try_from(wait.as_millis()).unwrap_or(i32::MAX).max(1);
        let _ = poll(&mut fds, ms);
        // A session that hung up while paused is noticed by its next write or read.
    }

    fn accept(&mut self) -> io::Result<()> {
        loop {
            match self.listener.accept() {
                Ok((stream, _)) => {
                    // The socket is this user's only (mode 0600 in a private directory);
                    // a peer of another user (root, say) is turned away all the same.
                    match trust::peer_uid(&stream).map(|p| trust::same_user(p, self.uid)) {
                        Ok(Ok(())) => {}
                        Ok(Err(why)) => {
                            eprintln!("chasles: refused a session: {why}");
                            continue;
                        }
                        Err(_) => continue,
                    }
                    stream.set_nonblocking(true)?;
                    let id = self.next_session;
                    self.next_session += 1;
                    self.sessions.insert(
                        id,
                        Session {
                            stream,
                            rx: Decoder::new(),
                            sent: VecDeque::new(),
                            in_flight: 0,
                            out: Backlog::default(),
                            gone: false,
                        },
                    );
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(()),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
    }

    /// One read of at most [`READ_BUDGET`] from each session, in turn (the first one
    /// read changes every time), each frame handled as soon as it is decoded.
    fn read_sessions(&mut self) {
        let ids: Vec<u64> = self.sessions.keys().copied().collect();
        if ids.is_empty() {
            return;
        }
        self.turn = self.turn.wrapping_add(1);
        let first = self.turn % ids.len();
        let mut buf = [0u8; READ_BUDGET];
        for id in ids.iter().cycle().skip(first).take(ids.len()) {
            let Some(s) = self.sessions.get_mut(id) else {
                continue;
            };
            if s.gone || s.out.len() > PAUSE_BACKLOG {
                continue;
            }
            let n = match s.stream.read(&mut buf) {
                Ok(0) => {
                    s.gone = true;
                    continue;
                }
                Ok(n) => n,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                    ) =>
                {
                    continue
                }
                Err(_) => {
                    s.gone = true;
                    continue;
                }
            };
            let mut payloads = Vec::new();
            for &b in buf.get(..n).unwrap_or(&[]) {
                match s.rx.push(b) {
                    Some(Ok(p)) => payloads.push(p.to_vec()),
                    Some(Err(_)) => payloads.push(Vec::new()),
                    None => {}
                }
            }
            for p in payloads {
                self.on_request(*id, &p);
            }
        }
    }

    /// One frame from session `id` (empty: a frame that did not check out).
    fn on_request(&mut self, id: u64, payload: &[u8]) {
        if payload.is_empty() {
            self.send_session(id, &DeviceMsg::FrameDropped(ChannelError::BadCrc));
            return;
        }
        let req = match wire::decode_request(payload) {
            Ok(r) => r,
            Err((Some(seq), e)) => {
                self.reply(id, seq, Err(e));
                return;
            }
            Err((None, _)) => {
                self.send_session(id, &DeviceMsg::FrameDropped(ChannelError::Undecodable));
                return;
            }
        };
        if req.command == Command::EStop {
            self.estop(id, req.seq);
            return;
        }
        // A ramped stop, like the e-stop, is anyone's: an observer (a second
        // terminal, a dashboard) can always halt the arm without latching an e-stop.
        // It neither needs nor takes control.
        if !req.command.is_query() && req.command != Command::Stop {
            match self.controller {
                Some((owner, at)) if owner != id && at.elapsed() < CONTROL_LEASE => {
                    self.reply(id, req.seq, Err(Refusal::NotController));
                    return;
                }
                _ => self.controller = Some((id, Instant::now())),
            }
        }
        // A program is its uploader's: another session that took control since
        // cannot add to it or run it, even knowing its name.
        if let Command::ProgramAppend { program, .. } | Command::ProgramRun { program } =
            req.command
        {
            if self.program != Some((program, id)) {
                self.reply(id, req.seq, Err(Refusal::ProgramMismatch { current: 0 }));
                return;
            }
        }
        // Exactly once at any age: the retry of a state-changing request (same seq,
        // same bytes) goes to the device under the line number of its first copy, and
        // only within the retry window; the device executes queries and heartbeats
        // again anyway, so those get a fresh number each time.
        let kept = !req.command.is_query() && req.command != Command::Heartbeat;
        let digest = wire::frame::CRC32C.checksum(payload);
        let Some(s) = self.sessions.get(&id) else {
            return;
        };
        let in_flight = s.in_flight;
        let retry_of = if kept {
            s.sent
                .iter()
                .find(|e| e.seq == req.seq && e.digest == digest)
                .map(|e| (e.line, e.first))
        } else {
            None
        };
        let line = match retry_of {
            Some((_, first)) if first.elapsed() > retry_window() => {
                self.reply(id, req.seq, Err(Refusal::StaleRetry));
                return;
            }
            Some((line, _)) => line,
            None => self.next_seq,
        };
        let takes_slot = !self.pending.contains_key(&line);
        if takes_slot && in_flight >= MAX_IN_FLIGHT {
            self.reply(id, req.seq, Err(Refusal::Busy));
            return;
        }
        if retry_of.is_none() {
            self.next_seq = self.next_seq.wrapping_add(1);
        }
        let Some(s) = self.sessions.get_mut(&id) else {
            return;
        };
        if takes_slot {
            // (A retry whose first copy is still unanswered shares its slot.)
            s.in_flight += 1;
            self.pending.insert(
                line,
                Pending {
                    waiters: vec![(id, req.seq)],
                    windowed: true,
                    at: Instant::now(),
                },
            );
        }
        if retry_of.is_none() && kept {
            if s.sent.len() >= SEQ_MEMORY {
                s.sent.pop_front();
            }
            s.sent.push_back(Sent {
                seq: req.seq,
                digest,
                line,
                first: Instant::now(),
            });
        }
        let lane = if matches!(req.command, Command::ClearFault { .. }) {
            Lane::Clears
        } else {
            Lane::Normal
        };
        self.queue(
            &Request {
                seq: line,
                command: req.command,
            },
            lane,
        );
    }

    /// Session `id`'s e-stop `seq`: into the e-stop lane and out to the port at once.
    fn estop(&mut self, id: u64, seq: u32) {
        if !self.link_up {
            return; // no port to send it to; the session's retries find it back
        }
        if let Some(p) = self
            .to_device
            .estop_line
            .and_then(|line| self.pending.get_mut(&line))
        {
            // An e-stop frame is waiting for the port: this one rides along.
            p.waiters.push((id, seq));
            return;
        }
        let line = self.take_seq();
        self.pending.insert(
            line,
            Pending {
                waiters: vec![(id, seq)],
                windowed: false,
                at: Instant::now(),
            },
        );
        // A delimiter first: the device drops any partial frame it may hold.
        let mut frame = vec![0];
        frame.extend(
            encode(&Request {
                seq: line,
                command: Command::EStop,
            })
            .unwrap_or_default(),
        );
        self.to_device.estop = Some(frame);
        self.to_device.estop_line = Some(line);
        // A ClearFault queued before the e-stop arrived would run after it and undo
        // it; in arrival order the e-stop comes last, so it is repeated behind it.
        let clear_queued = self
            .to_device
            .queue
            .iter()
            .rev()
            .take_while(|q| q.lane != Lane::EStopAgain)
            .any(|q| q.lane == Lane::Clears);
        if clear_queued {
            let seq = self.take_seq();
            self.queue(
                &Request {
                    seq,
                    command: Command::EStop,
                },
                Lane::EStopAgain,
            );
        }
        self.write_device();
    }

    fn queue(&mut self, req: &Request, lane: Lane) {
        if let Some(frame) = encode(req) {
            self.to_device.queue.push_back(Queued { frame, lane });
        }
    }

    fn take_seq(&mut self) -> u32 {
        let s = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        s
    }

    /// Writes what the port takes now: the frame under way, then the e-stop lane, then
    /// the queue.
    fn write_device(&mut self) {
        if !self.link_up {
            self.to_device.clear();
            return;
        }
        let Ok(fd) = self.link.raw_fd() else {
            return;
        };
        loop {
            let td = &mut self.to_device;
            if td.current.is_none() {
                td.current = if let Some(f) = td.estop.take() {
                    td.estop_line = None;
                    Some((f, 0))
                } else {
                    td.queue.pop_front().map(|q| (q.frame, 0))
                };
            }
            let Some((frame, done)) = td.current.as_mut() else {
                return;
            };
            match nix::unistd::write(fd, frame.get(*done..).unwrap_or(&[])) {
                Ok(0) => return,
                Ok(n) => {
                    *done += n;
                    if *done >= frame.len() {
                        td.current = None;
                    }
                }
                Err(nix::errno::Errno::EAGAIN | nix::errno::Errno::EINTR) => return,
                Err(_) => {
                    self.link_up = false;
                    self.to_device.clear();
                    return;
                }
            }
        }
    }

    fn read_device(&mut self) {
        if !self.link_up {
            if self.last_reopen.elapsed() >= REOPEN_EVERY {
                self.last_reopen = Instant::now();
                if self.link.reopen().is_ok()
                    && self.link.raw_fd().and_then(set_nonblocking).is_ok()
                {
                    self.link_up = true;
                    self.rx = Decoder::new();
                }
            }
            return;
        }
        let Ok(fd) = self.link.raw_fd() else {
            return;
        };
        let mut buf = [0u8; DEVICE_READ];
        let n = match nix::unistd::read(fd, &mut buf) {
            // The port is raw with VMIN 1: no bytes is a hang-up, not "nothing yet".
            Ok(0) => {
                self.link_up = false;
                return;
            }
            Ok(n) => n,
            Err(nix::errno::Errno::EAGAIN | nix::errno::Errno::EINTR) => return,
            Err(_) => {
                self.link_up = false;
                self.to_device.clear();
                return;
            }
        };
        let mut msgs = Vec::new();
        for &b in buf.get(..n).unwrap_or(&[]) {
            if let Some(Ok(p)) = self.rx.push(b) {
                if let Ok(m) = wire::decode::<DeviceMsg>(p) {
                    msgs.push(m);
                }
            }
        }
        for m in msgs {
            match m {
                DeviceMsg::Response(r) => {
                    if let Some(p) = self.pending.remove(&r.seq) {
                        for (id, seq) in p.waiters {
                            if p.windowed {
                                self.release(id);
                            }
                            let result = match r.result {
                                Ok(Reply::ProgramOpened { program }) => {
                                    self.program = Some((program, id));
                                    r.result.clone()
                                }
                                // The device's program is not named to a session
                                // that does not own it.
                                Err(Refusal::ProgramMismatch { current })
                                    if self.program != Some((current, id)) =>
                                {
                                    Err(Refusal::ProgramMismatch { current: 0 })
                                }
                                ref other => other.clone(),
                            };
                            self.reply(id, seq, result);
                        }
                    }
                }
                other => {
                    let ids: Vec<u64> = self.sessions.keys().copied().collect();
                    for id in ids {
                        self.send_session(id, &other);
                    }
                }
            }
        }
    }

    /// A slot of session `id`'s window is free again.
    fn release(&mut self, id: u64) {
        if let Some(s) = self.sessions.get_mut(&id) {
            s.in_flight = s.in_flight.saturating_sub(1);
        }
    }

    fn reply(&mut self, id: u64, seq: u32, result: Result<wire::Reply, Refusal>) {
        self.send_session(id, &DeviceMsg::Response(Response { seq, result }));
    }

    fn send_session(&mut self, id: u64, msg: &DeviceMsg) {
        let Some(s) = self.sessions.get_mut(&id) else {
            return;
        };
        if s.gone {
            return;
        }
        if let Ok(frame) = wire::encode(msg) {
            s.out.push(&frame);
        }
        if s.out.len() > MAX_BACKLOG {
            s.gone = true;
        }
    }

    fn write_sessions(&mut self) {
        for s in self.sessions.values_mut() {
            while !s.out.is_empty() && !s.gone {
                match s.stream.write(s.out.pending()) {
                    Ok(0) => s.gone = true,
                    Ok(n) => s.out.consume(n),
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(_) => s.gone = true,
                }
            }
        }
    }

    /// Forgets replies that never came (freeing their windows' slots) and requests
    /// too old to be retried.
    fn expire(&mut self) {
        let now = Instant::now();
        let old: Vec<u32> = self
            .pending
            .iter()
            .filter(|(_, p)| now.duration_since(p.at) >= PENDING_TTL)
            .map(|(line, _)| *line)
            .collect();
        for line in old {
            if let Some(p) = self.pending.remove(&line) {
                if p.windowed {
                    for (id, _) in p.waiters {
                        self.release(id);
                    }
                }
            }
        }
        for s in self.sessions.values_mut() {
            while s
                .sent
                .front()
                .is_some_and(|e| now.duration_since(e.first) > SEQ_MEMORY_TTL)
            {
                s.sent.pop_front();
            }
        }
    }

    /// Forgets the sessions that closed; a controller that went away gets its arm
    /// stopped (ramped).
    fn drop_gone(&mut self) {
        let gone: Vec<u64> = self
            .sessions
            .iter()
            .filter(|(_, s)| s.gone)
            .map(|(id, _)| *id)
            .collect();
        for id in gone {
            self.sessions.remove(&id);
            for p in self.pending.values_mut() {
                p.waiters.retain(|(s, _)| *s != id);
            }
            self.pending.retain(|_, p| !p.waiters.is_empty());
            if self.controller.is_some_and(|(owner, _)| owner == id) {
                self.controller = None;
                let seq = self.take_seq();
                self.queue(
                    &Request {
                        seq,
                        command: Command::Stop,
                    },
                    Lane::Normal,
                );
            }
        }
    }
}

impl Drop for Broker {
    fn drop(&mut self) {
        // Only the socket this broker made: not whatever took its path since.
        let ours = std::fs::symlink_metadata(&self.socket)
            .is_ok_and(|m| m.file_type().is_socket() && (m.dev(), m.ino()) == self.socket_id);
        if ours {
            let _ = std::fs::remove_file(&self.socket);
        }
    }
}

fn encode(req: &Request) -> Option<Vec<u8>> {
    wire::encode(req).ok().map(|f| f.to_vec())
}

/// A starting sequence number unlikely to match a recent host's.
fn seed() -> u32 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32).rotate_left(16))
        .unwrap_or(7);
    (t ^ std::process::id().rotate_left(12)) | 0x4000_0000
}
