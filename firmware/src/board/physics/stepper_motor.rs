//! A hybrid stepper as an [`Actuator`], driven through the pins the real
//! [`StepGenerator`](crate::drivers::stepper::StepGenerator) drives, with an optional
//! quadrature encoder on the joint.
//!
//! # The model
//! - **Pins** ([`StepPin`], [`DirPin`], [`EnablePin`]: `embedded_hal::digital::OutputPin`s
//!   sharing the motor's state): each rising edge of the step pin moves the commanded
//!   count by one microstep, up while the direction pin is high; the drive is energised
//!   while the enable pin is at its active level.
//! - **Commanded angle**: `θ_cmd = count · 2π / (full_steps · microsteps)` (motor rad),
//!   the angle of the stator field the driver's currents set.
//! - **Torque**: the rotor (`θ_m = gear · q`, `q` the joint) is pulled toward the field
//!   by `τ_m = −τ_hold(ω) · sin(p · (θ_m − θ_cmd)) − b · ω`, `p` pole pairs (50 for a
//!   1.8° motor: 200 full steps are 50 electrical turns), with the pull-out torque
//!   falling with speed as the coils' current cannot follow,
//!   `τ_hold(ω) = τ_hold0 / (1 + |ω| / ω_c)` (the usual hyperbolic shape of a
//!   pull-out curve), and `b` the motor's internal damping (eddy currents, back EMF
//!   into the driver). The joint gets `gear · τ_m`. A load below `τ_hold` is held
//!   `asin(τ_load / τ_hold) / p` behind the field; a load above it cannot be: the
//!   rotor slips by whole electrical turns (4 full steps each) and those steps are
//!   lost, as on a real motor. De-energised, the motor applies only its damping.
//! - **Encoder** ([`StepperMotor::encoder`]): a `QuadratureCounter` of the true joint
//!   position, `round(q · counts_per_turn / 2π)` wrapped to 16 bits, so
//!   [`Encoder`](crate::drivers::stepper::Encoder) and `StepperJoints` read the true
//!   position and fault on a disagreement with the step count beyond their `max_slip`.
//!
//! # Defaults ([`StepperParams::nema17`])
//! A NEMA 17 1.8° motor of the common 0.45 N·m class (e.g. 17HS4401: holding torque
//! 0.40–0.45 N·m at 1.5–1.7 A), 16 microsteps, `ω_c = 30 rad/s` (its pull-out torque
//! halves near 5 rev/s at 24 V, a typical datasheet curve), `b = 1e-3 N·m·s/rad`, no
//! gear.

use core::cell::Cell;
use core::convert::Infallible;
use core::f64::consts::TAU;
use std::rc::Rc;

use embedded_hal::digital::{ErrorType, OutputPin};

use super::Actuator;
use crate::drivers::stepper::QuadratureCounter;

/// A stepper's physical parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepperParams {
    /// Full steps per motor turn (200 for 1.8°).
    pub full_steps: u32,
    /// Microsteps per full step the driver is set to.
    pub microsteps: u32,
    /// Holding torque at standstill (N·m, motor shaft).
    pub holding_torque: f64,
    /// Speed at which the pull-out torque halves (rad/s, motor shaft).
    pub corner_speed: f64,
    /// Internal viscous damping (N·m·s/rad, motor shaft).
    pub damping: f64,
    /// Motor turns per joint turn (the gear reduction; 1: direct).
    pub gear: f64,
}

impl StepperParams {
    /// A 0.45 N·m NEMA 17 at 16 microsteps, direct drive.
    #[must_use]
    pub fn nema17() -> Self {
        Self {
            full_steps: 200,
            microsteps: 16,
            holding_torque: 0.45,
            corner_speed: 30.0,
            damping: 1e-3,
            gear: 1.0,
        }
    }

    /// Pole pairs: one electrical turn is 4 full steps.
    #[must_use]
    pub fn pole_pairs(&self) -> f64 {
        f64::from(self.full_steps) / 4.0
    }

