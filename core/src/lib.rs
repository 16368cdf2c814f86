//! # chasles-core
//!
//! Product-of-exponentials kinematics for serial arms, `no_std` and heap-free, generic
//! over `f32` (microcontrollers) and `f64` (host) with sizes fixed at compile time.
//!
//! ```text
//!   so3 ── pose ── spatial (Twist, Wrench) ── twist (exp, log, screws)
//!                          │
//!                dh ── chain ── kinematics (FK, J^s, J^b, world-aligned, analytic)
//!                          ├── manipulability (SVD, σ_min, Yoshikawa)
//!                          ├── statics (τ = Jᵀ F)
//!                          ├── dynamics (RNEA, g(q), M(q), forward dynamics)
//!                          ├── ik (numeric, closed form, Paden–Kahan subproblems)
//!                          ├── coupling (mimic joints: FK, J, IK, dynamics in N coordinates)
//!                          ├── control (resolved rate, jog, DLS, limits)
//!                          └── path, trajectory (straight lines, jerk-limited profiles)
//! ```
//!
//! ## Public API
//!
//! | name | what it is |
//! |---|---|
//! | [`Chain`], [`ChainBuilder`], [`ChainError`] | a validated serial chain of N one-DoF joints (unit space screws at home, `g_st(0)`, limits); its builder from link frames; why a chain is invalid |
//! | [`JointKind`], [`JointLimits`] | revolute (unit `ω`, any pitch) or prismatic; one joint's position, velocity, acceleration and jerk limits |
//! | [`Kinematics`], [`ReferenceFrame`], [`AnalyticJacobianError`], [`wrap_angle`] | the pose, `J^s` and `J^b` at one `q` (one pass); the frame of a twist or Jacobian (`Space`, `Body`, `WorldAligned`); why the ZYZ analytic Jacobian does not exist; an angle into `(−π, π]` |
//! | [`Pose`], [`PoseError`] | a rigid transform `g = (R, p)`, child to parent; `act`/`act_inv` carry twists and wrenches; why a matrix is not one |
//! | [`Twist`], [`Wrench`], [`Spatial`] | `(v, ω)` and `(f, τ)` as distinct types; the sealed trait of what a pose carries between frames |
//! | [`ScrewMotion`], [`Pitch`] | a screw motion (axis, point, pitch, magnitude), to and from a twist |
//! | [`chain_from_dh`], [`DhConvention`], [`DhRow`] | standard or modified DH tables to a chain |
//! | [`Manipulability`], [`SingularValues`], [`singular_values`], [`Task`] | manipulability measures (`Manipulability::of`), singular values, and the rows a rank test is about |
//! | [`DynamicChain`], [`LinkInertia`], [`MassMatrix`], [`DynamicsError`], [`InertiaError`] | RNEA, `g(q)`, CRBA and forward dynamics; one body's inertia; why a model or a body is not physical |
//! | [`AnalyticIk`], [`AnalyticSolutions`], [`solve_analytic`] | closed-form IK, all solutions, of the 6R families |
//! | [`solve_numeric`], [`NumericConfig`], [`NumericSolution`], [`IkError`] | box-constrained Levenberg–Marquardt IK with restarts, its settings and result; why IK cannot answer |
//! | [`solve_weighted`], [`IkGoal`] | the same solver for partial goals: per-axis weights, position only, a tool axis along a direction |
//! | [`IkModel`], [`solve_numeric_on`], [`solve_weighted_on`] | what the numeric solvers need of a model (a chain, a coupled chain, a host's run-time-sized one); both solvers on any model |
//! | [`Coupling`], [`JointSource`], [`JointDrive`], [`CoupledChain`], [`CoupledDynamics`], [`CouplingError`] | mimic joints: `M` joints moved by `N` independent coordinates (`q = k x + b`); FK, Jacobians, IK and dynamics in the coordinates; why a coupling is invalid |
//! | [`ControlError`] | why a control law returned no command; the laws ([`control::pose_law`] by [`control::PoseLaw`], [`control::jog`], [`control::joint_p`]) and their [`control::VelocityCommand`] are in [`control`] |
//! | [`JointTrajectory`], [`Profile`], [`AxisLimits`], [`AxisState`], [`MoveTime`], [`TrajectoryError`] | synchronised jerk-limited joint moves; one axis' time-optimal profile, limits and state; the time into a move, advanced a period at a time without drift; why a move cannot be planned |
//! | [`velocity_step`], [`braking_speed`], [`braking_speed_decelerating`], [`stopping_distance`] | one period of a jerk-limited velocity ramp; the fastest speed that still stops in a distance, from zero acceleration or crediting a deceleration under way; a stop's distance |
//! | [`Real`], [`Vec3`], [`Mat3`], [`Mat4`], [`Mat6`], [`Jacobian`], [`Joints`] | the scalar (`f32`, `f64`) and the fixed-size matrices |
//! | [`robots`], [`path`], [`so3`], [`twist`], [`statics`] | the example arms; straight-line paths; SO(3) and se(3) maps; `τ = Jᵀ F` |
//!
//! Errors: each enum is defined in the module whose operations return it
//! ([`ChainError`] in [`chain`], [`PoseError`] in [`pose`], [`IkError`] in [`ik`], …) and
//! re-exported here; each is `Copy`, has a variant per cause and carries no strings.
//!
//! The example arms of the tests, benchmarks and the firmware's built-in model (UR5,
//! PUMA-560, Panda, a 5-DoF arm, planar 2R, the notes' SCARA) are in [`robots`].
//!
//! Conventions (the crate's contract):
//! - `g_st(θ)` maps tool coordinates to base coordinates; radians and metres.
//! - Twists are **linear first**, `ξ = (v, ω)`; wrenches `F = (f, τ)`.
//! - A revolute joint about unit `ω` through `q` has `ξ = (−ω × q, ω)`; a prismatic joint
//!   along unit `v` has `ξ = (v, 0)`.
//! - `g_st(θ) = e^{ξ̂₁θ₁} ⋯ e^{ξ̂ₙθₙ} g_st(0)`; `V^s = J^s θ̇`, `V^b = J^b θ̇`,
//!   `J^s = Ad_{g_st} J^b`.
//!
//! ## Example: a planar 2R arm
//!
//! ```
//! use chasles_core::{Chain, Pose, twist, Joints, Task, Vec3};
//!
//! // Two revolute joints about z, at x = 0 and x = 1; the tool at x = 2.
//! let z = Vec3::z();
//! let chain = Chain::<f64, 2>::new(
//!     [twist::revolute(&z, &Vec3::zeros()), twist::revolute(&z, &Vec3::x())],
//!     Pose::from_translation(Vec3::new(2.0, 0.0, 0.0)),
//! )?;
//! let q = Joints::<f64, 2>::new(0.3, 0.5);
//! let k = chain.kinematics(&q);
//! // Closed form: x = cos θ₁ + cos(θ₁ + θ₂).
//! let x = 0.3f64.cos() + 0.8f64.cos();
//! assert!((k.pose.translation.x - x).abs() < 1e-12);
//! // J^s = Ad_g J^b.
//! let err = (k.pose.adjoint() * k.jacobian_body - k.jacobian_space).amax();
//! assert!(err < 1e-12);
//! // At θ₂ = 0 the arm is stretched out: the tool point cannot move radially.
//! assert!(chain.is_singular(&Joints::<f64, 2>::new(0.3, 0.0), Task::Position, 1e-9));
//! assert!(!chain.is_singular(&q, Task::Position, 1e-9));
//! # Ok::<(), chasles_core::ChainError>(())
//! ```
#![no_std]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod chain;
pub mod control;
pub mod coupling;
pub mod dh;
pub mod dynamics;
pub mod ik;
pub mod kinematics;
pub mod manipulability;
pub mod path;
pub mod pose;
mod rng;
pub mod robots;
pub mod scalar;
pub mod so3;
pub mod spatial;
pub mod statics;
pub mod trajectory;
pub mod twist;

