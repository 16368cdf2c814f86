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
pub mod sim;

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

use crate::controller::{Config, Controller};
use crate::model::{self, DOF};
use crate::plant::Plant;
use crate::Identity;

/// Motor speed of the simulated plant (rad/s): twice the model's limit, so the
/// controller's limits, not the motors, are what the tests see.
pub const PLANT_MAX_SPEED: f32 = 2.0 * model::UR5_VELOCITY_LIMIT;
/// The simulated arm's hard end stops lie this far (rad) beyond the model's position
/// limits, so a test can see a joint leave its limits (the end stops do not hide it).
pub const PLANT_END_STOP_MARGIN: f32 = 0.2;

/// Why a board could not start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartError {
    /// The built-in model did not build.
    Model,
    /// The default configuration was refused.
    Config,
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
}
