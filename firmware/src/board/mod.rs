//! Boards: one module each, the only code that names registers or pseudo-terminals.
//!
//! - `qemu` (feature `qemu`, target `thumbv7em-none-eabihf`): QEMU's `mps2-an386`.
//! - `nucleo_f446re` (feature `nucleo-f446re`, same target): ST's Nucleo-F446RE with
//!   step/dir steppers or (feature `feetech`) Feetech bus servos.
//! - `sim` (feature `sim`, host `std`): the controller behind a pseudo-terminal.
//!
//! Another board is one more module: its serial port behind `embedded-io` (wrapped in
//! [`IoChannel`](crate::io::IoChannel)), a [`TickSource`](crate::hardware::TickSource), joint
//! drives from [`drivers`](crate::drivers), and a [`Platform`](crate::run::Platform)
//! for [`run::run`](crate::run::run) (see the crate README).

#[cfg(all(feature = "qemu", target_arch = "arm"))]
mod console;
#[cfg(all(feature = "nucleo-f446re", target_arch = "arm"))]
pub mod nucleo_f446re;
#[cfg(all(feature = "qemu", target_arch = "arm"))]
pub mod qemu;

#[cfg(all(feature = "qemu", feature = "nucleo-f446re", target_arch = "arm"))]
compile_error!("features `qemu` and `nucleo-f446re` are two images: build one at a time");
#[cfg(feature = "sim")]
pub mod physics;
#[cfg(feature = "sim")]
pub mod sim;
pub mod sim_drives;

/// `embedded_io::Read` on an interrupt-fed receive ring: waits (asleep, WFI) until a
/// byte is there, then takes what fits in `buf`; 0 only for an empty `buf`.
#[cfg(all(any(feature = "qemu", feature = "nucleo-f446re"), target_arch = "arm"))]
fn read_ring_blocking<const N: usize>(ring: &crate::io::IsrRing<N>, buf: &mut [u8]) -> usize {
    if buf.is_empty() {
        return 0;
    }
    while ring.is_empty() {
        // Checked again with interrupts off: a byte arriving between the check and the
        // WFI would otherwise leave us asleep (WFI still wakes on the pending IRQ).
        cortex_m::interrupt::free(|_| {
            if ring.is_empty() {
                cortex_m::asm::wfi();
            }
        });
    }
    ring.pop_into(buf)
}

use crate::controller::{Config, Controller, RecordFault};
use crate::model::{self, DOF};
use crate::plant::Plant;
use crate::wire::{DeviceConfig, Model, Refusal};
use crate::Identity;
use sim_drives::{SimDrives, TrueDrive};

/// Motor speed of the simulated plant (rad/s): twice the model's limit, so the
/// controller's limits, not the motors, are what the tests see.
pub const PLANT_MAX_SPEED: f32 = 2.0 * model::UR5_VELOCITY_LIMIT;
/// The simulated arm's hard end stops lie this far (rad) beyond the model's position
/// limits, so a test can see a joint leave its limits (the end stops do not hide it).
pub const PLANT_END_STOP_MARGIN: f32 = 0.2;

/// Why a board could not start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartError {
    /// The built-in model (or a device configuration's model with its hard limits) did
    /// not build.
    Model,
    /// The default configuration (or a device configuration's gains or record) was
    /// refused.
    Config,
    /// A device configuration has another number of joints than the controller.
    JointCount {
        /// The configuration's (its model's screws).
        got: usize,
    },
    /// A device configuration (or a part of it) was refused by the controller.
    Refused {
        /// What was refused.
        command: &'static str,
        /// Why.
        refusal: Refusal,
    },
}

/// Missed ticks in a row that fault an emulated board (`Overrun`): an emulator shares
/// a host with other work, so its tick can be late by tens of milliseconds without the
/// control loop overrunning. A real board keeps [`Config::default`]'s 5.
pub const EMULATOR_MAX_MISSED_TICKS: u16 = 200;

/// The built-in UR5-class controller and a simulated plant at [`model::READY`], with
/// end stops [`PLANT_END_STOP_MARGIN`] beyond the model's limits; what the QEMU and
/// sim boards run (with [`EMULATOR_MAX_MISSED_TICKS`]).
///
/// # Errors
/// [`StartError`] if the built-in model or configuration is refused (a unit test
/// checks they are not).
pub fn simulated_arm(id: Identity) -> Result<(Controller<DOF>, Plant<DOF>), StartError> {
    let base = Config::default();
    let a = model::ur5()
        .map_err(|_| StartError::Model)?
        .limits()
        .iter()
        .fold(0f32, |m, l| m.max(l.acceleration));
    let cfg = Config {
        max_missed_ticks: EMULATOR_MAX_MISSED_TICKS,
        tracking_limit: emulator_tracking_limit(base.tracking_limit, a, base.tick_hz),
        ..base
    };
    simulated_arm_with(id, cfg)
}

