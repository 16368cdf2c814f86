//! The built-in robot model: the UR5 of [`chasles_core::robots`] in `f32`.

use chasles_core::{robots, Chain, ChainError};

/// Number of joints of the built-in model (and of the firmware's controller).
pub const DOF: usize = 6;

/// Joint position limit of the built-in model (±2π, [`robots::UR5_POSITION_LIMIT`]).
// The nearest f32 of 2π is `core::f32::consts::TAU`: the value the model always had.
#[allow(clippy::cast_possible_truncation)]
pub const UR5_POSITION_LIMIT: f32 = robots::UR5_POSITION_LIMIT as f32;
/// Joint velocity limit of the built-in model (rad/s, [`robots::UR5_VELOCITY_LIMIT`]).
#[allow(clippy::cast_possible_truncation)]
pub const UR5_VELOCITY_LIMIT: f32 = robots::UR5_VELOCITY_LIMIT as f32;

/// A configuration away from singularities (elbow bent, wrist not aligned), where the
/// simulated plant starts ([`robots::UR5_READY`]).
pub const READY: [f32; DOF] = robots::UR5_READY;

/// The UR5-class default model ([`robots::ur5`]): standard DH, tool frame at the
/// flange, limits ±2π and 3.15 rad/s on every joint.
///
/// # Errors
/// Never for these constants (the core's `robots` tests build it); the `Result` is the
/// DH conversion's.
pub fn ur5() -> Result<Chain<f32, DOF>, ChainError> {
    robots::ur5()
}