    /// Microsteps per joint radian (what `AxisCal::steps_per_unit` must be).
    #[must_use]
    pub fn steps_per_rad(&self) -> f64 {
        f64::from(self.full_steps) * f64::from(self.microsteps) * self.gear / TAU
    }

    /// The pull-out torque at motor speed `omega` (N·m, motor shaft).
    #[must_use]
    pub fn pull_out(&self, omega: f64) -> f64 {
        self.holding_torque / (1.0 + omega.abs() / self.corner_speed.max(f64::MIN_POSITIVE))
    }

    /// The static lag of the joint behind its commanded position under a joint load
    /// `tau` (N·m) below the holding torque: `asin(τ / (gear · τ_hold)) / (p · gear)`
    /// (rad of joint; `None` above the holding torque).
    #[must_use]
    pub fn lag_under(&self, tau: f64) -> Option<f64> {
        let r = tau / (self.gear * self.holding_torque);
        (r.abs() <= 1.0).then(|| r.asin() / (self.pole_pairs() * self.gear))
    }
}

impl Default for StepperParams {
    fn default() -> Self {
        Self::nema17()
    }
}

#[derive(Debug, Default)]
struct Pins {
    step_high: Cell<bool>,
    dir_high: Cell<bool>,
    /// Microsteps commanded (rising edges, signed by the direction).
    count: Cell<i64>,
    /// The joint's true position, as last seen by the motor (rad).
    q: Cell<f64>,
}

/// The step pin: a rising edge is one microstep in the direction pin's sense.
#[derive(Clone, Debug)]
pub struct StepPin(Rc<Pins>);

/// The direction pin: high counts up.
#[derive(Clone, Debug)]
pub struct DirPin(Rc<Pins>);

/// The drivers' enable line, shared by every motor of one generator (it has one
/// enable pin for all its axes).
#[derive(Clone, Debug)]
pub struct EnableLine {
    high: Rc<Cell<bool>>,
    active_low: bool,
}

impl EnableLine {
    /// A line active low when `active_low` (as the generator is told), disabled.
    #[must_use]
    pub fn new(active_low: bool) -> Self {
        Self {
            high: Rc::new(Cell::new(active_low)),
            active_low,
        }
    }

    /// The pin driving it (for the generator).
    #[must_use]
    pub fn pin(&self) -> EnablePin {
        EnablePin(self.high.clone())
    }

    /// Whether the drivers are enabled (the coils energised).
    #[must_use]
    pub fn enabled(&self) -> bool {
        self.high.get() != self.active_low
    }
}

/// The enable pin.
#[derive(Clone, Debug)]
pub struct EnablePin(Rc<Cell<bool>>);

impl ErrorType for StepPin {
    type Error = Infallible;
}
impl ErrorType for DirPin {
    type Error = Infallible;
}
impl ErrorType for EnablePin {
    type Error = Infallible;
}

impl OutputPin for StepPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.step_high.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        if !self.0.step_high.get() {
            let d = if self.0.dir_high.get() { 1 } else { -1 };
            self.0.count.set(self.0.count.get() + d);
        }
        self.0.step_high.set(true);
        Ok(())
    }
}

impl OutputPin for DirPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.dir_high.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.0.dir_high.set(true);
        Ok(())
    }
}

impl OutputPin for EnablePin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.0.set(true);
        Ok(())
    }
}

/// A quadrature counter over the joint's true position (the position the motor saw
/// at its last sub-step).
#[derive(Clone, Debug)]
pub struct SimQuadrature {
    pins: Rc<Pins>,
    counts_per_rad: f64,
}

impl QuadratureCounter for SimQuadrature {
    fn count(&mut self) -> u16 {
        let c = (self.pins.q.get() * self.counts_per_rad).round();
        // The counter's low 16 bits of the signed count, as a hardware timer holds them.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let w = if c.is_finite() {
            (c.clamp(-1e15, 1e15) as i64) as u16
        } else {
            0
        };
        w
    }
}

