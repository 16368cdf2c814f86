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
//!    jerk-limited ramp of the twist (`controller/motion/jog.rs`) — tracked with
//!    feed-forward velocity plus P on the tracking error;
//! 5. the output guard (`controller/motion/guard.rs`): whatever a mode asks, per joint, the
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

//! The controller is a composition of parts that own their state, each in its own
//! file with its own tests:
//!
//! - the model (`model.rs`): the chain, its dynamics, the hard limits, the settings
//!   with the gains (held once) and the control-law settings derived from them;
//! - the link session (`session.rs`): frame decoder, transmit queue, reply cache,
//!   telemetry timing, the watchdog's feed — it needs nothing of the rest, so it can
//!   be served at another priority than the control step;
//! - the motion (`motion/`): the mode, trajectory, line, commanded state, tracking
//!   and move ids, with the output guard;
//! - health (`health.rs`): the loop's timing and counters, the sensor's state and the
//!   measured positions;
//! - commissioning (`commissioning.rs`): each joint's drive calibration and homing,
//!   which joints are ready, whether a configuration is in force, the storage's state
//!   (`persist.rs` turns the configuration into its stored record and back).
//!
//! This file runs the tick across them; `commands.rs` serves one command.

mod commands;
mod commissioning;
mod config;
mod health;
mod model;
mod motion;
mod persist;
mod replies;
mod session;

pub use commissioning::{Persist, REDUCED_SPEED};
pub use persist::RecordFault;

pub use config::{
    Config, ConfigError, Identity, MAX_DECELERATION, MAX_GAIN, MAX_JOG_ANGULAR, MAX_JOG_LINEAR,
    MIN_DAMPING, MIN_DECELERATION, MIN_ORIENTATION_TOLERANCE, MIN_POSITION_TOLERANCE, MIN_SCALE,
    MIN_SIGMA_THRESHOLD, RX_BUDGET, TX_CAPACITY,
};
pub use motion::JOINT_MOVE_HEADROOM;
pub use replies::{REPLY_SLOTS, REPLY_TTL_TICKS, SEEN_SLOTS};

use chasles_core::dynamics::DynamicChain;
use chasles_core::trajectory::AxisState;
use chasles_core::{Chain, JointLimits};
use chasles_wire::{
    self as wire, flags, joints_to_wire, Counters, DeviceMsg, Fault, Info, Mode, MoveReport,
    Telemetry, WirePose, MAX_PAYLOAD, PROTOCOL_VERSION,
};

use crate::hardware::{ByteChannel, JointIo, TickSource};
use commissioning::Commissioning;
use health::Health;
use model::ArmModel;
use motion::{Ctx, Motion};
use session::{ChannelSession, Priority};

fn index_u8(i: usize) -> u8 {
    u8::try_from(i).unwrap_or(u8::MAX)
}

