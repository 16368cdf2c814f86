//! The serial client: typed requests to a chasles controller, with timeouts, retries
//! and sequence-number matching, and the telemetry stream beside them.
//!
//! ```text
//!   Client::connect(path) ── open port ── Ping (retried until answered) ── GetInfo ── version check
//!
//!   client.state() ──▶ Request{seq, GetState} ─frame─▶ device
//!                  ◀── Response{seq, State}  ◀─frame─   (a reply with another seq: stale, ignored)
//!                      Telemetry / Event     ◀─frame─   → queued as Updates (next_update / updates)
//! ```
//!
//! - Every request has a timeout ([`ClientConfig::reply_timeout`]) and is sent again on
//!   a timeout up to [`ClientConfig::retries`] times with the same sequence number: the
//!   device executes a state-changing request once and answers a repeated sequence
//!   number with the stored reply (exactly once, protocol version 3), so a late reply
//!   to the first copy still counts and a retried move or `ClearFault` never runs twice.
//! - `ClearFault` names the fault it clears (protocol version 4); queries do not feed
//!   the device's motion watchdog, so [`Client::wait_move`] sends heartbeats for the
//!   move it waits on, and an observer's polling never keeps a dead host's move alive.
//! - Unsolicited messages (periodic [`Telemetry`], [`Event`]s) that arrive while a reply
//!   is awaited are queued, not lost; the stream reports lost frames as
//!   [`Update::Gap`]s (see [`telemetry`]).
//! - Errors say what was being done: `timed out after 200 ms waiting for reply to
//!   MoveToPose #17`.
//!
//! ```no_run
//! use chasles_core::wire::{MotionScale, Tolerance};
//! use chasles_host::client::{Client, PosePath, WaitOptions};
//!
//! let mut arm = Client::connect("/dev/ttyACM0")?;
//! println!("{} on {}", arm.info().firmware, arm.info().board);
//! let state = arm.state()?;
//! let mut target: Vec<f32> = state.positions.iter().copied().collect();
//! target[0] += 0.2;
//! // A jerk-limited joint move at half the velocity and acceleration limits.
//! let half = MotionScale { speed: 0.5, accel: 0.5 };
//! let planned = arm.move_joints_scaled(&target, half)?;
//! println!("move #{} planned {:?}", planned.move_id, planned.duration);
//! let done = arm.wait_move(planned.move_id, &WaitOptions::default(), |_| {})?;
//! println!("{:?} in {:?}", done.status, done.elapsed);
//! // Back to where the tool was on a straight line (PosePath::JointSpace: a joint
//! // move to the IK solution nearest the current joints instead).
//! let tol = Tolerance { position: 1e-3, orientation: 1e-2 };
//! let back = arm.move_pose(state.tool, tol, MotionScale::FULL, PosePath::Line)?;
//! arm.wait_move(back.planned.move_id, &WaitOptions::default(), |_| {})?;
//! # Ok::<(), chasles_host::client::ClientError>(())
//! ```

pub mod error;
pub mod link;
pub mod model;
pub mod telemetry;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use chasles_core::wire::{
    self, Command, Decoder, DeviceMsg, Event, Fault, FrameError, Gains, Info, JogFrame, JointVec,
    Mode, Model, MotionScale, MoveStatus, Reply, Request, Response, Telemetry, Tolerance, WirePose,
    PROTOCOL_VERSION,
};

use crate::urdf::UrdfChain;

pub use error::{ClientError, Millis};
pub use link::{list_ports, DeviceLink, Link, PortInfo, SerialLink, DEFAULT_BAUD};
pub use model::{chain_from_model, model_difference, model_from_chain};
pub use telemetry::{flag_names, Gap, GapTracker, LinkStats, Update};

/// Client settings (defaults suit a pseudo-terminal, QEMU and a USB serial board).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct ClientConfig {
    /// Baud rate of a real serial port (ignored by pseudo-terminals).
    pub baud: u32,
    /// How long one attempt of a request waits for its reply.
    pub reply_timeout: Duration,
    /// Extra attempts for requests that are safe to repeat (not moves).
    pub retries: u32,
    /// How long `connect` keeps pinging before giving up (QEMU's pseudo-terminal drops
    /// what is sent in the first second; real boards boot slowly).
    pub connect_timeout: Duration,
    /// How long each connection ping waits for its pong.
    pub ping_interval: Duration,
    /// Check the device's protocol version on connect.
    pub check_version: bool,
    /// Most updates kept for a reader that is not reading (oldest dropped first).
    pub max_queued: usize,
}

impl Default for ClientConfig {
    fn default() -> Self {
        Self {
            baud: DEFAULT_BAUD,
            reply_timeout: Duration::from_millis(200),
            retries: 2,
            connect_timeout: Duration::from_secs(5),
            ping_interval: Duration::from_millis(150),
            check_version: true,
            max_queued: 100_000,
        }
    }
}

/// The name of a reply, for messages.
#[must_use]
pub fn reply_name(r: &Reply) -> &'static str {
    match r {
        Reply::Pong { .. } => "Pong",
        Reply::Info(_) => "Info",
        Reply::Model(_) => "Model",
        Reply::State(_) => "State",
        Reply::Done => "Done",
        Reply::MoveStarted { .. } => "MoveStarted",
        Reply::Gains(_) => "Gains",
        Reply::Fk(_) => "Fk",
        Reply::MovePlanned { .. } => "MovePlanned",
        Reply::Inertias { .. } => "Inertias",
    }
}