/// One stepper motor on one joint.
#[derive(Debug)]
pub struct StepperMotor {
    params: StepperParams,
    pins: Rc<Pins>,
    enable: EnableLine,
    /// The joint position at commanded count 0 (rad).
    q_zero: f64,
    /// The fraction of the pull-out torque the coils' current gives (1: full; less
    /// when the supply sags).
    torque_fraction: f64,
}

impl StepperMotor {
    /// A motor on `enable` whose joint is at `q0`, the field aligned with it (count 0).
    #[must_use]
    pub fn new(params: StepperParams, q0: f64, enable: &EnableLine) -> Self {
        let pins = Rc::new(Pins::default());
        pins.q.set(q0);
        Self {
            params,
            pins,
            enable: enable.clone(),
            q_zero: q0,
            torque_fraction: 1.0,
        }
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &StepperParams {
        &self.params
    }

    /// Its step pin (for the generator).
    #[must_use]
    pub fn step_pin(&self) -> StepPin {
        StepPin(self.pins.clone())
    }

    /// Its direction pin (for the generator).
    #[must_use]
    pub fn dir_pin(&self) -> DirPin {
        DirPin(self.pins.clone())
    }

    /// An encoder on its joint, `counts_per_turn` counts per joint turn (for
    /// `drivers::stepper::Encoder::new`).
    #[must_use]
    pub fn encoder(&self, counts_per_turn: f64) -> SimQuadrature {
        SimQuadrature {
            pins: self.pins.clone(),
            counts_per_rad: counts_per_turn / TAU,
        }
    }

    /// Microsteps commanded so far.
    #[must_use]
    pub fn commanded_steps(&self) -> i64 {
        self.pins.count.get()
    }

    /// The joint position the commanded steps stand for (rad).
    #[must_use]
    pub fn commanded_position(&self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let s = self.pins.count.get() as f64;
        self.q_zero + s / self.params.steps_per_rad()
    }

    /// Steps lost so far: the commanded position less the true one, in whole
    /// electrical turns (4 full steps each) of slip, as full steps (rounded).
    #[must_use]
    pub fn lost_full_steps(&self) -> i64 {
        let p = self.params;
        let err = (self.commanded_position() - self.pins.q.get()) * p.gear * p.pole_pairs();
        let turns = (err / TAU).round();
        #[allow(clippy::cast_possible_truncation)]
        let t = turns.clamp(-1e15, 1e15) as i64;
        4 * t
    }

    /// Whether the coils are energised.
    #[must_use]
    pub fn energised(&self) -> bool {
        self.enable.enabled()
    }

    /// From now on the coils' current gives `fraction` (clamped to 0..=1; NaN is 0) of
    /// the pull-out torque: a brown-out of the drivers' supply. The damping stays.
    pub fn set_torque_fraction(&mut self, fraction: f64) {
        self.torque_fraction = if fraction.is_nan() {
            0.0
        } else {
            fraction.clamp(0.0, 1.0)
        };
    }

    /// The fraction of the pull-out torque the coils give.
    #[must_use]
    pub fn torque_fraction(&self) -> f64 {
        self.torque_fraction
    }
}

impl Actuator for StepperMotor {
    fn torque(&mut self, q: f64, qd: f64, _dt: f64) -> f64 {
        self.pins.q.set(q);
        let p = self.params;
        let omega = qd * p.gear;
        let damping = -p.damping * omega;
        let tau_m = if self.enable.enabled() {
            let theta_m = (q - self.q_zero) * p.gear;
            #[allow(clippy::cast_precision_loss)]
            let theta_cmd = self.pins.count.get() as f64 * TAU
                / (f64::from(p.full_steps) * f64::from(p.microsteps.max(1)));
            -self.torque_fraction
                * p.pull_out(omega)
                * (p.pole_pairs() * (theta_m - theta_cmd)).sin()
                + damping
        } else {
            damping
        };
        p.gear * tau_m
    }
}

/// `N` motors on one enable line: what a simulator board builds for a stepper arm.
/// The motors go to the arm as its joints' actuators, the pins to the real
/// `StepGenerator<StepPin, DirPin, EnablePin, N>`, the encoders (if any) to
/// `StepperJoints`.
#[derive(Debug)]
pub struct StepperMotors<const N: usize> {
    /// The motors, joint by joint.
    pub motors: [StepperMotor; N],
    /// Their shared enable line.
    pub line: EnableLine,
}

impl<const N: usize> StepperMotors<N> {
    /// Motors `params` with their joints at `q0`, the enable line active low when
    /// `enable_active_low`.
    #[must_use]
    pub fn new(params: [StepperParams; N], q0: [f64; N], enable_active_low: bool) -> Self {
        let line = EnableLine::new(enable_active_low);
        let motors = core::array::from_fn(|i| {
            let (p, q) = params
                .get(i)
                .zip(q0.get(i))
                .map_or((StepperParams::nema17(), 0.0), |(p, q)| (*p, *q));
            StepperMotor::new(p, q, &line)
        });
        Self { motors, line }
    }

