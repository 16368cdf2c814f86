//! The QEMU tests' skip rule, decided where libtest can report it: without a QEMU image
//! (`CHASLES_QEMU_ELF` unset) the QEMU tests are compiled `#[ignore]`d — listed as
//! ignored, never as passed — except in CI (`CI=true`), where they stay in and fail
//! for want of the image. `cargo xtask test` and `cargo xtask robustness` build the
//! image and set the variable.

fn main() {
    println!("cargo:rerun-if-env-changed=CHASLES_QEMU_ELF");
    println!("cargo:rerun-if-env-changed=CI");
    println!("cargo:rustc-check-cfg=cfg(chasles_no_qemu)");
    let image = std::env::var_os("CHASLES_QEMU_ELF").is_some_and(|v| !v.is_empty());
    let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
    if !image && !ci {
        println!("cargo:rustc-cfg=chasles_no_qemu");
    }
}
