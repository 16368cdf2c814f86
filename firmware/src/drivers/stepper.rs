//! Step/dir stepper drives over `embedded_hal::digital::OutputPin`.
//!
//! Two halves, shared through a `critical_section::Mutex`:
//!
//! - [`StepGenerator`] runs in a fast timer interrupt ([`StepGenerator::tick`], at
//!   [`StepTiming::isr_hz`]). Each axis has a phase accumulator: a fixed-point target
//!   position (Q32.32 steps) that grows by the commanded rate every tick; whenever the
//!   target is a whole step or more away from the emitted count, one step is emitted
//!   towards it. A step is a pulse of `pulse_ticks` on the step pin; two rising edges
//!   are at least `min_interval_ticks` apart (the driver's maximum step rate, never
//!   exceeded), and a direction change waits `dir_setup_ticks` before the next edge
//!   (the driver's direction set-up time). The emitted count stays within one step of
//!   the integral of the commanded rate, apart from the bounded lag those two waits
//!   cause, which is made up at once (commands are limited to 80 % of the maximum step
//!   rate, so there is headroom to catch up).
//! - [`StepperJoints`] is the controller's [`JointIo`]: it converts joint velocities to
//!   step rates and step counts to joint positions (steps per unit, direction, zero
//!   offset), optionally reading a quadrature encoder per joint instead of the step
//!   count and faulting when the two disagree by more than the allowed slip. The
//!   controller installs its joint setups with [`JointIo::set_calibration`] (a
//!   [`DriveKind::Stepper`] calibration's scale, direction and zero, through the
//!   firmware's raw↔joint mapping [`Calibration`]); [`JointIo::read_raw`] is the step
//!   count.
//! - [`HomeSwitches`] adds home (limit) switches on `embedded_hal::digital::InputPin`s
//!   to any joints ([`JointIo::home_switches`]), debounced.

use core::cell::RefCell;

use critical_section::Mutex;
use embedded_hal::digital::{InputPin, OutputPin, PinState};

use crate::calibration::Calibration;
use crate::hardware::{JointError, JointFault, JointIo};
use crate::run::Debounce;
use crate::wire::DriveKind;

/// Q32.32 one step.
const ONE: i64 = 1 << 32;

/// The commanded rate may use this fraction of the maximum step rate (the rest is the
/// headroom to make up the lag of direction set-up waits).
pub const COMMAND_HEADROOM: f32 = 0.8;

/// Timing of the step interrupt and of the drivers, in physical units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepConfig {
    /// Rate of the step interrupt (Hz).
    pub isr_hz: u32,
    /// Highest step rate the drivers accept (Hz).
    pub max_step_hz: u32,
    /// Minimum step pulse width (ns).
    pub pulse_ns: u32,
    /// Direction set-up time before a step edge (ns).
    pub dir_setup_ns: u32,
}

/// Why a [`StepConfig`] was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepConfigError {
    /// `isr_hz` or `max_step_hz` is zero.
    ZeroRate,
    /// The interrupt is too slow for the step rate: it needs at least two ticks per
    /// step (high, low) and the pulse width.
    TooFast,
    /// A joint's velocity limit needs more than [`COMMAND_HEADROOM`] of the maximum
    /// step rate (or its scale is not finite and positive).
    Scale {
        /// The joint.
        joint: u8,
    },
}

/// [`StepConfig`] in interrupt ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepTiming {
    /// Rate of the step interrupt (Hz).
    pub isr_hz: u32,
    /// Ticks the step pin stays high.
    pub pulse_ticks: u16,
    /// Least ticks between two rising edges.
    pub min_interval_ticks: u16,
    /// Least ticks between a direction change and the next rising edge.
    pub dir_setup_ticks: u16,
}

fn ns_to_ticks(ns: u32, hz: u32) -> u64 {
    (u64::from(ns) * u64::from(hz)).div_ceil(1_000_000_000)
}

