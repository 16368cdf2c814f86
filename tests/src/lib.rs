//! End-to-end test helpers.
pub mod board;
pub mod cli_harness;
pub mod fault_scenarios;
pub mod scenarios;
