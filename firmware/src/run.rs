//! The portable run loop every board calls: wait for the next tick, step the
//! controller, feed the watchdog. A board supplies its parts ([`JointIo`],
//! [`ByteChannel`], [`TickSource`]) and a [`Platform`] (how to sleep, how to feed its
//! watchdog, its e-stop input); no board copies the loop.
//!
//! ```text
//!   loop {
//!       wait until clock.now() != last   (Platform::wait_for_interrupt, race-free)
//!       Platform::before_step(joints, elapsed)  (e.g. the simulated plant integrates)
//!       e-stop input active → latch Fault::EStop
//!       clock.begin_step(now); controller.tick(joints, link, clock)
//!       Platform::feed_watchdog()
//!   }
//! ```

use crate::controller::{Controller, Persist, RecordFault};
use crate::hardware::{ByteChannel, ConfigStorage, JointIo, TickSource};
use crate::wire::frame::CRC32C;
use crate::wire::{Command, Fault, MAX_CONFIG_RECORD};

/// What a board adds to the loop besides its joints, link and clock.
pub trait Platform<J> {
    /// Sleeps until an interrupt, unless `idle()` has become false. Must evaluate
    /// `idle` and go to sleep with interrupts masked (PRIMASK set around the check and
    /// the `wfi`; a pending interrupt still wakes the core), so a tick arriving
    /// between the check and the sleep is never missed. May return early (spurious
    /// wake-ups are fine: the loop checks again).
    fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool);
    /// Feeds the hardware watchdog (once per completed step).
    fn feed_watchdog(&mut self);
    /// True while the e-stop input is active (debounced by the board); the loop then
    /// latches [`Fault::EStop`] in the controller, again after every clear.
    fn estop_active(&mut self) -> bool {
        false
    }
    /// Called before each step with the ticks elapsed since the previous one (a
    /// simulated plant integrates them here; real drives do nothing).
    fn before_step(&mut self, _joints: &mut J, _elapsed: u32) {}
    /// False ends [`run`] (host boards; an MCU board runs forever).
    fn keep_running(&mut self) -> bool {
        true
    }
    /// True for a board whose plant is simulated in step with the controller: a step
    /// that wakes late runs every tick it missed, one control step and one plant tick
    /// each (up to [`LOCKSTEP_MAX`] in a burst, simulated time slipping behind the
    /// clock by the rest of a longer stall), so simulated time never skips a tick
    /// because the host was busy. A real board's ticks are real time: false. (The host
    /// simulator goes further: its clock is simulated and advances one tick at a time,
    /// so no step ever wakes late and nothing slips; QEMU's emulated SysTick can still
    /// jump.)
    fn lockstep(&self) -> bool {
        false
    }
    /// Runs `op` with the board's configuration storage (a save or an erase the
    /// controller asked for, see [`carry_out`]); false for a board without storage. The
    /// call may block for seconds (a flash sector erase stalls the core): a board widens
    /// its hardware watchdog around it. The default has no storage.
    fn with_storage(&mut self, _op: &mut dyn FnMut(&mut dyn ConfigStorage)) -> bool {
        false
    }
}

/// Carries out the storage operation the controller asked for (`SaveConfig`,
/// `FactoryReset`) and reports it: a save writes [`Controller::config_record`]'s
/// encoding. True when the storage was used (the loop was blocked meanwhile).
#[cold]
#[inline(never)]
pub fn carry_out<const N: usize, J, P: Platform<J>>(
    ctl: &mut Controller<N>,
    platform: &mut P,
    op: Persist,
) -> bool {
    let mut result = Err(());
    let used = platform.with_storage(&mut |store| {
        result = match op {
            Persist::Save => {
                let mut buf = [0u8; MAX_CONFIG_RECORD];
                match ctl.encode_config(&mut buf) {
                    Ok(n) => {
                        let bytes = buf.get(..n).unwrap_or(&[]);
                        store
                            .save(bytes)
                            .map(|()| Some(CRC32C.checksum(bytes)))
                            .map_err(|_| ())
                    }
                    Err(_) => Err(()),
                }
            }
            Persist::Erase => store.erase().map(|()| None).map_err(|_| ()),
        };
    });
    ctl.persist_done(op, result);
    used
}

