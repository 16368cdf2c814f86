//! The fixed-rate controller: one [`Controller::tick`] per control period.
//!
//! Each tick, in this order:
//! 1. read the joint positions (a failed, NaN or infinite reading faults:
//!    `SensorFault` naming the joint);
//! 2. read the link: every complete frame is decoded and answered at once (a reply
//!    echoes the request's sequence number; a refused request changes nothing);
//! 3. safety: the command watchdog (no valid frame for `watchdog_ms` while moving →
//!    decelerate to a stop → fault `LinkLost`), the jog deadline, position-limit
//!    violations while moving;
//! 4. the active mode's control law from `chasles_core::control` (joint-space P for
//!    hold and joint moves, resolved-rate with DLS for pose moves, DLS jog), whose limit
//!    handling keeps every joint within its velocity limit by scaling the whole vector
//!    (direction kept) and blocks joints at position limits (one period look-ahead);
//! 5. command the velocities, emit telemetry every `telemetry_period` ticks, and hand
//!    queued output to the link.
//!
//! ```text
//!            MoveJoints        MoveToPose          Jog
//!   Idle/Hold ─────▶ JointMove   ─────▶ PoseMove   ─────▶ Jog
//!       ▲              │ reached          │ reached/stalled  │ deadline, Stop
//!       │              ▼                  ▼                  ▼
//!       │            Hold ◀──────────── Hold ◀─────────── Stopping ──▶ Hold
//!       │                   Stop (any move) ───────────▶ Stopping
//!       │   watchdog (any move) ──▶ Stopping ──(stopped)──▶ Faulted(LinkLost)
//!       └── ClearFault ── Faulted ◀── EStop (any mode, immediate), sensor/limit/control fault
//! ```

use chasles_core::control::{
    self, apply_limits, Frame, JogConfig, JointConfig, LimitReport, ResolvedRateConfig,
};
use chasles_core::wire::{
    self, flags, joints_from_wire, joints_to_wire, Command, CostUnit, Counters, DeviceMsg, Event,
    Fault, Gains, Info, JogFrame, Mode, Model, MoveReport, MoveStatus, Reply, Response, Telemetry,
    Tolerance, WireError, WirePose, MAX_FRAME, MAX_JOG_MS, MAX_PAYLOAD, MAX_WATCHDOG_MS,
    MIN_TELEMETRY_PERIOD, MIN_WATCHDOG_MS, PROTOCOL_VERSION,
};
use chasles_core::{Chain, Joints, Pose, Twist};
use heapless::Deque;

use crate::hal::{ByteLink, JointIo, TickSource};

/// Bytes of output the controller can queue while the link drains.
pub const TX_CAPACITY: usize = 2048;
/// Most bytes read from the link in one tick (bounds the work per tick).
pub const RX_BUDGET: usize = 1024;

/// Largest jog speed accepted (m/s, tool-origin linear velocity).
pub const MAX_JOG_LINEAR: f32 = 1.0;
/// Largest jog angular speed accepted (rad/s).
pub const MAX_JOG_ANGULAR: f32 = core::f32::consts::PI;
/// Accepted pose-move tolerances: position in `[MIN, 1 m]`.
pub const MIN_POSITION_TOLERANCE: f32 = 1e-5;
/// Accepted pose-move tolerances: orientation in `[MIN, π]`.
pub const MIN_ORIENTATION_TOLERANCE: f32 = 1e-4;
/// Largest accepted gain (1/s).
pub const MAX_GAIN: f32 = 100.0;
/// Largest accepted deceleration.
pub const MAX_DECELERATION: f32 = 1000.0;

/// Controller settings (defaults: 1 kHz, telemetry at 50 Hz, 500 ms watchdog).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct Config {
    /// Control rate (ticks per second), > 0.
    pub tick_hz: u16,
    /// Telemetry every this many ticks (0 = off).
    pub telemetry_period: u16,
    /// Command watchdog timeout while moving.
    pub watchdog_ms: u16,
    /// Control gains.
    pub gains: Gains,
    /// A joint move is done when every joint is within this of its target.
    pub joint_tolerance: f32,
    /// A joint this far outside its position limits while moving faults.
    pub limit_margin: f32,
    /// A move whose error did not shrink by 10 % over this long is stalled.
    pub stall_window_ms: u16,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            tick_hz: 1000,
            telemetry_period: 20,
            watchdog_ms: 500,
            gains: Gains {
                linear: 4.0,
                angular: 4.0,
                joint: 5.0,
                damping: 0.05,
                sigma_threshold: 0.05,
                deceleration: 10.0,
            },
            joint_tolerance: 1e-3,
            limit_margin: 0.05,
            stall_window_ms: 1000,
        }
    }
}

