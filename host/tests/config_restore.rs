//! `chasles config restore FILE` on files that cannot be restored: every violation is
//! listed at once, one line each naming the joint by its URDF name, the limit and both
//! values, and the run exits 2 before any device is asked anything; a file of another
//! format or with a syntax error is refused with one line naming why (and the line).

mod util;

use chasles_host::client::model_from_chain;
use chasles_host::config_file::{Backup, Source};
use chasles_host::text::JointNames;
use chasles_wire::{DeviceConfig, Gains, JointSetup, CONFIG_FORMAT};
use util::{ur5, TestCommand};

/// A backup of the UR5 with direct drives, its joints named by the URDF.
fn ur5_backup() -> Backup {
    let arm = chasles_host::urdf::load_chain(&ur5(), "base_link", "tool0").unwrap();
    let model = model_from_chain(&arm.chain).unwrap();
    let n = model.screws.len();
    let config = DeviceConfig {
        format: CONFIG_FORMAT,
        hard_limits: model.limits.clone(),
        model,
        inertias: heapless::Vec::new(),
        joints: heapless::Vec::from_slice(&vec![JointSetup::DIRECT; n]).unwrap(),
        gains: Gains {
            linear: 4.0,
            angular: 4.0,
            joint: 5.0,
            damping: 0.05,
            sigma_threshold: 0.05,
            deceleration: 10.0,
        },
    };
    Backup::new(
        &config,
        &JointNames::new(arm.joint_names),
        Source {
            board: "sim".into(),
            ..Source::default()
        },
    )
}

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let dir = chasles_testkit::cli::scratch(name);
    let f = dir.join("arm.toml");
    std::fs::write(&f, text).unwrap();
    f
}

fn restore(file: &std::path::Path) -> chasles_testkit::cli::Run {
    TestCommand::new(["config", "restore", file.to_str().unwrap()]).run()
}

#[test]
fn a_good_file_gets_as_far_as_the_device() {
    let f = write("restore-good", &ur5_backup().to_toml().unwrap());
    // No port: the file passed every check of its own.
    restore(&f).fails(2, &["no device port given"]);
}

#[test]
fn a_bad_file_lists_every_violation_and_exits_2() {
    let mut b = ur5_backup();
    b.joints[0].limits.upper = b.joints[0].hard.upper + 1.0;
    b.joints[2].hard.lower = 5.0;
    b.joints[2].hard.upper = 4.0;
    b.joints[4].drive.counts_per_unit = 0.0;
    b.joints[5].limits.jerk = f64::NAN;
    let f = write("restore-bad", &b.to_toml().unwrap());
    let r = restore(&f);
    let lines: Vec<&str> = r
        .stderr
        .lines()
        .filter(|l| l.starts_with("chasles: "))
        .collect();
    let want = [
        "shoulder_pan_joint: model upper limit 7.2831855 is above the hard upper limit 6.2831855",
        "elbow_joint: hard lower limit 5 is above its upper limit 4",
        "elbow_joint: model lower limit -6.2831855 is below the hard lower limit 5",
        "wrist_2_joint: drive counts_per_unit is 0",
        "wrist_3_joint: model jerk limit is NaN",
    ];
    for w in want {
        assert!(
            lines.iter().any(|l| l.contains(w)),
            "`{w}` not in {lines:#?}"
        );
    }
    let n = lines.len();
    assert!(n >= want.len(), "{lines:#?}");
    let e = r.fails(
        2,
        &["cannot be restored", "(listed above); nothing was written"],
    );
    assert!(e.contains(&format!("{n} violations")), "{e}");
}

#[test]
fn another_format_and_a_syntax_error_are_one_line_usage_errors() {
    let text = ur5_backup().to_toml().unwrap();
    let f = write("restore-format", &text.replace("format = 1", "format = 7"));
    TestCommand::new(["config", "restore", f.to_str().unwrap()]).assert_usage_error(&[
        "is not a configuration backup chasles can read",
        "configuration format 7; this chasles reads format 1",
    ]);
    let line = text.lines().position(|l| l.starts_with("board")).unwrap() + 1;
    let f = write(
        "restore-syntax",
        &text.replace("board = \"sim\"", "board = sim"),
    );
    TestCommand::new(["config", "restore", f.to_str().unwrap()])
        .assert_usage_error(&[&format!("line {line}:")]);
    TestCommand::new(["config", "restore", "/nonexistent/arm.toml"])
        .assert_usage_error(&["cannot read /nonexistent/arm.toml"]);
    // A factory reset asks for --yes before it connects.
    TestCommand::new(["config", "reset"]).assert_usage_error(&["--yes", "config backup"]);
}
