//! The rigid-body [`Arm`] on geared hybrid steppers, driven by the firmware's real
//! [`StepperJoints`] driver and its [`StepGenerator`]: the plant of
//! `chasles-sim --plant stepper`.
//!
//! Each joint is a NEMA 17 ([`StepperParams::nema17`], 0.45 N·m holding torque) at
//! [`MICROSTEPS`] microsteps behind a [`GEAR`]:1 reduction, the gearing the Nucleo
//! board's `STEPS_PER_RAD` assumes (200 × 8 × 10 microsteps per turn). Why 10:1: the
//! SO-101-class arms this plant carries need about 1 N·m at the shoulder with a
//! 0.2 kg payload; 10:1 holds 4.5 N·m (more than four times that, the margin a
//! stepper needs because its pull-out torque halves by 30 rad/s of motor speed,
//! 3 rad/s of joint), while 80 % of the drivers' 100 kHz still allows 31 rad/s of
//! joint speed and a microstep is 0.39 mrad of joint. The motors' pins are the
//! generator's pins; the generator is ticked at the board's step-interrupt rate
//! ([`STEP_ISR_HZ`], 200 kHz), interleaved with the arm's sub-steps (25 interrupt
//! periods, then one sub-step, the motors' torques taken at the field the emitted
//! steps set). The controller's [`JointIo`] is the driver itself: the step counts
//! (open loop), or with encoders ([`StepperArmSpec::encoders`]: 4000 counts per motor
//! turn on each joint, [`SimQuadrature`]) the encoder readings, the driver faulting
//! with `Following` (the controller's `SensorFault{joint}`) when a joint's encoder
//! and step count disagree by more than [`MAX_SLIP_FULL_STEPS`] full steps: lost
//! steps.
//!
//! Faults: obstacles (the arm's contacts) and a brown-out (every motor's pull-out
//! torque a fraction of full from a simulated time on: [`StepperMotor::set_torque_fraction`]).

use core::cell::RefCell;
use core::f64::consts::TAU;
use std::boxed::Box;
use std::vec::Vec;

use chasles_core::{Chain, Joints, LinkInertia};
use critical_section::Mutex;

use super::arm::{Arm, ArmError, Friction, SUBSTEPS};
use super::stepper_motor::{
    DirPin, EnableLine, EnablePin, SimQuadrature, StepPin, StepperMotor, StepperParams,
};
use super::torque_arm::Brownout;
use crate::calibration::Calibration;
use crate::drivers::stepper::{
    AxisCal, Encoder, StepConfig, StepConfigError, StepGenerator, StepTiming, StepperJoints,
};
use crate::hardware::{JointError, JointIo};

/// Motor turns per joint turn.
pub const GEAR: f64 = 10.0;

/// Microsteps per full step (the Nucleo board's setting).
pub const MICROSTEPS: u32 = 8;

/// The step interrupt's rate on the board (Hz).
pub const STEP_ISR_HZ: u32 = 200_000;

/// The drivers' timing on the board (DM542/TB6600 class: 100 kHz, 2.5 µs pulses,
/// 5 µs direction set-up).
pub const STEP_CONFIG: StepConfig = StepConfig {
    isr_hz: STEP_ISR_HZ,
    max_step_hz: 100_000,
    pulse_ns: 2_500,
    dir_setup_ns: 5_000,
};

/// A 17HS4401-class rotor (54 g·cm²) through the gear: `J_r · GEAR²` (kg·m²).
pub const STEPPER_ARMATURE: f64 = 5.4e-6 * GEAR * GEAR;

/// The gearbox's friction at the joint (a small planetary gear: viscous and dry).
pub const GEARBOX_FRICTION: Friction = Friction {
    viscous: 0.02,
    coulomb: 0.02,
};

/// Encoder counts per motor turn (a 1000-line quadrature encoder).
pub const ENCODER_COUNTS_PER_MOTOR_TURN: f64 = 4000.0;

/// The slip tolerated before the driver faults, in full steps: more than a held
/// rotor lags (one full step, at the pull-out angle), less than one slipped electrical
/// turn (four).
pub const MAX_SLIP_FULL_STEPS: f64 = 2.0;

/// The motor of every joint.
#[must_use]
pub fn motor_params() -> StepperParams {
    StepperParams {
        microsteps: MICROSTEPS,
        gear: GEAR,
        ..StepperParams::nema17()
    }
}

