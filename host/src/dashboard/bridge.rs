//! The device bridge: one thread owns the [`Client`], streams its telemetry to the
//! pages and carries out their commands, one at a time, e-stops first.
//!
//! ```text
//!   HTTP threads ── Job{command, reply} ──▶ bridge thread ── Client ──▶ device
//!                                              │  telemetry (50 Hz on the sim)
//!   pages ◀── Hub ◀── StateMsg (frames by FK) ─┘
//! ```
//!
//! - Every command goes through the same checks as the CLI's ([`motion::jog_twist`],
//!   [`motion::motion_scale`], [`motion::check_joint_count`]) and the server's rate
//!   limit; the device's refusals are passed back word for word.
//! - A jog is held as the CLI holds one ([`motion::jog_for`]): each renewal gives the
//!   device a [`JOG_LEASE`] deadline; the page renews every [`JOG_RENEW`] while the
//!   button is down. When no renewal came for [`JOG_KEEPALIVE`] (the button was
//!   released without a word, the page went away) the bridge sends `Stop`. A renewal
//!   renews only the page's jog (`JogRenew`): once a stop from anywhere ended it, the
//!   held button's renewals are refused until it is released and pressed again.
//! - A link that goes away is reported to the pages and reconnected to, for as long as
//!   the server runs; commands meanwhile are refused with "device disconnected".

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use chasles_wire::{Mode, ReferenceFrame, Refusal, Telemetry};

use crate::client::{
    chain_from_model, flag_names, ChannelStats, Client, ClientConfig, ClientError, Update,
};
use crate::motion::{self, JOG_LEASE, JOG_RENEW};
use crate::text::{self, JointNames};

use super::geometry::{Matrix16, Skeleton};
use super::hub::Hub;
use super::protocol::{
    CommandReply, DeviceInfo, JogFrameName, LinkQuality, PageCommand, ServerMsg, StateMsg,
};
use super::rate_limit::RateLimiter;

/// A jog with no renewal for this long is stopped by the bridge.
pub const JOG_KEEPALIVE: Duration = Duration::from_millis(300);

/// How often a move started from the page is kept alive while it runs.
const MOVE_FEED: Duration = Duration::from_millis(100);

/// Most state messages per second to the pages.
const MAX_RATE_HZ: f64 = 60.0;

/// Without telemetry from the device (or slower than this), the bridge polls the
/// state this often instead.
const POLL: Duration = Duration::from_millis(20);

/// A command from a page and where its answer goes.
#[derive(Debug)]
pub struct Job {
    /// The command.
    pub command: PageCommand,
    /// The answer.
    pub reply: Sender<CommandReply>,
}

/// Which device and how to talk to it.
#[derive(Clone, Debug)]
pub struct DeviceSpec {
    /// Serial port or pseudo-terminal.
    pub port: String,
    /// Client settings.
    pub config: ClientConfig,
    /// Joint names to show (default `q1..qN`), used when their count fits the device.
    pub joint_names: Option<Vec<String>>,
}

/// Opens the device: the one place the dashboard connects to a controller, so that it
/// can later become an observing session beside other `chasles` commands.
///
/// # Errors
/// As [`Client::connect_with`].
pub fn open_device(spec: &DeviceSpec) -> Result<Client, ClientError> {
    Client::connect_with(&spec.port, spec.config)
}

/// The held jog.
#[derive(Clone, Copy, Debug)]
struct Jog {
    /// Its move id: the page's renewals renew this jog only.
    id: u32,
    /// The page's last jog request.
    last: Instant,
    /// Ended by someone else (a stop from another session, a fault): the page's
    /// renewals are refused until the button is released (no jog request for
    /// [`JOG_KEEPALIVE`]), so a held button cannot start it again.
    ended: bool,
}

/// What the bridge keeps between loop turns.
pub struct Bridge {
    client: Client,
    spec: DeviceSpec,
    skeleton: Option<Skeleton>,
    names: Vec<String>,
    hub: Arc<Hub>,
    jobs: Receiver<Job>,
    stop: Arc<AtomicBool>,
    limiter: RateLimiter,
    jog: Option<Jog>,
    /// A move started from the page: fed while it runs.
    moving: bool,
    last_feed: Instant,
    target: Option<Matrix16>,
    seq: u64,
    last_sent: Option<Instant>,
    last_ping: Instant,
    last_poll: Instant,
    rtt_ms: Option<f64>,
    reconnects: u64,
    /// The newest state, not sent yet.
    latest: Option<Telemetry>,
}

fn wire_frame(f: JogFrameName) -> ReferenceFrame {
    match f {
        JogFrameName::Base => ReferenceFrame::WorldAligned,
        JogFrameName::Tool => ReferenceFrame::Body,
    }
}

