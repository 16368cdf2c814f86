//! Example robots, written once: the arms the firmware's built-in model, the tests,
//! the benchmarks and the examples share.
//!
//! | arm | joints | table | limits |
//! |---|---|---|---|
//! | [`ur5`] | 6R, three parallel axes | standard DH [`UR5_DH`] | ±2π, 3.15 rad/s ([`UR5_LIMITS`]) |
//! | [`puma560`] | 6R, spherical wrist | standard DH [`PUMA560_DH`] | none |
//! | [`panda`] | 7R, redundant | modified DH [`PANDA_MDH`], flange 0.107 m | Franka's ([`PANDA_LIMITS`]), 2 rad/s |
//! | [`arm5`] | 5R, youBot-like | standard DH [`ARM5_DH`] | asymmetric ([`ARM5_LIMITS`]), 2 rad/s |
//! | [`planar_2r`] | 2R about z | links `l1`, `l2` along x | none |
//! | [`scara`] | RRRP | modified DH of the course notes' worked example | none |
//!
//! Tables are `f64` constants; a constructor converts them with [`Real::of_f64`], so
//! `ur5::<f32>()` carries the nearest `f32` of each entry (the values an `f32` table
//! literal would hold). Every constructor returns the DH conversion's `Result`; for the
//! constants here it is always `Ok` (the module's tests build each arm in `f32` and
//! `f64`). [`UR5_READY`] is the UR5 configuration the simulated plants start in.
//!
//! ```
//! use chasles_core::{robots, Joints, JointLimits};
//!
//! // The UR5 without joint limits, for a kinematics test.
//! let arm = robots::ur5::<f64>()?.with_limits([JointLimits::unlimited(); 6])?;
//! let home = arm.fk(&Joints::<f64, 6>::zeros());
//! // At zero the flange is at x = a₂ + a₃, y = −(d₄ + d₆), z = d₁ − d₅.
//! assert!((home.translation.x - (-0.425 - 0.39225)).abs() < 1e-12);
//! assert!((home.translation.y - -(0.10915 + 0.0823)).abs() < 1e-12);
//! assert!((home.translation.z - (0.089159 - 0.09465)).abs() < 1e-12);
//! # Ok::<(), chasles_core::ChainError>(())
//! ```

use crate::scalar::Real;
use crate::{chain_from_dh, Chain, ChainError, DhConvention, DhRow, JointLimits, Pose, Vec3};

const H: f64 = core::f64::consts::FRAC_PI_2;

/// One row of a revolute DH table: `(a, α, d)` in metres and radians, θ offset zero.
pub type DhLengths = (f64, f64, f64);

/// UR5 standard-DH `(a, α, d)` per joint (θ offsets zero), flange at the last frame.
pub const UR5_DH: [DhLengths; 6] = [
    (0.0, H, 0.089159),
    (-0.425, 0.0, 0.0),
    (-0.39225, 0.0, 0.0),
    (0.0, H, 0.10915),
    (0.0, -H, 0.09465),
    (0.0, 0.0, 0.0823),
];

/// The UR5's joint position limit, symmetric (±2π).
pub const UR5_POSITION_LIMIT: f64 = core::f64::consts::TAU;
/// The UR5's joint velocity limit (rad/s), every joint.
pub const UR5_VELOCITY_LIMIT: f64 = 3.15;
/// The UR5's limits per joint `(lower, upper, velocity)`; acceleration and jerk are
/// the defaults of [`JointLimits::new`].
pub const UR5_LIMITS: [(f64, f64, f64); 6] =
    [(-UR5_POSITION_LIMIT, UR5_POSITION_LIMIT, UR5_VELOCITY_LIMIT); 6];

/// A UR5 configuration away from singularities (elbow bent, wrist not aligned): where
/// the simulated plants (firmware, host simulator, demos, end-to-end scenarios) start.
/// `f32`, as the wire protocol carries joints.
pub const UR5_READY: [f32; 6] = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];

/// PUMA-560 standard-DH `(a, α, d)` per joint (θ offsets zero): spherical wrist, the
/// shoulder offset `d₃ = 0.15005` m.
pub const PUMA560_DH: [DhLengths; 6] = [
    (0.0, H, 0.0),
    (0.4318, 0.0, 0.0),
    (0.0203, -H, 0.15005),
    (0.0, H, 0.4318),
    (0.0, -H, 0.0),
    (0.0, 0.0, 0.0),
];