/// The tracking bound of an emulated board (rad or m): the real board's `limit` plus
/// the lag that a command held through [`EMULATOR_MAX_MISSED_TICKS`] of host stall
/// builds while the reference accelerates at `accel` (the model's largest), `½ a t²`:
/// 0.05 + 0.2 rad for the built-in arm. Without it, a QEMU image whose host stalled it
/// for 100 ms while a joint move accelerated faulted with `TrackingError` (CI, a link-
/// loss scenario), where a real board's 5-tick bound would have said `Overrun`.
#[must_use]
pub fn emulator_tracking_limit(limit: f32, accel: f32, tick_hz: u16) -> f32 {
    let gap = f32::from(EMULATOR_MAX_MISSED_TICKS) / f32::from(tick_hz.max(1));
    limit + 0.5 * accel * gap * gap
}

/// [`simulated_arm`] with the given configuration (tests use the real board's).
///
/// # Errors
/// [`StartError`] if the built-in model or `cfg` is refused.
pub fn simulated_arm_with(
    id: Identity,
    cfg: Config,
) -> Result<(Controller<DOF>, Plant<DOF>), StartError> {
    let chain = model::ur5().map_err(|_| StartError::Model)?;
    let dt = 1.0 / f32::from(cfg.tick_hz);
    let lim = chain.limits();
    let plant = Plant::new(
        model::READY,
        lim.map(|l| l.lower - PLANT_END_STOP_MARGIN),
        lim.map(|l| l.upper + PLANT_END_STOP_MARGIN),
        PLANT_MAX_SPEED,
        dt,
    );
    let ctl = Controller::try_new(chain, cfg, id).map_err(|_| StartError::Config)?;
    Ok((ctl, plant))
}

/// A controller and its simulated drives built from a device configuration
/// ([`simulated_arm_from_config`]).
#[derive(Debug)]
pub struct ConfiguredArm<const N: usize> {
    /// The controller: hard limits, model, inertias, gains and joint setups of the
    /// configuration.
    pub controller: Controller<N>,
    /// The drives over the plant (end stops at the hard limits).
    pub drives: SimDrives<N>,
}

/// Where a simulated arm of hard limits `[lower, upper]` starts: 0 where 0 is inside
/// the limits, else the middle of the range.
#[must_use]
pub fn start_position(lower: f32, upper: f32) -> f32 {
    if lower <= 0.0 && 0.0 <= upper {
        0.0
    } else if lower.is_finite() && upper.is_finite() {
        0.5 * (lower + upper)
    } else if lower.is_finite() {
        lower
    } else {
        upper
    }
}

/// Any arm of `N` joints from its device configuration `dc`, on drives whose physical
/// hardware is `truth`: the controller is built on the chain with the configuration's
/// **hard** limits ([`Controller::try_new`]), with the emulator's missed-tick and
/// tracking bounds, then the whole configuration — the model within the hard limits,
/// the links' inertias, each joint's setup, the gains — is installed with
/// [`Controller::apply_config`], as a board loads its stored record. The plant's end
/// stops are the hard limits, its motors saturate at twice the fastest velocity limit,
/// and it starts at [`start_position`] of each joint.
///
/// # Errors
/// [`StartError::JointCount`] for a configuration of another size;
/// [`StartError::Model`] when the model with the hard limits is not a valid chain;
/// [`StartError::Config`] for a refused emulator configuration;
/// [`StartError::Refused`] with the controller's reason for a configuration it does
/// not take.
pub fn simulated_arm_from_config<const N: usize>(
    id: Identity,
    dc: &DeviceConfig,
    truth: [TrueDrive; N],
) -> Result<ConfiguredArm<N>, StartError> {
    simulated_arm_from_config_tuned(id, dc, truth, |c| c)
}

