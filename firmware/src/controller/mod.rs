//! The fixed-rate controller: one [`Controller::tick`] per control period.
//!
//! Each tick, in this order:
//! 1. read the joint positions (a NaN or infinite reading, or a jump larger than the
//!    limits allow, is a `SensorFault`, reported once, on the transition);
//! 2. read the link: every complete frame is decoded and answered at once (a reply
//!    echoes the request's sequence number; a refused request changes nothing; a
//!    state-changing request whose sequence number was served in the last 2 s is
//!    answered with its stored reply and not executed again, a later copy is refused
//!    `StaleRetry`);
//! 3. safety: missed ticks (`Overrun`), the command watchdog (no valid frame for
//!    `watchdog_ms` while moving → ramped stop → `LinkLost`), the jog deadline, joints
//!    outside their limits and commanded further out (`LimitViolation`), the tracking
//!    error (`TrackingError`), a stop that overruns its profile (`StopTimeout`);
//! 4. the active mode: every motion comes from a trajectory that respects each joint's
//!    velocity, acceleration and jerk limits (`chasles_core::trajectory`) — joint moves
//!    are time-synchronised jerk-limited profiles from the current commanded state,
//!    straight-line moves a jerk-limited time scaling of a [`LinePath`], jogs a
//!    jerk-limited ramp of the twist (`controller/jog.rs`) — tracked with
//!    feed-forward velocity plus P on the tracking error;
//! 5. the output guard (`controller/guard.rs`): whatever a mode asks, per joint, the
//!    command's acceleration changes by at most `j_max·dt` per tick, stays within `a_max`,
//!    the speed stays within `v_max`, and a jerk-limited stop from the next state ends
//!    inside the position limits; only the e-stop zeroes at once. Everything that
//!    shapes the command works in control periods, so a late tick never changes it by
//!    more than one period's worth;
//! 6. with the links' inertias set: the gravity torques `g(q)` at the measured
//!    positions (reported in telemetry) and the torque feed-forward
//!    `RNEA(q, q̇_cmd, q̈_cmd)` of the commanded state, handed to
//!    [`JointIo::feed_forward_torques`] (zeros without inertias and once e-stopped);
//! 7. command the velocities, emit telemetry every `telemetry_period` ticks, and hand
//!    queued output to the link.
//!
//! Every stop ramps (jerk-limited, per joint, profile frozen when the stop starts):
//! `Stop`, a jog deadline, a stall, the watchdog, a limit, a tracking error, a control
//! or sensor failure. Only [`Command::EStop`](chasles_wire::Command::EStop)
//! stops at once (stop category 0) and latches.
//!
//! ```text
//!            MoveJoints        MoveLine            Jog
//!   Idle/Hold ─────▶ JointMove   ─────▶ LineMove   ─────▶ Jog
//!       ▲              │ reached          │ reached/blocked  │ deadline, Stop
//!       │              ▼                  ▼                  ▼
//!       │            Hold ◀──────────── Hold ◀─────────── Stopping ──▶ Hold
//!       │                   Stop (any move) ───────────▶ Stopping
//!       │   fault (any move) ──▶ Stopping ──(stopped)──▶ Faulted(fault)
//!       └── ClearFault ── Faulted ◀── EStop (any mode, immediate, latched)
//! ```
//!
//! [`LinePath`]: chasles_core::path::LinePath

mod commands;
mod config;
mod guard;
mod jog;
mod link;
mod modes;
mod motion;
mod replies;

pub use config::{
    Config, ConfigError, Identity, MAX_DECELERATION, MAX_GAIN, MAX_JOG_ANGULAR, MAX_JOG_LINEAR,
    MIN_DAMPING, MIN_DECELERATION, MIN_ORIENTATION_TOLERANCE, MIN_POSITION_TOLERANCE, MIN_SCALE,
    MIN_SIGMA_THRESHOLD, RX_BUDGET, TX_CAPACITY,
};
pub use motion::JOINT_MOVE_HEADROOM;
pub use replies::{REPLY_SLOTS, REPLY_TTL_TICKS, SEEN_SLOTS};

