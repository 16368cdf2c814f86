//! A simulated arm for boards without motors (QEMU, the host simulator, tests):
//! velocity-commanded joints integrated once per tick, stopped by hard end stops and
//! saturated at a motor speed limit.

use crate::hardware::{JointError, JointIo};

/// What the simulator's drive layer ([`SimDrives`](crate::board::sim_drives::SimDrives))
/// stands on: `N` joints with a true position, moved by commanded velocities (and, for
/// a plant with torque drives, the firmware's torque feed-forward), advanced one
/// control tick at a time. [`Plant`] is the ideal one; the simulator's physical arm is
/// another.
pub trait TrueJoints<const N: usize> {
    /// The true joint positions (rad, or m).
    fn true_positions(&self) -> [f32; N];
    /// What the joints' sensors read of them: the true positions, or with the sensor's
    /// noise. Called once per reading.
    fn measured_positions(&mut self) -> [f32; N] {
        self.true_positions()
    }
    /// The velocities the firmware commands (joint units), held until the next.
    fn command(&mut self, velocities: &[f32; N]);
    /// The firmware's torque feed-forward (N·m, or N); ignored by a plant without
    /// torque drives.
    fn feed_forward(&mut self, _tau: &[f32; N]) {}
    /// Advances one control tick.
    fn step(&mut self);
    /// Moves the joints (test set-up), at rest.
    fn place(&mut self, q: [f32; N]);
}

/// `N` velocity-commanded joints: `q ← clamp(q + dt · sat(q̇), lower, upper)` per tick.
#[derive(Clone, Debug)]
pub struct Plant<const N: usize> {
    q: [f32; N],
    qd: [f32; N],
    lower: [f32; N],
    upper: [f32; N],
    max_speed: f32,
    dt: f32,
}

impl<const N: usize> Plant<N> {
    /// Joints at `q0`, end stops `[lower, upper]`, motors saturating at `max_speed`,
    /// integrated with step `dt` seconds.
    #[must_use]
    pub fn new(q0: [f32; N], lower: [f32; N], upper: [f32; N], max_speed: f32, dt: f32) -> Self {
        Self {
            q: q0,
            qd: [0.0; N],
            lower,
            upper,
            max_speed,
            dt,
        }
    }

    /// Advances one tick with the last commanded velocities.
    pub fn advance(&mut self) {
        for (((q, v), lo), hi) in self
            .q
            .iter_mut()
            .zip(self.qd.iter())
            .zip(self.lower.iter())
            .zip(self.upper.iter())
        {
            // max/min rather than clamp: clamp asserts min <= max, and a panic path
            // (with its float formatting) has no place in the firmware.
            let v = if v.is_finite() {
                v.max(-self.max_speed).min(self.max_speed)
            } else {
                0.0
            };
            let x = *q + v * self.dt;
            // A NaN stays NaN (a broken sensor is what tests inject); max/min would
            // hide it.
            *q = if x.is_nan() { x } else { x.max(*lo).min(*hi) };
        }
    }

    /// The joint positions.
    #[must_use]
    pub fn positions(&self) -> [f32; N] {
        self.q
    }

    /// The last commanded velocities.
    #[must_use]
    pub fn velocities(&self) -> [f32; N] {
        self.qd
    }

    /// Moves the joints (test set-up).
    pub fn set_positions(&mut self, q: [f32; N]) {
        self.q = q;
    }
}

impl<const N: usize> TrueJoints<N> for Plant<N> {
    fn true_positions(&self) -> [f32; N] {
        self.q
    }
    fn command(&mut self, velocities: &[f32; N]) {
        self.qd = *velocities;
    }
    fn step(&mut self) {
        self.advance();
    }
    fn place(&mut self, q: [f32; N]) {
        self.q = q;
    }
}

impl<const N: usize> JointIo<N> for Plant<N> {
    /// Never fails: a NaN position (what tests inject) is reported as it is, and the
    /// controller faults on it.
    fn read_positions(&mut self) -> Result<[f32; N], JointError> {
        Ok(self.q)
    }
    fn command_velocities(&mut self, velocities: &[f32; N]) -> Result<(), JointError> {
        self.qd = *velocities;
        Ok(())
    }
}