impl StepTiming {
    /// Converts `cfg` to ticks (rounding every wait up).
    ///
    /// # Errors
    /// [`StepConfigError`] for zero rates or an interrupt too slow for the step rate.
    pub fn new(cfg: &StepConfig) -> Result<Self, StepConfigError> {
        if cfg.isr_hz == 0 || cfg.max_step_hz == 0 {
            return Err(StepConfigError::ZeroRate);
        }
        let pulse = ns_to_ticks(cfg.pulse_ns, cfg.isr_hz).max(1);
        let interval = u64::from(cfg.isr_hz)
            .div_ceil(u64::from(cfg.max_step_hz))
            .max(pulse + 1);
        let setup = ns_to_ticks(cfg.dir_setup_ns, cfg.isr_hz).max(1);
        // The commanded rate (≤ 80 % of max_step_hz) must be reachable.
        #[allow(clippy::cast_precision_loss)]
        let reachable = cfg.isr_hz as f32 / interval as f32;
        #[allow(clippy::cast_precision_loss)]
        if reachable < COMMAND_HEADROOM * cfg.max_step_hz as f32 {
            return Err(StepConfigError::TooFast);
        }
        let t = |x: u64| u16::try_from(x).map_err(|_| StepConfigError::TooFast);
        Ok(Self {
            isr_hz: cfg.isr_hz,
            pulse_ticks: t(pulse)?,
            min_interval_ticks: t(interval)?,
            dir_setup_ticks: t(setup)?,
        })
    }

    /// The highest rate the generator emits (Hz): one step per `min_interval_ticks`.
    #[must_use]
    pub fn max_step_hz(&self) -> f32 {
        #[allow(clippy::cast_precision_loss)]
        let r = self.isr_hz as f32 / f32::from(self.min_interval_ticks.max(1));
        r
    }

    /// The largest commanded rate accepted (Hz); faster commands are clamped.
    #[must_use]
    pub fn max_command_hz(&self) -> f32 {
        COMMAND_HEADROOM * self.max_step_hz()
    }
}

/// `steps_per_s / isr_hz` in Q32.32 steps per tick, truncated toward zero (an
/// `isr_hz` of 0 counts as 1; beyond `i64` saturates). This is the exact quotient, in
/// integer arithmetic: the Cortex-M4F has no double-precision unit, and the soft-float
/// division it replaced, `(f64::from(steps_per_s) / f64::from(isr_hz) * 2^32) as i64`,
/// took the soft-float routines into every command of every axis (3,116 B of the
/// Nucleo-F446RE image, against compiler-builtins' 64-bit division). Below 2^21
/// steps per second the two agree on every input (the f64 quotient's rounding error,
/// under 2^-21 of a Q32.32 unit, never reaches the next integer, which is at least
/// `1 / isr_hz` away); the driver tests compare them.
#[must_use]
pub fn steps_per_tick_q32(steps_per_s: f32, isr_hz: u32) -> i64 {
    if steps_per_s.is_nan() {
        return 0;
    }
    let hz = u64::from(isr_hz.max(1));
    let bits = steps_per_s.abs().to_bits();
    let biased = bits >> 23;
    let frac = u64::from(bits & 0x007F_FFFF);
    // |steps_per_s| = m * 2^e, m < 2^24; the Q32.32 value is m * 2^(e + 32) / hz.
    let (m, e) = if biased == 0 {
        (frac, -149)
    } else {
        (frac | 0x0080_0000, i32::try_from(biased).unwrap_or(0) - 150)
    };
    let s = e + 32;
    let q: u64 = if biased == 0xFF {
        u64::MAX // infinity
    } else if s <= 0 {
        // m < 2^24 <= hz * 2^k once k >= 24: the quotient is 0.
        let k = s.unsigned_abs();
        if k >= 24 {
            0
        } else {
            m / (hz << k)
        }
    } else if s <= 40 {
        (m << s) / hz
    } else {
        // Long division by doubling, for the rest of the shift (|steps_per_s| >= 2^31).
        let mut q = (m << 40) / hz;
        let mut r = (m << 40) % hz;
        for _ in 40..s {
            if q >= 1 << 63 {
                break;
            }
            r <<= 1;
            q <<= 1;
            if r >= hz {
                r -= hz;
                q += 1;
            }
        }
        q
    };
    let q = i64::try_from(q).unwrap_or(i64::MAX);
    if steps_per_s < 0.0 {
        if q == i64::MAX {
            i64::MIN
        } else {
            -q
        }
    } else {
        q
    }
}