fn quality(s: &ChannelStats, rtt_ms: Option<f64>, reconnects: u64) -> LinkQuality {
    LinkQuality {
        telemetry: u64::from(s.telemetry),
        telemetry_missed: u64::from(s.telemetry_missed),
        retries: u64::from(s.retries),
        bad_crc: u64::from(s.bad_crc),
        stale_replies: u64::from(s.stale_replies),
        rtt_ms,
        reconnects,
    }
}

impl Bridge {
    /// A bridge over a connected `client`.
    pub fn new(
        client: Client,
        spec: DeviceSpec,
        hub: Arc<Hub>,
        jobs: Receiver<Job>,
        stop: Arc<AtomicBool>,
    ) -> Self {
        let now = Instant::now();
        Self {
            client,
            spec,
            skeleton: None,
            names: Vec::new(),
            hub,
            jobs,
            stop,
            limiter: RateLimiter::new(),
            jog: None,
            moving: false,
            last_feed: now,
            target: None,
            seq: 0,
            last_sent: None,
            last_ping: now,
            last_poll: now,
            rtt_ms: None,
            reconnects: 0,
            latest: None,
        }
    }

    /// Reads the device's model and tells the pages what is connected.
    fn introduce(&mut self) -> Result<(), ClientError> {
        let model = self.client.model()?;
        let dof = model.screws.len();
        self.skeleton = chain_from_model(&model).ok().map(Skeleton::new);
        self.names = match &self.spec.joint_names {
            Some(n) if n.len() == dof => n.clone(),
            _ => (1..=dof).map(|i| format!("q{i}")).collect(),
        };
        let info = self.client.info().clone();
        let limits = model
            .limits
            .iter()
            .map(|l| {
                let f = |x: f32| x.is_finite().then_some(f64::from(x));
                [f(l.lower), f(l.upper)]
            })
            .collect();
        self.hub.publish(&ServerMsg::Hello {
            source: "device",
            joint_names: self.names.clone(),
            limits,
            device: Some(DeviceInfo {
                port: self.client.port().to_owned(),
                firmware: format!(
                    "{} {}",
                    info.firmware,
                    info.version.map(|v| v.to_string()).join(".")
                ),
                board: info.board.as_str().to_owned(),
                tick_hz: u32::from(info.tick_hz),
                telemetry_period: info.telemetry_period,
                watchdog_ms: info.watchdog_ms,
            }),
            urdf: None,
        });
        self.hub.publish(&ServerMsg::Link {
            connected: true,
            message: format!("connected to {}", self.client.port()),
        });
        Ok(())
    }

    /// Runs until `stop` is set: streams, commands, reconnects.
    pub fn run(mut self) {
        let mut up = match self.introduce() {
            Ok(()) => true,
            Err(e) => {
                self.lost(&e);
                false
            }
        };
        while !self.stop.load(Ordering::SeqCst) {
            if !up {
                up = self.reconnect();
                continue;
            }
            if let Err(e) = self.turn() {
                if e.is_disconnect() || matches!(e, ClientError::Timeout { .. }) {
                    self.lost(&e);
                    up = false;
                }
            }
        }
        // Leaving: a jog the page held must not outlive the server.
        if up && (self.jog.is_some() || self.moving) {
            let _ = self.client.stop();
        }
    }

    /// One turn of the loop.
    fn turn(&mut self) -> Result<(), ClientError> {
        let mut batch: Vec<Job> = self.jobs.try_iter().collect();
        // E-stops first, whatever else is queued.
        batch.sort_by_key(|j| !matches!(j.command, PageCommand::Estop {}));
        let mut failure = None;
        for job in batch {
            let reply = match self.execute(&job.command) {
                Ok(r) => r,
                Err(e) => {
                    let r = CommandReply::refused(self.error_text(&e));
                    if e.is_disconnect() || matches!(e, ClientError::Timeout { .. }) {
                        failure = Some(e);
                    }
                    r
                }
            };
            let _ = job.reply.send(reply);
        }
        if let Some(e) = failure {
            return Err(e);
        }
        let now = Instant::now();
        if let Some(j) = self
            .jog
            .filter(|j| now.duration_since(j.last) > JOG_KEEPALIVE)
        {
            // Released: the held jog stops (one someone else ended is already over).
            self.jog = None;
            if !j.ended {
                self.client.stop()?;
            }
        }
        if self.moving && now.duration_since(self.last_feed) >= MOVE_FEED {
            // The page's move is this session's: its heartbeat keeps the device's
            // motion watchdog fed (queries do not, protocol version 4).
            self.last_feed = now;
            self.client.heartbeat()?;
            let t = self.client.state()?;
            self.moving = matches!(t.mode, Mode::JointMove | Mode::PoseMove | Mode::Stopping);
            self.show(t);
        }
        if now.duration_since(self.last_ping) >= Duration::from_secs(1) {
            self.last_ping = now;
            self.rtt_ms = Some(self.client.ping()?.as_secs_f64() * 1e3);
        }
        let period = self.client.info().telemetry_period;
        let hz = f64::from(self.client.info().tick_hz) / f64::from(period.max(1));
        if (period == 0 || hz < 30.0) && now.duration_since(self.last_poll) >= POLL {
            self.last_poll = now;
            let t = self.client.state()?;
            self.show(t);
        }
        // Short, so that a page's e-stop waits at most this long for its turn.
        let mut wait = Duration::from_millis(4);
        while let Some(u) = self.client.next_update(wait)? {
            wait = Duration::ZERO;
            if let Update::Telemetry(t) = u {
                self.show(t);
            }
        }
        // A state held back by the rate limit goes out once it is due.
        self.flush_state(false);
        Ok(())
    }

