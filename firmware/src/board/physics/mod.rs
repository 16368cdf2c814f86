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
