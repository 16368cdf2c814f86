//! The Cortex-M firmware image under QEMU (`mps2-an386`), over UART0 on a
//! pseudo-terminal: the same scenarios as on the simulator. The image comes from
//! `CHASLES_QEMU_ELF`, which `cargo xtask test` sets after building it; unset, the
//! tests skip — except in CI (`CI=true`), where that is a failure.

use chasles_tests::board::{qemu_image, Board};
use chasles_tests::scenarios;

fn qemu() -> Option<Board> {
    qemu_image().map(|elf| Board::qemu(&elf))
}

#[test]
fn qemu_connects_and_identifies() {
    if let Some(b) = qemu() {
        scenarios::connect_and_identify(&b);
    }
}

#[test]
fn qemu_takes_a_model_and_reaches_a_pose() {
    if let Some(b) = qemu() {
        scenarios::upload_model_then_move_to_pose(&b);
    }
}

#[test]
fn qemu_survives_a_garbage_burst_mid_move() {
    if let Some(b) = qemu() {
        scenarios::garbage_burst_mid_move(&b);
    }
}

#[test]
fn qemu_stops_the_arm_when_the_port_closes_mid_move() {
    if let Some(b) = qemu() {
        scenarios::closing_the_port_mid_move_stops_the_arm(&b);
    }
}