/// [`simulated_arm_from_config`] with the emulator's configuration passed through
/// `tune` before the controller is built (a plant whose sensors call for other
/// tolerances, e.g. the servo plant's encoder counts).
///
/// # Errors
/// As [`simulated_arm_from_config`].
pub fn simulated_arm_from_config_tuned<const N: usize>(
    id: Identity,
    dc: &DeviceConfig,
    truth: [TrueDrive; N],
    tune: impl FnOnce(Config) -> Config,
) -> Result<ConfiguredArm<N>, StartError> {
    if dc.model.screws.len() != N || dc.hard_limits.len() != N {
        return Err(StartError::JointCount {
            got: dc.model.screws.len(),
        });
    }
    let hard = Model {
        screws: dc.model.screws.clone(),
        home: dc.model.home,
        limits: dc.hard_limits.clone(),
    };
    let chain = hard.to_chain::<f32, N>().map_err(|_| StartError::Model)?;
    let lim = *chain.limits();
    let base = Config::default();
    let a = lim.iter().fold(0f32, |m, l| m.max(l.acceleration));
    let cfg = tune(Config {
        max_missed_ticks: EMULATOR_MAX_MISSED_TICKS,
        tracking_limit: emulator_tracking_limit(base.tracking_limit, a, base.tick_hz),
        ..base
    });
    let dt = 1.0 / f32::from(cfg.tick_hz);
    let mut controller = Controller::try_new(chain, cfg, id).map_err(|_| StartError::Config)?;
    controller.apply_config(dc).map_err(|e| match e {
        RecordFault::Refused(refusal) => StartError::Refused {
            command: "configuration",
            refusal,
        },
        RecordFault::Record(_) => StartError::Config,
    })?;
    let vmax = lim.iter().fold(0f32, |m, l| m.max(l.velocity));
    let plant = Plant::new(
        lim.map(|l| start_position(l.lower, l.upper)),
        lim.map(|l| l.lower),
        lim.map(|l| l.upper),
        2.0 * vmax,
        dt,
    );
    Ok(ConfiguredArm {
        controller,
        drives: SimDrives::new(plant, truth),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_emulated_arm_tolerates_the_lag_of_its_own_missed_tick_bound() {
        let (ctl, _) = simulated_arm(Identity::new("t", crate::wire::CostUnit::Cycles))
            .expect("the built-in arm starts");
        let cfg = ctl.config();
        let real = Config::default();
        assert_eq!(cfg.max_missed_ticks, EMULATOR_MAX_MISSED_TICKS);
        // 200 ms held at 10 rad/s²: ½ a t² = 0.2 rad on top of the real bound.
        let want = real.tracking_limit + 0.2;
        assert!(
            (cfg.tracking_limit - want).abs() < 1e-5,
            "{}",
            cfg.tracking_limit
        );
        // The real board's bounds are untouched.
        assert_eq!(real.tracking_limit, 0.05);
        assert_eq!(real.max_missed_ticks, 5);
    }

    /// A planar two-joint arm's configuration: both joints about z, hard limits
    /// `[-1, 2]` and `[0.5, 1.5]` (0 outside the second), a model narrowing the first.
    fn two_joint_config() -> DeviceConfig {
        use crate::wire::{JointSetup, WireJointLimits, WirePose, CONFIG_FORMAT};
        let lim = |lower, upper| WireJointLimits {
            lower,
            upper,
            velocity: 2.0,
            acceleration: 10.0,
            jerk: 100.0,
        };
        let hard: heapless::Vec<_, 8> = [lim(-1.0, 2.0), lim(0.5, 1.5)].into_iter().collect();
        let mut narrowed = hard.clone();
        narrowed[0].upper = 1.0;
        DeviceConfig {
            format: CONFIG_FORMAT,
            model: Model {
                screws: [
                    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                    [0.0, -1.0, 0.0, 0.0, 0.0, 1.0],
                ]
                .into_iter()
                .collect(),
                home: WirePose {
                    rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                    translation: [2.0, 0.0, 0.0],
                },
                limits: narrowed,
            },
            inertias: heapless::Vec::new(),
            hard_limits: hard,
            joints: [JointSetup::DIRECT; 2].into_iter().collect(),
            gains: Config::default().gains,
        }
    }

    #[test]
    fn any_arm_runs_on_its_hard_limits_with_its_model_applied() {
        let dc = two_joint_config();
        let id = Identity::new("t", crate::wire::CostUnit::Cycles);
        let arm = simulated_arm_from_config::<2>(id, &dc, [TrueDrive::Direct; 2])
            .expect("the configuration starts");
        let hard = arm.controller.hard_limits();
        assert_eq!((hard[0].lower, hard[0].upper), (-1.0, 2.0));
        assert_eq!((hard[1].lower, hard[1].upper), (0.5, 1.5));
        // The model narrows the first joint within the hard limits.
        let l = arm.controller.chain().limits();
        assert_eq!((l[0].lower, l[0].upper), (-1.0, 1.0));
        assert_eq!(
            arm.controller.config().max_missed_ticks,
            EMULATOR_MAX_MISSED_TICKS
        );
        // The plant starts inside the limits (0, or the middle of a range without it).
        assert_eq!(arm.drives.plant().positions(), [0.0, 1.0]);
        // Its end stops are the hard limits.
        let mut d = arm.drives;
        d.plant_mut().set_positions([1.9, 1.4]);
        use crate::hardware::JointIo;
        d.command_velocities(&[3.0, 3.0]).unwrap();
        for _ in 0..200 {
            d.plant_mut().advance();
        }
        assert_eq!(d.plant().positions(), [2.0, 1.5]);
    }

    #[test]
    fn a_configuration_of_another_size_or_a_widening_model_is_refused() {
        let id = Identity::new("t", crate::wire::CostUnit::Cycles);
        let dc = two_joint_config();
        assert_eq!(
            simulated_arm_from_config::<3>(id, &dc, [TrueDrive::Direct; 3]).err(),
            Some(StartError::JointCount { got: 2 })
        );
        let mut wide = dc;
        wide.model.limits[1].upper = 3.0;
        assert!(matches!(
            simulated_arm_from_config::<2>(id, &wide, [TrueDrive::Direct; 2]),
            Err(StartError::Refused {
                command: "configuration",
                ..
            })
        ));
    }

    #[test]
    fn start_positions_are_inside_the_limits() {
        assert_eq!(start_position(-1.0, 1.0), 0.0);
        assert_eq!(start_position(0.5, 1.5), 1.0);
        assert_eq!(start_position(-3.0, -1.0), -2.0);
        assert_eq!(start_position(f32::NEG_INFINITY, f32::INFINITY), 0.0);
        assert_eq!(start_position(1.0, f32::INFINITY), 1.0);
    }
}
