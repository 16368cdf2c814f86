//! End-to-end test helpers.
pub mod cli_harness;
pub mod board;
pub mod scenarios;