/// The arm controller for an `N`-joint model. Heap-free.
#[derive(Clone, Debug)]
pub struct Controller<const N: usize> {
    /// The model and the settings in force.
    model: ArmModel<N>,
    /// The link: frames in, replies and telemetry out.
    session: ChannelSession,
    /// The mode and the command.
    motion: Motion<N>,
    /// The loop's timing and the sensor.
    health: Health<N>,
    /// Who the firmware is (reported by `GetInfo`).
    id: Identity,
    /// The drives' calibration and homing, readiness, the configuration's state.
    comm: Commissioning<N>,
    /// The drives' raw counts read on the last tick.
    raw: [i32; N],
    /// The home switches read on the last tick.
    switches: u16,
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
        Ok(Self {
            model: ArmModel::try_new(chain, cfg)?,
            session: ChannelSession::new(cfg.telemetry_period),
            motion: Motion::new(),
            health: Health::new(),
            id,
            comm: Commissioning::new(),
            raw: [0; N],
            switches: 0,
        })
    }

    /// The motion, and what its steps and commands work with (the other parts).
    fn split(&mut self) -> (&mut Motion<N>, Ctx<'_, N>) {
        (
            &mut self.motion,
            Ctx {
                model: &self.model,
                q: self.health.positions(),
                estimate: self.health.estimate(),
                now: self.health.now(),
                out: &mut self.session,
                setups: self.comm.setups(),
                switches: self.switches,
                raw: &self.raw,
            },
        )
    }

    // ----- observation (tests, boards) -----

    /// The current mode.
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.motion.mode()
    }

    /// The active fault, when faulted.
    #[must_use]
    pub fn fault(&self) -> Option<Fault> {
        self.motion.fault()
    }

    /// The fault a ramped stop in progress will end in, if any.
    #[must_use]
    pub fn pending_fault(&self) -> Option<Fault> {
        self.motion.pending_fault()
    }

    /// The latest move's id and status.
    #[must_use]
    pub fn last_move(&self) -> MoveReport {
        self.motion.last_move()
    }

    /// The active model.
    #[must_use]
    pub fn chain(&self) -> &Chain<f32, N> {
        self.model.chain()
    }

    /// The firmware's hard limits (those of the model the controller was built with).
    #[must_use]
    pub fn hard_limits(&self) -> &[JointLimits<f32>; N] {
        self.model.hard_limits()
    }

    /// The settings in force (gains, rates, timeouts).
    #[must_use]
    pub fn config(&self) -> &Config {
        self.model.config()
    }

    /// The velocities commanded on the last tick.
    #[must_use]
    pub fn commanded(&self) -> [f32; N] {
        (*self.motion.commanded()).into()
    }

    /// The commanded state per joint (reference position, velocity, acceleration).
    #[must_use]
    pub fn commanded_state(&self) -> [AxisState<f32>; N] {
        *self.motion.commanded_state()
    }

    /// The joint positions read on the last tick.
    #[must_use]
    pub fn positions(&self) -> [f32; N] {
        (*self.health.positions()).into()
    }

    /// The position estimate joint moves and holds feed back on (the readings smoothed
    /// across encoder steps by the commanded velocity).
    #[must_use]
    pub fn estimate(&self) -> [f32; N] {
        (*self.health.estimate()).into()
    }

    /// The largest tracking error `|θ_ref − θ|` of the last tick, while following a
    /// trajectory.
    #[must_use]
    pub fn tracking_error(&self) -> Option<f32> {
        self.motion.tracking()
    }

    /// The counters as telemetry reports them.
    #[must_use]
    pub fn counters(&self) -> Counters {
        self.health
            .counters(self.session.counters(Counters::default()))
    }

    /// The state report (what `GetState` answers and telemetry sends).
    #[must_use]
    #[inline(never)]
    pub fn telemetry(&self) -> Telemetry {
        let q = self.health.positions();
        let tool = self
            .motion
            .tool()
            .unwrap_or_else(|| self.model.chain().fk(q));
        let diag = self.motion.diag();
        let mut f = diag.flags;
        if self.motion.watchdog_armed() {
            f |= flags::WATCHDOG_ARMED;
        }
        if self.fault() == Some(Fault::EStop) {
            f |= flags::ESTOP_LATCHED;
        }
        Telemetry {
            tick: self.health.now(),
            mode: self.mode(),
            fault: self.fault(),
            flags: f,
            positions: joints_to_wire(q),
            velocities: joints_to_wire(self.motion.commanded()),
            tool: WirePose::from_pose(&tool),
            position_error: diag.position_error,
            orientation_error: diag.orientation_error,
            joint_error: diag.joint_error,
            sigma_min: diag.sigma_min,
            last_move: self.motion.last_move(),
            counters: self.counters(),
            tracking_error: self.motion.tracking(),
            gravity_torque: self.model.gravity().map(joints_to_wire),
            ready: self.comm.ready(),
            assumed: self.comm.assumed(),
            program: self.motion.program_progress(),
        }
    }

    /// The device description.
    #[must_use]
    pub fn info(&self) -> Info {
        let mut firmware = heapless::String::new();
        let _ = firmware.push_str(self.id.firmware);
        let mut board = heapless::String::new();
        let _ = board.push_str(self.id.board);
        let cfg = self.model.config();
        Info {
            protocol_version: PROTOCOL_VERSION,
            firmware,
            version: self.id.version,
            board,
            dof: index_u8(N),
            tick_hz: cfg.tick_hz,
            max_payload: u16::try_from(MAX_PAYLOAD).unwrap_or(u16::MAX),
            telemetry_period: cfg.telemetry_period,
            watchdog_ms: cfg.watchdog_ms,
            cost_unit: self.id.cost_unit,
            config: self.comm.status(self.config_hash()),
        }
    }

    /// The gravity torques `g(q)` of the last tick, when the links' inertias are set.
    #[must_use]
    pub fn gravity_torques(&self) -> Option<[f32; N]> {
        self.model.gravity().map(|g| (*g).into())
    }

    /// The active dynamic model, when the links' inertias are set.
    #[must_use]
    pub fn dynamics(&self) -> Option<&DynamicChain<f32, N>> {
        self.model.dynamics()
    }

    // ----- the link -----

    /// Serves the link between ticks: decodes and answers every frame that has
    /// completed, and hands queued output to the link — so a request is answered as
    /// soon as it arrives, not at the next tick. The run loop calls it while it waits
    /// for the next tick (on an MCU, after each receive interrupt); the control step
    /// itself runs only in [`tick`](Self::tick).
    ///
    /// An e-stop served here zeroes the drives at once, not at the next tick.
    pub fn serve<J: JointIo<N>, L: ByteChannel>(&mut self, joints: &mut J, channel: &mut L) {
        let latched = self.fault() == Some(Fault::EStop);
        self.receive(channel);
        if !latched && self.fault() == Some(Fault::EStop) {
            // Stop category 0: the drives get zero now. A drive that refuses is
            // reported by the next tick, which commands zero again.
            let _ = joints.command_velocities(&[0.0; N]);
        }
        self.session.flush(channel);
    }

    /// Reads up to [`RX_BUDGET`] bytes and serves every request they complete (a
    /// retried state-changing request gets its first reply, see `replies.rs`).
    fn receive<L: ByteChannel>(&mut self, channel: &mut L) {
        let now = self.health.now();
        let ttl = self.model.ms_to_ticks_u32(wire::REPLY_TTL_MS);
        self.session.begin_receive();
        while let Some(req) = self.session.next_request(channel, now) {
            let (result, fresh) = match self.session.kept(&req.ticket, now, ttl) {
                Some(kept) => (kept, false),
                None => (self.handle(req.command), true),
            };
            self.session.answer(&req.ticket, result, now, fresh);
        }
    }

    // ----- the tick -----

    /// One control period: read joints, serve the link, run the active mode, guard
    /// and command velocities, emit telemetry. Never blocks, never panics. The
    /// period's tick is `clock.now()` (see [`Controller::tick_at`]).
    pub fn tick<J: JointIo<N>, L: ByteChannel, C: TickSource>(
        &mut self,
        joints: &mut J,
        channel: &mut L,
        clock: &C,
    ) {
        self.tick_at(clock.now(), joints, channel, clock);
    }

    /// [`Controller::tick`] for the tick `now` that the run loop woke for: the ticks
    /// elapsed since the last period (the time the sensor check and the motion
    /// integrate over) are the ones the loop saw and the platform accounted (a
    /// simulated plant advanced by them), even if the clock moved on before this call.
    pub fn tick_at<J: JointIo<N>, L: ByteChannel, C: TickSource>(
        &mut self,
        now: u32,
        joints: &mut J,
        channel: &mut L,
        clock: &C,
    ) {
        let (elapsed, first) = self.health.begin_tick(now);
        if first {
            self.session.feed_watchdog(now);
        }
        // A changed calibration reaches the drives before the reading; the positions
        // then read differently, so this reading is not checked against the last.
        let rebase = self.comm.take_dirty();
        let mut refused_calibration = None;
        if rebase {
            let cals = self.comm.calibrations(self.model.hard_limits());
            if let Err(e) = joints.set_calibration(&cals) {
                refused_calibration = Some(e.joint);
            }
        }
        self.switches = joints.home_switches();
        if let Ok(raw) = joints.read_raw() {
            self.raw = raw;
        }
        self.motion.begin_tick();
        self.session.begin_tick();
        let cfg = *self.model.config();
        #[allow(clippy::cast_precision_loss)] // tick counts far below 2^24
        let dt = self.model.dt() * elapsed.clamp(1, 1000) as f32;

        // A failed reading (the driver names the joint), a non-finite one or an
        // impossible jump is a sensor fault.
        let bad = match joints.read_positions() {
            Ok(reading) => {
                let slack = (cfg.sensor_margin, cfg.sensor_slack);
                let limits = self.model.limits();
                let bad = self
                    .health
                    .check_reading(&reading, limits, dt, slack, first || rebase);
                if bad.is_none() {
                    self.health.accept(reading);
                    if first {
                        self.motion.reset_reference(self.health.positions());
                    } else if rebase {
                        self.motion.rebase(self.health.positions());
                    }
                }
                bad
            }
            Err(e) => Some(usize::from(e.joint)),
        };
        let bad = bad.or(refused_calibration.map(usize::from));
        if bad.is_none() {
            let bound = 0.5 * cfg.tracking_limit;
            self.health
                .observe(self.motion.commanded(), dt, first || rebase, bound);
        }
        // Before the link is served, so a state reply pairs g(q) with these positions.
        self.model.update_gravity(self.health.positions());
        self.receive(channel);
        self.health.set_sensor_ok(bad.is_none());
        if let Some(j) = bad {
            // Every tick a reading is bad faults, unless a fault is active or pending
            // (reported once): a fault cleared while the sensor is still dead, or one
            // that replaced an e-stop-time failure, faults again at once rather than
            // letting the arm move on frozen positions.
            let (m, mut cx) = self.split();
            m.fault_with_ramp(&mut cx, Fault::SensorFault { joint: index_u8(j) });
        }
        if self.health.overran(cfg.max_missed_ticks) {
            let (m, mut cx) = self.split();
            m.fault_with_ramp(&mut cx, Fault::Overrun);
        }
        {
            let (m, mut cx) = self.split();
            m.tick(&mut cx, dt);
        }
        if let Some((j, raw)) = self.motion.take_homed() {
            self.apply_homed(j, raw);
        }
        // The torque feed-forward of the commanded state; zeros once e-stopped.
        let tau = if self.fault() == Some(Fault::EStop) {
            [0.0; N]
        } else {
            let q = self.health.positions();
            self.model.feed_forward(q, self.motion.commanded_state())
        };
        joints.feed_forward_torques(&tau);
        if let Err(e) = joints.command_velocities(&self.commanded()) {
            // A drive refused its command: stop the others with a ramp and fault,
            // naming the joint (once: a latched fault is never replaced).
            let (m, mut cx) = self.split();
            m.fault_with_ramp(&mut cx, Fault::SensorFault { joint: e.joint });
        }

        if self
            .session
            .telemetry_due(self.model.config().telemetry_period)
        {
            let t = DeviceMsg::Telemetry(self.telemetry());
            self.session.send(&t, Priority::Periodic);
        }
        self.session.flush(channel);
        self.health.record_cost(clock.step_cost());
    }
}

/// The mask with a bit for each of `n` joints.
pub(crate) fn all_joints_mask(n: usize) -> u16 {
    if n >= 16 {
        u16::MAX
    } else {
        (1u16 << n) - 1
    }
}