/// One full step of a joint (rad).
#[must_use]
pub fn full_step() -> f64 {
    TAU / 200.0 / GEAR
}

type Gen<const N: usize> = StepGenerator<StepPin, DirPin, EnablePin, N>;

/// The driver over the simulated pins.
pub type StepperDriver<const N: usize> =
    StepperJoints<'static, StepPin, DirPin, EnablePin, SimQuadrature, N>;

/// What the plant is built with.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepperArmSpec {
    /// A payload point mass at the tool (kg).
    pub payload_kg: f64,
    /// Gravity on.
    pub gravity: bool,
    /// An encoder on every joint (the driver's lost-step check); else open loop.
    pub encoders: bool,
    /// Stiff obstacles: (joint, 0-based; position, rad).
    pub obstacles: Vec<(usize, f64)>,
    /// From simulated time `at` (s) on, every motor gives `fraction` of its torque.
    pub brownout: Option<Brownout>,
}

/// Why a stepper plant cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepperArmError {
    /// The arm: the core's error, or the payload.
    Arm(ArmError),
    /// The driver refused a joint's scale (its velocity limit needs more than the
    /// step rate allows), or the timing.
    Step(StepConfigError),
}

/// The arm on steppers (see the module documentation).
pub struct StepperArm<const N: usize> {
    arm: Arm<N>,
    motors: [StepperMotor; N],
    gen: &'static Mutex<RefCell<Gen<N>>>,
    joints: StepperDriver<N>,
    dt: f64,
    isr_per_tick: u32,
    brownout: Option<Brownout>,
    browned_out: bool,
    /// The dynamics failed (a singular mass matrix): the arm stays where it is.
    frozen: bool,
}

impl<const N: usize> core::fmt::Debug for StepperArm<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("StepperArm")
            .field("arm", &self.arm)
            .field("motors", &self.motors)
            .finish_non_exhaustive()
    }
}

impl<const N: usize> StepperArm<N> {
    /// The arm of `chain` (its velocity limits must fit the step rate) with `links`,
    /// end stops `stops`, its motors' fields at `q0` (step count 0), each joint resting
    /// where its motor holds it against gravity there (the static lag), the drivers
    /// enabled; the control period `dt` seconds.
    ///
    /// The generator is shared with the driver for the life of the process (a board's
    /// is a `static`; this one is leaked once per plant).
    ///
    /// # Errors
    /// [`StepperArmError::Arm`] as [`Arm::new`]; [`StepperArmError::Step`] for a joint
    /// too fast for the step rate.
    pub fn new(
        chain: Chain<f64, N>,
        links: &[LinkInertia<f64>; N],
        stops: ([f64; N], [f64; N]),
        q0: [f64; N],
        dt: f64,
        spec: &StepperArmSpec,
    ) -> Result<Self, StepperArmError> {
        let limits = chain.limits();
        let mut arm = Arm::new(chain, links, spec.payload_kg, spec.gravity, stops, q0)
            .map_err(StepperArmError::Arm)?
            .with_armature([STEPPER_ARMATURE; N])
            .with_friction([GEARBOX_FRICTION; N]);
        for &(j, p) in &spec.obstacles {
            arm.add_obstacle(j, p);
        }
        let params = motor_params();
        let line = EnableLine::new(true);
        let motors: [StepperMotor; N] =
            core::array::from_fn(|j| StepperMotor::new(params, get(&q0, j), &line));
        let timing = StepTiming::new(&STEP_CONFIG).map_err(StepperArmError::Step)?;
        let gen: &'static Mutex<RefCell<Gen<N>>> =
            Box::leak(Box::new(Mutex::new(RefCell::new(StepGenerator::new(
                timing,
                motors.each_ref().map(StepperMotor::step_pin),
                motors.each_ref().map(StepperMotor::dir_pin),
                line.pin(),
                true,
            )))));
        let counts_per_turn = ENCODER_COUNTS_PER_MOTOR_TURN * GEAR;
        #[allow(clippy::cast_possible_truncation)]
        let cal: [AxisCal; N] = core::array::from_fn(|j| AxisCal {
            steps_per_unit: params.steps_per_rad() as f32,
            reversed: false,
            zero: get(&q0, j) as f32,
            velocity_limit: limits.get(j).map_or(0.0, |l| l.velocity) as f32,
            counts_per_unit: if spec.encoders {
                (counts_per_turn / TAU) as f32
            } else {
                0.0
            },
            max_slip: (MAX_SLIP_FULL_STEPS * full_step()) as f32,
        });
        // The encoders count from the fields' position (the motors' pins hold q0 until
        // the first sub-step), so they read the static lag below as it is.
        let encoders: [Option<Encoder<SimQuadrature>>; N] = motors.each_ref().map(|m| {
            spec.encoders
                .then(|| Encoder::new(m.encoder(counts_per_turn)))
        });
        let mut joints = StepperJoints::new(gen, cal, encoders).map_err(StepperArmError::Step)?;
        joints.set_enabled(true);
        // At rest where each field holds its joint against gravity (a load dropped onto
        // a motor at once overshoots, and past half the holding torque it would slip).
        let g = <[f64; N]>::from(arm.dynamics().gravity_torques(&Joints::from(q0)));
        let start: [f64; N] =
            core::array::from_fn(|j| get(&q0, j) + params.lag_under(-get(&g, j)).unwrap_or(0.0));
        arm.set_state(start, [0.0; N]);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let isr_per_tick = (f64::from(STEP_ISR_HZ) * dt).round().max(1.0) as u32;
        Ok(Self {
            arm,
            motors,
            gen,
            joints,
            dt,
            isr_per_tick,
            brownout: spec.brownout,
            browned_out: false,
            frozen: false,
        })
    }