/// Position (m) and orientation (rad) residuals under which an inverse-kinematics
/// answer for a pose that came through `f32` counts as reaching it.
const F32_POSE_TOLERANCE: (f64, f64) = (1e-6, 1e-5);

/// A move the device started, and how long it planned it to take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedMove {
    /// The move's id.
    pub move_id: u32,
    /// The planned duration ([`Reply::MovePlanned`]); `None` when the device answered
    /// only [`Reply::MoveStarted`] (firmware that does not plan its moves).
    pub duration: Option<Duration>,
}

/// How a pose move gets to its pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PosePath {
    /// Straight line of the tool (the device's `MoveLine`).
    #[default]
    Line,
    /// Joint-interpolated move to the inverse-kinematics solution nearest the current
    /// configuration (`MoveJointsScaled`).
    JointSpace,
}

/// A pose move the device started ([`Client::move_pose`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseMove {
    /// The move and its planned duration.
    pub planned: PlannedMove,
    /// For [`PosePath::JointSpace`]: the joint target sent.
    pub joints: Option<Vec<f32>>,
}

/// How [`Client::wait_move`] waits.
#[derive(Clone, Copy, Debug)]
#[non_exhaustive]
pub struct WaitOptions<'a> {
    /// Give up (with [`ClientError::MoveTimeout`]) after this long.
    pub timeout: Duration,
    /// Ask for the state this often; the requests also feed the device's command
    /// watchdog, which stops a move whose host went quiet.
    pub poll: Duration,
    /// When this becomes true the move is stopped (`Stop`) and waited for — e.g. set
    /// from a Ctrl-C handler.
    pub cancel: Option<&'a AtomicBool>,
}

impl Default for WaitOptions<'_> {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(60),
            poll: Duration::from_millis(50),
            cancel: None,
        }
    }
}

/// What [`Client::wait_move`] shows its callback.
#[derive(Clone, Copy, Debug)]
pub enum Seen<'a> {
    /// An item of the telemetry stream.
    Update(&'a Update),
    /// The answer to one of the wait's own state polls.
    State(&'a Telemetry),
}

/// How a move ended.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveOutcome {
    /// The move.
    pub move_id: u32,
    /// How it ended (`Reached`, `Stopped`, `Stalled`, `Preempted`, `Aborted`).
    pub status: MoveStatus,
    /// The device's state when the end was seen.
    pub state: Telemetry,
    /// From the start of the wait.
    pub elapsed: Duration,
    /// The wait's `cancel` flag stopped it.
    pub cancelled: bool,
}

/// Position error `‖p_d − p‖` (m) and orientation error (the angle of `Rᵀ R_d`, rad)
/// of the tool pose `actual` against `target`.
#[must_use]
pub fn pose_errors(target: &WirePose, actual: &WirePose) -> (f64, f64) {
    let a = actual.to_pose_unchecked::<f64>();
    a.error_to(&target.to_pose_unchecked::<f64>())
}

/// A sequence number nobody else's session is likely to use (a reply meant for an
/// earlier process, still in the port's buffer, must not match ours).
fn initial_seq() -> u32 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32).rotate_left(16))
        .unwrap_or(1);
    (t ^ std::process::id().rotate_left(8)) & 0x3fff_ffff
}

/// A connection to one controller (see the module docs).
pub struct Client<L: Link = DeviceLink> {
    link: L,
    cfg: ClientConfig,
    rx: Decoder,
    seq: u32,
    info: Info,
    responses: VecDeque<Response>,
    updates: VecDeque<Update>,
    gaps: GapTracker,
    stats: LinkStats,
}

impl<L: Link> std::fmt::Debug for Client<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("port", &self.link.name())
            .field("info", &self.info)
            .finish_non_exhaustive()
    }
}

fn placeholder_info() -> Info {
    Info {
        protocol_version: 0,
        firmware: Default::default(),
        version: [0; 3],
        board: Default::default(),
        dof: 0,
        tick_hz: 0,
        max_payload: 0,
        telemetry_period: 0,
        watchdog_ms: 0,
        cost_unit: wire::CostUnit::Nanoseconds,
    }
}

impl Client<DeviceLink> {
    /// Opens the serial port or pseudo-terminal `path` and connects with the default
    /// [`ClientConfig`].
    ///
    /// # Errors
    /// See [`Client::connect_with`].
    pub fn connect(path: &str) -> Result<Self, ClientError> {
        Self::connect_with(path, ClientConfig::default())
    }

    /// Opens `path` and connects: pings until the device answers (or
    /// `cfg.connect_timeout` passes), reads its [`Info`] and checks the protocol version.
    ///
    /// # Errors
    /// [`ClientError::Open`] when the port cannot be opened, [`ClientError::NoAnswer`]
    /// when nothing answers, [`ClientError::VersionMismatch`] when the firmware speaks
    /// another protocol version.
    pub fn connect_with(path: &str, cfg: ClientConfig) -> Result<Self, ClientError> {
        let link = DeviceLink::open(path, cfg.baud).map_err(|cause| ClientError::Open {
            port: path.to_owned(),
            cause,
        })?;
        Self::over(link, cfg)
    }
}

