//! Fixtures: where things are, and the core's example arms with other joint limits.

use std::path::{Path, PathBuf};

use chasles_core::{robots, so3, Chain, JointLimits, Mat3, Real, Vec3};

/// The workspace root.
#[must_use]
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// The bundled UR5-class URDF (`host/data/ur5.urdf`).
#[must_use]
pub fn ur5_urdf() -> PathBuf {
    root().join("host/data/ur5.urdf")
}

/// The UR5 of [`robots::ur5`] with other joint limits.
///
/// # Panics
/// If the limits are refused.
#[must_use]
pub fn ur5_with<T: Real>(limits: [JointLimits<T>; 6]) -> Chain<T, 6> {
    robots::ur5()
        .and_then(|c| c.with_limits(limits))
        .expect("UR5 chain")
}

/// The Panda of [`robots::panda`] with other joint limits.
///
/// # Panics
/// If the limits are refused.
#[must_use]
pub fn panda_with(limits: [JointLimits<f64>; 7]) -> Chain<f64, 7> {
    robots::panda()
        .and_then(|c| c.with_limits(limits))
        .expect("Panda chain")
}

/// The UR5 without joint limits.
#[must_use]
pub fn ur5_unlimited<T: Real>() -> Chain<T, 6> {
    ur5_with([JointLimits::unlimited(); 6])
}

/// A unit vector from two uniform numbers (uniform on the sphere).
#[must_use]
pub fn unit(u: f64, v: f64) -> Vec3<f64> {
    let z = 2.0 * u - 1.0;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f64::consts::TAU * v;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// A random rotation from a uniform axis and an angle in [0, π].
#[must_use]
pub fn rotation(u: f64, v: f64, angle: f64) -> Mat3<f64> {
    so3::exp(&(unit(u, v) * angle))
}
