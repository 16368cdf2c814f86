//! The Cortex-M firmware image under QEMU (`mps2-an386`), over UART0 on a
//! pseudo-terminal: the same scenarios as on the simulator. The image comes from
//! `CHASLES_QEMU_ELF`, which `cargo xtask test` sets after building it; without it the
//! tests are ignored (reported as skipped, never as passed) — except in CI
//! (`CI=true`), where they fail.

use chasles_tests::board::{qemu_image, Board};
use chasles_tests::scenarios;

fn qemu() -> Board {
    Board::qemu(&qemu_image())
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_connects_and_identifies() {
    scenarios::connect_and_identify(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_takes_a_model_and_reaches_a_pose() {
    scenarios::upload_model_then_move_to_pose(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_survives_a_garbage_burst_mid_move() {
    scenarios::garbage_burst_mid_move(&qemu());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_stops_the_arm_when_the_port_closes_mid_move() {
    scenarios::closing_the_port_mid_move_stops_the_arm(&qemu());
}
