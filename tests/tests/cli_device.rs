//! End-to-end tests of the `chasles` device subcommands: the real binary against the
//! host simulator (and the QEMU image when `CHASLES_QEMU_ELF` is set) over a
//! pseudo-terminal, asserting on JSON output and exit codes; and the failure paths —
//! no such port, a port nobody answers on, a device of another protocol version, a
//! device that resets mid-session, bad arguments. Nothing may panic.

use std::time::Duration;

use chasles_tests::cli_harness::{
    bare_pty, numbers, scratch, start_qemu, start_sim, ur5_urdf, Chasles, FakeDevice,
};
use serde_json::Value;

/// Every subcommand, as typed after `chasles`.
const SUBCOMMANDS: &[&[&str]] = &[
    &["ports"],
    &["info"],
    &["state"],
    &["model"],
    &["model", "upload"],
    &["model", "show"],
    &["move"],
    &["move", "joints"],
    &["move", "pose"],
    &["jog"],
    &["stream"],
    &["teleop"],
    &["stop"],
    &["estop"],
    &["clear"],
    &["gains"],
    &["record"],
    &["sim"],
    &["serve"],
    &["completions"],
    &["man"],
    &["demo"],
    &["fk"],
    &["ik"],
    &["plan"],
    &["plan", "joints"],
    &["plan", "pose"],
    &["urdf"],
    &["urdf", "show"],
    &["config"],
    &["config", "show"],
    &["config", "set"],
    &["config", "save"],
    &["config", "backup"],
    &["config", "restore"],
    &["config", "reset"],
    &["calibrate"],
    &["home"],
];

#[test]
fn every_subcommand_has_help() {
    for sub in SUBCOMMANDS {
        let mut args: Vec<&str> = sub.to_vec();
        args.push("--help");
        let out = Chasles::new(&args).run().ok();
        assert!(out.contains("Usage: chasles"), "{sub:?}: {out}");
        // Each ends with an example of itself.
        let example = format!("\n  chasles {}", sub.join(" "));
        assert!(
            out.contains("Example") && out.contains(&example),
            "{sub:?} has no example: {out}"
        );
        if !matches!(
            sub[0],
            "ports"
                | "sim"
                | "demo"
                | "fk"
                | "ik"
                | "model"
                | "move"
                | "plan"
                | "completions"
                | "man"
                | "urdf"
                | "config"
                // Two devices: --leader and --follower.
                | "teleop"
        ) {
            assert!(out.contains("--port"), "{sub:?} has no --port: {out}");
        }
    }
}

#[test]
fn usage_errors_exit_2() {
    // No port at all.
    Chasles::new(["info"])
        .run()
        .fails(2, &["no device port given", "CHASLES_PORT"]);
    let p = "/dev/null-not-used";
    for (args, needle) in [
        (vec!["move", "joints", "0", "abc"], "not a number"),
        (
            vec!["move", "pose", "--xyz", "1,2", "--rpy", "0,0,0"],
            "--xyz has 2 values",
        ),
        (
            vec![
                "move", "pose", "--xyz", "1,2,3", "--rpy", "0,0,0", "--tol", "0,1",
            ],
            "--tol",
        ),
        (
            vec!["jog", "--twist", "1,2", "--for", "1"],
            "--twist has 2 values",
        ),
        (vec!["jog", "--twist", "0,0,0,0,0,0", "--for=-1"], "--for"),
        (
            vec!["record", "--seconds", "0", "--csv", "x.csv"],
            "--seconds",
        ),
        (
            vec![
                "record",
                "--seconds",
                "1",
                "--csv",
                "x.csv",
                "--plot",
                "x.jpg",
            ],
            ".svg nor .png",
        ),
        (vec!["state", "--watch", "--interval", "0"], "--interval"),
        (vec!["gains", "--linear", "nan"], "--linear"),
        (vec!["frobnicate"], "frobnicate"),
        (vec!["move", "joints"], "required"),
        (vec!["jog", "--twist", "0,0,0,0,0,0"], "--for"),
    ] {
        let mut a = args.clone();
        a.extend(["--port", p]);
        let line = Chasles::new(&a).run().fails(2, &[needle]);
        assert!(line.contains("; "), "no hint: {line}");
    }
}

#[test]
fn device_options_go_before_the_subcommand_too() {
    // Taken as the subcommand's own (a device failure, not a usage error).
    Chasles::new(["--port", "/dev/chasles-no-such-port", "info"])
        .run()
        .fails(1, &["/dev/chasles-no-such-port", "no such port"]);
    Chasles::new([
        "--port=/dev/chasles-no-such-port",
        "--reply-timeout",
        "50",
        "--json",
        "model",
        "show",
    ])
    .run()
    .fails(1, &["no such port"]);
    // Checked by the subcommand as if given after it.
    Chasles::new(["--reply-timeout", "0", "--port", "/dev/x", "state"])
        .run()
        .fails(2, &["--reply-timeout is 0"]);
}