    /// The step pins, joint by joint.
    #[must_use]
    pub fn step_pins(&self) -> [StepPin; N] {
        core::array::from_fn(|i| StepPin(self.pins_of(i)))
    }

    /// The direction pins, joint by joint.
    #[must_use]
    pub fn dir_pins(&self) -> [DirPin; N] {
        core::array::from_fn(|i| DirPin(self.pins_of(i)))
    }

    /// The enable pin.
    #[must_use]
    pub fn enable_pin(&self) -> EnablePin {
        self.line.pin()
    }

    /// An encoder of `counts_per_turn[i]` counts per joint turn on each joint.
    #[must_use]
    pub fn encoders(&self, counts_per_turn: [f64; N]) -> [SimQuadrature; N] {
        core::array::from_fn(|i| SimQuadrature {
            pins: self.pins_of(i),
            counts_per_rad: counts_per_turn.get(i).copied().unwrap_or(0.0) / TAU,
        })
    }

    fn pins_of(&self, i: usize) -> Rc<Pins> {
        self.motors
            .get(i)
            .map_or_else(|| Rc::new(Pins::default()), |m| m.pins.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivers::stepper::{StepConfig, StepGenerator, StepTiming};

    const ISR_HZ: u32 = 40_000;

    struct Rig {
        motor: StepperMotor,
        gen: StepGenerator<StepPin, DirPin, EnablePin, 1>,
        q: f64,
        qd: f64,
        j: f64,
    }

    impl Rig {
        fn new(params: StepperParams, j: f64) -> Self {
            let line = EnableLine::new(true);
            let motor = StepperMotor::new(params, 0.0, &line);
            let timing = StepTiming::new(&StepConfig {
                isr_hz: ISR_HZ,
                max_step_hz: 20_000,
                pulse_ns: 2_000,
                dir_setup_ns: 5_000,
            })
            .unwrap();
            let mut gen = StepGenerator::new(
                timing,
                [motor.step_pin()],
                [motor.dir_pin()],
                line.pin(),
                true,
            );
            gen.set_enabled(true);
            Self {
                motor,
                gen,
                q: 0.0,
                qd: 0.0,
                j,
            }
        }

        /// One interrupt period: the generator ticks, the joint (inertia `j` under
        /// `load`) is integrated over it in 2 sub-steps.
        fn tick(&mut self, load: f64) {
            self.gen.tick();
            let dt = 0.5 / f64::from(ISR_HZ);
            for _ in 0..2 {
                let tau = self.motor.torque(self.q, self.qd, dt);
                self.qd += (tau + load) * dt / self.j;
                self.q += self.qd * dt;
            }
        }
    }

    #[test]
    fn pins_count_edges_with_the_direction() {
        let line = EnableLine::new(false);
        let m = StepperMotor::new(StepperParams::nema17(), 0.0, &line);
        let (mut s, mut d) = (m.step_pin(), m.dir_pin());
        d.set_high().unwrap();
        for _ in 0..5 {
            s.set_high().unwrap();
            s.set_high().unwrap(); // still high: no edge
            s.set_low().unwrap();
        }
        d.set_low().unwrap();
        s.set_high().unwrap();
        s.set_low().unwrap();
        assert_eq!(m.commanded_steps(), 4);
        assert!(!m.energised());
        line.pin().set_high().unwrap();
        assert!(m.energised());
    }

    #[test]
    fn an_arm_shares_its_enable_line() {
        let arm = StepperMotors::new([StepperParams::nema17(); 2], [0.0, 1.0], false);
        let (mut steps, mut dirs, mut en) = (arm.step_pins(), arm.dir_pins(), arm.enable_pin());
        en.set_high().unwrap();
        assert!(arm.motors.iter().all(StepperMotor::energised));
        dirs[1].set_high().unwrap();
        steps[1].set_high().unwrap();
        assert_eq!(
            (
                arm.motors[0].commanded_steps(),
                arm.motors[1].commanded_steps()
            ),
            (0, 1)
        );
        let mut enc = arm.encoders([4000.0; 2]);
        assert_eq!(enc[1].count(), (4000.0 / TAU).round() as u16);
    }

    /// A slow step train (200 microsteps/s = 0.39 rad/s) through the real generator:
    /// the rotor follows the field to within its dynamic lag, and at rest sits exactly
    /// on the commanded position.
    #[test]
    fn follows_a_slow_step_train_exactly() {
        let p = StepperParams::nema17();
        let mut r = Rig::new(p, 1e-5); // a light load on the shaft
        r.gen.set_rate(0, 200.0);
        let mut worst: f64 = 0.0;
        for _ in 0..ISR_HZ {
            r.tick(0.0);
            worst = worst.max((r.q - r.motor.commanded_position()).abs());
        }
        r.gen.set_rate(0, 0.0);
        for _ in 0..ISR_HZ / 2 {
            r.tick(0.0);
        }
        let steps = r.motor.commanded_steps();
        assert!((199..=201).contains(&steps), "{steps} microsteps in 1 s");
        let micro = 1.0 / p.steps_per_rad();
        assert!(
            worst < 2.0 * micro,
            "lag {worst:e} rad, a microstep {micro:e}"
        );
        assert!(
            (r.q - r.motor.commanded_position()).abs() < 1e-3 * micro,
            "at rest off by {:e}",
            r.q - r.motor.commanded_position()
        );
        assert_eq!(r.motor.lost_full_steps(), 0);
    }

    /// A constant load below the holding torque is held `asin(τ/τ_hold)/p` behind.
    #[test]
    fn holds_a_load_with_the_predicted_lag() {
        for gear in [1.0, 5.0] {
            let p = StepperParams {
                gear,
                ..StepperParams::nema17()
            };
            let load = -0.3 * gear; // joint N·m: 2/3 of the holding torque
            let mut r = Rig::new(p, 2e-4 * gear * gear);
            // Ramped in over 1 s (a sudden load of 2/3 the holding torque would
            // overshoot past the pull-out angle: the rotor would slip), then held 2 s.
            for i in 0..3 * ISR_HZ {
                r.tick(load * (f64::from(i) / f64::from(ISR_HZ)).min(1.0));
            }
            let want = p.lag_under(load).unwrap();
            assert!(
                (r.q - want).abs() < 1e-3 * want.abs(),
                "gear {gear}: lag {} vs {want}",
                r.q
            );
            assert!(r.qd.abs() < 5e-3, "still ringing at {} rad/s", r.qd);
        }
        assert_eq!(StepperParams::nema17().lag_under(0.5), None);
    }

    /// A load above the holding torque cannot be held: the rotor slips whole
    /// electrical turns and the steps are lost.
    #[test]
    fn a_load_past_pull_out_loses_steps() {
        let p = StepperParams::nema17();
        let mut r = Rig::new(p, 1e-4);
        for _ in 0..ISR_HZ / 10 {
            r.tick(-0.6);
        }
        assert!(
            r.motor.lost_full_steps() >= 4,
            "{}",
            r.motor.lost_full_steps()
        );
        assert_eq!(r.motor.lost_full_steps() % 4, 0);
        // Pull-out falls with speed: half at the corner speed.
        assert!((p.pull_out(p.corner_speed) - 0.5 * p.holding_torque).abs() < 1e-12);
    }
}
