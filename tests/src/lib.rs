//! End-to-end test helpers.
pub mod board;
pub mod browser;
pub mod cli_harness;
pub mod events;
pub mod fault_scenarios;
pub mod recording;
pub use chasles_testkit::rng;
pub mod scenarios;