    /// Sends a state message, at most [`MAX_RATE_HZ`] a second (the latest wins).
    fn show(&mut self, t: Telemetry) {
        self.latest = Some(t);
        self.flush_state(false);
    }

    /// Sends the newest state if it is not sent yet and the rate allows it (or `now`).
    fn flush_state(&mut self, now: bool) {
        let at = Instant::now();
        let due = now
            || self
                .last_sent
                .is_none_or(|s| at.duration_since(s).as_secs_f64() >= 1.0 / MAX_RATE_HZ);
        if !due {
            return;
        }
        let Some(t) = self.latest.take() else {
            return;
        };
        self.last_sent = Some(at);
        self.seq += 1;
        let positions: Vec<f64> = t.positions.iter().map(|x| f64::from(*x)).collect();
        let frames = self.skeleton.as_ref().and_then(|s| s.frames(&positions));
        let f = |x: Option<f32>| x.map(f64::from);
        let msg = StateMsg {
            seq: self.seq,
            time_s: f64::from(t.tick) / f64::from(self.client.info().tick_hz.max(1)),
            tick: t.tick,
            mode: format!("{:?}", t.mode),
            mode_text: text::mode(t.mode).to_owned(),
            fault: t.fault.map(|x| format!("{x:?}")),
            fault_text: t.fault.map(|x| text::fault(x, &self.joint_names())),
            flags: flag_names(t.flags),
            positions,
            velocities: t.velocities.iter().map(|x| f64::from(*x)).collect(),
            tool_xyz: Some(tool_xyz(&t)),
            tool_rpy: Some(tool_rpy(&t)),
            position_error: f(t.position_error),
            orientation_error: f(t.orientation_error),
            joint_error: f(t.joint_error),
            tracking_error: f(t.tracking_error),
            sigma_min: f(t.sigma_min),
            last_move: Some((
                t.last_move.id,
                text::move_status(t.last_move.status).to_owned(),
            )),
            counters: Some(t.counters),
            frames,
            target: self.target,
            link: Some(quality(&self.client.stats(), self.rtt_ms, self.reconnects)),
        };
        self.hub.publish(&ServerMsg::State(Box::new(msg)));
    }

