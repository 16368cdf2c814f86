//! # chasles-firmware
//!
//! A fixed-rate arm controller on [`chasles_core`]: the wire protocol served over a
//! byte link, modes with explicit transitions, a command watchdog, a latched e-stop,
//! validated commands and model uploads, telemetry — generic over three small traits
//! ([`hardware::JointIo`], [`hardware::TickSource`], [`hardware::ByteChannel`]) so that the loop knows no
//! board.
//!
//! ```text
//!   board (qemu | sim | your MCU)              controller (this crate, no_std, no heap)
//!   ┌──────────────────────────┐ tick()      ┌──────────────────────────────────────┐
//!   │ SysTick / ticker ────────┼────────────▶│ read joints ─▶ serve frames ─▶ safety │
//!   │ UART / pty    ◀──────────┼─ByteChannel─│ ─▶ chasles_core::control law ─▶ limits│
//!   │ drives / Plant ◀─────────┼─JointIo─────│ ─▶ command velocities ─▶ telemetry    │
//!   └──────────────────────────┘             └──────────────────────────────────────┘
//! ```
//!
//! Boards live in [`board`], one module each; they are the only code that names
//! registers or pseudo-terminals. See the crate README for building, running under
//! QEMU, and adding a real MCU board.
//!
//! ```
//! use chasles_firmware::{model, Config, Controller, Identity, Plant};
//! use chasles_firmware::hardware::{ByteChannel, TickSource};
//! use chasles_wire::{CostUnit, Mode};
//!
//! struct Silent;
//! impl ByteChannel for Silent {
//!     fn read(&mut self, _: &mut [u8]) -> usize { 0 }
//!     fn write(&mut self, b: &[u8]) -> usize { b.len() }
//! }
//! struct Clock(u32);
//! impl TickSource for Clock {
//!     fn now(&self) -> u32 { self.0 }
//!     fn step_cost(&self) -> u32 { 0 }
//! }
//!
//! let chain = model::ur5().expect("built-in model");
//! let id = Identity::new("doc", CostUnit::Nanoseconds);
//! let mut ctl = Controller::try_new(chain, Config::default(), id).expect("config");
//! let lim = chain.limits();
//! let mut plant = Plant::new(model::READY, lim.map(|l| l.lower), lim.map(|l| l.upper), 6.3, 1e-3);
//! for t in 0..10 {
//!     plant.advance();
//!     ctl.tick(&mut plant, &mut Silent, &Clock(t));
//! }
//! assert_eq!(ctl.mode(), Mode::Idle);
//! ```
#![no_std]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(
        clippy::indexing_slicing,
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic
    )
)]

#[cfg(any(test, feature = "sim"))]
extern crate std;

pub mod board;
pub mod calibration;
pub mod controller;
pub mod drivers;
pub mod hardware;
pub mod io;
pub mod model;
pub mod plant;
pub mod run;
pub mod storage;

pub use chasles_wire as wire;
pub use controller::{Config, ConfigError, Controller, Identity, Persist, REDUCED_SPEED};
pub use plant::Plant;