/// Loads the stored configuration into `ctl` at boot: a valid record that fits this
/// board is applied (configured); none, or one that does not decode or fit, leaves the
/// controller unconfigured, refusing every motion. Tells the controller the board has
/// storage. Returns what happened, for the board's boot message.
pub fn load_configuration<const N: usize>(
    ctl: &mut Controller<N>,
    store: &mut dyn ConfigStorage,
) -> Boot {
    let mut buf = [0u8; MAX_CONFIG_RECORD];
    let outcome = match store.load(&mut buf) {
        Ok(Some(len)) => {
            let bytes = buf.get(..len).unwrap_or(&[]);
            let hash = CRC32C.checksum(bytes);
            match ctl.apply_record(bytes) {
                Ok(()) => {
                    ctl.set_storage(Some(hash));
                    return Boot::Loaded { hash };
                }
                Err(RecordFault::Refused(e)) => Boot::Refused(e),
                Err(RecordFault::Record(_)) => Boot::Undecodable,
            }
        }
        Ok(None) => Boot::Empty,
        Err(_) => Boot::Failed,
    };
    ctl.set_storage(None);
    ctl.set_unconfigured();
    outcome
}

/// What [`load_configuration`] found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boot {
    /// A configuration was loaded (its record's hash).
    Loaded {
        /// CRC-32C of the record.
        hash: u32,
    },
    /// The storage holds no configuration: unconfigured.
    Empty,
    /// The stored record is not a configuration this firmware reads: unconfigured.
    Undecodable,
    /// The stored configuration does not fit this board: unconfigured.
    Refused(crate::wire::Refusal),
    /// The storage could not be read: unconfigured.
    Failed,
}

/// The most missed ticks a lockstep board replays in one burst; simulated time slips
/// by the rest of a longer stall (see [`LoopTime`]).
pub const LOCKSTEP_MAX: u32 = 50;

/// A debounced input: active once it has read active on `need` consecutive samples,
/// inactive at the first inactive sample (an e-stop releases only when really
/// released; a glitch shorter than `need` samples never latches it).
#[derive(Clone, Copy, Debug)]
pub struct Debounce {
    count: u8,
    need: u8,
}

impl Debounce {
    /// Active after `need` consecutive active samples (at least 1).
    #[must_use]
    pub const fn new(need: u8) -> Self {
        Self {
            count: 0,
            need: if need == 0 { 1 } else { need },
        }
    }

    /// Takes one sample; whether the input counts as active now.
    pub fn sample(&mut self, active: bool) -> bool {
        self.count = if active {
            self.count.saturating_add(1)
        } else {
            0
        };
        self.count >= self.need
    }
}

/// Where the loop is in time: the last tick it stepped, and how far the ticks it steps
/// have fallen behind the clock's. Only a [`Platform::lockstep`] board falls behind:
/// a stall longer than [`LOCKSTEP_MAX`] (the host descheduled the simulator, or QEMU's
/// emulated SysTick caught up a burst of periods at once) replays that many ticks and
/// lets simulated time slip by the rest, as if the whole simulation had paused — the
/// plant is simulated, so a host stall is not time that passed for the arm. The ticks
/// the controller sees (its watchdog, telemetry, move clocks) stay gap-free.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LoopTime {
    /// The last tick stepped, in the loop's ticks.
    pub last: u32,
    /// Clock ticks minus loop ticks (0 on a board that is not in lockstep).
    pub slip: u32,
}

impl LoopTime {
    /// Before the first step: that step runs at once, at the clock's tick `now`.
    #[must_use]
    pub const fn starting_at(now: u32) -> Self {
        Self {
            last: now.wrapping_sub(1),
            slip: 0,
        }
    }
}