/// Every retry must go out within the protocol's retry window (a later copy could run
/// a `ClearFault` again after the device forgot the first one): a reply timeout and a
/// retry count whose last retry would be later are a usage error, before any port is
/// opened.
#[test]
fn retries_past_the_retry_window_are_a_usage_error() {
    let line = Chasles::new(["clear", "--reply-timeout", "1100", "--port", "/dev/x"])
        .run()
        .fails(
            2,
            &[
                "--reply-timeout 1100 with --retries 2",
                "2200 ms after the first copy",
                "1500 ms retry window",
                "--retries 1 or fewer",
                "at most 749 ms",
            ],
        );
    println!("figure: {line}");
    Chasles::new([
        "--retries",
        "3",
        "--reply-timeout",
        "500",
        "--port",
        "/dev/x",
        "state",
    ])
    .run()
    .fails(2, &["--reply-timeout 500 with --retries 3"]);
    // Within the window: on to the port (which does not exist).
    for args in [
        ["--reply-timeout", "1100", "--retries", "1"],
        ["--reply-timeout", "2000", "--retries", "0"],
        ["--reply-timeout", "700", "--retries", "2"],
    ] {
        Chasles::new(
            ["clear"]
                .into_iter()
                .chain(args)
                .chain(["--port", "/dev/chasles-no-such-port"]),
        )
        .run()
        .fails(1, &["no such port"]);
    }
}

#[test]
fn completions_and_the_man_page_are_generated() {
    let bash = Chasles::new(["completions", "bash"]).run().ok();
    assert!(
        bash.contains("complete") && bash.contains("chasles"),
        "{bash}"
    );
    for shell in ["zsh", "fish"] {
        assert!(Chasles::new(["completions", shell])
            .run()
            .ok()
            .contains("estop"));
    }
    Chasles::new(["completions", "tcsh"])
        .run()
        .fails(2, &["tcsh"]);
    let man = Chasles::new(["man"]).run().ok();
    assert!(man.contains(".TH chasles"), "{man}");
    assert!(man.contains("estop"), "the man page lists the subcommands");
}

#[test]
fn no_such_port_is_a_device_failure() {
    let line = Chasles::on("/dev/chasles-no-such-port", &["info"])
        .run()
        .fails(1, &["/dev/chasles-no-such-port", "no such port"]);
    assert!(line.contains("chasles ports"), "{line}");
}

#[test]
fn sim_without_an_emulator_says_what_is_missing() {
    Chasles::new(["sim", "--host"])
        .env("CHASLES_SIM", "/nonexistent/chasles-sim")
        .run()
        .fails(1, &["chasles-sim", "was not found", "cargo build"]);
    Chasles::new(["sim", "--qemu"])
        .env("CHASLES_QEMU_ELF", "/nonexistent/chasles-qemu")
        .run()
        .fails(1, &["cannot run the QEMU image", "not built"]);
}

#[test]
fn a_port_nobody_answers_times_out_clearly() {
    let (_master, path) = bare_pty();
    let r = Chasles::on(&path, &["state", "--connect-timeout", "0.6"]).run();
    assert!(r.elapsed < Duration::from_secs(5), "took {:?}", r.elapsed);
    r.fails(1, &["no answer from", &path, "pings over"]);
}

#[test]
fn a_device_of_another_protocol_version_is_named() {
    let dev = FakeDevice::start(99);
    Chasles::on(dev.path(), &["info", "--json"]).run().fails(
        1,
        &[
            "protocol version mismatch",
            "version 99",
            "fake-firmware 0.0.1",
        ],
    );
}

#[test]
fn estop_is_the_first_frame_and_works_on_another_protocol_version() {
    let dev = FakeDevice::start(99);
    let r = Chasles::on(dev.path(), &["estop"]).run();
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains("e-stop acknowledged in"), "{}", r.stdout);
    assert!(r.stdout.contains("version 99"), "{}", r.stdout);
    let got = dev.received();
    assert_eq!(got.first().map(String::as_str), Some("EStop"), "{got:?}");
}

