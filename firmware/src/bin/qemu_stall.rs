//! The QEMU image with a stalling loop, for the receive-ring overrun test
//! (`tests/tests/qemu_overrun.rs`): the normal firmware, except that the loop stops for
//! 250 ms every 2000 ticks while the UART interrupt keeps filling the 1 KiB receive
//! ring. Built beside `chasles-qemu` by `cargo xtask firmware`; never flashed.
#![no_std]
#![no_main]

use chasles_firmware::board::qemu::{self, Stall};

#[cortex_m_rt::entry]
fn main() -> ! {
    qemu::run_stalling(Stall {
        every_ticks: 2000,
        ms: 250,
    })
}
