//! The input files the offline commands read (`--urdf`, `--joint-limits`), through the
//! binary: only regular files of at most 64 MiB are read (a device, a FIFO or a
//! directory is refused at once). Each refusal is a usage error (exit code 2, one
//! line), as a missing file is.

mod util;

use std::path::{Path, PathBuf};
use std::time::Duration;

use util::{ur5, TestCommand};

/// Long enough for a loaded machine; a run that reads `/dev/zero` or waits on a FIFO
/// never finishes.
const QUICK: Duration = Duration::from_secs(20);

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("chasles-cli-inputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn mkfifo(path: &Path) {
    let st = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(st.success(), "mkfifo {}", path.display());
}

fn fk(urdf: &Path) -> TestCommand {
    TestCommand::fk(urdf, "base_link", "tool0", &[0.0; 6], &[])
        .within(QUICK)
        .memory_capped(1024)
}

#[test]
fn urdf_must_be_a_regular_file_of_at_most_64_mib() {
    let d = scratch("urdf");
    fk(Path::new("/dev/zero")).assert_usage_error(&[
        "cannot read URDF file /dev/zero",
        "a character device (only regular files are read)",
        "check the --urdf path",
    ]);
    let fifo = d.join("robot.urdf");
    mkfifo(&fifo);
    fk(&fifo).assert_usage_error(&[&fifo.display().to_string(), "a FIFO"]);
    fk(&d).assert_usage_error(&["a directory"]);
    // A sparse file over the cap: refused from its size, not read.
    let big = d.join("big.urdf");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(64 * 1024 * 1024 + 1)
        .unwrap();
    fk(&big).assert_usage_error(&[
        &big.display().to_string(),
        "larger than the 64 MiB limit for input files",
    ]);
    // dynamics and the dashboard's viewer read URDFs the same way.
    TestCommand::offline("dynamics", Path::new("/dev/zero"), "a", "b", ["--q=0"])
        .within(QUICK)
        .memory_capped(1024)
        .assert_usage_error(&["/dev/zero", "a character device"]);
    TestCommand::offline("dashboard", &fifo, "a", "b", ["--listen", "127.0.0.1:0"])
        .within(QUICK)
        .assert_usage_error(&["a FIFO"]);
    // A symbolic link to a regular file is read.
    let link = d.join("ur5.urdf");
    std::os::unix::fs::symlink(ur5(), &link).unwrap();
    fk(&link).stdout();
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn joint_limits_file_must_be_a_regular_file() {
    let d = scratch("limits");
    let fifo = d.join("joint_limits.yaml");
    mkfifo(&fifo);
    let plan = |file: &Path| {
        TestCommand::offline(
            "plan joints",
            &ur5(),
            "base_link",
            "tool0",
            [
                "--from=0,0,0,0,0,0",
                "--to=0.1,0,0,0,0,0",
                "--joint-limits",
                file.to_str().unwrap(),
            ],
        )
        .within(QUICK)
        .memory_capped(1024)
    };
    plan(Path::new("/dev/zero")).assert_usage_error(&["/dev/zero", "a character device"]);
    plan(&fifo).assert_usage_error(&[&fifo.display().to_string(), "a FIFO"]);
    let _ = std::fs::remove_dir_all(&d);
}