/// One axis's phase accumulator and pulse state.
#[derive(Clone, Copy, Debug, Default)]
struct Axis {
    /// Commanded position, Q32.32 steps.
    target: i64,
    /// Q32.32 steps per tick.
    rate: i64,
    /// Steps emitted (signed).
    position: i32,
    /// Direction pin state (true: counting up).
    forward: bool,
    pulse_left: u16,
    since_step: u16,
    since_dir: u16,
}

/// The step interrupt's state: `N` axes with step and direction pins, one enable pin.
#[derive(Debug)]
pub struct StepGenerator<S, D, E, const N: usize> {
    timing: StepTiming,
    axes: [Axis; N],
    step: [S; N],
    dir: [D; N],
    enable: E,
    enable_active_low: bool,
    enabled: bool,
    pin_fault: Option<u8>,
}

/// Sets pin `i` of `pins` high or low; false when there is no such pin or it failed.
fn set_pin<P: OutputPin>(pins: &mut [P], i: usize, high: bool) -> bool {
    pins.get_mut(i)
        .is_some_and(|p| p.set_state(PinState::from(high)).is_ok())
}

impl<S: OutputPin, D: OutputPin, E: OutputPin, const N: usize> StepGenerator<S, D, E, N> {
    /// Axes at step count 0, drives disabled, step pins low, direction pins forward
    /// (high).
    pub fn new(timing: StepTiming, step: [S; N], dir: [D; N], enable: E, active_low: bool) -> Self {
        let mut g = Self {
            timing,
            axes: [Axis {
                forward: true,
                since_step: u16::MAX,
                since_dir: u16::MAX,
                ..Axis::default()
            }; N],
            step,
            dir,
            enable,
            enable_active_low: active_low,
            enabled: false,
            pin_fault: None,
        };
        for i in 0..N {
            g.drive_step(i, false);
            g.drive_dir(i, true);
        }
        g.set_enabled(false);
        g
    }

    /// The timing in ticks.
    #[must_use]
    pub fn timing(&self) -> StepTiming {
        self.timing
    }

    fn note_pin(&mut self, i: usize, ok: bool) {
        if !ok && self.pin_fault.is_none() {
            self.pin_fault = Some(u8::try_from(i).unwrap_or(u8::MAX));
        }
    }

    fn drive_step(&mut self, i: usize, high: bool) {
        let ok = set_pin(&mut self.step, i, high);
        self.note_pin(i, ok);
    }

    fn drive_dir(&mut self, i: usize, high: bool) {
        let ok = set_pin(&mut self.dir, i, high);
        self.note_pin(i, ok);
    }

    /// Enables (or disables) the drivers. Disabled, no steps are emitted and the
    /// targets follow the emitted counts (nothing to make up when enabled again).
    pub fn set_enabled(&mut self, on: bool) {
        let level = on != self.enable_active_low;
        let ok = self.enable.set_state(PinState::from(level)).is_ok();
        self.note_pin(0, ok);
        self.enabled = on;
        if !on {
            for a in &mut self.axes {
                a.rate = 0;
                a.target = i64::from(a.position) << 32;
            }
        }
    }

    /// Whether the drivers are enabled.
    #[must_use]
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Sets axis `i`'s rate in steps per second (clamped to
    /// [`StepTiming::max_command_hz`]; NaN is 0). Out-of-range axes are ignored.
    pub fn set_rate(&mut self, i: usize, steps_per_s: f32) {
        let max = self.timing.max_command_hz();
        let r = if steps_per_s.is_nan() {
            0.0
        } else {
            steps_per_s.max(-max).min(max)
        };
        let q = steps_per_tick_q32(r, self.timing.isr_hz);
        if let Some(a) = self.axes.get_mut(i) {
            a.rate = if self.enabled { q } else { 0 };
        }
    }

    /// Steps emitted on axis `i` (0 for an out-of-range axis).
    #[must_use]
    pub fn position(&self, i: usize) -> i32 {
        self.axes.get(i).map_or(0, |a| a.position)
    }

