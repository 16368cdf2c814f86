//! The rigid-body [`Arm`] on Feetech STS3215 bus servos, read and driven by the
//! firmware's real [`FeetechBus`] driver over the emulated bus: the plant of
//! `chasles-sim --plant servo`.
//!
//! Each joint `j` is moved by servo id `j + 1` ([`FeetechServo`](super::feetech_servo),
//! its own position loop on its 12-bit encoder, zero 2048 at joint position 0) on a
//! [`FeetechSimBus`] at 1 Mbaud. The controller's [`JointIo`] is the driver itself: its
//! SYNC READ of the present positions and its SYNC WRITE of the goals cross the emulated
//! line every tick, with their timing, their timeouts and the faults switched on
//! ([`ServoFaults`]: a torque limit that drops, a servo that stops answering, corrupted
//! replies, obstacles on the joints).
//!
//! One control tick ([`ServoArm::step`]): the arm's
//! [`SUBSTEPS`](super::arm::SUBSTEPS) sub-steps, each servo's torque taken at the
//! joint's true state, then the bus clock moved on to the tick's start, where the
//! controller's step (its bus traffic) runs.

use std::vec::Vec;

use chasles_core::{Chain, LinkInertia};

use super::arm::{Arm, ArmError, Friction};
use super::feetech_bus::{BusParams, EmuStats, FeetechSimBus, SimDelay};
use super::feetech_servo::{ServoParams, SharedServo};
use super::torque_arm::Brownout;
use crate::calibration::Calibration;
use crate::drivers::feetech::{BusConfig, FeetechBus, ServoCal, ServoStats, MAX_SERVOS};
use crate::hardware::{JointError, JointIo};

/// The reflected inertia of an STS3215's motor at its output (kg·m²): a rotor of about
/// 5·10⁻⁸ kg·m² through its 1:345 gear (an estimate; Feetech publishes neither).
/// It also keeps the explicit sub-step of a light wrist link stable against the
/// servo's back-EMF damping (`τ_stall / ω_no_load` ≈ 0.4 N·m·s/rad).
pub const STS3215_ARMATURE: f64 = 0.006;

/// Each joint's friction on the servo plant (the gear's viscous and dry friction at
/// the output; the back EMF is the servo model's).
pub const STS3215_FRICTION: Friction = Friction {
    viscous: 0.02,
    coulomb: 0.01,
};

/// The driver on the emulated bus.
pub type ServoDriver<const N: usize> = FeetechBus<FeetechSimBus, SimDelay, N>;

/// Faults on demand.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ServoFaults {
    /// Stiff obstacles: (joint, 0-based; position, rad).
    pub obstacles: Vec<(usize, f64)>,
    /// From simulated time `at` (s) on, every servo's torque limit is `fraction` of
    /// full (the supply sagging).
    pub brownout: Option<Brownout>,
    /// Servos that stop answering: (joint, 0-based; from this simulated time, s).
    pub unplug: Vec<(usize, f64)>,
    /// The fraction of replies corrupted on the line (0..=1).
    pub corruption: f64,
    /// The corruption's seed.
    pub seed: u64,
}

/// Why a servo plant cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ServoArmError {
    /// The arm: the core's error, or the payload.
    Arm(ArmError),
    /// More joints than one bus addresses.
    TooManyServos,
}

/// The arm on servos (see the module documentation).
pub struct ServoArm<const N: usize> {
    arm: Arm<N>,
    servos: [SharedServo; N],
    bus: ServoDriver<N>,
    dt: f64,
    tick: u64,
    tick_ns: u64,
    brownout: Option<Brownout>,
    browned_out: bool,
    /// Pending unplugs: (bus id, at s).
    unplug: Vec<(u8, f64)>,
    /// The dynamics failed (a singular mass matrix): the arm stays where it is.
    frozen: bool,
}

impl<const N: usize> core::fmt::Debug for ServoArm<N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ServoArm")
            .field("arm", &self.arm)
            .field("tick", &self.tick)
            .finish_non_exhaustive()
    }
}