/// Franka Panda modified-DH `(a, α, d)` per joint (θ offsets zero).
pub const PANDA_MDH: [DhLengths; 7] = [
    (0.0, 0.0, 0.333),
    (0.0, -H, 0.0),
    (0.0, H, 0.316),
    (0.0825, H, 0.0),
    (-0.0825, -H, 0.384),
    (0.0, H, 0.0),
    (0.088, H, 0.0),
];
/// The Panda's flange along the last frame's z (m).
pub const PANDA_FLANGE: f64 = 0.107;
/// The Panda's position limits `(lower, upper)` per joint, the manufacturer's.
pub const PANDA_LIMITS: [(f64, f64); 7] = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
];
/// The velocity limit the examples give the Panda's and the 5-DoF arm's joints (rad/s).
pub const EXAMPLE_VELOCITY_LIMIT: f64 = 2.0;

/// A 5-DoF arm (KUKA youBot-like: base yaw, three parallel pitch joints, wrist roll):
/// standard-DH `(a, α, d)` per joint (θ offsets zero).
pub const ARM5_DH: [DhLengths; 5] = [
    (0.033, H, 0.147),
    (0.155, 0.0, 0.0),
    (0.135, 0.0, 0.0),
    (0.0, H, 0.0),
    (0.0, 0.0, 0.218),
];
/// The 5-DoF arm's position limits `(lower, upper)` per joint (asymmetric).
pub const ARM5_LIMITS: [(f64, f64); 5] = [
    (-2.9496, 2.9496),
    (-1.1345, H),
    (-2.6354, 2.5481),
    (-1.7890, 1.7890),
    (-2.9234, 2.9234),
];

/// The chain of a revolute DH `table` followed by the fixed `tool` transform, with
/// `limits`; entries converted with [`Real::of_f64`].
///
/// # Errors
/// Any [`ChainError`] of [`chain_from_dh`] (none for the tables of this module).
pub fn revolute_dh<T: Real, const N: usize>(
    table: &[DhLengths; N],
    convention: DhConvention,
    tool: &Pose<T>,
    limits: [JointLimits<T>; N],
) -> Result<Chain<T, N>, ChainError> {
    let rows = table.map(|(a, alpha, d)| {
        DhRow::revolute(T::of_f64(a), T::of_f64(alpha), T::of_f64(d), T::zero())
    });
    chain_from_dh(&rows, convention, tool, limits)
}

fn position_limits<T: Real, const N: usize>(
    bounds: &[(f64, f64); N],
    velocity: f64,
) -> [JointLimits<T>; N] {
    bounds.map(|(lower, upper)| JointLimits {
        lower: T::of_f64(lower),
        upper: T::of_f64(upper),
        velocity: T::of_f64(velocity),
        ..JointLimits::unlimited()
    })
}

/// The UR5 ([`UR5_DH`], tool frame at the flange) with [`UR5_LIMITS`]; the firmware's
/// built-in model. Other limits: [`Chain::with_limits`].
///
/// # Errors
/// None for these constants (see the module's tests); the `Result` is the DH
/// conversion's.
pub fn ur5<T: Real>() -> Result<Chain<T, 6>, ChainError> {
    let limits = UR5_LIMITS.map(|(lower, upper, velocity)| {
        JointLimits::new(T::of_f64(lower), T::of_f64(upper), T::of_f64(velocity))
    });
    revolute_dh(&UR5_DH, DhConvention::Standard, &Pose::identity(), limits)
}

/// The PUMA-560 ([`PUMA560_DH`], tool frame at the wrist centre's last frame), no
/// joint limits.
///
/// # Errors
/// None for these constants; the `Result` is the DH conversion's.
pub fn puma560<T: Real>() -> Result<Chain<T, 6>, ChainError> {
    revolute_dh(
        &PUMA560_DH,
        DhConvention::Standard,
        &Pose::identity(),
        [JointLimits::unlimited(); 6],
    )
}

/// The Franka Panda ([`PANDA_MDH`], flange [`PANDA_FLANGE`]) with [`PANDA_LIMITS`]
/// and [`EXAMPLE_VELOCITY_LIMIT`] (acceleration and jerk unlimited).
///
/// # Errors
/// None for these constants; the `Result` is the DH conversion's.
pub fn panda<T: Real>() -> Result<Chain<T, 7>, ChainError> {
    let tool = Pose::from_translation(Vec3::new(T::zero(), T::zero(), T::of_f64(PANDA_FLANGE)));
    let limits = position_limits(&PANDA_LIMITS, EXAMPLE_VELOCITY_LIMIT);
    revolute_dh(&PANDA_MDH, DhConvention::Modified, &tool, limits)
}