/// One iteration of the loop: waits for a tick after `time.last`, steps the
/// controller (on a lockstep board, every tick it missed, up to [`LOCKSTEP_MAX`]),
/// feeds the watchdog. Returns the loop's time after it.
pub fn step<const N: usize, J, L, C, P>(
    ctl: &mut Controller<N>,
    joints: &mut J,
    channel: &mut L,
    clock: &mut C,
    platform: &mut P,
    time: LoopTime,
) -> LoopTime
where
    J: JointIo<N>,
    L: ByteChannel,
    C: TickSource,
    P: Platform<J>,
{
    let LoopTime { mut last, mut slip } = time;
    let mut now = loop {
        let t = clock.now().wrapping_sub(slip);
        if t != last {
            break t;
        }
        // Requests that completed since the last tick are answered now, not at the
        // next tick (a back-to-back round trip is not one period long).
        ctl.serve(joints, channel);
        let c: &C = clock;
        platform.wait_for_interrupt(&|| c.now().wrapping_sub(slip) == last);
    };
    if platform.lockstep() {
        let gap = now.wrapping_sub(last);
        if gap > LOCKSTEP_MAX {
            slip = slip.wrapping_add(gap - LOCKSTEP_MAX);
            now = last.wrapping_add(LOCKSTEP_MAX);
        }
        while last.wrapping_add(1) != now {
            last = last.wrapping_add(1);
            one_step(ctl, joints, channel, clock, platform, last, slip, 1);
        }
    }
    one_step(
        ctl,
        joints,
        channel,
        clock,
        platform,
        now,
        slip,
        now.wrapping_sub(last),
    );
    LoopTime { last: now, slip }
}

/// The step of the loop's tick `now` (the clock's `now + slip`), `elapsed` ticks after
/// the previous one.
#[allow(clippy::too_many_arguments)]
fn one_step<const N: usize, J, L, C, P>(
    ctl: &mut Controller<N>,
    joints: &mut J,
    channel: &mut L,
    clock: &mut C,
    platform: &mut P,
    now: u32,
    slip: u32,
    elapsed: u32,
) where
    J: JointIo<N>,
    L: ByteChannel,
    C: TickSource,
    P: Platform<J>,
{
    platform.before_step(joints, elapsed);
    if platform.estop_active() && ctl.fault() != Some(Fault::EStop) {
        // Always accepted; the reply is for a host, there is none here.
        let _ = ctl.handle(Command::EStop);
    }
    // The clock's own tick: the step's cost is counted from it.
    clock.begin_step(now.wrapping_add(slip));
    // The tick woken for, not the clock read again: the platform accounted `now`.
    ctl.tick_at(now, joints, channel, &*clock);
    platform.feed_watchdog();
    if let Some(op) = ctl.take_persist() {
        if carry_out(ctl, platform, op) && !platform.lockstep() {
            // The storage blocked a real-time loop (drives disabled): the ticks it
            // took are not missed ticks of the control loop. (A lockstep board replays
            // or slips them, as any stall.)
            ctl.resume_at(clock.now().wrapping_sub(slip));
        }
    }
}