impl Client<DeviceLink> {
    /// Opens `path` (or the session of the broker serving it) and sends
    /// [`Command::EStop`] as the very first frame — before any
    /// ping, version check or other handshake, so it works on a device that speaks
    /// another protocol version — again every 50 ms until the device acknowledges it
    /// (a pseudo-terminal drops what arrives in the first moments after it is opened;
    /// a booting board reads nothing yet) or `cfg.connect_timeout` passes. Returns the
    /// client, not yet handshaken, and the time from opening the port to the
    /// acknowledgement.
    ///
    /// # Errors
    /// [`ClientError::Open`], [`ClientError::NoAnswer`] when nothing acknowledged the
    /// e-stop, or a link error.
    pub fn estop_first(path: &str, cfg: ClientConfig) -> Result<(Self, Duration), ClientError> {
        let start = Instant::now();
        let link = DeviceLink::open(path, cfg.baud).map_err(|cause| ClientError::Open {
            port: path.to_owned(),
            cause,
        })?;
        let mut c = Self::unconnected(link, cfg);
        let seq = c.next_seq();
        let frame = wire::encode(&Request {
            seq,
            command: Command::EStop,
        })
        .map_err(|cause| ClientError::Encode {
            command: "EStop",
            cause,
        })?;
        let mut attempts = 0u32;
        loop {
            attempts += 1;
            c.send_frame(&frame, || format!("sending EStop #{seq}"))?;
            let deadline = Instant::now() + Duration::from_millis(50);
            while Instant::now() < deadline {
                if let Some(r) = c.take_response(seq) {
                    return match r.result {
                        Ok(_) => Ok((c, start.elapsed())),
                        Err(error) => Err(ClientError::Refused {
                            command: "EStop",
                            seq,
                            error,
                        }),
                    };
                }
                let left = deadline.saturating_duration_since(Instant::now());
                c.pump(left, || format!("waiting for reply to EStop #{seq}"))?;
            }
            if start.elapsed() >= c.cfg.connect_timeout {
                return Err(ClientError::NoAnswer {
                    port: path.to_owned(),
                    waited: start.elapsed(),
                    attempts,
                });
            }
        }
    }
}

impl<L: Link> Client<L> {
    /// A client over `link` that has not talked to the device yet.
    fn unconnected(link: L, cfg: ClientConfig) -> Self {
        Self {
            link,
            cfg,
            rx: Decoder::new(),
            seq: initial_seq(),
            info: placeholder_info(),
            responses: VecDeque::new(),
            updates: VecDeque::new(),
            gaps: GapTracker::new(0),
            stats: LinkStats::default(),
        }
    }

    /// Pings, reads the device's [`Info`] and checks its protocol version (what
    /// [`Client::connect_with`] does after opening the port): for a client made by
    /// [`Client::estop_first`].
    ///
    /// # Errors
    /// [`ClientError::NoAnswer`], [`ClientError::VersionMismatch`], or a link error.
    pub fn handshake_now(&mut self) -> Result<(), ClientError> {
        self.handshake()
    }

    /// Connects over an already open link (see [`Client::connect_with`]).
    ///
    /// # Errors
    /// [`ClientError::NoAnswer`], [`ClientError::VersionMismatch`], or a link error.
    pub fn over(link: L, cfg: ClientConfig) -> Result<Self, ClientError> {
        let mut c = Self::unconnected(link, cfg);
        c.handshake()?;
        Ok(c)
    }

    /// The device's description as read on connect (or by the latest
    /// [`get_info`](Self::get_info)).
    #[must_use]
    pub fn info(&self) -> &Info {
        &self.info
    }

    /// The port's name.
    #[must_use]
    pub fn port(&self) -> &str {
        self.link.name()
    }

    /// The settings in force.
    #[must_use]
    pub fn config(&self) -> &ClientConfig {
        &self.cfg
    }

    /// Changes the settings (e.g. a longer reply timeout for a slow board).
    pub fn set_config(&mut self, cfg: ClientConfig) {
        self.cfg = cfg;
    }

    /// What the client has seen on the link since it connected.
    #[must_use]
    pub fn stats(&self) -> LinkStats {
        let s = self.rx.stats();
        LinkStats {
            frames_ok: s.ok,
            bad_crc: s.bad_crc,
            truncated: s.truncated,
            oversized: s.oversized,
            ..self.stats
        }
    }

    /// The link, e.g. to inject bytes in a test.
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    fn next_seq(&mut self) -> u32 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    fn io_error(&self, doing: String, source: std::io::Error) -> ClientError {
        if error::is_hangup(&source) {
            ClientError::Disconnected {
                port: self.link.name().to_owned(),
                doing,
            }
        } else {
            ClientError::Io {
                port: self.link.name().to_owned(),
                doing,
                cause: source,
            }
        }
    }

    fn send_frame(&mut self, frame: &[u8], doing: impl Fn() -> String) -> Result<(), ClientError> {
        // A delimiter first ends whatever partial frame the device may hold (bytes lost
        // while the port was being opened), so this frame is not lost with it.
        let mut bytes = Vec::with_capacity(frame.len() + 1);
        bytes.push(0);
        bytes.extend_from_slice(frame);
        self.link
            .send(&bytes)
            .map_err(|e| self.io_error(doing(), e))
    }

