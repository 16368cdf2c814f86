//! `cargo xtask crosscheck`: `chasles fk`/`chasles ik` and `chasles dynamics` against
//! Pinocchio, an independent rigid-body library (its `rnea`, `computeGeneralizedGravity`,
//! `nonLinearEffects` and `crba`), on real robots' URDFs shipped by the
//! `example-robot-data` package (UR3/UR5/UR10, Franka Panda, xArm7, Kinova, Unitree Z1)
//! and on the bundled UR5; then all three on random URDF arms
//! (`tests/crosscheck/random_urdfs.py`: shapes no real robot has, written under
//! `target/crosscheck-random/`).
//!
//! Not part of `cargo xtask test`: it needs PyPI packages (about 200 MB). It installs
//! them with pip when they are missing.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::exec::{build_chasles_release, run};

/// `(URDF path below example-robot-data's robots/, base link, tip link)`.
const ROBOTS: &[(&str, &str, &str)] = &[
    ("ur_description/urdf/ur3_robot.urdf", "base_link", "tool0"),
    ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    (
        "ur_description/urdf/ur10_robot.urdf",
        "base_link",
        "ee_link",
    ),
    (
        "panda_description/urdf/panda.urdf",
        "panda_link0",
        "panda_link8",
    ),
    ("xarm_description/urdf/xarm7.urdf", "world", "link7"),
    ("z1_description/urdf/z1.urdf", "world", "link06"),
    (
        "kinova_description/robots/kinova.urdf",
        "base",
        "j2s6s200_end_effector",
    ),
];

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn robots_dir() -> Result<PathBuf, String> {
    let out = Command::new("python3")
        .args(["-c", "import sys; print(sys.prefix)"])
        .output()
        .map_err(|e| format!("python3: {e}"))?;
    let prefix = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let candidates = [
        Path::new(&prefix).join("share/example-robot-data/robots"),
        Path::new(&prefix).join(format!(
            "lib/python3.{}/site-packages/cmeel.prefix/share/example-robot-data/robots",
            python_minor()
        )),
    ];
    candidates
        .into_iter()
        .find(|p| p.is_dir())
        .ok_or_else(|| "example-robot-data's robots/ folder not found".to_string())
}

fn python_minor() -> String {
    Command::new("python3")
        .args(["-c", "import sys; print(sys.version_info.minor)"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// Runs the cross-check; fails if any robot disagrees beyond the script's tolerances.
pub fn crosscheck(root: &Path) -> Result<(), String> {
    if !python_has("pinocchio") || robots_dir().is_err() {
        let mut pip = Command::new("python3");
        pip.args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "pin",
            "example-robot-data",
        ]);
        run(pip, "installing pin and example-robot-data (pip)")?;
    }
    run(build_chasles_release(root), "building chasles")?;
    let exe = root.join("target/release/chasles");
    let script = root.join("tests/crosscheck/pinocchio_check.py");
    let dynamics = root.join("tests/crosscheck/pinocchio_dynamics.py");
    let robots = robots_dir()?;
    let mut cases: Vec<(PathBuf, &str, &str)> =
        vec![(root.join("host/data/ur5.urdf"), "base_link", "tool0")];
    cases.extend(ROBOTS.iter().map(|(p, b, t)| (robots.join(p), *b, *t)));
    let mut failed = Vec::new();
    for (urdf, base, tip) in cases {
        let mut c = Command::new("python3");
        c.arg(&script).arg(&exe).arg(&urdf).args([base, tip, "50"]);
        if run(c, &format!("pinocchio cross-check: {}", urdf.display())).is_err() {
            failed.push(urdf.display().to_string());
        }
        let mut c = Command::new("python3");
        c.arg(&dynamics)
            .arg(&exe)
            .arg(&urdf)
            .args([base, tip, "20"]);
        if run(
            c,
            &format!("pinocchio dynamics cross-check: {}", urdf.display()),
        )
        .is_err()
        {
            failed.push(format!("{} (dynamics)", urdf.display()));
        }
    }
    // Random arms, after the real robots: a fixed seed, so the same URDFs every run.
    let random = root.join("target/crosscheck-random");
    match std::fs::remove_dir_all(&random) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(format!("removing {}: {e}", random.display())),
    }
    let mut c = Command::new("python3");
    c.arg(root.join("tests/crosscheck/random_urdfs.py"))
        .arg(&exe)
        .arg(&random)
        .args(["40", "20"]);
    if run(c, "pinocchio cross-check: random URDFs").is_err() {
        failed.push(format!("random URDFs (see {})", random.display()));
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "disagreement with pinocchio on: {}",
            failed.join(", ")
        ))
    }
}
