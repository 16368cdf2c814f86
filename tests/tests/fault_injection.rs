//! Fault injection over a real pseudo-terminal, against the host simulator and against
//! the Cortex-M image under QEMU: the same scenarios (`chasles_tests::fault_scenarios`)
//! on both. The QEMU image comes from `CHASLES_QEMU_ELF` (`cargo xtask test` and `cargo
//! xtask robustness` build it and set it); without it the QEMU tests are ignored —
//! reported as skipped, never as passed — except in CI (`CI=true`), where they fail.
//!
//! Measured figures are printed as lines starting with `figure:` (`cargo test -p
//! chasles-tests --test fault_injection -- --show-output`), which `cargo xtask
//! robustness` collects into `docs/robustness.md`.

use std::path::Path;

use chasles_tests::board::{qemu_image, Board};
use chasles_tests::fault_scenarios as s;

fn sim() -> Board {
    Board::sim(Path::new(env!("CARGO_BIN_EXE_firmware-sim")))
}

fn qemu() -> Board {
    Board::qemu(&qemu_image())
}

// ----- the host simulator -----

#[test]
fn link_loss_port_closed_mid_move_stops_within_the_bound() {
    s::link_loss_port_closed(&sim());
}

#[test]
fn link_loss_bytes_stopped_mid_move_stops_within_the_bound() {
    s::link_loss_bytes_stopped(&sim());
}

#[test]
fn garbage_flood_interleaved_with_requests_loses_no_valid_request() {
    s::garbage_flood(&sim());
}

#[test]
fn truncated_and_mangled_frames_at_every_position_are_counted_never_executed() {
    s::truncated_and_mangled(&sim());
}

#[test]
fn duplicated_and_reordered_sequence_numbers_are_echoed_as_sent() {
    s::sequence_numbers(&sim());
}

#[test]
fn invalid_models_are_refused_with_their_reason_and_change_nothing() {
    s::invalid_models(&sim());
}

#[test]
fn commands_outside_limits_are_refused_with_their_reason_and_change_nothing() {
    s::commands_outside_limits(&sim());
}

#[test]
fn estop_latches_in_every_mode_until_cleared_and_survives_reconnect() {
    s::estop_every_mode(&sim());
}

// ----- the same on the Cortex-M image under QEMU -----

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_link_loss_port_closed_mid_move_stops_within_the_bound() {
    s::link_loss_port_closed(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_link_loss_bytes_stopped_mid_move_stops_within_the_bound() {
    s::link_loss_bytes_stopped(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_garbage_flood_interleaved_with_requests_loses_no_valid_request() {
    s::garbage_flood(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_truncated_and_mangled_frames_are_counted_never_executed() {
    s::truncated_and_mangled(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_duplicated_and_reordered_sequence_numbers_are_echoed_as_sent() {
    s::sequence_numbers(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_invalid_models_are_refused_with_their_reason_and_change_nothing() {
    s::invalid_models(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_commands_outside_limits_are_refused_with_their_reason_and_change_nothing() {
    s::commands_outside_limits(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_estop_latches_in_every_mode_until_cleared() {
    s::estop_every_mode(&qemu());
}
