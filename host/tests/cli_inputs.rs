//! The input files the offline commands read (`--urdf`, `--joint-limits`) and the
//! numbers in a URDF, through the binary: only regular files of at most 64 MiB are
//! read (a device, a FIFO or a directory is refused at once), every number the chain
//! uses must be finite as written, and an axis keeps its direction however large or
//! small its components. Each refusal is a usage error (exit code 2, one line), as a
//! missing file is.

mod util;

use std::path::{Path, PathBuf};
use std::time::Duration;

use util::{data, ur5, TestCommand};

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

/// `text` with `from` replaced by `to` (once), written to `dir/name`.
fn edited(dir: &Path, name: &str, text: &str, from: &str, to: &str) -> PathBuf {
    assert!(text.contains(from), "{from}");
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

#[test]
fn non_finite_urdf_numbers_are_refused_naming_where() {
    let d = scratch("nonfinite");
    let ur5_text = std::fs::read_to_string(ur5()).unwrap();
    // The UR5's first joint, as the file writes it.
    let limit = r#"<limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.15"/>"#;
    let cases = [
        (
            limit.to_owned(),
            limit.replace(r#"upper="6.283185307179586""#, r#"upper="1e309""#),
            r#"<limit upper="1e309">"#,
        ),
        (
            limit.to_owned(),
            limit.replace(r#"lower="-6.283185307179586""#, r#"lower="-inf""#),
            r#"<limit lower="-inf">"#,
        ),
        (
            limit.to_owned(),
            limit.replace(r#"velocity="3.15""#, r#"velocity="2e308""#),
            r#"<limit velocity="2e308">"#,
        ),
    ];
    for (i, (from, to, needle)) in cases.iter().enumerate() {
        let p = edited(&d, &format!("bad{i}.urdf"), &ur5_text, from, to);
        fk(&p).assert_usage_error(&["joint `shoulder_pan_joint` has a non-finite number", needle]);
    }
    // An origin, in a URDF 1.2 file (where a bound left out reads as infinite, and
    // still means no bound).
    let text = std::fs::read_to_string(data("planar_2r.urdf")).unwrap();
    let v12 = text.replacen("<robot ", r#"<robot version="1.2" "#, 1);
    let p = edited(
        &d,
        "origin.urdf",
        &v12,
        r#"xyz="1 0 0""#,
        r#"xyz="1e400 0 0""#,
    );
    TestCommand::fk(&p, "base", "tool", &[0.0, 0.0], &[])
        .within(QUICK)
        .assert_usage_error(&["joint `", r#"<origin xyz="1e400 0 0">"#]);
    // An inertial's mass, for dynamics.
    let inertial = std::fs::read_to_string(data("planar_2r_inertial.urdf")).unwrap();
    let p = edited(
        &d,
        "mass.urdf",
        &inertial,
        r#"<mass value="1.0"/>"#,
        r#"<mass value="1e309"/>"#,
    );
    TestCommand::offline("dynamics", &p, "base", "tool", ["--q=0,0"])
        .within(QUICK)
        .assert_usage_error(&[
            "link `link2` has a non-finite number in its <inertial>",
            r#"<mass value="1e309">"#,
        ]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn huge_axes_keep_their_direction() {
    let d = scratch("axes");
    let text = std::fs::read_to_string(data("planar_2r.urdf")).unwrap();
    assert_eq!(text.matches(r#"<axis xyz="0 0 1"/>"#).count(), 2);
    let fk_json = |p: &Path| {
        TestCommand::fk(p, "base", "tool", &[0.3, -0.7], &["--json"])
            .within(QUICK)
            .json()
    };
    let plain = fk_json(&data("planar_2r.urdf"));
    for (i, axis) in ["0 0 1e300", "0 0 1.7976931348623157e308", "0 0 1e-320"]
        .iter()
        .enumerate()
    {
        let p = edited(
            &d,
            &format!("axis{i}.urdf"),
            &text,
            r#"<axis xyz="0 0 1"/>"#,
            &format!(r#"<axis xyz="{axis}"/>"#),
        );
        assert_eq!(fk_json(&p)["pose"], plain["pose"], "axis {axis}");
    }
    // Two huge components: the direction (1, 1, 0) / sqrt 2, as written small.
    let a = edited(
        &d,
        "diag_huge.urdf",
        &text,
        r#"<axis xyz="0 0 1"/>"#,
        r#"<axis xyz="1e200 1e200 0"/>"#,
    );
    let b = edited(
        &d,
        "diag.urdf",
        &text,
        r#"<axis xyz="0 0 1"/>"#,
        r#"<axis xyz="1 1 0"/>"#,
    );
    assert_eq!(fk_json(&a)["pose"], fk_json(&b)["pose"]);
    let z = edited(
        &d,
        "zero.urdf",
        &text,
        r#"<axis xyz="0 0 1"/>"#,
        r#"<axis xyz="0 0 0"/>"#,
    );
    TestCommand::fk(&z, "base", "tool", &[0.0, 0.0], &[])
        .assert_usage_error(&["has a zero axis", r#"<axis xyz="0 0 0">"#]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn xacro_svg_and_other_xml_are_named_not_read_as_empty_robots() {
    let d = scratch("not-urdf");
    let xacro = d.join("arm.urdf.xacro");
    std::fs::write(
        &xacro,
        r#"<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="$(find arm_description)/urdf/arm.xacro"/>
  <xacro:arm prefix=""/>
</robot>"#,
    )
    .unwrap();
    let shown = xacro.display().to_string();
    fk(&xacro).assert_usage_error(&[
        &format!("{shown} is a xacro file"),
        &format!("expand it first with `xacro {shown} > robot.urdf`"),
    ]);
    let svg = d.join("drawing.urdf");
    std::fs::write(
        &svg,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<!-- Created with Inkscape -->
<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"><rect width="5" height="5"/></svg>"#,
    )
    .unwrap();
    fk(&svg).assert_usage_error(&[
        &format!("{} is an SVG image, not a URDF", svg.display()),
        "give --urdf a URDF file",
    ]);
    let launch = d.join("bringup.launch");
    std::fs::write(&launch, "<launch><node pkg=\"x\" type=\"y\"/></launch>").unwrap();
    fk(&launch).assert_usage_error(&["root element <launch>, not a URDF (<robot>)"]);
    let empty = d.join("empty.urdf");
    std::fs::write(&empty, "<robot name=\"nothing\"></robot>").unwrap();
    fk(&empty).assert_usage_error(&["a <robot> without any <link>"]);
    let _ = std::fs::remove_dir_all(&d);
}