    /// The arm.
    #[must_use]
    pub fn arm(&self) -> &Arm<N> {
        &self.arm
    }

    /// The motors (joint `j`'s is `motors()[j]`).
    #[must_use]
    pub fn motors(&self) -> &[StepperMotor; N] {
        &self.motors
    }

    /// The driver.
    pub fn driver_mut(&mut self) -> &mut StepperDriver<N> {
        &mut self.joints
    }

    /// Steps emitted by the generator on joint `j`.
    #[must_use]
    pub fn emitted_steps(&self, j: usize) -> i32 {
        critical_section::with(|cs| self.gen.borrow_ref(cs).position(j))
    }

    /// The true joint positions.
    #[must_use]
    pub fn true_positions(&self) -> [f32; N] {
        #[allow(clippy::cast_possible_truncation)]
        self.arm.positions().map(|q| q as f32)
    }

    /// One control tick: the brown-out if due, then [`SUBSTEPS`] times the step
    /// interrupt's share of the tick followed by one sub-step of the arm.
    pub fn step(&mut self) {
        if let Some(b) = self.brownout {
            if !self.browned_out && self.arm.time() >= b.at {
                self.browned_out = true;
                for m in &mut self.motors {
                    m.set_torque_fraction(b.fraction);
                }
            }
        }
        let h = self.dt / f64::from(SUBSTEPS);
        let mut done = 0;
        for s in 1..=SUBSTEPS {
            let upto = self.isr_per_tick * s / SUBSTEPS;
            critical_section::with(|cs| {
                let mut g = self.gen.borrow_ref_mut(cs);
                for _ in done..upto {
                    g.tick();
                }
            });
            done = upto;
            if !self.frozen {
                let mut acts: [&mut StepperMotor; N] = self.motors.each_mut();
                if self.arm.substep(&mut acts, h).is_err() {
                    self.frozen = true;
                }
            }
        }
    }
}

/// `x[j]` (0 outside).
fn get<const N: usize>(x: &[f64; N], j: usize) -> f64 {
    x.get(j).copied().unwrap_or(0.0)
}