impl<const N: usize> ServoArm<N> {
    /// The arm of `chain` with `links` and a payload of `payload_kg` at the tool,
    /// gravity on or off, end stops `stops`, at rest at `q0`, each joint on an STS3215
    /// (`servo`) with [`STS3215_ARMATURE`] and [`STS3215_FRICTION`]; the driver's control
    /// period `dt` seconds.
    ///
    /// # Errors
    /// [`ServoArmError::Arm`] as [`Arm::new`]; [`ServoArmError::TooManyServos`] beyond
    /// [`MAX_SERVOS`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        chain: Chain<f64, N>,
        links: &[LinkInertia<f64>; N],
        payload_kg: f64,
        gravity: bool,
        stops: ([f64; N], [f64; N]),
        q0: [f64; N],
        servo: ServoParams,
        dt: f64,
        faults: &ServoFaults,
    ) -> Result<Self, ServoArmError> {
        if N > MAX_SERVOS {
            return Err(ServoArmError::TooManyServos);
        }
        let mut arm = Arm::new(chain, links, payload_kg, gravity, stops, q0)
            .map_err(ServoArmError::Arm)?
            .with_armature([STS3215_ARMATURE; N])
            .with_friction([STS3215_FRICTION; N]);
        for &(j, p) in &faults.obstacles {
            arm.add_obstacle(j, p);
        }
        let params = BusParams {
            corruption: faults.corruption.clamp(0.0, 1.0),
            seed: faults.seed,
            ..BusParams::default()
        };
        let (emu, servos) = FeetechSimBus::sts3215_arm(&q0, servo, params);
        let servos: [SharedServo; N] = servos
            .try_into()
            .map_err(|_| ServoArmError::TooManyServos)?;
        let delay = emu.delay();
        #[allow(clippy::cast_possible_truncation)]
        let cfg = BusConfig {
            dt: dt as f32,
            ..BusConfig::default()
        };
        let bus = FeetechBus::new(
            emu,
            delay,
            core::array::from_fn(|j| ServoCal::sts3215(bus_id(j))),
            cfg,
        );
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let tick_ns = (dt * 1e9).round().max(1.0) as u64;
        Ok(Self {
            arm,
            servos,
            bus,
            dt,
            tick: 0,
            tick_ns,
            brownout: faults.brownout,
            browned_out: false,
            unplug: faults
                .unplug
                .iter()
                .filter(|(j, _)| *j < N)
                .map(|&(j, t)| (bus_id(j), t))
                .collect(),
            frozen: false,
        })
    }

    /// The arm.
    #[must_use]
    pub fn arm(&self) -> &Arm<N> {
        &self.arm
    }

    /// The servos (joint `j`'s is `servos()[j]`).
    #[must_use]
    pub fn servos(&self) -> &[SharedServo; N] {
        &self.servos
    }

    /// The driver, with the emulated bus behind it (its clock, its faults, its
    /// counts: `bus_mut().uart_mut()`).
    pub fn bus_mut(&mut self) -> &mut ServoDriver<N> {
        &mut self.bus
    }

    /// What the driver counted of joint `j`'s replies (lost, corrupted, malformed).
    #[must_use]
    pub fn driver_stats(&self, j: usize) -> ServoStats {
        self.bus.stats(j)
    }

    /// What the emulated bus counted of joint `j`'s servo's traffic.
    pub fn bus_stats(&mut self, j: usize) -> EmuStats {
        self.bus.uart_mut().stats(bus_id(j))
    }

    /// The true joint positions.
    #[must_use]
    pub fn true_positions(&self) -> [f32; N] {
        #[allow(clippy::cast_possible_truncation)]
        self.arm.positions().map(|q| q as f32)
    }

    /// One control tick: the faults due, the arm's sub-steps under the servos'
    /// torques, then the bus clock at the next tick's start.
    pub fn step(&mut self) {
        let t = self.arm.time();
        if let Some(b) = self.brownout {
            if !self.browned_out && t >= b.at {
                self.browned_out = true;
                for s in &self.servos {
                    s.with(|s| s.set_torque_limit(b.fraction));
                }
            }
        }
        let due: Vec<u8> = self
            .unplug
            .iter()
            .filter(|(_, at)| t >= *at)
            .map(|(id, _)| *id)
            .collect();
        if !due.is_empty() {
            self.unplug.retain(|(_, at)| t < *at);
            for id in due {
                self.bus.uart_mut().set_unplugged(id, true);
            }
        }
        if !self.frozen {
            let mut acts: [&mut SharedServo; N] = self.servos.each_mut();
            if self.arm.advance(&mut acts, self.dt).is_err() {
                self.frozen = true;
            }
        }
        self.tick += 1;
        let clock = self.bus.uart_mut().clock().clone();
        clock.advance_to(self.tick.saturating_mul(self.tick_ns));
    }
}

/// Joint `j`'s servo's bus id (`j + 1`).
fn bus_id(j: usize) -> u8 {
    u8::try_from(j + 1).unwrap_or(u8::MAX)
}