fn ok_json(port: &str, args: &[&str]) -> Value {
    Chasles::on(port, args).run().json()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// The whole device session, on one emulator: every device subcommand at least once.
fn session(port: &str, board: &str) {
    // info
    let info = ok_json(port, &["info", "--json"]);
    assert_eq!(info["board"], board);
    assert_eq!(info["protocol_version"], info["host_protocol_version"]);
    assert_eq!(info["dof"], 6);

    // model upload (URDF -> POE, validated, uploaded, read back) and show
    let urdf = ur5_urdf();
    let up = ok_json(
        port,
        &[
            "model",
            "upload",
            "--urdf",
            urdf.to_str().unwrap(),
            "--base",
            "base_link",
            "--tip",
            "tool0",
            "--json",
        ],
    );
    assert_eq!(up["uploaded"], true);
    assert_eq!(up["readback_max_difference"], 0.0);
    // The bundled UR5 URDF has <inertial>s: the links' inertias went too.
    assert_eq!(up["inertias_sent"], true);
    assert!(up["total_mass"].as_f64().unwrap() > 10.0, "{up}");
    let m = ok_json(port, &["model", "show", "--json"]);
    assert_eq!(m["screws"].as_array().unwrap().len(), 6);
    assert_eq!(numbers(&m["screws"][0]), [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    assert!(close(
        m["limits"][0]["velocity"].as_f64().unwrap(),
        3.15,
        1e-6
    ));
    assert!(Chasles::on(port, &["model", "show"])
        .run()
        .ok()
        .contains("6 joints"));

    // state
    let s = ok_json(port, &["state", "--json"]);
    assert_eq!(numbers(&s["positions"]).len(), 6);
    assert!(s["mode"].is_string());
    assert_eq!(numbers(&s["tool"]["xyz"]).len(), 3);
    let text = Chasles::on(port, &["state"]).run().ok();
    assert!(
        text.contains("mode: ") && text.contains("q6") && text.contains("fault: none"),
        "{text}"
    );
    // The counters say what they count and since when; no Rust debug text.
    assert!(
        text.contains("device counters since boot (")
            && text.contains("frames received ")
            && text.contains("control ticks missed "),
        "{text}"
    );
    assert!(!text.contains("Some(") && !text.contains("None"), "{text}");

    // gains: show, change one, check the others stayed
    let g = ok_json(port, &["gains", "--json"]);
    let g2 = ok_json(port, &["gains", "--linear", "3.5", "--json"]);
    assert_eq!(g2["linear"], 3.5);
    assert_eq!(g2["angular"], g["angular"]);
    assert_eq!(g2["changed"], true);
    Chasles::on(port, &["gains", "--linear", "-1"])
        .run()
        .fails(1, &["the device refused the gains", "out of range"]);
    ok_json(
        port,
        &[
            "gains",
            "--linear",
            g["linear"].as_f64().unwrap().to_string().as_str(),
            "--json",
        ],
    );

    // move joints: reached, close to the target
    let q = [0.2, -1.0, 1.2, -0.5, 1.0, 0.3];
    let mut args = vec!["move", "joints"];
    let qs: Vec<String> = q.iter().map(|x| x.to_string()).collect();
    args.extend(qs.iter().map(String::as_str));
    args.push("--json");
    let r = ok_json(port, &args);
    assert_eq!(r["reached"], true, "{r}");
    assert!(r["joint_error"].as_f64().unwrap() < 2e-3, "{r}");
    for (a, b) in numbers(&r["positions"]).iter().zip(q) {
        assert!(close(*a, b, 2e-3), "{r}");
    }

    // move pose: 5 cm from where the tool is, same orientation
    let xyz = numbers(&r["tool"]["xyz"]);
    let rpy = numbers(&r["tool"]["rpy"]);
    let target = format!("{},{},{}", xyz[0] + 0.05, xyz[1], xyz[2] - 0.03);
    let rpy_s = format!("{},{},{}", rpy[0], rpy[1], rpy[2]);
    let p = ok_json(
        port,
        &[
            "move",
            "pose",
            "--xyz",
            &target,
            "--rpy",
            &rpy_s,
            "--tol",
            "0.001,0.01",
            "--json",
        ],
    );
    assert_eq!(p["reached"], true, "{p}");
    assert!(p["position_error"].as_f64().unwrap() <= 1.5e-3, "{p}");
    assert!(p["orientation_error"].as_f64().unwrap() <= 0.015, "{p}");
    assert!(
        close(numbers(&p["tool"]["xyz"])[0], xyz[0] + 0.05, 2e-3),
        "{p}"
    );

    // move pose --position-only and --axis: solved on the host, a joint move.
    let here = numbers(&p["tool"]["xyz"]);
    let shifted = format!("{},{},{}", here[0], here[1] + 0.03, here[2]);
    let m = ok_json(
        port,
        &[
            "move",
            "pose",
            "--xyz",
            &shifted,
            "--position-only",
            "--json",
        ],
    );
    assert_eq!(m["reached"], true, "{m}");
    assert_eq!(m["kind"], "joints", "{m}");
    assert!(
        close(numbers(&m["tool"]["xyz"])[1], here[1] + 0.03, 2e-3),
        "{m}"
    );
    let z: Vec<f64> = (0..3)
        .map(|i| numbers(&p["tool"]["rotation"][i])[2])
        .collect();
    let axis = format!("{},{},{}", z[0], z[1], z[2]);
    let m = ok_json(
        port,
        &["move", "pose", "--xyz", &target, "--axis", &axis, "--json"],
    );
    assert_eq!(m["reached"], true, "{m}");
    for i in 0..3 {
        let zi = numbers(&m["tool"]["rotation"][i])[2];
        assert!(close(zi, z[i], 2e-3), "{m}");
    }

    // jog 0.5 s at 4 cm/s along base x: about 2 cm
    let j = ok_json(
        port,
        &[
            "jog",
            "--twist",
            "0.04,0,0,0,0,0",
            "--frame",
            "base",
            "--for",
            "0.5",
            "--json",
        ],
    );
    assert_eq!(j["status"], "Stopped", "{j}");
    let d = numbers(&j["displacement"]);
    assert!(d[0] > 0.012 && d[0] < 0.03, "{j}");
    assert!(d[1].abs() < 3e-3 && d[2].abs() < 3e-3, "{j}");

    // stop; estop latches and refuses moves; clear releases
    Chasles::on(port, &["stop"]).run().ok();
    let out = Chasles::on(port, &["estop"]).run().ok();
    assert!(
        out.contains("e-stop latched in ")
            && out
                .contains("mode: faulted, fault: e-stop latched (run `chasles clear` to release)"),
        "{out}"
    );
    assert!(!out.contains("Some(") && !out.contains("EStop"), "{out}");
    let text = Chasles::on(port, &["state"]).run().ok();
    assert!(
        text.contains("mode: faulted   fault: e-stop latched   flags: estop_latched"),
        "{text}"
    );
    let s = ok_json(port, &["state", "--json"]);
    assert_eq!(s["mode"], "Faulted");
    assert_eq!(s["fault"], "EStop");
    assert_eq!(s["fault_text"], "e-stop latched");
    assert!(s["flags"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f == "estop_latched"));
    let mut args = vec!["move", "joints"];
    args.extend(qs.iter().map(String::as_str));
    Chasles::on(port, &args).run().fails(
        1,
        &[
            "the device refused the joint move",
            "faulted",
            "chasles clear",
        ],
    );
    let cleared = Chasles::on(port, &["clear"]).run().ok();
    assert!(
        cleared.contains("cleared (e-stop latched); mode: idle"),
        "{cleared}"
    );
    assert_eq!(ok_json(port, &["state", "--json"])["mode"], "Idle");

    // a target outside the limits names the joint, its value and the limits (read
    // from the device's model), and says what to do; nothing moves
    let before = ok_json(port, &["state", "--json"]);
    let line = Chasles::on(port, &["move", "joints", "0", "0", "9", "0", "0", "0"])
        .run()
        .fails(
            1,
            &[
                "the target of q3, 9 rad, is outside its limits",
                "chasles model show",
            ],
        );
    let model = ok_json(port, &["model", "show", "--json"]);
    let upper = model["limits"][2]["upper"]
        .as_f64()
        .expect("q3's upper limit");
    assert!(
        line.contains(&format!("{upper:.4} rad")),
        "{line} (upper {upper})"
    );
    let after = ok_json(port, &["state", "--json"]);
    assert_eq!(
        before["last_move"], after["last_move"],
        "a move was started"
    );

    // state --watch: three refreshes, then done
    let w = Chasles::on(
        port,
        &["state", "--watch", "--interval", "50", "--count", "3"],
    )
    .run()
    .ok();
    assert_eq!(w.matches("counters").count(), 3, "{w}");

    // record while a joint move runs: CSV rows converge, plots are written
    let dir = scratch(&format!("record-{board}"));
    let csv = dir.join("run.csv");
    let svg = dir.join("run.svg");
    let png = dir.join("run.png");
    let rec = ok_json(
        port,
        &[
            "record",
            "--seconds",
            "2.5",
            "--period",
            "10",
            "--csv",
            csv.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
            "--joints",
            "0,-1.2,1.4,-0.3,1.1,0.4",
            "--json",
        ],
    );
    assert_eq!(rec["move"]["reached"], true, "{rec}");
    let frames = rec["frames"].as_u64().unwrap();
    assert!(frames > 100, "{rec}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no {name} in {head:?}"))
    };
    let (pe, je, q1) = (col("position_error_m"), col("joint_error"), col("q1"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, frames);
    // The gaps it reports are the CSV's: steps of more than 1.5 periods between ticks.
    assert_eq!(rec["telemetry_period_ticks"], 10, "{rec}");
    let tick = col("tick");
    let ticks: Vec<u64> = rows.iter().map(|r| r[tick].parse().unwrap()).collect();
    let csv_gaps = ticks
        .windows(2)
        .filter(|w| 2 * (w[1] - w[0]) > 3 * 10)
        .count();
    assert_eq!(rec["gaps"].as_u64(), Some(csv_gaps as u64), "{rec}");
    let longest = ticks.windows(2).map(|w| w[1] - w[0]).max().unwrap();
    let hz = ok_json(port, &["info", "--json"])["tick_hz"]
        .as_f64()
        .unwrap();
    assert!(
        (rec["longest_gap_s"].as_f64().unwrap() - longest as f64 / hz).abs() < 1e-9,
        "{rec}"
    );
    assert!(rec["missed"].as_u64().unwrap() >= csv_gaps as u64, "{rec}");
    let num = |r: &Vec<&str>, c: usize| r[c].parse::<f64>().unwrap();
    let first_pe = num(&rows[0], pe);
    let last_pe = num(rows.last().unwrap(), pe);
    assert!(first_pe > 0.05, "starts away from the target: {first_pe}");
    assert!(last_pe < 2e-3, "converges: {last_pe}");
    // Monotone enough: the error a quarter of the way in is below the start.
    assert!(num(&rows[rows.len() / 4], pe) < first_pe);
    assert!(num(rows.last().unwrap(), je) < 2e-3);
    assert!(close(num(rows.last().unwrap(), q1), 0.0, 2e-3));
    assert!(std::fs::metadata(&svg).unwrap().len() > 5_000);
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.contains("<svg") && svg_text.contains("joint positions"));
    // A PNG of an idle stretch.
    let out = Chasles::on(
        port,
        &[
            "record",
            "--seconds",
            "0.5",
            "--csv",
            dir.join("idle.csv").to_str().unwrap(),
            "--plot",
            png.to_str().unwrap(),
        ],
    )
    .run()
    .ok();
    assert!(out.contains("recorded"), "{out}");
    // The summary says what the telemetry's gaps were (never a bare "0 lost").
    assert!(out.contains(" in the telemetry ("), "{out}");
    assert!(std::fs::metadata(&png).unwrap().len() > 1_000);
}

#[test]
fn every_device_subcommand_against_the_host_simulator() {
    let sim = start_sim();
    session(sim.port(), "sim");
    let v = Chasles::new(["--port", sim.port(), "--json", "info"])
        .run()
        .json();
    assert_eq!(v["board"], "sim", "{v}");
    // ports lists what the OS knows (ptys are not listed): it just works.
    Chasles::new(["ports"]).run().ok();
    assert!(Chasles::new(["ports", "--json"]).run().json().is_array());
    sim.stop();
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn every_device_subcommand_against_qemu() {
    let qemu = start_qemu();
    session(qemu.port(), "qemu-mps2-an386");
    qemu.stop();
}

#[test]
fn sim_prints_its_port_and_stops_cleanly() {
    let dir = scratch("sim");
    let link = dir.join("port");
    let mut sim = Chasles::new(["sim", "--host", "--link", link.to_str().unwrap()]).spawn();
    let port = sim.first_line();
    assert!(port.starts_with("/dev/"), "{port}");
    assert_eq!(
        std::fs::read_link(&link).unwrap().to_str(),
        Some(port.as_str())
    );
    let info = ok_json(link.to_str().unwrap(), &["info", "--json"]);
    assert_eq!(info["board"], "sim");
    // CHASLES_PORT works as --port.
    let v = Chasles::new(["state", "--json"])
        .env("CHASLES_PORT", &port)
        .run()
        .json();
    assert!(v["tick"].as_u64().is_some());
    let r = sim.terminate().code(0);
    assert!(r.stderr.contains("stopped"), "{}", r.stderr);
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "the link is removed"
    );
    // The emulator is gone with it: its port does not answer.
    Chasles::on(&port, &["info", "--connect-timeout", "0.3"])
        .run()
        .code(1);
}

/// `--link` replaces only an earlier emulator's link (a symbolic link to a
/// pseudo-terminal, left behind by one that was killed); a file, a directory or a link
/// to anything else at the path is left as it is, and the command fails at once.
#[test]
fn sim_link_replaces_only_an_emulators_link() {
    let dir = scratch("sim-link");
    let sim = |p: &std::path::Path| {
        Chasles::new([
            "sim",
            "--host",
            "--for",
            "0.3",
            "--link",
            p.to_str().unwrap(),
        ])
        .run()
    };
    let file = dir.join("notes.txt");
    std::fs::write(&file, "the operator's notes\n").unwrap();
    let link_to_file = dir.join("shortcut");
    std::os::unix::fs::symlink(&file, &link_to_file).unwrap();
    let sub = dir.join("sub");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("inside"), "x").unwrap();
    for (p, what) in [
        (&file, "it is a regular file".to_owned()),
        (&sub, "it is a directory".to_owned()),
        (
            &link_to_file,
            format!("it is a symbolic link to {}", file.display()),
        ),
    ] {
        let r = sim(p);
        assert!(r.elapsed < Duration::from_secs(5), "{r:?}");
        r.fails(
            1,
            &[
                &p.display().to_string(),
                &what,
                "remove it or choose another path",
            ],
        );
    }
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        "the operator's notes\n"
    );
    assert_eq!(std::fs::read_link(&link_to_file).unwrap(), file);
    assert!(sub.join("inside").is_file());
    // A stale link of a killed emulator (its pty gone) is taken over, and removed at
    // the end.
    let stale = dir.join("port");
    std::os::unix::fs::symlink("/dev/pts/987654", &stale).unwrap();
    let out = sim(&stale).ok();
    assert!(out.trim().starts_with("/dev/"), "{out}");
    assert!(
        std::fs::symlink_metadata(&stale).is_err(),
        "the link is removed"
    );
}