use chasles_core::control::{JogConfig, JointPConfig, PoseLawConfig};
use chasles_core::dynamics::DynamicChain;
use chasles_core::trajectory::{AxisState, JointTrajectory};
use chasles_core::{Chain, JointLimits, Joints, Pose};
use chasles_wire::{
    self as wire, flags, joints_to_wire, Counters, DeviceMsg, Fault, Gains, Info, Mode, MoveReport,
    MoveStatus, Telemetry, WirePose, MAX_PAYLOAD, PROTOCOL_VERSION,
};
use heapless::Deque;

use crate::hal::{ByteLink, JointIo, TickSource};
use config::{check_bounds, check_gains, telemetry_period_ok, watchdog_ok};
use link::Priority;
use modes::{Diag, State};

fn index_u8(i: usize) -> u8 {
    u8::try_from(i).unwrap_or(u8::MAX)
}

/// The arm controller for an `N`-joint model. Heap-free.
#[derive(Clone, Debug)]
pub struct Controller<const N: usize> {
    chain: Chain<f32, N>,
    /// The active chain with the uploaded link inertias ([`Command::SetInertias`]);
    /// cleared by a model upload.
    ///
    /// [`Command::SetInertias`]: chasles_wire::Command::SetInertias
    dynamics: Option<DynamicChain<f32, N>>,
    /// `g(q)` of the last tick, when the inertias are set.
    gravity: Option<Joints<f32, N>>,
    /// The limits of the model the controller was built with: an uploaded model may
    /// narrow them, never widen them.
    hard: [JointLimits<f32>; N],
    cfg: Config,
    id: Identity,
    rr: PoseLawConfig<f32>,
    jog: JogConfig<f32>,
    joint: JointPConfig<f32>,
    state: State<N>,
    /// The joint trajectory of the current (or last) joint move.
    traj: JointTrajectory<f32, N>,
    /// The current (or last) straight-line move.
    line: motion::LineMove,
    started: bool,
    now: u32,
    last_rx: u32,
    /// Measured positions (the last good reading).
    q: Joints<f32, N>,
    /// The commanded state per joint: reference position, commanded velocity and
    /// acceleration (what a preempting trajectory starts from).
    cmd: [AxisState<f32>; N],
    /// Velocities commanded on the last tick.
    qd: Joints<f32, N>,
    /// The acceleration of the last tick's command, `(qd − qd_before)/period` (what
    /// the guard's jerk limit starts from).
    qdd: Joints<f32, N>,
    /// What the mode asked the guard for on the last tick.
    request: Joints<f32, N>,
    /// The time since the last step (s; one period but after a late tick).
    elapsed: f32,
    tracking: Option<f32>,
    missed_run: u32,
    sensor_ok: bool,
    tool: Option<Pose<f32>>,
    diag: Diag,
    move_id: u32,
    last_move: MoveReport,
    counters: Counters,
    rx: wire::Decoder,
    replies: replies::ReplyCache,
    tx: Deque<u8, TX_CAPACITY>,
    telemetry_countdown: u16,
    frame_error_sent: bool,
}