    /// Carries out one command.
    fn execute(&mut self, cmd: &PageCommand) -> Result<CommandReply, ClientError> {
        if let Err(e) = self.limiter.check(cmd, Instant::now()) {
            return Ok(CommandReply::refused(e));
        }
        match cmd {
            PageCommand::Estop {} => {
                self.client.estop()?;
                self.jog = None;
                self.moving = false;
                // The device's own word that it latched, to the pages at once rather
                // than with the next telemetry frame.
                let t = self.client.state()?;
                self.latest = Some(t);
                self.flush_state(true);
                Ok(CommandReply::ok("e-stop latched (clear to release)"))
            }
            PageCommand::Stop {} => {
                self.jog = None;
                self.client.stop()?;
                Ok(CommandReply::ok("stopping"))
            }
            PageCommand::Clear {} => {
                // The active fault, read and cleared by name: one that latches in
                // between is refused by the device (FaultMismatch) and shown.
                match self.client.clear_active_fault()? {
                    Some(fault) => Ok(CommandReply::ok(format!(
                        "cleared {}",
                        text::fault(fault, &self.joint_names())
                    ))),
                    None => Ok(CommandReply::refused("no fault to clear".to_owned())),
                }
            }
            PageCommand::Jog { frame, twist } => {
                let t = match motion::jog_twist(twist) {
                    Ok(t) => t,
                    Err(e) => return Ok(CommandReply::refused(e.to_string())),
                };
                let frame = wire_frame(*frame);
                let ended = |id: u32| {
                    CommandReply::refused(format!(
                        "jog #{id} was stopped (a stop from elsewhere, a fault or its deadline): release the button and press it again to jog"
                    ))
                };
                let (id, first) = match self.jog {
                    // A renewal takes only the page's jog: a stop from anywhere else
                    // ended it for good, and the button must be released first.
                    Some(j) if j.ended => {
                        self.jog = Some(Jog {
                            last: Instant::now(),
                            ..j
                        });
                        return Ok(ended(j.id));
                    }
                    Some(j) => match self.client.jog_renew(j.id, t, frame, JOG_LEASE) {
                        Ok(()) => (j.id, false),
                        Err(ClientError::Refused {
                            error: Refusal::JogEnded,
                            ..
                        }) => {
                            self.jog = Some(Jog {
                                last: Instant::now(),
                                ended: true,
                                ..j
                            });
                            return Ok(ended(j.id));
                        }
                        Err(e) => return Err(e),
                    },
                    None => (self.client.jog(t, frame, JOG_LEASE)?, true),
                };
                self.jog = Some(Jog {
                    id,
                    last: Instant::now(),
                    ended: false,
                });
                self.moving = false;
                self.target = None;
                Ok(CommandReply::ok(if first {
                    format!("jog #{id} (renew every {} ms)", JOG_RENEW.as_millis())
                } else {
                    format!("jog #{id} renewed")
                }))
            }
            PageCommand::MoveJoints { q, speed, accel } => {
                let scale = match motion::motion_scale(*speed, *accel) {
                    Ok(s) => s,
                    Err(e) => return Ok(CommandReply::refused(e.to_string())),
                };
                #[allow(clippy::cast_possible_truncation)]
                let q32: Vec<f32> = q.iter().map(|x| *x as f32).collect();
                if let Err(e) = motion::check_joint_count(&q32, usize::from(self.client.info().dof))
                {
                    return Ok(CommandReply::refused(e.to_string()));
                }
                if let Some(i) = q32.iter().position(|x| !x.is_finite()) {
                    return Ok(CommandReply::refused(format!(
                        "joint value {} is not a finite number",
                        i + 1
                    )));
                }
                let planned = self.client.move_joints_scaled(&q32, scale)?;
                self.jog = None;
                self.moving = true;
                self.last_feed = Instant::now();
                self.target = self.skeleton.as_ref().and_then(|s| s.tool(q));
                Ok(CommandReply::ok(match planned.duration {
                    Some(d) => {
                        format!("move #{} planned {:.2} s", planned.move_id, d.as_secs_f64())
                    }
                    None => format!("move #{} started", planned.move_id),
                }))
            }
            PageCommand::SetJoints { .. } => Ok(CommandReply::refused(
                "the joint sliders drive the viewer without a device; use the joint move form",
            )),
        }
    }

    /// The joints by the names the pages show.
    fn joint_names(&self) -> JointNames {
        JointNames::new(self.names.clone())
    }

    /// A failed command's message, naming joints as the pages do.
    fn error_text(&self, e: &ClientError) -> String {
        text::client_error(e, &self.joint_names())
    }

    /// Tells the pages the device went away.
    fn lost(&mut self, e: &ClientError) {
        self.jog = None;
        self.moving = false;
        self.target = None;
        self.hub.publish(&ServerMsg::Link {
            connected: false,
            message: format!("disconnected: {e}"),
        });
    }

    /// One attempt to get the device back (refusing commands meanwhile); true when it
    /// answers again.
    fn reconnect(&mut self) -> bool {
        for job in self.jobs.try_iter() {
            let _ = job.reply.send(CommandReply::refused(format!(
                "device disconnected ({}); reconnecting",
                self.spec.port
            )));
        }
        // Short handshakes, so that commands are answered (refused) promptly.
        let mut cfg = self.spec.config;
        cfg.connect_timeout = Duration::from_millis(500);
        self.client.set_config(cfg);
        let back = self.client.reconnect(Duration::from_millis(300));
        self.client.set_config(self.spec.config);
        if back.is_err() {
            return false;
        }
        self.reconnects += 1;
        self.limiter = RateLimiter::new();
        match self.introduce() {
            Ok(()) => true,
            Err(e) => {
                self.lost(&e);
                false
            }
        }
    }
}

/// The tool position of a state (m).
fn tool_xyz(t: &Telemetry) -> [f64; 3] {
    t.tool.translation.map(f64::from)
}

/// The tool orientation of a state as roll, pitch, yaw (rad).
fn tool_rpy(t: &Telemetry) -> [f64; 3] {
    let g = t.tool.to_pose_unchecked::<f64>();
    let (r, p, y) = chasles_core::so3::to_rpy(&g.rotation);
    [r, p, y]
}
