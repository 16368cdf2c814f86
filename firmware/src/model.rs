//! The built-in robot model: a UR5-class 6R arm from its DH table.

use chasles_core::{chain_from_dh, Chain, ChainError, DhConvention, DhRow, Limits, Pose};

/// Number of joints of the built-in model (and of the firmware's controller).
pub const DOF: usize = 6;

/// UR5 standard-DH `(a, α, d)` per joint (θ offsets are 0).
const UR5_DH: [(f32, f32, f32); DOF] = [
    (0.0, core::f32::consts::FRAC_PI_2, 0.089_159),
    (-0.425, 0.0, 0.0),
    (-0.392_25, 0.0, 0.0),
    (0.0, core::f32::consts::FRAC_PI_2, 0.109_15),
    (0.0, -core::f32::consts::FRAC_PI_2, 0.094_65),
    (0.0, 0.0, 0.0823),
];

/// Joint position limit of the built-in model (±2π).
pub const UR5_POSITION_LIMIT: f32 = core::f32::consts::TAU;
/// Joint velocity limit of the built-in model (rad/s).
pub const UR5_VELOCITY_LIMIT: f32 = 3.15;

/// A configuration away from singularities (elbow bent, wrist not aligned), where the
/// simulated plant starts.
pub const READY: [f32; DOF] = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];

/// The UR5-class default model: standard DH, tool frame at the flange, limits ±2π and
/// 3.15 rad/s on every joint.
///
/// # Errors
/// Never for these constants (a unit test builds it); the `Result` is the DH
/// conversion's.
pub fn ur5() -> Result<Chain<f32, DOF>, ChainError> {
    let rows = UR5_DH.map(|(a, alpha, d)| DhRow::revolute(a, alpha, d, 0.0));
    let lim = Limits::new(-UR5_POSITION_LIMIT, UR5_POSITION_LIMIT, UR5_VELOCITY_LIMIT);
    chain_from_dh(&rows, DhConvention::Standard, &Pose::identity(), [lim; DOF])
}