/// The 5-DoF arm ([`ARM5_DH`]) with [`ARM5_LIMITS`] and [`EXAMPLE_VELOCITY_LIMIT`]
/// (acceleration and jerk unlimited).
///
/// # Errors
/// None for these constants; the `Result` is the DH conversion's.
pub fn arm5<T: Real>() -> Result<Chain<T, 5>, ChainError> {
    let limits = position_limits(&ARM5_LIMITS, EXAMPLE_VELOCITY_LIMIT);
    revolute_dh(&ARM5_DH, DhConvention::Standard, &Pose::identity(), limits)
}

/// A planar 2R arm: two revolute joints about z, at the origin and at `(l1, 0, 0)`,
/// the tool at `(l1 + l2, 0, 0)` with the base's orientation; no joint limits.
///
/// # Errors
/// [`ChainError`] for a non-finite or out-of-reach length.
pub fn planar_2r<T: Real>(l1: T, l2: T) -> Result<Chain<T, 2>, ChainError> {
    let z = Vec3::z();
    let at = |x: T| Vec3::new(x, T::zero(), T::zero());
    Chain::new(
        [
            crate::twist::revolute(&z, &Vec3::zeros()),
            crate::twist::revolute(&z, &at(l1)),
        ],
        Pose::from_translation(at(l1 + l2)),
    )
}

/// The SCARA (RRRP) of the course notes' worked example (seed notes 002): modified DH
/// rows `(a, α, d, θ)` = `(0, 0, 0, θ₁)`, `(l1, 0, 0, θ₂)`, `(l2, 0, 0, θ₃)`,
/// `(0, π, d₄, 0)` with `d₄` the prismatic joint; no joint limits.
///
/// # Errors
/// [`ChainError`] for a non-finite or out-of-reach length.
pub fn scara<T: Real>(l1: T, l2: T) -> Result<Chain<T, 4>, ChainError> {
    let zero = T::zero();
    let rows = [
        DhRow::revolute(zero, zero, zero, zero),
        DhRow::revolute(l1, zero, zero, zero),
        DhRow::revolute(l2, zero, zero, zero),
        DhRow::prismatic(zero, T::pi(), zero, zero),
    ];
    chain_from_dh(
        &rows,
        DhConvention::Modified,
        &Pose::identity(),
        [JointLimits::unlimited(); 4],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every constructor succeeds on its constants, in both precisions: the `Result`s
    /// above are never `Err` for them.
    #[test]
    fn every_arm_builds_in_f32_and_f64() {
        assert!(ur5::<f64>().is_ok() && ur5::<f32>().is_ok());
        assert!(puma560::<f64>().is_ok() && puma560::<f32>().is_ok());
        assert!(panda::<f64>().is_ok() && panda::<f32>().is_ok());
        assert!(arm5::<f64>().is_ok() && arm5::<f32>().is_ok());
        assert!(planar_2r(0.7f64, 0.4).is_ok() && planar_2r(1.0f32, 1.0).is_ok());
        assert!(scara(0.3f64, 0.25).is_ok() && scara(0.3f32, 0.25).is_ok());
    }

    /// The limits tables reach the chains as written.
    #[test]
    fn limits_are_the_tables() {
        let u = ur5::<f64>().unwrap_or_else(|e| panic!("{e}"));
        for l in u.limits() {
            assert_eq!((l.lower, l.upper, l.velocity), UR5_LIMITS[0]);
        }
        let p = panda::<f64>().unwrap_or_else(|e| panic!("{e}"));
        for (l, (lo, hi)) in p.limits().iter().zip(PANDA_LIMITS) {
            assert_eq!((l.lower, l.upper, l.velocity), (lo, hi, 2.0));
        }
        let a = arm5::<f64>().unwrap_or_else(|e| panic!("{e}"));
        for (l, (lo, hi)) in a.limits().iter().zip(ARM5_LIMITS) {
            assert_eq!((l.lower, l.upper, l.velocity), (lo, hi, 2.0));
        }
        assert!(UR5_READY
            .iter()
            .all(|q| f64::from(q.abs()) < UR5_POSITION_LIMIT));
    }

    /// A bad length is an error, not a panic.
    #[test]
    fn non_finite_lengths_are_refused() {
        assert!(planar_2r(f64::NAN, 1.0).is_err());
        assert!(scara(1.0, f64::INFINITY).is_err());
    }
}