#[test]
fn a_device_that_resets_mid_session_is_reconnected_or_reported() {
    let dir = scratch("reset");
    let link = dir.join("port");
    let l = link.to_str().unwrap().to_owned();
    let mut sim = Chasles::new(["sim", "--host", "--link", &l]).spawn();
    sim.first_line();
    // A recording over a restart: the client notices, reconnects through the link,
    // and records on.
    let csv = dir.join("r.csv");
    let mut rec = Chasles::on(
        &l,
        &[
            "record",
            "--seconds",
            "3",
            "--csv",
            csv.to_str().unwrap(),
            "--json",
        ],
    )
    .spawn();
    std::thread::sleep(Duration::from_millis(1000));
    sim.terminate().code(0);
    let mut sim2 = Chasles::new(["sim", "--host", "--link", &l]).spawn();
    sim2.first_line();
    let r = rec.wait().code(0);
    assert!(r.stderr.contains("lost the link"), "{}", r.stderr);
    assert!(r.stderr.contains("reconnected"), "{}", r.stderr);
    let v: Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(v["reconnects"], 1, "{v}");
    assert!(v["frames"].as_u64().unwrap() > 50, "{v}");

    // Without a restart the watcher says so and fails (exit 1), quickly.
    let mut watch = Chasles::on(&l, &["state", "--watch", "--reconnect-timeout", "0.5"]).spawn();
    std::thread::sleep(Duration::from_millis(500));
    sim2.terminate().code(0);
    let r = watch.wait();
    let line = r.fails(1, &["lost the link", "reconnecting within"]);
    assert!(!line.contains("panicked"));
}