    /// Sets axis `i`'s step count (homing); the target follows.
    pub fn set_position(&mut self, i: usize, steps: i32) {
        if let Some(a) = self.axes.get_mut(i) {
            a.position = steps;
            a.target = i64::from(steps) << 32;
        }
    }

    /// The pins, handed back (tests, re-configuration).
    pub fn into_pins(self) -> ([S; N], [D; N], E) {
        (self.step, self.dir, self.enable)
    }

    /// The first axis whose pin could not be driven, if any.
    #[must_use]
    pub fn pin_fault(&self) -> Option<u8> {
        self.pin_fault
    }

    /// One step-interrupt period: advances every axis's accumulator and drives its
    /// pins. Constant work per axis, no division, no float.
    pub fn tick(&mut self) {
        for i in 0..N {
            let Some(mut a) = self.axes.get(i).copied() else {
                continue;
            };
            a.since_step = a.since_step.saturating_add(1);
            a.since_dir = a.since_dir.saturating_add(1);
            if !self.enabled {
                a.rate = 0;
            }
            a.target = a.target.wrapping_add(a.rate);
            if a.pulse_left > 0 {
                a.pulse_left -= 1;
                if a.pulse_left == 0 {
                    self.drive_step(i, false);
                }
            } else if self.enabled {
                let err = a.target.wrapping_sub(i64::from(a.position) << 32);
                let want = if err >= ONE {
                    Some(true)
                } else if err <= -ONE {
                    Some(false)
                } else {
                    None
                };
                if let Some(fwd) = want {
                    if fwd != a.forward {
                        // Change direction now, step once the set-up time has passed.
                        a.forward = fwd;
                        a.since_dir = 0;
                        self.drive_dir(i, fwd);
                    } else if a.since_dir >= self.timing.dir_setup_ticks
                        && a.since_step >= self.timing.min_interval_ticks
                    {
                        self.drive_step(i, true);
                        a.pulse_left = self.timing.pulse_ticks;
                        a.since_step = 0;
                        a.position = a.position.wrapping_add(if fwd { 1 } else { -1 });
                    }
                }
            }
            if let Some(slot) = self.axes.get_mut(i) {
                *slot = a;
            }
        }
    }
}

/// A hardware quadrature counter (e.g. an STM32 timer in encoder mode): its raw,
/// wrapping 16-bit count.
pub trait QuadratureCounter {
    /// The counter's current value.
    fn count(&mut self) -> u16;
}

/// A wrapping 16-bit counter extended to 32 bits (read it at least once per half
/// turn of the counter).
#[derive(Debug)]
pub struct Encoder<Q> {
    counter: Q,
    last: u16,
    total: i32,
}

impl<Q: QuadratureCounter> Encoder<Q> {
    /// Starts counting from the counter's current value as 0.
    pub fn new(mut counter: Q) -> Self {
        let last = counter.count();
        Self {
            counter,
            last,
            total: 0,
        }
    }

    /// Counts since [`new`](Self::new), signed.
    pub fn read(&mut self) -> i32 {
        let now = self.counter.count();
        // The wrapping difference as i16 is the signed motion since the last read.
        #[allow(clippy::cast_possible_wrap)]
        let d = now.wrapping_sub(self.last) as i16;
        self.last = now;
        self.total = self.total.wrapping_add(i32::from(d));
        self.total
    }
}

/// A quadrature counter that is not there (the type of an encoder-less arm).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCounter;

impl QuadratureCounter for NoCounter {
    fn count(&mut self) -> u16 {
        0
    }
}

/// One joint's calibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisCal {
    /// Motor steps (microsteps) per joint unit (rad or m), > 0.
    pub steps_per_unit: f32,
    /// The motor turns the other way (a positive joint velocity steps down).
    pub reversed: bool,
    /// The joint position at step count 0 (rad or m): set by homing.
    pub zero: f32,
    /// The joint's velocity limit (rad/s or m/s): must fit in the command headroom.
    pub velocity_limit: f32,
    /// Encoder counts per joint unit (0: no encoder on this joint).
    pub counts_per_unit: f32,
    /// Largest encoder/step disagreement tolerated (joint units) before
    /// [`JointFault::Following`].
    pub max_slip: f32,
}

