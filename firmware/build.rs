//! For the Cortex-M images only (feature `qemu` or `nucleo-f446re` on an ARM target):
//! put the board's memory map (`memory.x`, `memory-nucleo-f446re.x`) as `memory.x` on
//! the linker's search path and link the binaries with cortex-m-rt's `link.x`. Host
//! builds are untouched.

use std::path::PathBuf;

fn main() {
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=memory-nucleo-f446re.x");
    let qemu = std::env::var_os("CARGO_FEATURE_QEMU").is_some();
    let nucleo = std::env::var_os("CARGO_FEATURE_NUCLEO_F446RE").is_some();
    let arm = std::env::var("CARGO_CFG_TARGET_ARCH").is_ok_and(|a| a == "arm");
    if !((qemu || nucleo) && arm) {
        return;
    }
    let src = if nucleo {
        "memory-nucleo-f446re.x"
    } else {
        "memory.x"
    };
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::copy(src, out.join("memory.x")).expect("copy memory.x to OUT_DIR");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rustc-link-arg-bins=-Tlink.x");
}