/// Who the firmware is (reported in [`Info`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// Firmware name.
    pub firmware: &'static str,
    /// Firmware version.
    pub version: [u8; 3],
    /// Board name.
    pub board: &'static str,
    /// Unit of the board's [`TickSource::step_cost`].
    pub cost_unit: CostUnit,
}

const fn parse_u8(s: &str) -> u8 {
    let mut b = s.as_bytes();
    let mut v = 0u8;
    while let [d, rest @ ..] = b {
        v = v.wrapping_mul(10).wrapping_add(d.wrapping_sub(b'0'));
        b = rest;
    }
    v
}

impl Identity {
    /// This crate's name and version on `board`.
    #[must_use]
    pub const fn new(board: &'static str, cost_unit: CostUnit) -> Self {
        Self {
            firmware: "chasles-firmware",
            version: [
                parse_u8(env!("CARGO_PKG_VERSION_MAJOR")),
                parse_u8(env!("CARGO_PKG_VERSION_MINOR")),
                parse_u8(env!("CARGO_PKG_VERSION_PATCH")),
            ],
            board,
            cost_unit,
        }
    }
}

/// Why a controller could not be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `tick_hz` is 0.
    TickRate,
    /// A gain is invalid (the [`WireError`] a `SetGains` with it would get).
    Gains(WireError),
    /// The telemetry period or the watchdog timeout is out of range.
    OutOfRange,
}

/// What to do once a stop has finished.
#[derive(Clone, Copy, Debug, PartialEq)]
enum AfterStop {
    Hold,
    Fault(Fault),
}

/// The mode with its data.
#[derive(Clone, Copy, Debug, PartialEq)]
enum State<const N: usize> {
    Idle,
    Hold {
        target: Joints<f32, N>,
    },
    JointMove {
        target: Joints<f32, N>,
        progress: Progress,
    },
    PoseMove {
        target: Pose<f32>,
        tolerance: Tolerance,
        progress: Progress,
    },
    Jog {
        twist: Twist<f32>,
        frame: Frame,
        until: u32,
    },
    Stopping {
        then: AfterStop,
    },
    Faulted {
        fault: Fault,
    },
}

impl<const N: usize> State<N> {
    fn mode(&self) -> Mode {
        match self {
            Self::Idle => Mode::Idle,
            Self::Hold { .. } => Mode::Hold,
            Self::JointMove { .. } => Mode::JointMove,
            Self::PoseMove { .. } => Mode::PoseMove,
            Self::Jog { .. } => Mode::Jog,
            Self::Stopping { .. } => Mode::Stopping,
            Self::Faulted { .. } => Mode::Faulted,
        }
    }

    fn moving(&self) -> bool {
        matches!(
            self,
            Self::JointMove { .. } | Self::PoseMove { .. } | Self::Jog { .. }
        )
    }
}

/// Stall detection: the error at the start of the current window.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Progress {
    since: u32,
    error: f32,
}

impl Progress {
    fn start(now: u32) -> Self {
        Self {
            since: now,
            error: f32::INFINITY,
        }
    }

    /// True when `error` did not shrink by 10 % over a whole window.
    fn stalled(&mut self, now: u32, error: f32, window: u32) -> bool {
        if now.wrapping_sub(self.since) < window {
            return false;
        }
        let stalled = error > 0.9 * self.error;
        self.since = now;
        self.error = error;
        stalled
    }
}

/// What the last control step saw (for telemetry).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Diag {
    position_error: Option<f32>,
    orientation_error: Option<f32>,
    joint_error: Option<f32>,
    sigma_min: Option<f32>,
    flags: u16,
}

impl Diag {
    fn of(d: &control::Diagnostics<f32>) -> Self {
        Self {
            position_error: d.position_error,
            orientation_error: d.orientation_error,
            joint_error: d.joint_error,
            sigma_min: d.sigma_min,
            flags: limit_flags(&d.limits) | if d.damping > 0.0 { flags::DAMPED } else { 0 },
        }
    }
}