/// Step/dir joints as the controller's [`JointIo`].
pub struct StepperJoints<'a, S, D, E, Q, const N: usize> {
    gen: &'a Mutex<RefCell<StepGenerator<S, D, E, N>>>,
    cal: [AxisCal; N],
    encoders: [Option<Encoder<Q>>; N],
}

impl<'a, S, D, E, Q, const N: usize> StepperJoints<'a, S, D, E, Q, N>
where
    S: OutputPin,
    D: OutputPin,
    E: OutputPin,
    Q: QuadratureCounter,
{
    /// Joints over the generator in `gen` (shared with the step interrupt), with
    /// `encoders[i]` on the joints that have one.
    ///
    /// # Errors
    /// [`StepConfigError::Scale`] for a joint whose velocity limit would need more than
    /// the command headroom of the step rate, or whose scale is not positive.
    pub fn new(
        gen: &'a Mutex<RefCell<StepGenerator<S, D, E, N>>>,
        cal: [AxisCal; N],
        encoders: [Option<Encoder<Q>>; N],
    ) -> Result<Self, StepConfigError> {
        let max = critical_section::with(|cs| gen.borrow_ref(cs).timing().max_command_hz());
        for (j, c) in cal.iter().enumerate() {
            let fits = c.steps_per_unit.is_finite()
                && c.steps_per_unit > 0.0
                && c.velocity_limit.is_finite()
                && c.velocity_limit >= 0.0
                && c.velocity_limit * c.steps_per_unit <= max
                && c.counts_per_unit.is_finite()
                && c.counts_per_unit >= 0.0
                && c.max_slip.is_finite();
            if !fits {
                return Err(StepConfigError::Scale {
                    joint: u8::try_from(j).unwrap_or(u8::MAX),
                });
            }
        }
        Ok(Self { gen, cal, encoders })
    }

    /// Enables or disables the drivers.
    pub fn set_enabled(&mut self, on: bool) {
        critical_section::with(|cs| self.gen.borrow_ref_mut(cs).set_enabled(on));
    }

    /// The joints' calibrations.
    #[must_use]
    pub fn calibration(&self) -> &[AxisCal; N] {
        &self.cal
    }
}

impl AxisCal {
    /// This axis with a stepper's drive calibration `c`: its steps per unit and
    /// direction, and the joint position at step count 0 that `c`'s zero (the step
    /// count at joint position 0) gives. The encoder scale, slip and velocity limit
    /// stay. `None` when `c` is not a stepper's, or its scale is not usable or needs
    /// more than `max_command_hz` at the velocity limit.
    #[must_use]
    pub fn with_calibration(&self, c: &Calibration, max_command_hz: f32) -> Option<Self> {
        let d = &c.cal;
        let usable = d.kind == DriveKind::Stepper
            && Calibration::fits(d, f32::NEG_INFINITY, f32::INFINITY)
            && self.velocity_limit * d.counts_per_unit <= max_command_hz;
        usable.then_some(Self {
            steps_per_unit: d.counts_per_unit,
            reversed: d.reversed,
            zero: c.to_joint(0),
            ..*self
        })
    }
}

fn sign(reversed: bool) -> f32 {
    if reversed {
        -1.0
    } else {
        1.0
    }
}