/// The controller's joints are the driver's.
impl<const N: usize> JointIo<N> for StepperArm<N> {
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        self.joints.read_positions()
    }
    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        self.joints.command_velocities(velocities)
    }
    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        self.joints.set_calibration(cal)
    }
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        self.joints.read_raw()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardware::JointFault;
    use chasles_core::{Mat3, Vec3};

    /// One link of 0.3 kg, its centre 0.1 m out along x, on a joint about y at the
    /// base: horizontal at q = 0, 0.29 N·m of gravity there.
    fn one_link(spec: &StepperArmSpec) -> StepperArm<1> {
        let (chain, link) = super::super::test_arm::one_link();
        StepperArm::new(chain, &[link], ([-2.5], [2.5]), [0.0], 1e-3, spec).unwrap()
    }

    /// Ticks with the driver reading, then commanding `v`, as the controller does.
    fn run(p: &mut StepperArm<1>, v: f32, ticks: usize) -> Result<[f32; 1], JointError> {
        let mut q = [0.0];
        for _ in 0..ticks {
            p.step();
            q = p.read_positions()?;
            p.command_velocities(&[v])?;
        }
        Ok(q)
    }

    fn spec(encoders: bool, brownout: Option<Brownout>) -> StepperArmSpec {
        StepperArmSpec {
            gravity: true,
            encoders,
            brownout,
            ..StepperArmSpec::default()
        }
    }

    /// Held at rest against gravity at the static lag from the start (no ringing from
    /// a dropped load), then 0.5 rad/s for 1 s through the generator at 200 kHz: the
    /// steps emitted are the integral of the command, and the joint follows them to
    /// within its lag under the load.
    #[test]
    fn the_driver_moves_the_joint_through_the_step_generator() {
        let mut p = one_link(&spec(true, None));
        // Gravity's torque on the joint: +0.29 N·m about +y (the link along +x).
        let lag = motor_params().lag_under(0.3 * 9.81 * 0.1).unwrap();
        let start = p.arm().positions()[0];
        run(&mut p, 0.0, 300).unwrap();
        let held = p.arm().positions()[0];
        assert!((start - lag).abs() < 1e-9, "started at {start}, lag {lag}");
        assert!((held - start).abs() < 2e-4, "from {start} to {held}");
        let q = run(&mut p, 0.5, 1000).unwrap();
        run(&mut p, 0.0, 300).unwrap();
        let steps = f64::from(p.emitted_steps(0));
        let want = 0.5 * motor_params().steps_per_rad();
        assert!((steps - want).abs() <= 2.0, "{steps} steps for {want}");
        let truth = p.arm().positions()[0];
        let commanded = p.motors()[0].commanded_position();
        assert!(
            (truth - commanded - lag).abs() < 1e-3,
            "at {truth}, commanded {commanded}, lag {lag}"
        );
        // The reading is the encoder: the truth within a count.
        let read = f64::from(p.read_positions().unwrap()[0]);
        assert!(
            (read - truth).abs() < 2.0 * TAU / 40_000.0,
            "{read} vs {truth}"
        );
        assert!(q[0] > 0.45, "{q:?}");
        assert_eq!(p.motors()[0].lost_full_steps(), 0);
    }

    /// A brown-out to 5 % (0.23 N·m at the joint) under a 0.29 N·m load: the rotor
    /// slips, and with encoders the driver's check says `Following` on that joint;
    /// without, the readings stay on the step count while the joint falls.
    #[test]
    fn lost_steps_are_the_drivers_fault_with_an_encoder_and_unseen_without() {
        let b = Some(Brownout {
            at: 0.2,
            fraction: 0.05,
        });
        let mut p = one_link(&spec(true, b));
        let e = run(&mut p, 0.0, 1000).unwrap_err();
        assert_eq!((e.joint, e.cause), (0, JointFault::Following));
        assert!((p.motors()[0].torque_fraction() - 0.05).abs() < 1e-12);

        let mut p = one_link(&spec(false, b));
        let q = run(&mut p, 0.0, 1000).unwrap();
        assert!(q[0].abs() < 1e-6, "read {q:?}");
        let fallen = p.arm().positions()[0];
        assert!(fallen.abs() > 0.1, "fell to {fallen}");
        assert!(p.motors()[0].lost_full_steps().abs() >= 4);
    }

    /// A joint whose velocity limit needs more than 80 % of the drivers' 100 kHz is
    /// refused by the driver.
    #[test]
    fn a_joint_too_fast_for_the_step_rate_is_refused() {
        let chain = Chain::new(
            [chasles_core::twist::revolute(
                &Vec3::new(0.0, 0.0, 1.0),
                &Vec3::zeros(),
            )],
            chasles_core::Pose::new(Mat3::identity(), Vec3::new(0.2, 0.0, 0.0)),
        )
        .unwrap()
        .with_limits([chasles_core::JointLimits::new(-2.0, 2.0, 40.0)])
        .unwrap();
        let link = LinkInertia::new(
            0.3,
            Vec3::new(0.1, 0.0, 0.0),
            Mat3::from_diagonal(&Vec3::new(1e-3, 1e-3, 1e-3)),
        )
        .unwrap();
        let e = StepperArm::new(
            chain,
            &[link],
            ([-2.5], [2.5]),
            [0.0],
            1e-3,
            &spec(false, None),
        )
        .unwrap_err();
        assert_eq!(
            e,
            StepperArmError::Step(StepConfigError::Scale { joint: 0 })
        );
    }
}
