//! The firmware image for QEMU's `mps2-an386`: `cargo xtask firmware` builds it,
//! `cargo xtask qemu` boots it with UART0 on a pseudo-terminal.
#![no_std]
#![no_main]

#[cortex_m_rt::entry]
fn main() -> ! {
    chasles_firmware::board::qemu::run()
}