pub use chain::{Chain, ChainBuilder, ChainError, JointKind, JointLimits};
pub use control::ControlError;
pub use coupling::{
    CoupledChain, CoupledDynamics, Coupling, CouplingError, JointDrive, JointSource,
};
pub use dh::{chain_from_dh, DhConvention, DhRow};
pub use dynamics::{DynamicChain, DynamicsError, InertiaError, LinkInertia, MassMatrix};
pub use ik::{
    solve_analytic, solve_numeric, solve_numeric_on, solve_weighted, solve_weighted_on, AnalyticIk,
    AnalyticSolutions, IkError, IkGoal, IkModel, NumericConfig, NumericSolution,
};
pub use kinematics::{wrap_angle, AnalyticJacobianError, Kinematics, ReferenceFrame};
pub use manipulability::{singular_values, Manipulability, SingularValues, Task};
pub use pose::{Pose, PoseError};
pub use scalar::{Jacobian, Joints, Mat3, Mat4, Mat6, Real, Vec3};
pub use spatial::{Spatial, Twist, Wrench};
pub use trajectory::{
    braking_speed, braking_speed_decelerating, stopping_distance, velocity_step, AxisLimits,
    AxisState, JointTrajectory, MoveTime, Profile, TrajectoryError,
};
pub use twist::{Pitch, ScrewMotion};

/// Re-export of the linear-algebra crate the core's types come from.
pub use nalgebra;