impl<const N: usize> Controller<N> {
    /// A controller for `chain`, idle, at joint positions 0 until the first tick reads
    /// them. The chain's limits become the firmware's hard limits: a model uploaded
    /// later may narrow them but never widen them.
    ///
    /// # Errors
    /// [`ConfigError`] for a zero tick rate, invalid gains, an out-of-range telemetry
    /// period or watchdog timeout, invalid bounds, or a chain whose velocity,
    /// acceleration or jerk limits (or a prismatic joint's position limits) are not
    /// finite.
    pub fn try_new(chain: Chain<f32, N>, cfg: Config, id: Identity) -> Result<Self, ConfigError> {
        if cfg.tick_hz == 0 {
            return Err(ConfigError::TickRate);
        }
        check_gains(&cfg.gains).map_err(ConfigError::Gains)?;
        if !telemetry_period_ok(cfg.telemetry_period) || !watchdog_ok(cfg.watchdog_ms) {
            return Err(ConfigError::OutOfRange);
        }
        check_bounds(&cfg)?;
        for (i, (l, k)) in chain.limits().iter().zip(chain.kinds()).enumerate() {
            let rates = [l.velocity, l.acceleration, l.jerk];
            let prismatic = *k == chasles_core::JointKind::Prismatic;
            let floors = l.acceleration >= wire::MIN_ACCELERATION && l.jerk >= wire::MIN_JERK;
            if !config::all_finite(&rates)
                || !floors
                || (prismatic && !config::all_finite(&[l.lower, l.upper]))
            {
                return Err(ConfigError::HardLimits { joint: index_u8(i) });
            }
        }
        let mut c = Self {
            hard: *chain.limits(),
            chain,
            dynamics: None,
            gravity: None,
            cfg,
            id,
            rr: PoseLawConfig::default(),
            jog: JogConfig::default(),
            joint: JointPConfig::default(),
            state: State::Idle,
            traj: JointTrajectory::at_rest(&[0.0; N]),
            line: motion::LineMove::idle(),
            started: false,
            now: 0,
            last_rx: 0,
            q: Joints::zeros(),
            cmd: [AxisState {
                position: 0.0,
                velocity: 0.0,
                acceleration: 0.0,
            }; N],
            qd: Joints::zeros(),
            qdd: Joints::zeros(),
            request: Joints::zeros(),
            elapsed: 0.0,
            tracking: None,
            missed_run: 0,
            sensor_ok: true,
            tool: None,
            diag: Diag::default(),
            move_id: 0,
            last_move: MoveReport {
                id: 0,
                status: MoveStatus::None,
            },
            counters: Counters::default(),
            rx: wire::Decoder::new(),
            replies: replies::ReplyCache::default(),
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
        self.ms_to_ticks_u32(u32::from(ms))
    }

    fn ms_to_ticks_u32(&self, ms: u32) -> u32 {
        ms.saturating_mul(u32::from(self.cfg.tick_hz))
            .div_ceil(1000)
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

    /// The fault a ramped stop in progress will end in, if any.
    #[must_use]
    pub fn pending_fault(&self) -> Option<Fault> {
        self.state.pending_fault()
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

    /// The firmware's hard limits (those of the model the controller was built with).
    #[must_use]
    pub fn hard_limits(&self) -> &[JointLimits<f32>; N] {
        &self.hard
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

    /// The commanded state per joint (reference position, velocity, acceleration).
    #[must_use]
    pub fn commanded_state(&self) -> [AxisState<f32>; N] {
        self.cmd
    }

    /// The joint positions read on the last tick.
    #[must_use]
    pub fn positions(&self) -> [f32; N] {
        self.q.into()
    }

    /// The largest tracking error `|θ_ref − θ|` of the last tick, while following a
    /// trajectory.
    #[must_use]
    pub fn tracking_error(&self) -> Option<f32> {
        self.tracking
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

    /// The state report (what `GetState` answers and telemetry sends).
    #[must_use]
    #[inline(never)]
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
            tracking_error: self.tracking,
            gravity_torque: self.gravity.as_ref().map(joints_to_wire),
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

    /// One control period: read joints, serve the link, run the active mode, guard
    /// and command velocities, emit telemetry. Never blocks, never panics. The
    /// period's tick is `clock.now()` (see [`Controller::tick_at`]).
    pub fn tick<J: JointIo<N>, L: ByteLink, C: TickSource>(
        &mut self,
        joints: &mut J,
        link: &mut L,
        clock: &C,
    ) {
        self.tick_at(clock.now(), joints, link, clock);
    }

    /// [`Controller::tick`] for the tick `now` that the run loop woke for: the ticks
    /// elapsed since the last period (the time the sensor check and the motion
    /// integrate over) are the ones the loop saw and the platform accounted (a
    /// simulated plant advanced by them), even if the clock moved on before this call.
    pub fn tick_at<J: JointIo<N>, L: ByteLink, C: TickSource>(
        &mut self,
        now: u32,
        joints: &mut J,
        link: &mut L,
        clock: &C,
    ) {
        let first = !self.started;
        let elapsed = if self.started {
            now.wrapping_sub(self.now)
        } else {
            self.started = true;
            self.last_rx = now;
            1
        };
        if elapsed > 1 {
            let missed = elapsed - 1;
            self.counters.loop_overruns = self.counters.loop_overruns.wrapping_add(missed);
            self.missed_run = self.missed_run.saturating_add(missed);
        } else {
            self.missed_run = 0;
        }
        self.now = now;
        self.tool = None;
        self.frame_error_sent = false;
        #[allow(clippy::cast_precision_loss)] // tick counts far below 2^24
        let dt = self.dt() * elapsed.clamp(1, 1000) as f32;
        self.elapsed = dt;

        // A failed reading (the driver names the joint), a non-finite one or an
        // impossible jump is a sensor fault.
        let bad = match joints.read_positions() {
            Ok(reading) => {
                let bad = self.check_reading(&reading, dt, first);
                if bad.is_none() {
                    self.q = Joints::from(reading);
                    if first {
                        self.reset_reference();
                    }
                }
                bad
            }
            Err(e) => Some(usize::from(e.joint)),
        };
        // Before the link is served, so a state reply pairs g(q) with these positions.
        self.update_gravity();
        self.receive(link);
        if let Some(j) = bad {
            // Every tick a reading is bad faults, unless a fault is active or pending
            // (reported once): a fault cleared while the sensor is still dead, or one
            // that replaced an e-stop-time failure, faults again at once rather than
            // letting the arm move on frozen positions.
            self.sensor_ok = false;
            self.fault_with_ramp(Fault::SensorFault { joint: index_u8(j) });
        } else {
            self.sensor_ok = true;
        }
        if self.missed_run >= u32::from(self.cfg.max_missed_ticks) {
            self.missed_run = 0;
            self.fault_with_ramp(Fault::Overrun);
        }
        let qd = self.step(dt);
        let qd = if config::all_finite(qd.as_slice()) {
            qd
        } else {
            Joints::zeros()
        };
        self.qdd = (qd - self.qd) / self.dt();
        self.qd = qd;
        let tau = self.dynamics_step();
        joints.feed_forward_torques(&tau);
        if let Err(e) = joints.command_velocities(&self.qd.into()) {
            // A drive refused its command: stop the others with a ramp and fault,
            // naming the joint (once: a latched fault is never replaced).
            self.fault_with_ramp(Fault::SensorFault { joint: e.joint });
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

    /// `g(q)` at the measured positions, kept for telemetry (`None` without inertias
    /// or for a non-finite result).
    #[inline(never)]
    fn update_gravity(&mut self) {
        self.gravity = self.dynamics.as_ref().and_then(|d| {
            let g = d.gravity_torques(&self.q);
            config::all_finite(g.as_slice()).then_some(g)
        });
    }

    /// The torque feed-forward `RNEA(q, q̇_cmd, q̈_cmd)` of the commanded state (it
    /// includes `g(q)`); zeros without inertias, once e-stopped, or for a non-finite
    /// result.
    #[inline(never)]
    fn dynamics_step(&mut self) -> [f32; N] {
        let Some(d) = &self.dynamics else {
            return [0.0; N];
        };
        if matches!(
            self.state,
            modes::State::Faulted {
                fault: Fault::EStop
            }
        ) {
            return [0.0; N];
        }
        let qd = Joints::<f32, N>::from_fn(|i, _| self.cmd.get(i).map_or(0.0, |c| c.velocity));
        let qdd = Joints::<f32, N>::from_fn(|i, _| self.cmd.get(i).map_or(0.0, |c| c.acceleration));
        let tau = d.inverse_dynamics(&self.q, &qd, &qdd, None);
        if config::all_finite(tau.as_slice()) {
            tau.into()
        } else {
            [0.0; N]
        }
    }

    /// The gravity torques `g(q)` of the last tick, when the links' inertias are set.
    #[must_use]
    pub fn gravity_torques(&self) -> Option<[f32; N]> {
        self.gravity.map(Into::into)
    }

    /// The active dynamic model, when the links' inertias are set.
    #[must_use]
    pub fn dynamics(&self) -> Option<&DynamicChain<f32, N>> {
        self.dynamics.as_ref()
    }

    /// The first joint whose reading is not finite, or moved further since the last
    /// good reading than its velocity limit allows over `dt` (with the configured
    /// margin and slack): an encoder glitch.
    #[inline(never)]
    fn check_reading(&self, reading: &[f32; N], dt: f32, first: bool) -> Option<usize> {
        reading
            .iter()
            .zip(self.q.iter().zip(self.chain.limits().iter()))
            .position(|(x, (prev, lim))| {
                if !x.is_finite() {
                    return true;
                }
                if first || !self.sensor_ok {
                    return false;
                }
                (x - prev).abs()
                    > lim.velocity * self.cfg.sensor_margin * dt + self.cfg.sensor_slack
            })
    }

    /// The commanded state at rest at the measured positions.
    fn reset_reference(&mut self) {
        for (c, q) in self.cmd.iter_mut().zip(self.q.iter()) {
            *c = AxisState {
                position: *q,
                velocity: 0.0,
                acceleration: 0.0,
            };
        }
    }
}