#[test]
fn ctrl_c_stops_a_move() {
    let sim = start_sim();
    let port = sim.port().to_owned();
    // A long way to go: about two seconds at the velocity limits.
    let mv = Chasles::on(
        &port,
        &[
            "move", "joints", "2.5", "-2.5", "2.5", "-2.5", "2.5", "2.5", "--json",
        ],
    )
    .spawn();
    std::thread::sleep(Duration::from_millis(600));
    let r = mv.signal("INT");
    let v: Value = serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("{e}: {}", r.stdout));
    assert_eq!(v["cancelled"], true, "{v}");
    assert_eq!(v["status"], "Stopped", "{v}");
    r.fails(130, &["stopped by Ctrl-C"]);
    let s = ok_json(&port, &["state", "--json"]);
    assert_eq!(s["mode"], "Hold", "{s}");
    assert_eq!(s["last_move"]["status"], "Stopped");
    sim.stop();
}

#[test]
fn estop_from_a_second_terminal_stops_a_move_holding_the_port() {
    let sim = start_sim();
    let port = sim.port().to_owned();
    let mut mv = Chasles::on(
        &port,
        &["move", "joints", "2.5", "-2.5", "2.5", "-2.5", "2.5", "2.5"],
    )
    .spawn();
    std::thread::sleep(Duration::from_millis(600));
    // The move holds the port (exclusive lock): the e-stop is written past the lock.
    let r = Chasles::on(&port, &["estop"]).run();
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains("e-stop"), "{}", r.stdout);
    let m = mv.wait();
    m.fails(1, &["ended aborted by a fault"]);
    let s = ok_json(&port, &["state", "--json"]);
    assert_eq!(s["mode"], "Faulted", "{s}");
    assert_eq!(s["fault"], "EStop", "{s}");
    sim.stop();
}

