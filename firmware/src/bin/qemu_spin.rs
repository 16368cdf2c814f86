//! The QEMU image whose loop spins instead of sleeping, for the `-icount` flood test
//! (`tests/tests/qemu_overrun.rs`): the normal firmware, except that it waits for an
//! interrupt by spinning on what the interrupt handlers change instead of `wfi`. Under `-icount shift=0` its
//! clock is then its instruction count (1 ns each), whatever the host's load: a
//! sleeping guest's clock follows the host's, and a host that wakes QEMU late would show
//! as late or missed ticks. Built beside `chasles-qemu` by `cargo xtask firmware`; never
//! flashed.
#![no_std]
#![no_main]

use chasles_firmware::board::qemu;

#[cortex_m_rt::entry]
fn main() -> ! {
    qemu::run_spinning()
}
