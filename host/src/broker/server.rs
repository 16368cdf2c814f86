//! The broker itself: one thread that owns the serial port and the listening socket and
//! moves frames between them (see [`super`] for the rules it keeps).

use std::collections::{HashMap, VecDeque};
use std::io::{self, Read, Write};
use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use chasles_core::wire::{
    self, Command, Decoder, DeviceMsg, LinkError, Refusal, Request, Response,
};

use super::{trust, CONTROL_LEASE};
use crate::client::{Link, SerialLink};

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

/// Retries a session may make under one sequence number are recognised among its last
/// this many requests.
const SEQ_MEMORY: usize = 64;
/// Output queued for a session that does not read (a stalled observer) beyond which it
/// is dropped rather than holding up the others.
const MAX_BACKLOG: usize = 1 << 20;
/// How long a forwarded request waits for its reply before the broker forgets it.
const PENDING_TTL: Duration = Duration::from_secs(5);
/// How often to try reopening the port after it hung up.
const REOPEN_EVERY: Duration = Duration::from_millis(200);

/// One connected program.
struct Session {
    stream: UnixStream,
    rx: Decoder,
    /// `(its seq, payload CRC, broker seq)` of its recent requests.
    seqs: VecDeque<(u32, u32, u32)>,
    out: Vec<u8>,
    gone: bool,
}

/// A request forwarded to the device, waiting for its reply.
struct Pending {
    session: u64,
    seq: u32,
    at: Instant,
}