    /// Reads what arrives within `timeout` (returning as soon as something did) and
    /// sorts the decoded messages: responses for the waiter, the rest to the stream.
    fn pump(&mut self, timeout: Duration, doing: impl Fn() -> String) -> Result<(), ClientError> {
        let mut buf = [0u8; 4096];
        let n = self
            .link
            .recv(&mut buf, timeout)
            .map_err(|e| self.io_error(doing(), e))?;
        for &b in buf.get(..n).unwrap_or(&[]) {
            let msg = match self.rx.push(b) {
                None | Some(Err(_)) => continue, // bad frames are counted by the decoder
                Some(Ok(payload)) => wire::decode::<DeviceMsg>(payload),
            };
            match msg {
                Ok(m) => self.route(m),
                Err(FrameError::Undecodable) | Err(_) => {
                    self.stats.undecodable = self.stats.undecodable.wrapping_add(1);
                }
            }
        }
        Ok(())
    }

    fn route(&mut self, m: DeviceMsg) {
        match m {
            DeviceMsg::Response(r) => self.responses.push_back(r),
            DeviceMsg::Telemetry(t) => {
                self.stats.telemetry = self.stats.telemetry.wrapping_add(1);
                if let Some(u) = self.gaps.observe(t.tick, t.counters.loop_overruns) {
                    if let Update::Gap(g) = &u {
                        self.stats.telemetry_missed =
                            self.stats.telemetry_missed.wrapping_add(g.missed);
                    }
                    self.queue(u);
                }
                self.queue(Update::Telemetry(t));
            }
            DeviceMsg::Event(e) => self.queue(Update::Event(e)),
            DeviceMsg::FrameError(_) => {
                self.stats.device_frame_errors = self.stats.device_frame_errors.wrapping_add(1);
            }
        }
    }

    fn queue(&mut self, u: Update) {
        if self.updates.len() >= self.cfg.max_queued.max(1) {
            self.updates.pop_front();
            self.stats.queue_dropped = self.stats.queue_dropped.wrapping_add(1);
        }
        self.updates.push_back(u);
    }

    fn take_response(&mut self, seq: u32) -> Option<Response> {
        while let Some(r) = self.responses.pop_front() {
            if r.seq == seq {
                return Some(r);
            }
            self.stats.stale_replies = self.stats.stale_replies.wrapping_add(1);
        }
        None
    }

    /// Sends `command` and waits for its reply, with the timeout and the retries of the
    /// [`ClientConfig`] (same sequence number: the device does not execute it twice).
    ///
    /// # Errors
    /// [`ClientError::Timeout`] with the command's name and sequence number,
    /// [`ClientError::Refused`] when the device answered with an error, or a link
    /// error.
    pub fn request(&mut self, command: Command) -> Result<Reply, ClientError> {
        let name = command.name();
        let seq = self.next_seq();
        let frame =
            wire::encode(&Request { seq, command }).map_err(|cause| ClientError::Encode {
                command: name,
                cause,
            })?;
        let attempts_max = 1 + self.cfg.retries;
        let start = Instant::now();
        let mut attempts = 0;
        loop {
            attempts += 1;
            if attempts > 1 {
                self.stats.retries = self.stats.retries.wrapping_add(1);
            }
            self.send_frame(&frame, || format!("sending {name} #{seq}"))?;
            let frame_errors = self.stats.device_frame_errors;
            let deadline = Instant::now() + self.cfg.reply_timeout;
            loop {
                if let Some(r) = self.take_response(seq) {
                    return r.result.map_err(|error| ClientError::Refused {
                        command: name,
                        seq,
                        error,
                    });
                }
                let now = Instant::now();
                if now >= deadline {
                    break;
                }
                // The device could not read our frame: send it again now.
                if self.stats.device_frame_errors != frame_errors && attempts < attempts_max {
                    break;
                }
                self.pump(deadline - now, || {
                    format!("waiting for reply to {name} #{seq}")
                })?;
            }
            if attempts >= attempts_max {
                return Err(ClientError::Timeout {
                    command: name,
                    seq,
                    waited: start.elapsed(),
                    attempts,
                });
            }
        }
    }