impl<S, D, E, Q, const N: usize> JointIo<N> for StepperJoints<'_, S, D, E, Q, N>
where
    S: OutputPin,
    D: OutputPin,
    E: OutputPin,
    Q: QuadratureCounter,
{
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        let (steps, fault) = critical_section::with(|cs| {
            let g = self.gen.borrow_ref(cs);
            (
                core::array::from_fn::<i32, N, _>(|i| g.position(i)),
                g.pin_fault(),
            )
        });
        if let Some(j) = fault {
            return Err(JointError::new(usize::from(j), JointFault::Pin));
        }
        let mut q = [0.0; N];
        for (j, ((out, c), enc)) in q
            .iter_mut()
            .zip(self.cal.iter())
            .zip(self.encoders.iter_mut())
            .enumerate()
        {
            #[allow(clippy::cast_precision_loss)]
            let by_steps = c.zero
                + sign(c.reversed) * steps.get(j).copied().unwrap_or(0) as f32 / c.steps_per_unit;
            *out = match enc {
                Some(e) if c.counts_per_unit > 0.0 => {
                    #[allow(clippy::cast_precision_loss)]
                    let by_enc = c.zero + sign(c.reversed) * e.read() as f32 / c.counts_per_unit;
                    if (by_enc - by_steps).abs() > c.max_slip {
                        return Err(JointError::new(j, JointFault::Following));
                    }
                    by_enc
                }
                _ => by_steps,
            };
        }
        Ok(q)
    }

    /// Every joint takes its stepper calibration; all or none (a joint given another
    /// kind than `Stepper`, other than `Direct` which is ignored, or an unusable scale,
    /// refuses them all with [`JointFault::Calibration`]).
    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        let max = critical_section::with(|cs| self.gen.borrow_ref(cs).timing().max_command_hz());
        let mut next = self.cal;
        for (j, (a, c)) in next.iter_mut().zip(cal.iter()).enumerate() {
            if c.cal.kind == DriveKind::Direct {
                continue;
            }
            *a = a
                .with_calibration(c, max)
                .ok_or(JointError::new(j, JointFault::Calibration))?;
        }
        self.cal = next;
        Ok(())
    }

    /// The step counts.
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        Ok(critical_section::with(|cs| {
            let g = self.gen.borrow_ref(cs);
            core::array::from_fn(|i| g.position(i))
        }))
    }

    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        let cal = &self.cal;
        let fault = critical_section::with(|cs| {
            let mut g = self.gen.borrow_ref_mut(cs);
            for (i, (v, c)) in velocities.iter().zip(cal.iter()).enumerate() {
                g.set_rate(i, sign(c.reversed) * v * c.steps_per_unit);
            }
            g.pin_fault()
        });
        match fault {
            Some(j) => Err(JointError::new(usize::from(j), JointFault::Pin)),
            None => Ok(()),
        }
    }
}

/// Home (limit) switches on input pins, added to joints `J` ([`JointIo::home_switches`]):
/// joint `i`'s switch is `pins[i]` (`None`: it has none), pressed at `active_low`
/// level low (the usual normally-open switch to ground with a pull-up), debounced over
/// `samples` consecutive reads (one per tick). A pin that cannot be read counts as
/// pressed, so a broken switch stops a homing seek rather than letting it run on.
#[derive(Debug)]
pub struct HomeSwitches<J, P, const N: usize> {
    joints: J,
    pins: [Option<P>; N],
    active_low: bool,
    debounce: [Debounce; N],
}

impl<J, P: InputPin, const N: usize> HomeSwitches<J, P, N> {
    /// `joints` with switches `pins`.
    pub fn new(joints: J, pins: [Option<P>; N], active_low: bool, samples: u8) -> Self {
        Self {
            joints,
            pins,
            active_low,
            debounce: [Debounce::new(samples); N],
        }
    }

    /// The joints.
    pub fn joints_mut(&mut self) -> &mut J {
        &mut self.joints
    }

    /// The joints and the pins, handed back.
    pub fn into_parts(self) -> (J, [Option<P>; N]) {
        (self.joints, self.pins)
    }
}

impl<J: JointIo<N>, P: InputPin, const N: usize> JointIo<N> for HomeSwitches<J, P, N> {
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        self.joints.read_positions()
    }
    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        self.joints.command_velocities(velocities)
    }
    fn feed_forward_torques(&mut self, tau: &[f32; N]) {
        self.joints.feed_forward_torques(tau);
    }
    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        self.joints.set_calibration(cal)
    }
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        self.joints.read_raw()
    }
    fn home_switches(&mut self) -> u16 {
        let active_low = self.active_low;
        self.pins
            .iter_mut()
            .zip(self.debounce.iter_mut())
            .enumerate()
            .take(16)
            .fold(0u16, |bits, (i, (pin, d))| {
                let pressed = pin
                    .as_mut()
                    .is_some_and(|p| p.is_low().map_or(true, |low| low == active_low));
                if d.sample(pressed) {
                    bits | (1 << i)
                } else {
                    bits
                }
            })
    }
}