/// The controller's joints are the driver's.
impl<const N: usize> JointIo<N> for ServoArm<N> {
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        self.bus.read_positions()
    }
    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        self.bus.command_velocities(velocities)
    }
    fn set_calibration(&mut self, cal: &[Calibration; N]) -> Result<(), JointError> {
        self.bus.set_calibration(cal)
    }
    fn read_raw(&mut self) -> Result<[i32; N], JointError> {
        self.bus.read_raw()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::board::physics::feetech_servo::COUNTS_PER_RAD;
    use std::vec;

    /// One link of 0.3 kg, its centre 0.1 m out along x, on a joint about y at the
    /// base: horizontal at q = 0.
    fn one_link(gravity: bool, faults: &ServoFaults) -> ServoArm<1> {
        let (chain, link) = super::super::test_arm::one_link();
        ServoArm::new(
            chain,
            &[link],
            0.0,
            gravity,
            ([-2.5], [2.5]),
            [0.0],
            ServoParams::sts3215(),
            1e-3,
            faults,
        )
        .unwrap()
    }

    /// Ticks with the driver reading and commanding `v` each tick, as the controller
    /// does.
    fn run(p: &mut ServoArm<1>, v: f32, ticks: usize) -> Result<[f32; 1], JointError> {
        let mut q = [0.0];
        for _ in 0..ticks {
            p.step();
            q = p.read_positions()?;
            p.command_velocities(&[v])?;
        }
        Ok(q)
    }

    #[test]
    fn the_driver_moves_the_joint_through_the_bus_and_reads_it_back() {
        let mut p = one_link(true, &ServoFaults::default());
        // Held under gravity at rest (0.29 N·m at the horizontal: ~0.03 rad of sag).
        run(&mut p, 0.0, 500).unwrap();
        let sag = p.arm().positions()[0];
        assert!(sag.abs() < 0.05, "sag {sag} rad");
        // 0.5 rad/s for 1 s: the goal runs 0.5 rad on, the joint follows.
        let q = run(&mut p, 0.5, 1000).unwrap();
        run(&mut p, 0.0, 1000).unwrap();
        let truth = p.arm().positions()[0];
        let goal = f64::from(p.bus_mut().goals()[0]);
        // From the first (sagged) reading, 0.5 rad on.
        assert!((goal - 0.5).abs() < 0.06, "goal {goal}");
        assert!((truth - goal).abs() < 0.05, "at {truth} for {goal}");
        // The reading is the servo's encoder: within a count of the truth when still.
        let read = f64::from(p.read_positions().unwrap()[0]);
        assert!(
            (read - truth).abs() <= 1.0 / COUNTS_PER_RAD,
            "{read} vs {truth}"
        );
        assert!(q[0] > 0.3, "{q:?}");
        let s = p.bus_stats(0);
        assert!(s.goals >= 2400 && s.replies >= 2400, "{s:?}");
    }

    #[test]
    fn an_unplugged_servo_is_the_drivers_error_and_a_brownout_lets_the_joint_sag() {
        let mut p = one_link(
            true,
            &ServoFaults {
                unplug: vec![(0, 0.5)],
                ..ServoFaults::default()
            },
        );
        assert!(run(&mut p, 0.0, 400).is_ok());
        let e = run(&mut p, 0.0, 200).unwrap_err();
        assert_eq!(e.joint, 0);
        assert!(p.bus_stats(0).unanswered > 0);

        let mut p = one_link(
            true,
            &ServoFaults {
                brownout: Some(Brownout {
                    at: 0.5,
                    fraction: 0.05,
                }),
                ..ServoFaults::default()
            },
        );
        run(&mut p, 0.0, 400).unwrap();
        let held = p.arm().positions()[0];
        run(&mut p, 0.0, 1500).unwrap();
        let fallen = p.arm().positions()[0];
        // 5 % of 1.91 N·m holds 0.1 N·m: less than the link's 0.29 N·m at the horizontal.
        assert!((fallen - held).abs() > 0.5, "held at {held}, then {fallen}");
        assert!(p.servos()[0].with(|s| (s.torque_limit() - 0.05).abs() < 1e-12));
    }

    #[test]
    fn corrupted_replies_are_counted_by_the_driver_and_the_bus_alike() {
        let mut p = one_link(
            false,
            &ServoFaults {
                corruption: 0.05,
                seed: 11,
                ..ServoFaults::default()
            },
        );
        run(&mut p, 0.2, 2000).unwrap();
        let (drv, emu) = (p.driver_stats(0), p.bus_stats(0));
        assert!(emu.corrupted > 50, "{emu:?}");
        assert_eq!(drv.checksum, emu.corrupted, "{drv:?} {emu:?}");
    }
}
