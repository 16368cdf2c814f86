//! The session: opening the port, the connection handshake (ping, info, version
//! check), e-stop before any handshake, and one request's round trip over the link
//! (sequence numbers, retries, timeouts), with the routing of everything else that
//! arrives to the telemetry stream.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use chasles_wire::{
    self as wire, Command, Decoder, DeviceMsg, FrameError, Info, Refusal, Reply, Request, Response,
    PROTOCOL_VERSION, RETRY_WINDOW_MS,
};

use super::{
    error, Channel, ChannelStats, Client, ClientConfig, ClientError, DeviceChannel, GapTracker,
    Update,
};

/// A sequence number nobody else's session is likely to use (a reply meant for an
/// earlier process, still in the port's buffer, must not match ours).
fn initial_seq() -> u32 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() ^ (d.as_secs() as u32).rotate_left(16))
        .unwrap_or(1);
    (t ^ std::process::id().rotate_left(8)) & 0x3fff_ffff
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
        config: wire::ConfigStatus {
            configured: false,
            hash: 0,
            saved: None,
            storage: false,
            busy: false,
            failed: false,
        },
    }
}

impl Client<DeviceChannel> {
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
        let channel = DeviceChannel::open(path, cfg.baud).map_err(|cause| ClientError::Open {
            port: path.to_owned(),
            cause,
        })?;
        Self::over(channel, cfg)
    }
}

impl Client<DeviceChannel> {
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
        let channel = DeviceChannel::open(path, cfg.baud).map_err(|cause| ClientError::Open {
            port: path.to_owned(),
            cause,
        })?;
        let mut c = Self::unconnected(channel, cfg);
        let first_seq = c.seq.wrapping_add(1);
        let window = Duration::from_millis(u64::from(RETRY_WINDOW_MS));
        let mut seq = 0;
        let mut frame = wire::FrameBuf::new();
        let mut since = start;
        let mut attempts = 0u32;
        loop {
            // Copies of one request go out within the retry window; after it, the
            // e-stop is sent as a new request (the device executes every e-stop).
            if attempts == 0 || since.elapsed() >= window {
                since = Instant::now();
                seq = c.next_seq();
                frame = wire::encode(&Request {
                    seq,
                    command: Command::EStop,
                })
                .map_err(|cause| ClientError::Encode {
                    command: "EStop",
                    cause,
                })?;
            }
            attempts += 1;
            c.send_frame(&frame, || format!("sending EStop #{seq}"))?;
            let deadline = Instant::now() + Duration::from_millis(50);
            while Instant::now() < deadline {
                // A reply to any of its copies will do.
                while let Some(r) = c.responses.pop_front() {
                    if r.seq.wrapping_sub(first_seq) > seq.wrapping_sub(first_seq) {
                        c.stats.stale_replies = c.stats.stale_replies.wrapping_add(1);
                        continue;
                    }
                    return match r.result {
                        Ok(_) => Ok((c, start.elapsed())),
                        Err(error) => Err(ClientError::Refused {
                            command: "EStop",
                            seq: r.seq,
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
impl<L: Channel> Client<L> {
    /// A client over `link` that has not talked to the device yet.
    fn unconnected(channel: L, cfg: ClientConfig) -> Self {
        Self {
            channel,
            cfg,
            rx: Decoder::new(),
            seq: initial_seq(),
            info: placeholder_info(),
            responses: VecDeque::new(),
            updates: VecDeque::new(),
            gaps: GapTracker::new(0),
            stats: ChannelStats::default(),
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
    pub fn over(channel: L, cfg: ClientConfig) -> Result<Self, ClientError> {
        let mut c = Self::unconnected(channel, cfg);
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
        self.channel.name()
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
    pub fn stats(&self) -> ChannelStats {
        let s = self.rx.stats();
        ChannelStats {
            frames_ok: s.ok,
            bad_crc: s.bad_crc,
            truncated: s.truncated,
            oversized: s.oversized,
            ..self.stats
        }
    }

    /// The channel (e.g. to ask whether it goes through `chasles serve`).
    pub fn channel(&self) -> &L {
        &self.channel
    }

    /// The channel, e.g. to inject bytes in a test.
    pub fn channel_mut(&mut self) -> &mut L {
        &mut self.channel
    }

    fn next_seq(&mut self) -> u32 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    fn io_error(&self, doing: String, source: std::io::Error) -> ClientError {
        if error::is_hangup(&source) {
            ClientError::Disconnected {
                port: self.channel.name().to_owned(),
                doing,
            }
        } else {
            ClientError::Io {
                port: self.channel.name().to_owned(),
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
        self.channel
            .send(&bytes)
            .map_err(|e| self.io_error(doing(), e))
    }

    /// Reads what arrives within `timeout` (returning as soon as something did) and
    /// sorts the decoded messages: responses for the waiter, the rest to the stream.
    pub(super) fn pump(
        &mut self,
        timeout: Duration,
        doing: impl Fn() -> String,
    ) -> Result<(), ClientError> {
        let mut buf = [0u8; 4096];
        let n = self
            .channel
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
            DeviceMsg::FrameDropped(_) => {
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
    /// No copy is sent later than [`RETRY_WINDOW_MS`] after the first: past the window
    /// a copy could no longer be told from a new request, so the client stops and says
    /// that the request may or may not have run.
    ///
    /// # Errors
    /// [`ClientError::Timeout`] with the command's name and sequence number,
    /// [`ClientError::RetryWindowClosed`] when the retries left did not fit in the
    /// window, [`ClientError::StaleRetry`] when a late copy was refused,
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
        let window = Duration::from_millis(u64::from(RETRY_WINDOW_MS));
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
                    return r.result.map_err(|error| match error {
                        Refusal::StaleRetry => ClientError::StaleRetry {
                            command: name,
                            seq,
                            attempts,
                        },
                        error => ClientError::Refused {
                            command: name,
                            seq,
                            error,
                        },
                    });
                }
                let now = Instant::now();
                if now >= deadline {
                    break;
                }
                // The device could not read our frame: send it again now.
                if self.stats.device_frame_errors != frame_errors
                    && attempts < attempts_max
                    && start.elapsed() < window
                {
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
            if start.elapsed() >= window {
                return Err(ClientError::RetryWindowClosed {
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
                        port: self.channel.name().to_owned(),
                        frames: garbled,
                        host: PROTOCOL_VERSION,
                    });
                }
                return Err(ClientError::NoAnswer {
                    port: self.channel.name().to_owned(),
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
                port: self.channel.name().to_owned(),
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
            let err = match self.channel.reopen() {
                Ok(()) => match self.handshake() {
                    Ok(()) => return Ok(()),
                    Err(e @ ClientError::VersionMismatch { .. }) => return Err(e),
                    Err(e) => e,
                },
                Err(cause) => ClientError::Open {
                    port: self.channel.name().to_owned(),
                    cause,
                },
            };
            if start.elapsed() >= timeout {
                return Err(err);
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}
