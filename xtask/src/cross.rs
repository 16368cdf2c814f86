//! The `thumbv7em-none-eabihf` toolchain: rustup's target when it is installed, else
//! Debian's rustc with its library sources and `-Z build-std` (see shared TOOLCHAIN.md).
//! Everything that cross-compiles goes through [`Cross::cargo`], so there is one place
//! that knows how.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::setup;

/// The Cortex-M4F target triple.
pub const TARGET: &str = "thumbv7em-none-eabihf";

/// How the cross build is done.
pub enum Route {
    /// `rustup target add thumbv7em-none-eabihf` was done: plain cargo.
    Rustup,
    /// Debian's `rustc-web` + `rust-web-src` and `-Z build-std`.
    BuildStd { rustc: PathBuf },
}

/// A ready cross toolchain.
pub struct Cross {
    route: Route,
    root: PathBuf,
}

impl Cross {
    /// Finds (and, on Debian as root, installs) a working cross toolchain and the linker.
    pub fn detect(root: &Path) -> Result<Self, String> {
        if rustup_has_target() {
            setup::ensure(&[("ld.lld", "lld")])?;
            eprintln!("xtask: cross toolchain: rustup target {TARGET}");
            return Ok(Self {
                route: Route::Rustup,
                root: root.to_path_buf(),
            });
        }
        setup::ensure_packages(
            &["rustc-web", "rust-web-src", "libstd-rust-web-dev", "lld"],
            || debian_rustc().is_some() && Path::new("/usr/bin/ld.lld").exists(),
        )?;
        let rustc = debian_rustc().ok_or_else(|| {
            format!(
                "no {TARGET} toolchain: run `rustup target add {TARGET}`, or on Debian \
                 `apt-get install rustc-web rust-web-src libstd-rust-web-dev lld`"
            )
        })?;
        eprintln!(
            "xtask: cross toolchain: {} with -Z build-std (Debian route)",
            rustc.display()
        );
        Ok(Self {
            route: Route::BuildStd { rustc },
            root: root.to_path_buf(),
        })
    }

    /// The target directory of cross builds (kept apart from host builds).
    pub fn target_dir(&self) -> PathBuf {
        self.root.join("target").join("cross")
    }

    /// `cargo <sub> --target thumbv7em-none-eabihf ...` set up for this route, with the
    /// linker and cortex-m-rt's `link.x` passed here so host builds stay untouched.
    pub fn cargo(&self, sub: &str) -> Command {
        let mut c = crate::exec::cargo(&self.root);
        c.arg(sub).arg("--target").arg(TARGET);
        c.arg("--target-dir").arg(self.target_dir());
        let key = "CARGO_TARGET_THUMBV7EM_NONE_EABIHF";
        c.env(format!("{key}_LINKER"), "ld.lld");
        // Never leak the host's RUSTFLAGS into the cross build.
        c.env_remove("RUSTFLAGS");
        if let Route::BuildStd { rustc } = &self.route {
            c.env("RUSTC", rustc);
            c.env("RUSTC_BOOTSTRAP", "1");
            c.args(["-Z", "build-std=core,compiler_builtins"]);
            c.args(["-Z", "build-std-features=compiler-builtins-mem"]);
        }
        c
    }

    /// `cargo clippy` of the cross build with warnings denied: rustup's clippy for its
    /// target, or Debian's `clippy-driver` (package `rust-web-clippy`, installed here
    /// when missing) wrapping its rustc, as `cargo clippy` itself does. Callers add the
    /// package, features and targets.
    pub fn clippy(&self) -> Result<Command, String> {
        match &self.route {
            Route::Rustup => {
                let mut c = self.cargo("clippy");
                c.env(
                    "CLIPPY_ARGS",
                    "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__",
                );
                Ok(c)
            }
            Route::BuildStd { .. } => {
                let driver = Path::new("/usr/bin/clippy-driver");
                setup::ensure_packages(&["rust-web-clippy"], || driver.exists())?;
                let mut c = self.cargo("check");
                c.env("RUSTC_WORKSPACE_WRAPPER", driver);
                c.env(
                    "CLIPPY_ARGS",
                    "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__",
                );
                Ok(c)
            }
        }
    }

    /// A one-line description of the route, for reports.
    pub fn describe(&self) -> String {
        match &self.route {
            Route::Rustup => format!("rustup target {TARGET}"),
            Route::BuildStd { rustc } => format!("{} + -Z build-std", rustc.display()),
        }
    }
}

fn rustup_has_target() -> bool {
    Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .any(|l| l.trim() == TARGET)
        })
        .unwrap_or(false)
}

/// Debian's rustc, if installed (its sysroot has the library sources build-std needs).
fn debian_rustc() -> Option<PathBuf> {
    let p = PathBuf::from("/usr/bin/rustc");
    let src = Path::new("/usr/lib/rustlib/src/rust/library/core/Cargo.toml");
    (p.exists() && src.exists()).then_some(p)
}