fn limit_flags(r: &LimitReport<f32>) -> u16 {
    let mut f = 0;
    if r.scale < 1.0 {
        f |= flags::VELOCITY_LIMITED;
    }
    if r.position_limited_count > 0 {
        f |= flags::POSITION_LIMITED;
    }
    f
}

/// How much room to leave in the transmit queue when queueing a message: periodic
/// output must never crowd out a reply.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Priority {
    Reply,
    Periodic,
}

fn index_u8(i: usize) -> u8 {
    u8::try_from(i).unwrap_or(u8::MAX)
}

fn all_finite(xs: &[f32]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// `now` is at or past `t` (wrapping tick arithmetic).
fn reached(now: u32, t: u32) -> bool {
    now.wrapping_sub(t) < (1 << 31)
}

/// Checks gains the way `SetGains` does.
fn check_gains(g: &Gains) -> Result<(), WireError> {
    let all = [
        g.linear,
        g.angular,
        g.joint,
        g.damping,
        g.sigma_threshold,
        g.deceleration,
    ];
    if !all_finite(&all) {
        return Err(WireError::NotFinite);
    }
    let gain_ok = |k: f32| (0.0..=MAX_GAIN).contains(&k);
    let ok = gain_ok(g.linear)
        && gain_ok(g.angular)
        && g.joint > 0.0
        && g.joint <= MAX_GAIN
        && (0.0..=1.0).contains(&g.damping)
        && (0.0..=1.0).contains(&g.sigma_threshold)
        && g.deceleration > 0.0
        && g.deceleration <= MAX_DECELERATION;
    if ok {
        Ok(())
    } else {
        Err(WireError::OutOfRange)
    }
}

fn telemetry_period_ok(p: u16) -> bool {
    p == 0 || p >= MIN_TELEMETRY_PERIOD
}

fn watchdog_ok(ms: u16) -> bool {
    (MIN_WATCHDOG_MS..=MAX_WATCHDOG_MS).contains(&ms)
}

/// The arm controller for an `N`-joint model. Heap-free; about 3.5 KiB for `N = 6`
/// (most of it the frame and transmit buffers).
#[derive(Clone, Debug)]
pub struct Controller<const N: usize> {
    chain: Chain<f32, N>,
    cfg: Config,
    id: Identity,
    rr: ResolvedRateConfig<f32>,
    jog: JogConfig<f32>,
    joint: JointConfig<f32>,
    state: State<N>,
    started: bool,
    now: u32,
    last_rx: u32,
    q: Joints<f32, N>,
    qd: Joints<f32, N>,
    tool: Option<Pose<f32>>,
    diag: Diag,
    move_id: u32,
    last_move: MoveReport,
    counters: Counters,
    rx: wire::Decoder,
    tx: Deque<u8, TX_CAPACITY>,
    telemetry_countdown: u16,
    frame_error_sent: bool,
}

impl<const N: usize> Controller<N> {
    /// A controller for `chain`, idle, at joint positions 0 until the first tick reads
    /// them.
    ///
    /// # Errors
    /// [`ConfigError`] for a zero tick rate, invalid gains, or an out-of-range
    /// telemetry period or watchdog timeout.
    pub fn try_new(chain: Chain<f32, N>, cfg: Config, id: Identity) -> Result<Self, ConfigError> {
        if cfg.tick_hz == 0 {
            return Err(ConfigError::TickRate);
        }
        check_gains(&cfg.gains).map_err(ConfigError::Gains)?;
        if !telemetry_period_ok(cfg.telemetry_period) || !watchdog_ok(cfg.watchdog_ms) {
            return Err(ConfigError::OutOfRange);
        }
        let mut c = Self {
            chain,
            cfg,
            id,
            rr: ResolvedRateConfig::default(),
            jog: JogConfig::default(),
            joint: JointConfig::default(),
            state: State::Idle,
            started: false,
            now: 0,
            last_rx: 0,
            q: Joints::zeros(),
            qd: Joints::zeros(),
            tool: None,
            diag: Diag::default(),
            move_id: 0,
            last_move: MoveReport {
                id: 0,
                status: MoveStatus::None,
            },
            counters: Counters::default(),
            rx: wire::Decoder::new(),
            tx: Deque::new(),
            telemetry_countdown: cfg.telemetry_period,
            frame_error_sent: false,
        };
        c.apply_gains(cfg.gains);
        Ok(c)
    }

    fn dt(&self) -> f32 {
        1.0 / f32::from(self.cfg.tick_hz)
    }

    fn ms_to_ticks(&self, ms: u16) -> u32 {
        (u32::from(ms) * u32::from(self.cfg.tick_hz)).div_ceil(1000)
    }

    fn apply_gains(&mut self, g: Gains) {
        let lookahead = self.dt();
        self.cfg.gains = g;
        self.rr.linear_gain = g.linear;
        self.rr.angular_gain = g.angular;
        self.rr.dls.max_damping = g.damping;
        self.rr.dls.sigma_threshold = g.sigma_threshold;
        self.rr.limits.lookahead = lookahead;
        self.jog.dls = self.rr.dls;
        self.jog.limits = self.rr.limits;
        self.joint.gain = g.joint;
        self.joint.limits.lookahead = lookahead;
    }

    // ----- observation (tests, boards) -----

    /// The current mode.
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.state.mode()
    }

    /// The active fault, when faulted.
    #[must_use]
    pub fn fault(&self) -> Option<Fault> {
        match self.state {
            State::Faulted { fault } => Some(fault),
            _ => None,
        }
    }

    /// The latest move's id and status.
    #[must_use]
    pub fn last_move(&self) -> MoveReport {
        self.last_move
    }

    /// The active model.
    #[must_use]
    pub fn chain(&self) -> &Chain<f32, N> {
        &self.chain
    }

    /// The settings in force (gains, rates, timeouts).
    #[must_use]
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The velocities commanded on the last tick.
    #[must_use]
    pub fn commanded(&self) -> [f32; N] {
        self.qd.into()
    }

    /// The joint positions read on the last tick.
    #[must_use]
    pub fn positions(&self) -> [f32; N] {
        self.q.into()
    }

    /// The counters as telemetry reports them.
    #[must_use]
    pub fn counters(&self) -> Counters {
        let s = self.rx.stats();
        Counters {
            crc_errors: s.bad_crc,
            truncated: s.truncated,
            oversized: s.oversized,
            ..self.counters
        }
    }

    /// The state report (what [`Command::GetState`] answers and telemetry sends).
    #[must_use]
    pub fn telemetry(&self) -> Telemetry {
        let tool = self.tool.unwrap_or_else(|| self.chain.fk(&self.q));
        let mut f = self.diag.flags;
        if self.state.moving() {
            f |= flags::WATCHDOG_ARMED;
        }
        if self.fault() == Some(Fault::EStop) {
            f |= flags::ESTOP_LATCHED;
        }
        Telemetry {
            tick: self.now,
            mode: self.mode(),
            fault: self.fault(),
            flags: f,
            positions: joints_to_wire(&self.q),
            velocities: joints_to_wire(&self.qd),
            tool: WirePose::from_pose(&tool),
            position_error: self.diag.position_error,
            orientation_error: self.diag.orientation_error,
            joint_error: self.diag.joint_error,
            sigma_min: self.diag.sigma_min,
            last_move: self.last_move,
            counters: self.counters(),
        }
    }

    /// The device description.
    #[must_use]
    pub fn info(&self) -> Info {
        let mut firmware = heapless::String::new();
        let _ = firmware.push_str(self.id.firmware);
        let mut board = heapless::String::new();
        let _ = board.push_str(self.id.board);
        Info {
            protocol_version: PROTOCOL_VERSION,
            firmware,
            version: self.id.version,
            board,
            dof: index_u8(N),
            tick_hz: self.cfg.tick_hz,
            max_payload: u16::try_from(MAX_PAYLOAD).unwrap_or(u16::MAX),
            telemetry_period: self.cfg.telemetry_period,
            watchdog_ms: self.cfg.watchdog_ms,
            cost_unit: self.id.cost_unit,
        }
    }

    // ----- the tick -----

    /// One control period: read joints, serve the link, run the active mode's law,
    /// command velocities, emit telemetry. Never blocks, never panics.
    pub fn tick<J: JointIo<N>, L: ByteLink, C: TickSource>(
        &mut self,
        joints: &mut J,
        link: &mut L,
        clock: &C,
    ) {
        let now = clock.now();
        let elapsed = if self.started {
            now.wrapping_sub(self.now)
        } else {
            self.started = true;
            self.last_rx = now;
            1
        };
        if elapsed > 1 {
            self.counters.loop_overruns = self.counters.loop_overruns.wrapping_add(elapsed - 1);
        }
        self.now = now;
        self.tool = None;
        self.frame_error_sent = false;
        #[allow(clippy::cast_precision_loss)] // tick counts far below 2^24
        let dt = self.dt() * elapsed.clamp(1, 1000) as f32;

        // A failed reading (the driver names the joint) or a non-finite one faults.
        let sensor_fault = match joints.read_positions() {
            Ok(q) => match q.iter().position(|x| !x.is_finite()) {
                Some(j) => Some(index_u8(j)),
                None => {
                    self.q = Joints::from(q);
                    None
                }
            },
            Err(e) => Some(e.joint),
        };
        self.receive(link);
        let stats = link.stats();
        self.counters.rx_overruns = stats.rx_overruns;
        self.counters.link_errors = stats.errors;
        let qd = match sensor_fault {
            Some(joint) => {
                self.enter_fault(Fault::SensorFault { joint });
                Joints::zeros()
            }
            None => self.step(dt),
        };
        // Belt and braces: what reaches the drives is finite.
        self.qd = if all_finite(qd.as_slice()) {
            qd
        } else {
            Joints::zeros()
        };
        if let Err(e) = joints.command_velocities(&self.qd.into()) {
            self.drive_fault(e.joint);
        }

        if self.cfg.telemetry_period > 0 {
            self.telemetry_countdown = self.telemetry_countdown.saturating_sub(1);
            if self.telemetry_countdown == 0 {
                self.telemetry_countdown = self.cfg.telemetry_period;
                let t = DeviceMsg::Telemetry(self.telemetry());
                self.send(&t, Priority::Periodic);
            }
        }
        self.flush(link);
        let cost = clock.step_cost();
        self.counters.last_step_cost = cost;
        self.counters.worst_step_cost = self.counters.worst_step_cost.max(cost);
    }

    /// A drive refused its command: fault once, naming the joint (the drives get zeros
    /// from the next tick on). Out of line: it is rare, and inlined its frame would
    /// grow the tick's stack.
    #[cold]
    #[inline(never)]
    fn drive_fault(&mut self, joint: u8) {
        if self.fault().is_none() {
            self.enter_fault(Fault::SensorFault { joint });
            self.qd = Joints::zeros();
        }
    }

    fn receive<L: ByteLink>(&mut self, link: &mut L) {
        let mut buf = [0u8; 64];
        let mut budget = RX_BUDGET;
        while budget > 0 {
            let want = budget.min(buf.len());
            let n = link.read(buf.get_mut(..want).unwrap_or(&mut []));
            if n == 0 {
                break;
            }
            budget = budget.saturating_sub(n);
            for &b in buf.get(..n.min(want)).unwrap_or(&[]) {
                self.on_byte(b);
            }
        }
    }

    fn on_byte(&mut self, b: u8) {
        let got = match self.rx.push(b) {
            None => return,
            Some(Ok(payload)) => Ok(wire::decode_request(payload)),
            Some(Err(e)) => Err(e.to_wire()),
        };
        match got {
            Ok(Ok(req)) => {
                self.counters.frames_ok = self.counters.frames_ok.wrapping_add(1);
                self.last_rx = self.now;
                let result = self.handle(req.command);
                self.send(
                    &DeviceMsg::Response(Response {
                        seq: req.seq,
                        result,
                    }),
                    Priority::Reply,
                );
            }
            Ok(Err((seq, e))) => {
                self.counters.undecodable = self.counters.undecodable.wrapping_add(1);
                match seq {
                    Some(seq) => {
                        self.send(
                            &DeviceMsg::Response(Response {
                                seq,
                                result: Err(e),
                            }),
                            Priority::Reply,
                        );
                    }
                    None => self.frame_error(e),
                }
            }
            Err(e) => self.frame_error(e),
        }
    }

    /// Reports a dropped frame, at most once per tick (a garbage burst must not flood
    /// the link).
    fn frame_error(&mut self, e: WireError) {
        if !self.frame_error_sent {
            self.frame_error_sent = true;
            self.send(&DeviceMsg::FrameError(e), Priority::Periodic);
        }
    }

    // Out of line: inlined at several call sites of `tick`, each copy's frame buffer
    // would add to the tick's stack.
    #[inline(never)]
    fn send(&mut self, msg: &DeviceMsg, priority: Priority) -> bool {
        let mut buf = [0u8; MAX_FRAME];
        let Ok(frame) = wire::encode_to_slice(msg, &mut buf) else {
            self.counters.tx_dropped = self.counters.tx_dropped.wrapping_add(1);
            return false;
        };
        // A delimiter first when the line was idle: it flushes whatever partial frame
        // the receiver may hold (e.g. bytes lost while the port was being opened).
        let lead = self.tx.is_empty();
        let reserve = match priority {
            Priority::Reply => 0,
            Priority::Periodic => MAX_FRAME,
        };
        let free = self.tx.capacity() - self.tx.len();
        if free < frame.len() + usize::from(lead) + reserve {
            self.counters.tx_dropped = self.counters.tx_dropped.wrapping_add(1);
            return false;
        }
        if lead {
            let _ = self.tx.push_back(0);
        }
        for &b in frame.iter() {
            let _ = self.tx.push_back(b);
        }
        true
    }

    fn flush<L: ByteLink>(&mut self, link: &mut L) {
        loop {
            let (front, _) = self.tx.as_slices();
            if front.is_empty() {
                return;
            }
            let len = front.len();
            let n = link.write(front).min(len);
            for _ in 0..n {
                let _ = self.tx.pop_front();
            }
            if n < len {
                return;
            }
        }
    }

    // ----- modes -----

    fn finish_move(&mut self, status: MoveStatus) {
        if self.last_move.status == MoveStatus::Active {
            self.last_move.status = status;
            let e = DeviceMsg::Event(Event::MoveFinished {
                move_id: self.last_move.id,
                status,
            });
            self.send(&e, Priority::Reply);
        }
    }

    fn enter_fault(&mut self, fault: Fault) {
        self.finish_move(MoveStatus::Aborted);
        self.state = State::Faulted { fault };
        self.qd = Joints::zeros();
        self.diag = Diag::default();
        self.send(&DeviceMsg::Event(Event::Faulted { fault }), Priority::Reply);
    }

    fn begin_stop(&mut self, then: AfterStop, status: MoveStatus) {
        self.finish_move(status);
        self.state = State::Stopping { then };
    }

    fn hold_here(&mut self) {
        self.state = State::Hold { target: self.q };
    }

    fn start_move(&mut self, state: State<N>) -> Reply {
        self.finish_move(MoveStatus::Preempted);
        self.move_id = self.move_id.wrapping_add(1);
        self.last_move = MoveReport {
            id: self.move_id,
            status: MoveStatus::Active,
        };
        self.state = state;
        Reply::MoveStarted {
            move_id: self.move_id,
        }
    }

    /// The safety checks and the active mode's law: the velocity command of this tick.
    fn step(&mut self, dt: f32) -> Joints<f32, N> {
        let q = self.q;
        if self.state.moving() {
            let timeout = self.ms_to_ticks(self.cfg.watchdog_ms);
            if self.now.wrapping_sub(self.last_rx) > timeout {
                self.begin_stop(AfterStop::Fault(Fault::LinkLost), MoveStatus::Aborted);
            } else if let Some(j) = self.limit_violation() {
                self.enter_fault(Fault::LimitViolation { joint: j });
            }
        }
        if let State::Jog { until, .. } = self.state {
            if reached(self.now, until) {
                self.begin_stop(AfterStop::Hold, MoveStatus::Stopped);
            }
        }
        let stall_window = self.ms_to_ticks(self.cfg.stall_window_ms);
        let result = match self.state {
            State::Idle | State::Faulted { .. } => {
                self.diag = Diag::default();
                Ok(Joints::zeros())
            }
            State::Hold { target } => {
                control::joint_p(&self.chain, &q, &target, &self.joint).map(|c| {
                    self.diag = Diag::of(&c.diagnostics);
                    c.velocity
                })
            }
            State::JointMove {
                target,
                mut progress,
            } => control::joint_p(&self.chain, &q, &target, &self.joint).map(|c| {
                self.diag = Diag::of(&c.diagnostics);
                let worst = (target - q).amax();
                if worst <= self.cfg.joint_tolerance {
                    self.finish_move(MoveStatus::Reached);
                    self.state = State::Hold { target };
                } else if progress.stalled(self.now, worst, stall_window) {
                    self.finish_move(MoveStatus::Stalled);
                    self.hold_here();
                    return Joints::zeros();
                } else {
                    self.state = State::JointMove { target, progress };
                }
                c.velocity
            }),
            State::PoseMove {
                target,
                tolerance,
                mut progress,
            } => {
                let kin = self.chain.kinematics(&q);
                self.tool = Some(kin.pose);
                control::resolved_rate_from(&self.chain, &q, &kin, &target, &self.rr).map(|c| {
                    self.diag = Diag::of(&c.diagnostics);
                    let pe = c.diagnostics.position_error.unwrap_or(f32::INFINITY);
                    let oe = c.diagnostics.orientation_error.unwrap_or(f32::INFINITY);
                    if pe <= tolerance.position && oe <= tolerance.orientation {
                        // Inside the tolerance: stop here and hold.
                        self.finish_move(MoveStatus::Reached);
                        self.hold_here();
                        Joints::zeros()
                    } else if progress.stalled(self.now, pe + 0.1 * oe, stall_window) {
                        self.finish_move(MoveStatus::Stalled);
                        self.hold_here();
                        Joints::zeros()
                    } else {
                        self.state = State::PoseMove {
                            target,
                            tolerance,
                            progress,
                        };
                        c.velocity
                    }
                })
            }
            State::Jog { twist, frame, .. } => {
                control::jog(&self.chain, &q, &twist, frame, &self.jog).map(|c| {
                    self.diag = Diag::of(&c.diagnostics);
                    c.velocity
                })
            }
            State::Stopping { then } => Ok(self.ramp_down(then, dt)),
        };
        match result {
            Ok(v) => v,
            Err(_) => {
                self.enter_fault(Fault::ControlFailure);
                Joints::zeros()
            }
        }
    }

    /// Decelerates the last command at the configured rate, keeping its direction and
    /// the position limits; on reaching zero, holds or faults.
    fn ramp_down(&mut self, then: AfterStop, dt: f32) -> Joints<f32, N> {
        let vmax = self.qd.amax();
        let dv = self.cfg.gains.deceleration * dt;
        let mut v = if vmax > dv {
            self.qd * ((vmax - dv) / vmax)
        } else {
            Joints::zeros()
        };
        let rep = apply_limits(self.chain.limits(), &self.q, &mut v, dt);
        self.diag = Diag {
            flags: limit_flags(&rep),
            ..Diag::default()
        };
        if v.amax() == 0.0 {
            match then {
                AfterStop::Hold => self.hold_here(),
                AfterStop::Fault(f) => self.enter_fault(f),
            }
        }
        v
    }

    fn limit_violation(&self) -> Option<u8> {
        let m = self.cfg.limit_margin;
        self.chain
            .limits()
            .iter()
            .zip(self.q.iter())
            .position(|(l, q)| *q < l.lower - m || *q > l.upper + m)
            .map(index_u8)
    }

    // ----- commands -----

    fn motion_allowed(&self) -> Result<(), WireError> {
        match self.state {
            State::Faulted { fault } => Err(WireError::Faulted { fault }),
            State::Stopping { .. } => Err(WireError::Busy),
            _ => Ok(()),
        }
    }

    /// Serves one command (what a request frame gets answered with). A refused command
    /// changes nothing.
    ///
    /// # Errors
    /// The [`WireError`] naming why the command was refused.
    pub fn handle(&mut self, cmd: Command) -> Result<Reply, WireError> {
        match cmd {
            Command::Ping { nonce } => Ok(Reply::Pong { nonce }),
            Command::GetInfo => Ok(Reply::Info(self.info())),
            Command::GetModel => Ok(Reply::Model(Model::from_chain(&self.chain))),
            Command::SetModel(m) => self.set_model(&m),
            Command::GetState => Ok(Reply::State(self.telemetry())),
            Command::MoveJoints { target } => {
                let t: Joints<f32, N> = joints_from_wire(&target)?;
                if let Some(j) = self
                    .chain
                    .limits()
                    .iter()
                    .zip(t.iter())
                    .position(|(l, x)| !l.contains(*x))
                {
                    return Err(WireError::JointOutOfLimits { joint: index_u8(j) });
                }
                self.motion_allowed()?;
                Ok(self.start_move(State::JointMove {
                    target: t,
                    progress: Progress::start(self.now),
                }))
            }
            Command::MoveToPose { target, tolerance } => {
                if !all_finite(&[tolerance.position, tolerance.orientation]) {
                    return Err(WireError::NotFinite);
                }
                if !(MIN_POSITION_TOLERANCE..=1.0).contains(&tolerance.position)
                    || !(MIN_ORIENTATION_TOLERANCE..=core::f32::consts::PI)
                        .contains(&tolerance.orientation)
                {
                    return Err(WireError::OutOfRange);
                }
                let g = target.to_pose::<f32>()?;
                self.motion_allowed()?;
                Ok(self.start_move(State::PoseMove {
                    target: g,
                    tolerance,
                    progress: Progress::start(self.now),
                }))
            }
            Command::Jog {
                twist,
                frame,
                duration_ms,
            } => {
                if !all_finite(&twist) {
                    return Err(WireError::NotFinite);
                }
                let t = Twist::from(twist);
                let lin = t.fixed_rows::<3>(0).norm();
                let ang = t.fixed_rows::<3>(3).norm();
                if lin > MAX_JOG_LINEAR
                    || ang > MAX_JOG_ANGULAR
                    || duration_ms == 0
                    || duration_ms > MAX_JOG_MS
                {
                    return Err(WireError::OutOfRange);
                }
                self.motion_allowed()?;
                let frame = match frame {
                    JogFrame::Base => Frame::Base,
                    JogFrame::Tool => Frame::Tool,
                };
                let until = self.now.wrapping_add(self.ms_to_ticks(duration_ms));
                let next = State::Jog {
                    twist: t,
                    frame,
                    until,
                };
                if matches!(self.state, State::Jog { .. }) {
                    // Renewal: same move, new twist and deadline.
                    self.state = next;
                    Ok(Reply::MoveStarted {
                        move_id: self.move_id,
                    })
                } else {
                    Ok(self.start_move(next))
                }
            }
            Command::Stop => {
                if self.state.moving() {
                    self.begin_stop(AfterStop::Hold, MoveStatus::Stopped);
                }
                Ok(Reply::Done)
            }
            Command::EStop => {
                self.enter_fault(Fault::EStop);
                Ok(Reply::Done)
            }
            Command::ClearFault => match self.state {
                State::Faulted { .. } => {
                    self.state = State::Idle;
                    Ok(Reply::Done)
                }
                State::Stopping {
                    then: AfterStop::Fault(_),
                } => Err(WireError::Busy),
                _ => Ok(Reply::Done),
            },
            Command::GetGains => Ok(Reply::Gains(self.cfg.gains)),
            Command::SetGains(g) => {
                check_gains(&g)?;
                self.apply_gains(g);
                Ok(Reply::Done)
            }
            Command::SetTelemetry { period_ticks } => {
                if !telemetry_period_ok(period_ticks) {
                    return Err(WireError::OutOfRange);
                }
                self.cfg.telemetry_period = period_ticks;
                self.telemetry_countdown = period_ticks;
                Ok(Reply::Done)
            }
            Command::SetWatchdog { timeout_ms } => {
                if !watchdog_ok(timeout_ms) {
                    return Err(WireError::OutOfRange);
                }
                self.cfg.watchdog_ms = timeout_ms;
                Ok(Reply::Done)
            }
            Command::ComputeFk { joints } => {
                let q: Joints<f32, N> = joints_from_wire(&joints)?;
                Ok(Reply::Fk(WirePose::from_pose(&self.chain.fk(&q))))
            }
        }
    }

    fn set_model(&mut self, m: &Model) -> Result<Reply, WireError> {
        let chain = m.to_chain::<f32, N>().map_err(WireError::InvalidModel)?;
        match self.state {
            State::Idle | State::Hold { .. } => self.state = State::Idle,
            State::Faulted { .. } => {}
            State::Stopping { .. } => return Err(WireError::Busy),
            State::JointMove { .. } | State::PoseMove { .. } | State::Jog { .. } => {
                return Err(WireError::WrongMode { mode: self.mode() })
            }
        }
        self.chain = chain;
        Ok(Reply::Done)
    }
}
