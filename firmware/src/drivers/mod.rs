//! Joint drives, generic over `embedded-hal` 1.0 and `embedded-io`, each a
//! [`JointIo`](crate::hardware::JointIo) the controller runs unchanged:
//!
//! - [`stepper`]: step/dir stepper drives (AR4-, Moveo-, Thor-class arms). A step
//!   generator with a phase accumulator per axis, run from a fast timer interrupt over
//!   `OutputPin`s; position is the integrated step count, optionally checked against a
//!   quadrature encoder ([`stepper::QuadratureCounter`]).
//! - [`feetech`]: Feetech STS/SCS serial bus servos (SO-100/SO-101 arms): sync-write of
//!   goal positions and sync-read of present positions over a half-duplex UART.
//!
//! Both are tested on the host against fakes of the traits (`firmware/tests/drivers_*`).

pub mod feetech;
pub mod stepper;
