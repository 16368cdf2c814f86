//! The simulator's physical arm: what the firmware drives when the simulator models
//! mass, gravity and real drives rather than an ideal integrator.
//!
//! The arm is one rigid-body system; each joint is moved by one [`Actuator`], the
//! model of its drive (a bus servo with its own position loop, a stepper, a
//! current-controlled motor). Every sub-step the arm asks each actuator for the torque
//! it applies at the joint's true state, then integrates the dynamics.

pub mod feetech_bus;
pub mod feetech_servo;
pub mod stepper_motor;

/// A joint's drive, seen from the joint: the generalised force it applies.
pub trait Actuator {
    /// The torque (N·m; N for a prismatic joint) the drive applies to its joint over
    /// the next sub-step of `dt` seconds, the joint being at true position `q` and
    /// velocity `qd` (joint units). Called once per sub-step, in time order.
    fn torque(&mut self, q: f64, qd: f64, dt: f64) -> f64;
}

pub mod arm;
pub mod servo_arm;
pub mod stepper_arm;
pub mod torque;
pub mod torque_arm;

pub use arm::Arm;
pub use servo_arm::ServoArm;
pub use stepper_arm::StepperArm;
pub use torque::TorqueDrive;
pub use torque_arm::TorqueArm;

/// What the plants' tests share.
#[cfg(test)]
pub(crate) mod test_arm {
    use chasles_core::{Chain, LinkInertia, Mat3, Vec3};

    /// One link of 0.3 kg, its centre 0.1 m out along x, on a joint about y at the
    /// base (limits ±2, 4 rad/s): horizontal at q = 0, 0.29 N·m of gravity there.
    pub(crate) fn one_link() -> (Chain<f64, 1>, LinkInertia<f64>) {
        let chain = Chain::new(
            [chasles_core::twist::revolute(
                &Vec3::new(0.0, 1.0, 0.0),
                &Vec3::zeros(),
            )],
            chasles_core::Pose::new(Mat3::identity(), Vec3::new(0.2, 0.0, 0.0)),
        )
        .unwrap()
        .with_limits([chasles_core::JointLimits::new(-2.0, 2.0, 4.0)])
        .unwrap();
        let link = LinkInertia::new(
            0.3,
            Vec3::new(0.1, 0.0, 0.0),
            Mat3::from_diagonal(&Vec3::new(1e-4, 1e-3, 1e-3)),
        )
        .unwrap();
        (chain, link)
    }
}
