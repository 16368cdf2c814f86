//! The firmware image for ST's Nucleo-F446RE: `cargo xtask firmware --board
//! nucleo-f446re` builds it, `cargo xtask flash --board nucleo-f446re` flashes it.
#![no_std]
#![no_main]

#[cortex_m_rt::entry]
fn main() -> ! {
    chasles_firmware::board::nucleo_f446re::run()
}