/// A port broker: the serial port, the socket, and the sessions.
pub struct Broker {
    port: String,
    socket: PathBuf,
    /// The socket file's device and inode: only that file is removed on drop.
    socket_id: (u64, u64),
    uid: u32,
    listener: UnixListener,
    link: SerialLink,
    link_up: bool,
    last_reopen: Instant,
    rx: Decoder,
    sessions: HashMap<u64, Session>,
    next_session: u64,
    pending: HashMap<u32, Pending>,
    next_seq: u32,
    /// The controlling session and when it last sent a control command.
    controller: Option<(u64, Instant)>,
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
        let link = SerialLink::open(port, baud).map_err(|cause| BrokerError::Open {
            port: port.to_owned(),
            cause,
        })?;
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
            sessions: HashMap::new(),
            next_session: 1,
            pending: HashMap::new(),
            next_seq: seed(),
            controller: None,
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
            self.accept()?;
            self.read_sessions();
            self.read_device();
            self.write_sessions();
            self.drop_gone();
            let now = Instant::now();
            self.pending
                .retain(|_, p| now.duration_since(p.at) < PENDING_TTL);
        }
        Ok(())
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
                            seqs: VecDeque::new(),
                            out: Vec::new(),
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

    fn read_sessions(&mut self) {
        let ids: Vec<u64> = self.sessions.keys().copied().collect();
        let mut buf = [0u8; 4096];
        for id in ids {
            let mut payloads = Vec::new();
            let Some(s) = self.sessions.get_mut(&id) else {
                continue;
            };
            loop {
                match s.stream.read(&mut buf) {
                    Ok(0) => {
                        s.gone = true;
                        break;
                    }
                    Ok(n) => {
                        for &b in buf.get(..n).unwrap_or(&[]) {
                            match s.rx.push(b) {
                                Some(Ok(p)) => payloads.push(p.to_vec()),
                                Some(Err(_)) => payloads.push(Vec::new()),
                                None => {}
                            }
                        }
                    }
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(_) => {
                        s.gone = true;
                        break;
                    }
                }
            }
            for p in payloads {
                self.on_request(id, &p);
            }
        }
    }

    /// One frame from session `id` (empty: a frame that did not check out).
    fn on_request(&mut self, id: u64, payload: &[u8]) {
        if payload.is_empty() {
            self.send_session(id, &DeviceMsg::FrameDropped(LinkError::BadCrc));
            return;
        }
        let req = match wire::decode_request(payload) {
            Ok(r) => r,
            Err((Some(seq), e)) => {
                self.reply(id, seq, Err(e));
                return;
            }
            Err((None, _)) => {
                self.send_session(id, &DeviceMsg::FrameDropped(LinkError::Undecodable));
                return;
            }
        };
        let control = !req.command.is_query() && req.command != Command::EStop;
        if control {
            match self.controller {
                Some((owner, at)) if owner != id && at.elapsed() < CONTROL_LEASE => {
                    self.reply(id, req.seq, Err(Refusal::NotController));
                    return;
                }
                _ => self.controller = Some((id, Instant::now())),
            }
        }
        let digest = wire::frame::CRC32C.checksum(payload);
        let Some(line_seq) = self.line_seq(id, req.seq, digest) else {
            return;
        };
        self.pending.insert(
            line_seq,
            Pending {
                session: id,
                seq: req.seq,
                at: Instant::now(),
            },
        );
        self.send_device(&Request {
            seq: line_seq,
            command: req.command,
        });
    }

    /// The line's sequence number for session `id`'s request `seq` (the same one for a
    /// retry: same number, same bytes).
    fn line_seq(&mut self, id: u64, seq: u32, digest: u32) -> Option<u32> {
        let fresh = self.next_seq;
        let s = self.sessions.get_mut(&id)?;
        if let Some(&(_, _, line)) = s.seqs.iter().find(|(q, d, _)| *q == seq && *d == digest) {
            return Some(line);
        }
        self.next_seq = self.next_seq.wrapping_add(1);
        if s.seqs.len() == SEQ_MEMORY {
            s.seqs.pop_front();
        }
        s.seqs.push_back((seq, digest, fresh));
        Some(fresh)
    }

    fn send_device(&mut self, req: &Request) {
        let Ok(frame) = wire::encode(req) else {
            return;
        };
        if self.link_up && self.link.send(&frame).is_err() {
            self.link_up = false;
        }
    }

    fn read_device(&mut self) {
        if !self.link_up {
            if self.last_reopen.elapsed() >= REOPEN_EVERY {
                self.last_reopen = Instant::now();
                if self.link.reopen().is_ok() {
                    self.link_up = true;
                    self.rx = Decoder::new();
                }
            }
            std::thread::sleep(Duration::from_millis(1));
            return;
        }
        let mut buf = [0u8; 4096];
        let n = match self.link.recv(&mut buf, Duration::from_millis(1)) {
            Ok(n) => n,
            Err(_) => {
                self.link_up = false;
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
                        self.reply(p.session, p.seq, r.result);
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

    fn reply(&mut self, id: u64, seq: u32, result: Result<wire::Reply, Refusal>) {
        self.send_session(id, &DeviceMsg::Response(Response { seq, result }));
    }

    fn send_session(&mut self, id: u64, msg: &DeviceMsg) {
        let Some(s) = self.sessions.get_mut(&id) else {
            return;
        };
        if let Ok(frame) = wire::encode(msg) {
            s.out.extend_from_slice(&frame);
        }
        if s.out.len() > MAX_BACKLOG {
            s.gone = true;
        }
    }

    fn write_sessions(&mut self) {
        for s in self.sessions.values_mut() {
            while !s.out.is_empty() && !s.gone {
                match s.stream.write(&s.out) {
                    Ok(0) => s.gone = true,
                    Ok(n) => {
                        s.out.drain(..n.min(s.out.len()));
                    }
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(_) => s.gone = true,
                }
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
            self.pending.retain(|_, p| p.session != id);
            if self.controller.is_some_and(|(owner, _)| owner == id) {
                self.controller = None;
                let seq = self.next_seq;
                self.next_seq = self.next_seq.wrapping_add(1);
                self.send_device(&Request {
                    seq,
                    command: Command::Stop,
                });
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

/// A starting sequence number unlikely to match a recent host's.
fn seed() -> u32 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32).rotate_left(16))
        .unwrap_or(7);
    (t ^ std::process::id().rotate_left(12)) | 0x4000_0000
}