    fn handshake(&mut self) -> Result<(), ClientError> {
        let start = Instant::now();
        let first_seq = self.seq.wrapping_add(1);
        let mut attempts = 0u32;
        self.rx.reset();
        self.responses.clear();
        let undecodable_before = self.stats.undecodable;
        'ping: loop {
            attempts += 1;
            let seq = self.next_seq();
            let frame = wire::encode(&Request {
                seq,
                command: Command::Ping { nonce: seq },
            })
            .map_err(|cause| ClientError::Encode {
                command: "Ping",
                cause,
            })?;
            self.send_frame(&frame, || format!("sending connection Ping #{seq}"))?;
            let deadline = Instant::now() + self.cfg.ping_interval;
            loop {
                // A pong to any of this handshake's pings will do: the first ones may
                // have been answered late.
                while let Some(r) = self.responses.pop_front() {
                    let ours = r.seq.wrapping_sub(first_seq) <= seq.wrapping_sub(first_seq);
                    if ours && matches!(r.result, Ok(Reply::Pong { nonce }) if nonce == r.seq) {
                        break 'ping;
                    }
                    self.stats.stale_replies = self.stats.stale_replies.wrapping_add(1);
                }
                let now = Instant::now();
                if now >= deadline {
                    break;
                }
                self.pump(deadline - now, || {
                    format!("waiting for reply to connection Ping #{seq}")
                })?;
            }
            if start.elapsed() >= self.cfg.connect_timeout {
                let garbled = self.stats.undecodable.wrapping_sub(undecodable_before);
                if garbled > 0 {
                    // Frames with good CRCs that are not our messages: another protocol.
                    return Err(ClientError::Undecodable {
                        port: self.link.name().to_owned(),
                        frames: garbled,
                        host: PROTOCOL_VERSION,
                    });
                }
                return Err(ClientError::NoAnswer {
                    port: self.link.name().to_owned(),
                    attempts,
                    waited: start.elapsed(),
                });
            }
        }
        // Late pongs to the other pings are of no interest.
        self.responses.clear();
        let info = self.get_info_unchecked()?;
        if self.cfg.check_version && info.protocol_version != PROTOCOL_VERSION {
            let v = info.version;
            return Err(ClientError::VersionMismatch {
                port: self.link.name().to_owned(),
                device: info.protocol_version,
                host: PROTOCOL_VERSION,
                firmware: info.firmware.as_str().to_owned(),
                version: format!("{}.{}.{}", v[0], v[1], v[2]),
                board: info.board.as_str().to_owned(),
            });
        }
        self.gaps = GapTracker::new(info.telemetry_period);
        self.info = info;
        Ok(())
    }

    /// Reopens the port and connects again (after [`ClientError::Disconnected`] or a
    /// device restart), trying until `timeout` passes. Queued updates are kept.
    ///
    /// # Errors
    /// The last failure when the device did not come back in time.
    pub fn reconnect(&mut self, timeout: Duration) -> Result<(), ClientError> {
        let start = Instant::now();
        loop {
            let err = match self.link.reopen() {
                Ok(()) => match self.handshake() {
                    Ok(()) => return Ok(()),
                    Err(e @ ClientError::VersionMismatch { .. }) => return Err(e),
                    Err(e) => e,
                },
                Err(cause) => ClientError::Open {
                    port: self.link.name().to_owned(),
                    cause,
                },
            };
            if start.elapsed() >= timeout {
                return Err(err);
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    // ----- the telemetry stream -----

    /// The next item of the telemetry stream, waiting up to `timeout` for one.
    ///
    /// # Errors
    /// A link error (e.g. [`ClientError::Disconnected`]).
    pub fn next_update(&mut self, timeout: Duration) -> Result<Option<Update>, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(u) = self.updates.pop_front() {
                return Ok(Some(u));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            self.pump(deadline - now, || "reading telemetry".into())?;
            // Replies nobody waits for are stale.
            self.stats.stale_replies = self
                .stats
                .stale_replies
                .wrapping_add(u32::try_from(self.responses.len()).unwrap_or(u32::MAX));
            self.responses.clear();
        }
    }

    /// The telemetry stream for the next `duration`: an iterator that ends when the
    /// time is up, or after yielding a link error.
    pub fn updates(&mut self, duration: Duration) -> Updates<'_, L> {
        Updates {
            client: self,
            deadline: Instant::now() + duration,
            failed: false,
        }
    }

    /// Drops queued updates (e.g. before starting a recording).
    pub fn clear_updates(&mut self) {
        self.updates.clear();
        self.gaps.reset();
    }

    // ----- typed requests -----

    fn unexpected(&self, command: &'static str, r: &Reply) -> ClientError {
        ClientError::UnexpectedReply {
            command,
            seq: self.seq,
            got: reply_name(r),
        }
    }

    fn expect_done(&mut self, command: Command) -> Result<(), ClientError> {
        let name = command.name();
        match self.request(command)? {
            Reply::Done => Ok(()),
            r => Err(self.unexpected(name, &r)),
        }
    }

    fn expect_planned(&mut self, command: Command) -> Result<PlannedMove, ClientError> {
        let name = command.name();
        match self.request(command)? {
            Reply::MovePlanned { move_id, duration } => match Duration::try_from_secs_f32(duration)
            {
                Ok(d) => Ok(PlannedMove {
                    move_id,
                    duration: Some(d),
                }),
                Err(_) => Err(ClientError::UnexpectedReply {
                    command: name,
                    seq: self.seq,
                    got: "MovePlanned with a duration that is not a duration",
                }),
            },
            Reply::MoveStarted { move_id } => Ok(PlannedMove {
                move_id,
                duration: None,
            }),
            r => Err(self.unexpected(name, &r)),
        }
    }

    fn expect_move(&mut self, command: Command) -> Result<u32, ClientError> {
        let name = command.name();
        match self.request(command)? {
            Reply::MoveStarted { move_id } => Ok(move_id),
            r => Err(self.unexpected(name, &r)),
        }
    }

    /// Round trip of one `Ping`.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn ping(&mut self) -> Result<Duration, ClientError> {
        let t = Instant::now();
        let nonce = self.seq.wrapping_mul(2_654_435_761);
        match self.request(Command::Ping { nonce })? {
            Reply::Pong { nonce: n } if n == nonce => Ok(t.elapsed()),
            r => Err(self.unexpected("Ping", &r)),
        }
    }

    fn get_info_unchecked(&mut self) -> Result<Info, ClientError> {
        match self.request(Command::GetInfo)? {
            Reply::Info(i) => Ok(i),
            r => Err(self.unexpected("GetInfo", &r)),
        }
    }

    /// Reads the device's [`Info`] again (and keeps it for [`info`](Self::info)).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn get_info(&mut self) -> Result<Info, ClientError> {
        let i = self.get_info_unchecked()?;
        self.gaps.set_period(i.telemetry_period);
        self.info = i.clone();
        Ok(i)
    }

    /// The active robot model.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn model(&mut self) -> Result<Model, ClientError> {
        match self.request(Command::GetModel)? {
            Reply::Model(m) => Ok(m),
            r => Err(self.unexpected("GetModel", &r)),
        }
    }

    /// Replaces the robot model (the device validates it; idle, hold or faulted only).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `InvalidModel(..)` or `WrongMode`, or see
    /// [`request`](Self::request).
    pub fn set_model(&mut self, model: &Model) -> Result<(), ClientError> {
        self.expect_done(Command::SetModel(model.clone()))
    }

    /// Replace the links' inertias (one per joint, base frame at home; an empty slice
    /// clears them). A model upload clears them on the device, so send them after
    /// [`set_model`](Self::set_model).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `InvalidModel` (wrong count, an unphysical
    /// inertia), `WrongMode`/`Busy` while moving, or see [`request`](Self::request).
    pub fn set_inertias(
        &mut self,
        links: &[chasles_core::wire::WireInertia],
    ) -> Result<(), ClientError> {
        let links = wire::WireInertias::from_slice(links).map_err(|_| ClientError::TooMany {
            what: "inertia list",
            got: links.len(),
            max: wire::MAX_JOINTS,
        })?;
        self.expect_done(Command::SetInertias { links })
    }

    /// The links' inertias the device uses (empty when none are set).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn inertias(&mut self) -> Result<Vec<chasles_core::wire::WireInertia>, ClientError> {
        match self.request(Command::GetInertias)? {
            Reply::Inertias { links } => Ok(links.to_vec()),
            r => Err(self.unexpected("GetInertias", &r)),
        }
    }

    /// The current state.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn state(&mut self) -> Result<Telemetry, ClientError> {
        match self.request(Command::GetState)? {
            Reply::State(t) => Ok(t),
            r => Err(self.unexpected("GetState", &r)),
        }
    }

    fn joint_vec(q: &[f32]) -> Result<JointVec, ClientError> {
        JointVec::from_slice(q).map_err(|_| ClientError::TooMany {
            what: "joint vector",
            got: q.len(),
            max: wire::MAX_JOINTS,
        })
    }

    /// Starts a joint-space move to `target`; its move id. Sent once (never retried).
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`JointOutOfLimits`, `WrongJointCount`, `Faulted`, ..),
    /// or see [`request`](Self::request).
    pub fn move_joints(&mut self, target: &[f32]) -> Result<u32, ClientError> {
        let target = Self::joint_vec(target)?;
        self.expect_move(Command::MoveJoints { target })
    }

    /// Starts a straight-line move of the tool to `target` at the full Cartesian limits
    /// (`MoveToPose`; see [`move_line`](Self::move_line) for scaled limits and the
    /// planned duration); its move id. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`InvalidPose`, `OutOfRange` tolerance, `Faulted`, ..),
    /// or see [`request`](Self::request).
    pub fn move_to_pose(
        &mut self,
        target: WirePose,
        tolerance: Tolerance,
    ) -> Result<u32, ClientError> {
        self.expect_move(Command::MoveToPose { target, tolerance })
    }

    /// Starts a jerk-limited, time-synchronised joint move to `target` with the
    /// velocity and acceleration limits scaled by `scale` (fractions in `(0, 1]`); the
    /// move id and planned duration. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`JointOutOfLimits`, `OutOfRange` scale, `Faulted`,
    /// ..), or see [`request`](Self::request).
    pub fn move_joints_scaled(
        &mut self,
        target: &[f32],
        scale: MotionScale,
    ) -> Result<PlannedMove, ClientError> {
        let target = Self::joint_vec(target)?;
        self.expect_planned(Command::MoveJointsScaled { target, scale })
    }

    /// Starts a straight-line move of the tool to `target` (`MoveL`: the tool origin on
    /// the segment, the orientation by slerp) within the Cartesian limits scaled by
    /// `scale`; the move id and planned duration. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`PathUnreachable` when the line leaves the workspace
    /// or the joint limits, `InvalidPose`, `OutOfRange`, `Faulted`, ..), or see
    /// [`request`](Self::request).
    pub fn move_line(
        &mut self,
        target: WirePose,
        tolerance: Tolerance,
        scale: MotionScale,
    ) -> Result<PlannedMove, ClientError> {
        self.expect_planned(Command::MoveLine {
            target,
            tolerance,
            scale,
        })
    }

    /// The joint configuration of the device's model that reaches the tool pose
    /// `target` nearest the current configuration: closed-form inverse kinematics when
    /// the model has it (all branches, each turned toward the current joints within
    /// their limits), numeric seeded from the current joints otherwise; computed on the
    /// host from the model and state read from the device.
    ///
    /// # Errors
    /// [`ClientError::Unreachable`] when no configuration within the limits reaches
    /// `target`, [`ClientError::BadModel`] / [`ClientError::Ik`] when the model cannot
    /// be solved, or see [`request`](Self::request).
    pub fn ik_nearest(&mut self, target: &WirePose) -> Result<Vec<f32>, ClientError> {
        let model = self.model()?;
        let chain = chain_from_model(&model).map_err(|error| ClientError::BadModel { error })?;
        let q: Vec<f64> = self
            .state()?
            .positions
            .iter()
            .map(|x| f64::from(*x))
            .collect();
        let arm = UrdfChain {
            joint_names: (1..=chain.dof()).map(|i| format!("q{i}")).collect(),
            chain,
            base: "base".into(),
            tip: "tool".into(),
            robot: "device".into(),
        };
        // The pose came through f32: the nearest rotation to its rotation, and a
        // tolerance for what f32 rounding leaves (the device works in f32 anyway).
        let mut g = target.to_pose_unchecked::<f64>();
        g.rotation = chasles_core::pose::orthonormalize(&g.rotation);
        let r = crate::offline::ik_nearest(&arm, &g, &q).map_err(|e| ClientError::Ik {
            message: e.to_string(),
        })?;
        let close_enough =
            r.position_error <= F32_POSE_TOLERANCE.0 && r.orientation_error <= F32_POSE_TOLERANCE.1;
        let q = match (r.solutions.first(), &r.closest) {
            (Some(s), _) if r.converged => s,
            (_, Some(c)) if close_enough => c,
            _ => {
                return Err(ClientError::Unreachable {
                    position_error: r.position_error,
                    orientation_error: r.orientation_error,
                })
            }
        };
        #[allow(clippy::cast_possible_truncation)]
        Ok(q.iter().map(|x| *x as f32).collect())
    }

    /// Starts a pose move of the tool to `target`: a straight line
    /// ([`move_line`](Self::move_line)) for [`PosePath::Line`], or for
    /// [`PosePath::JointSpace`] a joint move ([`move_joints_scaled`](Self::move_joints_scaled))
    /// to the configuration [`ik_nearest`](Self::ik_nearest) finds (`tolerance` is then
    /// not sent: the joint move ends at that configuration). Sent once.
    ///
    /// # Errors
    /// As the methods named.
    pub fn move_pose(
        &mut self,
        target: WirePose,
        tolerance: Tolerance,
        scale: MotionScale,
        path: PosePath,
    ) -> Result<PoseMove, ClientError> {
        match path {
            PosePath::Line => Ok(PoseMove {
                planned: self.move_line(target, tolerance, scale)?,
                joints: None,
            }),
            PosePath::JointSpace => {
                let q = self.ik_nearest(&target)?;
                Ok(PoseMove {
                    planned: self.move_joints_scaled(&q, scale)?,
                    joints: Some(q),
                })
            }
        }
    }

    /// Jogs the tool with `twist` `(v, ω)` in `frame` for `duration` (renewing a
    /// running jog); the move id. Sent once.
    ///
    /// # Errors
    /// [`ClientError::Refused`] (`OutOfRange` speed or duration, ..), or see
    /// [`request`](Self::request).
    pub fn jog(
        &mut self,
        twist: [f32; 6],
        frame: JogFrame,
        duration: Duration,
    ) -> Result<u32, ClientError> {
        let duration_ms = u16::try_from(duration.as_millis()).unwrap_or(u16::MAX);
        self.expect_move(Command::Jog {
            twist,
            frame,
            duration_ms,
        })
    }

    /// Decelerates to a stop and holds.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn stop(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::Stop)
    }

    /// Emergency stop: zero velocity now, latched until [`clear_fault`](Self::clear_fault).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn estop(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::EStop)
    }

    /// Clears the active fault `fault` (a latched e-stop included), as the device
    /// reported it: the device refuses when another fault is active, so a fault that
    /// latched after the caller looked is never cleared unseen.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `FaultMismatch` (another fault, or none, is
    /// active) or `Busy` while a fault's stop is still decelerating, or see
    /// [`request`](Self::request).
    pub fn clear_fault(&mut self, fault: Fault) -> Result<(), ClientError> {
        self.expect_done(Command::ClearFault { fault })
    }

    /// Reads the state and clears the fault it shows, if any; the fault cleared.
    /// (A fault that latches between the read and the clear is not cleared: the
    /// device refuses with `FaultMismatch`.)
    ///
    /// # Errors
    /// See [`clear_fault`](Self::clear_fault).
    pub fn clear_active_fault(&mut self) -> Result<Option<Fault>, ClientError> {
        let Some(fault) = self.state()?.fault else {
            return Ok(None);
        };
        self.clear_fault(fault)?;
        Ok(Some(fault))
    }

    /// Tells the device the controlling host is alive: feeds the motion watchdog
    /// (queries such as [`state`](Self::state) do not).
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn heartbeat(&mut self) -> Result<(), ClientError> {
        self.expect_done(Command::Heartbeat)
    }

    /// The controller gains.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn gains(&mut self) -> Result<Gains, ClientError> {
        match self.request(Command::GetGains)? {
            Reply::Gains(g) => Ok(g),
            r => Err(self.unexpected("GetGains", &r)),
        }
    }

    /// Replaces the controller gains (validated by the device).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `NotFinite` or `OutOfRange`, or see
    /// [`request`](Self::request).
    pub fn set_gains(&mut self, gains: &Gains) -> Result<(), ClientError> {
        self.expect_done(Command::SetGains(*gains))
    }

    /// Telemetry every `period_ticks` control ticks (0 = off).
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `OutOfRange`, or see [`request`](Self::request).
    pub fn set_telemetry(&mut self, period_ticks: u16) -> Result<(), ClientError> {
        self.expect_done(Command::SetTelemetry { period_ticks })?;
        self.gaps.set_period(period_ticks);
        self.info.telemetry_period = period_ticks;
        Ok(())
    }

    /// The command watchdog's timeout while moving.
    ///
    /// # Errors
    /// [`ClientError::Refused`] with `OutOfRange`, or see [`request`](Self::request).
    pub fn set_watchdog(&mut self, timeout: Duration) -> Result<(), ClientError> {
        let timeout_ms = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
        self.expect_done(Command::SetWatchdog { timeout_ms })?;
        self.info.watchdog_ms = timeout_ms;
        Ok(())
    }

    /// Forward kinematics of the active model at `joints`, computed on the device.
    ///
    /// # Errors
    /// See [`request`](Self::request).
    pub fn compute_fk(&mut self, joints: &[f32]) -> Result<WirePose, ClientError> {
        let joints = Self::joint_vec(joints)?;
        match self.request(Command::ComputeFk { joints })? {
            Reply::Fk(p) => Ok(p),
            r => Err(self.unexpected("ComputeFk", &r)),
        }
    }

    /// Waits until move `move_id` ends (and, when it was stopped, until the arm has
    /// finished decelerating), polling the state and sending a heartbeat every
    /// `opts.poll` (the heartbeat keeps the device's watchdog fed: this client owns the
    /// move) and showing every telemetry update and poll answer to `on_progress`. When `opts.cancel` becomes true the move is stopped and waited for.
    ///
    /// # Errors
    /// [`ClientError::MoveTimeout`] (the move keeps going: stop it),
    /// [`ClientError::DeviceRestarted`] when the device reset meanwhile, or a request
    /// error.
    pub fn wait_move(
        &mut self,
        move_id: u32,
        opts: &WaitOptions<'_>,
        mut on_progress: impl FnMut(Seen<'_>),
    ) -> Result<MoveOutcome, ClientError> {
        let start = Instant::now();
        let mut next_poll = start;
        let mut cancelled = false;
        let mut last_tick: Option<u32> = None;
        loop {
            if !cancelled && opts.cancel.is_some_and(|c| c.load(Ordering::SeqCst)) {
                self.stop()?;
                cancelled = true;
                next_poll = Instant::now();
            }
            let now = Instant::now();
            if now >= next_poll {
                let s = self.state()?;
                on_progress(Seen::State(&s));
                let went_back = last_tick.is_some_and(|t| s.tick.wrapping_sub(t) >= 1 << 31);
                if went_back || s.last_move.id < move_id {
                    return Err(ClientError::DeviceRestarted {
                        port: self.link.name().to_owned(),
                        from: last_tick.unwrap_or(0),
                        to: s.tick,
                    });
                }
                last_tick = Some(s.tick);
                let status = if s.last_move.id != move_id {
                    Some(MoveStatus::Preempted)
                } else if s.last_move.status != MoveStatus::Active && s.mode != Mode::Stopping {
                    // Ended, and (after a stop) done decelerating.
                    Some(s.last_move.status)
                } else {
                    None
                };
                if let Some(status) = status {
                    return Ok(MoveOutcome {
                        move_id,
                        status,
                        state: s,
                        elapsed: start.elapsed(),
                        cancelled,
                    });
                }
                self.heartbeat()?;
                next_poll = Instant::now() + opts.poll;
            }
            if start.elapsed() >= opts.timeout {
                return Err(ClientError::MoveTimeout {
                    move_id,
                    timeout: opts.timeout,
                });
            }
            let wait = next_poll.saturating_duration_since(Instant::now());
            if let Some(u) = self.next_update(wait)? {
                on_progress(Seen::Update(&u));
                match u {
                    Update::Event(Event::MoveFinished { move_id: id, .. }) if id == move_id => {
                        next_poll = Instant::now();
                    }
                    Update::Restarted { from, to } => {
                        return Err(ClientError::DeviceRestarted {
                            port: self.link.name().to_owned(),
                            from,
                            to,
                        });
                    }
                    _ => {}
                }
            }
        }
    }
}

/// The telemetry stream for a while ([`Client::updates`]).
pub struct Updates<'a, L: Link> {
    client: &'a mut Client<L>,
    deadline: Instant,
    failed: bool,
}

impl<L: Link> Iterator for Updates<'_, L> {
    type Item = Result<Update, ClientError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let left = self.deadline.saturating_duration_since(Instant::now());
        match self.client.next_update(left) {
            Ok(Some(u)) => Some(Ok(u)),
            Ok(None) => None,
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}

#[cfg(test)]
mod tests;