#[test]
fn a_device_that_dies_mid_move_is_reported() {
    let sim = start_sim();
    let port = sim.port().to_owned();
    let mut mv = Chasles::on(
        &port,
        &["move", "joints", "2.5", "-2.5", "2.5", "-2.5", "2.5", "2.5"],
    )
    .spawn();
    std::thread::sleep(Duration::from_millis(500));
    sim.stop();
    let r = mv.wait();
    assert!(r.elapsed < Duration::from_secs(10), "{:?}", r.elapsed);
    r.fails(1, &["lost the link to", "restart the controller"]);
}

/// `joint_limits.yaml` (MoveIt) for the UR5: pan and elbow limits changed.
const UR5_JOINT_LIMITS: &str = "joint_limits:
  shoulder_pan_joint:
    has_velocity_limits: true
    max_velocity: 2.0
    has_acceleration_limits: true
    max_acceleration: 5.0
    has_jerk_limits: true
    max_jerk: 50
  elbow_joint:
    has_velocity_limits: false
    max_velocity: 0
    has_acceleration_limits: true
    max_acceleration: 4.5
";

#[test]
fn scaled_joint_moves_and_straight_lines_against_the_host_simulator() {
    let sim = start_sim();
    let port = sim.port().to_owned();
    let dir = scratch("motion");
    let urdf = ur5_urdf();
    let urdf = urdf.to_str().unwrap();

    // model upload --joint-limits: the limits arrive, read back, and show.
    let jl = dir.join("joint_limits.yaml");
    std::fs::write(&jl, UR5_JOINT_LIMITS).unwrap();
    let up = ok_json(
        &port,
        &[
            "model",
            "upload",
            "--urdf",
            urdf,
            "--base",
            "base_link",
            "--tip",
            "tool0",
            "--joint-limits",
            jl.to_str().unwrap(),
            "--json",
        ],
    );
    assert_eq!(up["readback_max_difference"], 0.0, "{up}");
    let m = ok_json(&port, &["model", "show", "--json"]);
    let lim = |j: usize, k: &str| m["limits"][j][k].as_f64().unwrap();
    assert_eq!(
        (lim(0, "velocity"), lim(0, "acceleration"), lim(0, "jerk")),
        (2.0, 5.0, 50.0),
        "{m}"
    );
    assert_eq!(
        (lim(2, "acceleration"), lim(2, "jerk")),
        (4.5, 100.0),
        "{m}"
    );
    assert!(close(lim(2, "velocity"), 3.15, 1e-6), "{m}");
    // Joints the file does not name keep the URDF's velocity and the defaults.
    assert!(close(lim(1, "velocity"), 3.15, 1e-6), "{m}");
    assert_eq!(
        (lim(1, "acceleration"), lim(1, "jerk")),
        (10.0, 100.0),
        "{m}"
    );
    let text = Chasles::on(&port, &["model", "show"]).run().ok();
    assert!(text.contains("acceleration rad/s²"), "{text}");
    assert!(text.contains("2.000, 5.000, 50.000"), "{text}");

    // move joints --speed 0.5: reached, with the plan reported.
    let q = ["0.2", "-1.0", "1.2", "-0.5", "1.0", "0.3"];
    let mut args = vec!["move", "joints"];
    args.extend(q);
    args.extend(["--speed", "0.5", "--accel", "0.5", "--json"]);
    let half = ok_json(&port, &args);
    assert_eq!(half["reached"], true, "{half}");
    assert_eq!(half["path"], "joint_space", "{half}");
    assert!(half["joint_error"].as_f64().unwrap() < 2e-3, "{half}");
    let planned = |v: &Value| v["planned_duration"].as_f64();
    assert!(
        half["planned_duration"].is_null() || planned(&half).unwrap() > 0.0,
        "{half}"
    );
    // Back and forth at full speed; once the device plans, half speed plans longer.
    let back = ok_json(
        &port,
        &[
            "move", "joints", "0", "-1.2", "1.4", "-0.3", "1.1", "0.4", "--json",
        ],
    );
    assert_eq!(back["reached"], true, "{back}");
    let mut args = vec!["move", "joints"];
    args.extend(q);
    args.push("--json");
    let full = ok_json(&port, &args);
    assert_eq!(full["reached"], true, "{full}");
    if let (Some(h), Some(f)) = (planned(&half), planned(&full)) {
        assert!(h > f, "half speed planned {h} s, full speed {f} s");
    }
    let mut args = vec!["move", "joints"];
    args.extend(["0", "-1.2", "1.4", "-0.3", "1.1", "0.4", "--speed", "0.5"]);
    let text = Chasles::on(&port, &args).run().ok();
    assert!(text.contains("planned"), "{text}");

    // move pose: a straight line by default, 5 cm along x.
    // The arm is back at the ready configuration, where `back` ended.
    let xyz = numbers(&back["tool"]["xyz"]);
    let rpy = numbers(&back["tool"]["rpy"]);
    let target = format!("{},{},{}", xyz[0] + 0.05, xyz[1], xyz[2]);
    let rpy_s = format!("{},{},{}", rpy[0], rpy[1], rpy[2]);
    let line = ok_json(
        &port,
        &[
            "move", "pose", "--xyz", &target, "--rpy", &rpy_s, "--accel", "0.5", "--json",
        ],
    );
    assert_eq!(line["reached"], true, "{line}");
    assert_eq!(line["path"], "line", "{line}");
    assert!(line["joint_target"].is_null(), "{line}");
    assert!(line["position_error"].as_f64().unwrap() <= 1.5e-3, "{line}");
    assert!(
        close(numbers(&line["tool"]["xyz"])[0], xyz[0] + 0.05, 2e-3),
        "{line}"
    );

    // --joint-space: to the IK solution nearest the current joints, which reaches the
    // pose (checked offline with `chasles fk`) and is near where the arm was.
    let target = format!("{},{},{}", xyz[0], xyz[1] + 0.04, xyz[2] + 0.03);
    let js = ok_json(
        &port,
        &[
            "move",
            "pose",
            "--xyz",
            &target,
            "--rpy",
            &rpy_s,
            "--joint-space",
            "--speed",
            "0.5",
            "--json",
        ],
    );
    assert_eq!(js["reached"], true, "{js}");
    assert_eq!(js["path"], "joint_space", "{js}");
    let qt = numbers(&js["joint_target"]);
    let from = numbers(&line["positions"]);
    let travel = qt
        .iter()
        .zip(&from)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        travel < 0.5,
        "the nearest solution is near: {qt:?} from {from:?}"
    );
    let qt_s = qt
        .iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",");
    let fk = Chasles::new([
        "fk",
        "--urdf",
        urdf,
        "--base",
        "base_link",
        "--tip",
        "tool0",
        &format!("--q={qt_s}"),
        "--json",
    ])
    .run()
    .json();
    let p: Vec<f64> = (0..3).map(|r| fk["pose"][r][3].as_f64().unwrap()).collect();
    assert!(
        close(p[0], xyz[0], 1e-4) && close(p[1], xyz[1] + 0.04, 1e-4),
        "{fk}"
    );
    assert!(close(p[2], xyz[2] + 0.03, 1e-4), "{fk}");
    assert!(js["position_error"].as_f64().unwrap() <= 1.5e-3, "{js}");

    // record --xyz --rpy: a straight line by default, accelerations in the CSV.
    let csv = dir.join("line.csv");
    let svg = dir.join("line.svg");
    let target = format!("{},{},{}", xyz[0] + 0.03, xyz[1], xyz[2] - 0.02);
    let rec = ok_json(
        &port,
        &[
            "record",
            "--seconds",
            "2",
            "--period",
            "5",
            "--csv",
            csv.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
            "--xyz",
            &target,
            "--rpy",
            &rpy_s,
            "--speed",
            "0.5",
            "--json",
        ],
    );
    assert_eq!(rec["move"]["reached"], true, "{rec}");
    assert_eq!(rec["move"]["path"], "line", "{rec}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let head: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for c in ["qd1", "qdd1", "qdd6"] {
        assert!(head.contains(&c), "{c} not in {head:?}");
    }
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.contains("commanded joint accelerations"));
    sim.stop();
}

/// A port another program holds (its exclusive lock) is refused naming who may hold it
/// (`chasles serve`) and what to do, not a bare OS error.
#[test]
fn busy_port_names_chasles_serve() {
    let sim = start_sim();
    // This test's own client holds the port (opened exclusively, as every port is).
    let holder = chasles_host::client::Client::connect(sim.port()).expect("connects");
    let broker_dir = scratch("busy-broker");
    let line = Chasles::on(sim.port(), &["state", "--connect-timeout", "1"])
        .env("CHASLES_BROKER_DIR", &broker_dir)
        .run()
        .fails(1, &[sim.port(), "another program holds", "`chasles serve`"]);
    assert!(line.contains("fuser"), "{line}");
    drop(holder);
    sim.stop();
}