/// Runs the loop until [`Platform::keep_running`] says stop (never, on an MCU).
pub fn run<const N: usize, J, L, C, P>(
    ctl: &mut Controller<N>,
    joints: &mut J,
    channel: &mut L,
    clock: &mut C,
    platform: &mut P,
) where
    J: JointIo<N>,
    L: ByteChannel,
    C: TickSource,
    P: Platform<J>,
{
    // The first step runs at once: the joints are read (and motion allowed) before
    // any request is served between ticks.
    let mut time = LoopTime::starting_at(clock.now());
    while platform.keep_running() {
        time = step(ctl, joints, channel, clock, platform, time);
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use core::cell::Cell;
    use std::vec::Vec;

    use super::*;
    use crate::hardware::{JointError, NoChannel};
    use crate::wire::{CostUnit, Mode};
    use crate::{model, Config, Identity};

    struct Joints;
    impl JointIo<6> for Joints {
        fn read_positions(&mut self) -> Result<[f32; 6], JointError> {
            Ok(model::READY)
        }
        fn command_velocities(&mut self, _: &[f32; 6]) -> Result<(), JointError> {
            Ok(())
        }
    }
    struct Clock(Cell<u32>);
    impl TickSource for Clock {
        fn now(&self) -> u32 {
            self.0.get()
        }
        fn step_cost(&self) -> u32 {
            0
        }
    }
    #[derive(Default)]
    struct Board {
        waits: u32,
        feeds: u32,
        estop: bool,
        elapsed: u32,
        steps: u32,
    }
    impl Platform<Joints> for Board {
        fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
            assert!(idle(), "waited although a tick was due");
            self.waits += 1;
        }
        fn feed_watchdog(&mut self) {
            self.feeds += 1;
        }
        fn estop_active(&mut self) -> bool {
            self.estop
        }
        fn before_step(&mut self, _: &mut Joints, elapsed: u32) {
            self.elapsed += elapsed;
            self.steps += 1;
        }
        fn keep_running(&mut self) -> bool {
            self.steps < 5
        }
    }
    /// A board whose "interrupt" advances the clock by one tick.
    struct Ticking<'a>(&'a Clock, Board);
    impl Platform<Joints> for Ticking<'_> {
        fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
            assert!(idle());
            self.1.waits += 1;
            self.0 .0.set(self.0 .0.get().wrapping_add(1));
        }
        fn feed_watchdog(&mut self) {
            self.1.feed_watchdog();
        }
        fn estop_active(&mut self) -> bool {
            self.1.estop
        }
        fn before_step(&mut self, j: &mut Joints, elapsed: u32) {
            self.1.before_step(j, elapsed);
        }
        fn keep_running(&mut self) -> bool {
            self.1.keep_running()
        }
    }

    fn controller() -> Controller<6> {
        let chain = model::ur5().expect("model");
        Controller::try_new(
            chain,
            Config::default(),
            Identity::new("t", CostUnit::Cycles),
        )
        .expect("config")
    }

    #[test]
    fn waits_until_a_tick_then_steps_and_feeds_the_watchdog() {
        let mut ctl = controller();
        let clock = Clock(Cell::new(u32::MAX - 1));
        let mut c = &clock;
        let mut p = Ticking(&clock, Board::default());
        run(&mut ctl, &mut Joints, &mut NoChannel, &mut c, &mut p);
        assert_eq!(p.1.steps, 5);
        assert_eq!(p.1.feeds, 5);
        // One sleep per tick, but the first step runs at once (joints read first).
        assert_eq!(p.1.waits, 4, "one sleep per tick after the first");
        assert_eq!(p.1.elapsed, 5, "ticks accounted across the wrap");
        assert_eq!(clock.now(), 2);
    }

    #[test]
    fn a_due_tick_is_stepped_without_sleeping() {
        let mut ctl = controller();
        let clock = Clock(Cell::new(7));
        let mut c = &clock;
        let mut b = Board::default();
        let t = step(
            &mut ctl,
            &mut Joints,
            &mut NoChannel,
            &mut c,
            &mut b,
            LoopTime { last: 4, slip: 0 },
        );
        assert_eq!((t.last, b.waits, b.elapsed, b.feeds), (7, 0, 3, 1));
    }

    /// Joints whose reading or command fails on joint 2 from a given call on.
    struct Failing {
        read_fails: bool,
        command_fails: bool,
    }
    impl JointIo<6> for Failing {
        fn read_positions(&mut self) -> Result<[f32; 6], JointError> {
            if self.read_fails {
                Err(JointError::new(2, crate::hardware::JointFault::NoReply))
            } else {
                Ok(model::READY)
            }
        }
        fn command_velocities(&mut self, _: &[f32; 6]) -> Result<(), JointError> {
            if self.command_fails {
                Err(JointError::new(2, crate::hardware::JointFault::Bus))
            } else {
                Ok(())
            }
        }
    }

    #[test]
    fn joint_errors_fault_the_controller_naming_the_joint() {
        for (read_fails, command_fails) in [(true, false), (false, true)] {
            let mut ctl = controller();
            let mut j = Failing {
                read_fails: false,
                command_fails: false,
            };
            ctl.tick(&mut j, &mut NoChannel, &Clock(Cell::new(0)));
            assert_eq!(ctl.fault(), None);
            j.read_fails = read_fails;
            j.command_fails = command_fails;
            ctl.tick(&mut j, &mut NoChannel, &Clock(Cell::new(1)));
            // A ramped stop toward the fault (at rest here, so it ends at once or on
            // the next tick).
            assert_eq!(
                ctl.fault().or(ctl.pending_fault()),
                Some(Fault::SensorFault { joint: 2 })
            );
            assert!(ctl.commanded().iter().all(|v| *v == 0.0));
        }
    }

    #[test]
    fn debounce_ignores_glitches_and_follows_a_held_input() {
        let mut d = Debounce::new(3);
        let seq = [true, true, false, true, true, true, true, false];
        let got: Vec<bool> = seq.iter().map(|&s| d.sample(s)).collect();
        assert_eq!(got, [false, false, false, false, false, true, true, false]);
    }

    #[test]
    fn an_active_estop_input_latches_and_relatches_after_a_clear() {
        let mut ctl = controller();
        let clock = Clock(Cell::new(1));
        let mut c = &clock;
        let mut b = Board {
            estop: true,
            ..Board::default()
        };
        let t = LoopTime { last: 0, slip: 0 };
        step(&mut ctl, &mut Joints, &mut NoChannel, &mut c, &mut b, t);
        assert_eq!(ctl.fault(), Some(Fault::EStop));
        assert!(ctl
            .handle(Command::ClearFault {
                fault: Fault::EStop
            })
            .is_ok());
        assert_eq!(ctl.mode(), Mode::Idle);
        clock.0.set(2);
        let t = LoopTime { last: 1, slip: 0 };
        step(&mut ctl, &mut Joints, &mut NoChannel, &mut c, &mut b, t);
        assert_eq!(ctl.fault(), Some(Fault::EStop), "held input re-latches");
        b.estop = false;
        assert!(ctl
            .handle(Command::ClearFault {
                fault: Fault::EStop
            })
            .is_ok());
        clock.0.set(3);
        let t = LoopTime { last: 2, slip: 0 };
        step(&mut ctl, &mut Joints, &mut NoChannel, &mut c, &mut b, t);
        assert_eq!(ctl.mode(), Mode::Idle, "released input stays cleared");
    }

    /// A simulated plant advanced by the ticks the run loop saw, on a host that stalls
    /// the step every 50 ticks after the plant advanced and before the controller ran
    /// (the clock moves on by `stall` ticks there), as a loaded emulator does.
    struct Stalling<'a> {
        clock: &'a Clock,
        steps: u32,
        stall: u32,
    }
    impl Platform<crate::plant::Plant<6>> for Stalling<'_> {
        fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
            assert!(idle());
            self.clock.0.set(self.clock.0.get().wrapping_add(1));
        }
        fn feed_watchdog(&mut self) {}
        fn before_step(&mut self, plant: &mut crate::plant::Plant<6>, elapsed: u32) {
            for _ in 0..elapsed.min(1000) {
                plant.advance();
            }
            self.steps += 1;
            if self.steps.is_multiple_of(500) {
                self.clock
                    .0
                    .set(self.clock.0.get().wrapping_add(self.stall));
            }
        }
        fn keep_running(&mut self) -> bool {
            true
        }
    }

    /// The controller's step accounts the same ticks as the plant it reads: a stall
    /// between the run loop taking its tick and the step (the clock read again there
    /// would be 3 ticks later) is not a reading that jumped (`SensorFault`), on the
    /// real board's sensor bound (2x one tick's travel).
    #[test]
    fn a_stall_before_the_step_is_not_a_sensor_fault() {
        let id = Identity::new("t", CostUnit::Cycles);
        // The real board's configuration; no link here, so a watchdog past the move.
        let cfg = Config {
            watchdog_ms: crate::wire::MAX_WATCHDOG_MS,
            ..Config::default()
        };
        let (mut ctl, mut plant) = crate::board::simulated_arm_with(id, cfg).expect("arm");
        let clock = Clock(Cell::new(0));
        let mut c = &clock;
        let mut p = Stalling {
            clock: &clock,
            steps: 0,
            stall: 3,
        };
        let mut time = LoopTime::starting_at(clock.now());
        time = step(&mut ctl, &mut plant, &mut NoChannel, &mut c, &mut p, time);
        let mut target = model::READY;
        for (q, d) in target.iter_mut().zip([1.5f32, -0.8, 0.9, 1.2, -1.5, 2.0]) {
            *q += d;
        }
        let Ok(crate::wire::Reply::MovePlanned { duration, .. }) =
            ctl.handle(Command::MoveJointsScaled {
                target: crate::wire::JointVec::from_slice(&target).expect("6 joints"),
                scale: crate::wire::MotionScale::FULL,
            })
        else {
            panic!("move refused");
        };
        let mut fastest = 0f32;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        for k in 0..(duration * 1000.0) as u32 {
            time = step(&mut ctl, &mut plant, &mut NoChannel, &mut c, &mut p, time);
            assert_eq!(ctl.fault().or(ctl.pending_fault()), None, "tick {k}");
            let lim = ctl.chain().limits();
            fastest = ctl
                .commanded()
                .iter()
                .zip(lim.iter())
                .fold(fastest, |m, (v, l)| m.max(v.abs() / l.velocity));
        }
        assert!(p.steps > 500, "{} steps", p.steps);
        // The stalls came while joints moved near full speed.
        assert!(fastest > 0.9, "fastest joint at {fastest} of its limit");
    }

    /// A lockstep board whose clock jumps by `jump` ticks once, at step 100 of a move.
    struct Jumping<'a> {
        clock: &'a Clock,
        steps: u32,
        jump: u32,
        elapsed: u32,
    }
    impl Platform<crate::plant::Plant<6>> for Jumping<'_> {
        fn wait_for_interrupt(&mut self, idle: &dyn Fn() -> bool) {
            assert!(idle());
            let by = if self.steps == 100 { self.jump } else { 1 };
            self.clock.0.set(self.clock.0.get().wrapping_add(by));
        }
        fn feed_watchdog(&mut self) {}
        fn before_step(&mut self, plant: &mut crate::plant::Plant<6>, elapsed: u32) {
            plant.advance();
            self.elapsed += elapsed;
            self.steps += 1;
        }
        fn lockstep(&self) -> bool {
            true
        }
    }

    /// A stall of a lockstep board, short or long, is never a missed tick: up to
    /// [`LOCKSTEP_MAX`] ticks are replayed one by one and simulated time slips by the
    /// rest, so the controller's ticks stay gap-free, its plant advances one tick per
    /// step, and a move at full speed neither overruns nor lags its reference.
    #[test]
    fn a_lockstep_board_replays_a_short_stall_and_slips_a_long_one() {
        for jump in [7, LOCKSTEP_MAX, LOCKSTEP_MAX + 1, 400, 5_000] {
            let id = Identity::new("t", CostUnit::Cycles);
            let cfg = Config {
                watchdog_ms: crate::wire::MAX_WATCHDOG_MS,
                ..Config::default()
            };
            let (mut ctl, mut plant) = crate::board::simulated_arm_with(id, cfg).expect("arm");
            let clock = Clock(Cell::new(u32::MAX - 60));
            let mut c = &clock;
            let mut p = Jumping {
                clock: &clock,
                steps: 0,
                jump,
                elapsed: 0,
            };
            let mut time = LoopTime::starting_at(clock.now());
            time = step(&mut ctl, &mut plant, &mut NoChannel, &mut c, &mut p, time);
            let mut target = model::READY;
            target[0] += 3.0;
            assert!(ctl
                .handle(Command::MoveJoints {
                    target: crate::wire::JointVec::from_slice(&target).expect("6 joints"),
                })
                .is_ok());
            let first = ctl.telemetry().tick.wrapping_sub(p.steps - 1);
            while p.steps < 400 {
                time = step(&mut ctl, &mut plant, &mut NoChannel, &mut c, &mut p, time);
                assert_eq!(ctl.fault().or(ctl.pending_fault()), None, "jump {jump}");
            }
            assert_eq!(ctl.telemetry().counters.loop_overruns, 0, "jump {jump}");
            assert_eq!(p.elapsed, p.steps, "jump {jump}: one plant tick a step");
            assert_eq!(
                ctl.telemetry().tick.wrapping_sub(first),
                p.steps - 1,
                "jump {jump}: a step for every tick the controller saw"
            );
            let slipped = jump.saturating_sub(LOCKSTEP_MAX);
            assert_eq!(time.slip, slipped, "jump {jump}");
            assert_eq!(
                time.last.wrapping_add(time.slip),
                clock.now(),
                "jump {jump}: the loop's time is the clock's less the slip"
            );
        }
    }
}
