//! End-to-end test helpers.
pub mod cli_harness;
