//! End-to-end test helpers.
pub mod board;
pub mod browser;
pub mod cli_harness;
pub mod events;
pub mod fault_scenarios;
#[path = "../../core/tests/common/rng.rs"]
pub mod rng;
pub mod scenarios;
