//! Streamed targets end to end: a 30 Hz stream of a smooth joint path sent by the
//! client library to the simulator (and the QEMU image), recorded at 1 kHz, within the
//! velocity, acceleration and jerk limits on every tick, never stopping between
//! targets, ending in a ramped stop at the deadline (after which the stream takes no
//! more targets); and `chasles stream` from a CSV.

use std::time::Duration;

use chasles_host::client::{Client, ClientError, StreamOptions, Update};
use chasles_host::emulator::Emulator;
use chasles_tests::cli_harness::{scratch, start_qemu, start_sim, Chasles};
use chasles_tests::recording::{csv_velocities, limit_ratios, ratios_of};
use chasles_wire::{Event, Mode, MoveStatus, Telemetry};

/// The joint positions of a `--json` answer (`state`, `stream`).
fn positions(out: &serde_json::Value) -> Vec<f64> {
    out["positions"]
        .as_array()
        .unwrap_or_else(|| panic!("no positions in {out}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// A smooth path around `q0`: a different slow sine per joint.
fn path(q0: &[f32], t: f64) -> Vec<f32> {
    q0.iter()
        .enumerate()
        .map(|(i, q)| {
            let f = 0.25 + 0.05 * i as f64;
            let a = 0.25 + 0.03 * i as f64;
            q + (a * (std::f64::consts::TAU * f * t).sin()) as f32
        })
        .collect()
}

/// Streams the path at 30 Hz for `seconds` with telemetry every tick, and checks what
/// the device commanded tick by tick: every tick of the stream recorded, at least
/// `min_frames` of them.
fn stream_within_limits(emu: &Emulator, seconds: f64, min_frames: usize) {
    let mut c = Client::connect(emu.port()).expect("connects");
    let model = c.model().expect("the model");
    let q0 = c.state().expect("state").positions.to_vec();
    c.set_telemetry(1).expect("every tick");
    c.clear_updates();
    let n = (seconds * 30.0) as u32;
    let targets = (0..=n).map(|k| {
        let t = f64::from(k) / 30.0;
        (Duration::from_secs_f64(t), path(&q0, t))
    });
    let report = c
        .stream_joints(targets, &StreamOptions::default())
        .expect("the stream");
    assert_eq!(report.sent, n + 1);
    assert_eq!(
        (report.clamped, report.unreachable, report.stale),
        (0, 0, 0)
    );
    // The deadline (100 ms) passes after the last target, then the ramped stop.
    let mut frames: Vec<Telemetry> = Vec::new();
    let mut ended = false;
    for u in c.updates(Duration::from_millis(1500)) {
        match u.expect("telemetry") {
            Update::Telemetry(t) => frames.push(t),
            Update::Event(Event::MoveFinished { move_id, status }) if move_id == report.move_id => {
                assert_eq!(status, MoveStatus::StreamEnded);
                ended = true;
            }
            _ => {}
        }
    }
    // The frames queued while the targets were sent came first.
    let _ = c.set_telemetry(20);
    assert!(ended, "the stream ended with StreamEnded");
    let streaming: Vec<&Telemetry> = frames
        .iter()
        .filter(|f| f.mode == Mode::Streaming)
        .collect();
    let span = streaming
        .last()
        .map_or(0, |l| l.tick - streaming[0].tick + 1);
    let gaps = streaming
        .windows(2)
        .filter(|w| w[1].tick != w[0].tick + 1)
        .count();
    eprintln!("{} streaming frames over {span} ticks", streaming.len());
    assert_eq!(gaps, 0, "every tick of the stream is recorded");
    assert!(
        streaming.len() > min_frames,
        "{} streaming frames",
        streaming.len()
    );
    // Never stopped between targets: from the first 0.2 s on, some joint moves.
    let slowest = streaming
        .iter()
        .skip(200)
        .map(|f| f.velocities.iter().fold(0f32, |m, v| m.max(v.abs())))
        .fold(f32::INFINITY, f32::min);
    assert!(slowest > 1e-3, "the arm stopped while streaming: {slowest}");
    let r = limit_ratios(&frames, &model.limits, 1e-3);
    eprintln!("{} frames: {r}", frames.len());
    assert!(r.within(1.01), "{r}");
    let last = frames.last().expect("frames");
    assert_eq!(last.mode, Mode::Hold);
    assert!(last.velocities.iter().all(|v| v.abs() < 1e-6));
}

/// A stream the host pauses past its deadline is over: the device ramped to a stop,
/// and the next target is refused (`StreamEnded`) instead of moving the arm again.
#[test]
fn a_stream_paused_past_its_deadline_is_over() {
    let emu = start_sim();
    let mut c = Client::connect(emu.port()).expect("connects");
    let q0 = c.state().expect("state").positions.to_vec();
    let targets = (0..40u32).map(|k| {
        // Targets 0..=19 at 30 Hz, then a 0.5 s pause.
        let t = f64::from(k) / 30.0 + if k >= 20 { 0.5 } else { 0.0 };
        (Duration::from_secs_f64(t), path(&q0, t))
    });
    let opts = StreamOptions {
        deadline: Some(Duration::from_millis(100)),
        ..StreamOptions::default()
    };
    let e = c
        .stream_joints(targets, &opts)
        .expect_err("the stream ended");
    assert!(matches!(e, ClientError::StreamEnded { .. }), "{e}");
    assert!(e.to_string().contains("start a new stream"), "{e}");
    let s = c.state().expect("state");
    assert_eq!(s.last_move.status, MoveStatus::StreamEnded, "{s:?}");
    assert_eq!(s.mode, Mode::Hold);
    // A new stream moves again.
    let again = (0..10u32).map(|k| {
        let t = f64::from(k) / 30.0;
        (Duration::from_secs_f64(t), path(&q0, t))
    });
    let report = c
        .stream_joints(again, &StreamOptions::default())
        .expect("a new stream");
    assert_eq!(report.sent, 10);
    assert!(report.move_id > s.last_move.id);
}

#[test]
fn a_30_hz_stream_on_the_sim_stays_within_the_limits() {
    stream_within_limits(&start_sim(), 4.0, 2000);
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_a_30_hz_stream_stays_within_the_limits() {
    // QEMU on a loaded machine runs slower than real time: fewer ticks in the stream
    // (about 2,000 of 3,000 while two builds ran).
    stream_within_limits(&start_qemu(), 3.0, 300);
}

/// `chasles stream FILE --csv --plot` on `emu`: every target sent, the recording at
/// every tick within the limits, the plot drawn, the ramped stop reported; a bad
/// file is a usage error.
fn chasles_stream_recorded(emu: &Emulator, name: &str, min_frames: u64) {
    let port = emu.port();
    let mut c = Client::connect(port).expect("connects");
    let limits = c.model().expect("the model").limits;
    drop(c);
    let q0 = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    let dir = scratch(name);
    let csv = dir.join("targets.csv");
    let mut text = String::from("t,q1,q2,q3,q4,q5,q6\n");
    for k in 0..=45 {
        let t = f64::from(k) / 30.0;
        let q = path(&q0.iter().map(|x| *x as f32).collect::<Vec<_>>(), t);
        let row: Vec<String> = q.iter().map(|x| x.to_string()).collect();
        text.push_str(&format!("{t},{}\n", row.join(",")));
    }
    std::fs::write(&csv, text).unwrap();
    let (rec, plot) = (dir.join("run.csv"), dir.join("stream.svg"));
    let out = Chasles::on(
        port,
        &[
            "stream",
            csv.to_str().unwrap(),
            "--csv",
            rec.to_str().unwrap(),
            "--plot",
            plot.to_str().unwrap(),
            "--json",
        ],
    )
    .run()
    .json();
    assert_eq!(out["sent"], 46, "{out}");
    // Recorded at every tick from the first target to the hold: 1.5 s of targets, the
    // deadline and the stop.
    let frames = out["frames"].as_u64().unwrap();
    assert!(frames > min_frames, "{out}");
    let rows = csv_velocities(&rec);
    assert_eq!(rows.len() as u64, frames, "a row a frame");
    // The CSV's velocities have 6 decimals: their rounding is up to 1e-6 / dt^2 of
    // jerk, which the bound allows for.
    let r = ratios_of(&rows, &limits, 1e-3);
    let quantum = limits
        .iter()
        .map(|l| 2e-6 / 1e-6 / l.jerk)
        .fold(0f32, f32::max);
    eprintln!("{name}: {} frames, {r}", rows.len());
    assert!(r.within(1.01 + quantum), "{r}");
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("streamed targets (dots)")
            && svg.matches("<circle").count() >= 46 * 6,
        "the plot draws every target of every joint"
    );
    assert_eq!(out["status"], "StreamEnded", "{out}");
    assert_eq!(out["mode"], "holding", "{out}");
    // Near the last target: the stream ended there, and the stop at the deadline ramps
    // from the lag behind it (the arm brakes; it does not finish the last plan).
    let end = path(&q0.iter().map(|x| *x as f32).collect::<Vec<_>>(), 1.5);
    let got = positions(&out);
    if frames > 1500 {
        for (g, e) in got.iter().zip(&end) {
            assert!((g - f64::from(*e)).abs() < 0.1, "{got:?} vs {end:?}");
        }
    } else {
        // An emulator slower than real time saw the targets come faster than it
        // could follow: the arm stopped short of the last one, inside the path's
        // envelope (joint i swings 0.25 + 0.03 i about q0).
        for (i, (g, q)) in got.iter().zip(&q0).enumerate() {
            let a = 0.25 + 0.03 * i as f64;
            assert!(
                (g - q).abs() <= a + 1e-3,
                "q{}: {g} outside {q} ± {a}",
                i + 1
            );
        }
    }
    // A bad file: a usage error naming the line, nothing sent.
    std::fs::write(&csv, "t,q1,q2\n0,1\n").unwrap();
    Chasles::on(port, &["stream", csv.to_str().unwrap()])
        .run()
        .fails(2, &["line 2 has 2 values"]);
}

#[test]
fn chasles_stream_sends_a_csv_and_reports_the_stop() {
    chasles_stream_recorded(&start_sim(), "stream-cli", 1500);
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_chasles_stream_is_recorded_within_the_limits() {
    // QEMU on a loaded machine runs slower than real time: fewer ticks in the stream.
    chasles_stream_recorded(&start_qemu(), "stream-cli-qemu", 300);
}

/// `chasles stream --axis` on the sim: a 30 Hz circle of the tool's origin (4 cm
/// radius, 3 s) with the tool's z axis held where it points now. Solved on the host
/// row by row, streamed as joint targets: every tick within the limits, the tool on
/// the circle's plane and radius within 3 mm and its axis within 0.01 rad at every
/// tick of the stream (the device interpolates in joint space between solutions 4 mm
/// apart). A row off the reach is an error naming its line, and nothing moves;
/// positions without a constraint are a usage error.
#[test]
fn chasles_stream_of_tool_positions_holds_the_axis_on_a_circle() {
    let emu = start_sim();
    let port = emu.port();
    let mut c = Client::connect(port).expect("connects");
    let limits = c.model().expect("the model").limits;
    let s0 = c.state().expect("state");
    drop(c);
    let [x0, y0, z0] = s0.tool.translation.map(f64::from);
    let axis: Vec<f64> = (0..3).map(|i| f64::from(s0.tool.rotation[i][2])).collect();
    let r = 0.04;
    let dir = scratch("stream-axis");
    let csv = dir.join("circle.csv");
    let mut text = String::from("t,x,y,z\n");
    for k in 0..=90 {
        let t = f64::from(k) / 30.0;
        let a = std::f64::consts::TAU * t / 3.0;
        // From the tool's position now, round the centre at (x0 - r, y0).
        let (x, y) = (x0 - r + r * a.cos(), y0 + r * a.sin());
        text.push_str(&format!("{t},{x},{y},{z0}\n"));
    }
    std::fs::write(&csv, &text).unwrap();
    let rec = dir.join("run.csv");
    let axis_arg = format!("{},{},{}", axis[0], axis[1], axis[2]);
    let out = Chasles::on(
        port,
        &[
            "stream",
            csv.to_str().unwrap(),
            "--axis",
            &axis_arg,
            "--csv",
            rec.to_str().unwrap(),
            "--json",
        ],
    )
    .run()
    .json();
    assert_eq!(out["sent"], 91, "{out}");
    assert_eq!(out["status"], "StreamEnded", "{out}");
    let rows = csv_velocities(&rec);
    let r_lim = ratios_of(&rows, &limits, 1e-3);
    let quantum = limits
        .iter()
        .map(|l| 2e-6 / 1e-6 / l.jerk)
        .fold(0f32, f32::max);
    assert!(r_lim.within(1.01 + quantum), "{r_lim}");
    // The tool at every tick of the stream.
    let rec_text = std::fs::read_to_string(&rec).unwrap();
    let mut lines = rec_text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (mode, tick) = (col("mode"), col("tick"));
    let q_cols: Vec<usize> = (1..=6).map(|i| col(&format!("q{i}"))).collect();
    // The tool at every tick of the stream, from the recorded joints on the device's
    // model.
    let mut c = Client::connect(port).expect("connects");
    let (arm, _) = c.device_arm().expect("the device's chain");
    let before = c.state().expect("state").last_move.id;
    drop(c);
    let (mut worst_plane, mut worst_radius, mut worst_axis) = (0f64, 0f64, 0f64);
    let mut ticks = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        if f[mode] != "Streaming" {
            continue;
        }
        ticks.push(f[tick].parse::<u32>().unwrap());
        let q: Vec<f64> = q_cols.iter().map(|&i| f[i].parse().unwrap()).collect();
        let m = chasles_host::offline::fk(&arm, &q).unwrap().pose;
        worst_plane = worst_plane.max((m[2][3] - z0).abs());
        let rho = (m[0][3] - (x0 - r)).hypot(m[1][3] - y0);
        worst_radius = worst_radius.max((rho - r).abs());
        let cos: f64 = (0..3).map(|i| m[i][2] * axis[i]).sum();
        worst_axis = worst_axis.max(cos.min(1.0).acos());
    }
    let n = ticks.len();
    eprintln!(
        "{n} streaming frames: off the plane {worst_plane:.2e} m, off the radius {worst_radius:.2e} m, the axis off by {worst_axis:.2e} rad"
    );
    // Every tick of the stream recorded (the sim may run slower than real time on a
    // loaded machine: fewer of them, never a gap).
    assert!(
        ticks.windows(2).all(|w| w[1] == w[0] + 1),
        "a gap in the ticks"
    );
    assert!(n > 1000, "{n} streaming frames");
    assert!(
        worst_plane < 3e-3 && worst_radius < 3e-3 && worst_axis < 1e-2,
        "{worst_plane} m, {worst_radius} m, {worst_axis} rad"
    );
    // A row out of reach in the middle: named, nothing sent.
    let mut rows: Vec<&str> = text.lines().collect();
    let far = format!("1.51,3.0,0.0,{z0}");
    rows.insert(47, &far);
    std::fs::write(&csv, rows.join("\n") + "\n").unwrap();
    Chasles::on(port, &["stream", csv.to_str().unwrap(), "--position-only"])
        .run()
        .fails(1, &["line 48", "nothing was sent"]);
    let mut c = Client::connect(port).expect("connects");
    assert_eq!(
        c.state().expect("state").last_move.id,
        before,
        "no stream started"
    );
    drop(c);
    // Positions need a constraint.
    Chasles::on(port, &["stream", csv.to_str().unwrap()])
        .run()
        .fails(2, &["without an orientation", "--position-only"]);
}

/// A slow stream (rows 2 s apart): the first row's deadline waits for the second
/// (three times the gap, not the 100 ms a first target gets when no gap is known), the
/// deadline is held to the device's 5 s (6 s would be refused), and the link is kept
/// alive between rows (the device's 500 ms watchdog would fault the arm). Every row is
/// taken; the stream ends at its last deadline.
#[test]
fn a_slow_stream_file_keeps_its_stream_between_rows() {
    let emu = start_sim();
    let port = emu.port();
    let q0 = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    let dir = scratch("stream-slow");
    let csv = dir.join("slow.csv");
    let mut text = String::from("t,q1,q2,q3,q4,q5,q6\n");
    for (k, t) in [0.0, 2.0, 4.0].iter().enumerate() {
        let row: Vec<String> = q0
            .iter()
            .map(|q| (q + 0.05 * k as f64).to_string())
            .collect();
        text.push_str(&format!("{t},{}\n", row.join(",")));
    }
    std::fs::write(&csv, text).unwrap();
    let out = Chasles::on(port, &["stream", csv.to_str().unwrap(), "--json"])
        .run()
        .json();
    assert_eq!(out["sent"], 3, "{out}");
    assert_eq!(out["status"], "StreamEnded", "{out}");
    let end = positions(&out);
    for (e, q) in end.iter().zip(&q0) {
        assert!(
            (e - (q + 0.1)).abs() < 2e-3,
            "{end:?}: the last row not reached"
        );
    }
}

/// A stream file with a pause (rows at 30 Hz, then nothing for 1.5 s, then 30 Hz
/// again): each row's deadline covers the gap to the next, so the stream lives through
/// the pause (with the deadline of the gap before, 100 ms, it ended there and the next
/// row was refused) and the arm ends at the last row. A gap no deadline covers is a
/// usage error before anything moves.
#[test]
fn a_pause_in_a_stream_file_keeps_the_stream() {
    let emu = start_sim();
    let port = emu.port();
    let q0 = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    let dir = scratch("stream-pause");
    let file = |name: &str, times: &[f64]| {
        let mut text = String::from("t,q1,q2,q3,q4,q5,q6\n");
        for (k, t) in times.iter().enumerate() {
            let row: Vec<String> = q0
                .iter()
                .map(|q| (q + 0.01 * k as f64).to_string())
                .collect();
            text.push_str(&format!("{t},{}\n", row.join(",")));
        }
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let mut times: Vec<f64> = (0..10).map(|k| f64::from(k) / 30.0).collect();
    let resume = times[9] + 1.5;
    times.extend((0..10).map(|k| resume + f64::from(k) / 30.0));
    let paused = file("paused.csv", &times);
    let out = Chasles::on(port, &["stream", paused.to_str().unwrap(), "--json"])
        .run()
        .json();
    assert_eq!(out["sent"], 20, "{out}");
    assert_eq!(out["status"], "StreamEnded", "{out}");
    for (e, q) in positions(&out).iter().zip(&q0) {
        assert!(
            (e - (q + 0.19)).abs() < 2e-3,
            "{out}: the last row not reached"
        );
    }
    // 6 s between two rows: the device holds a stream at most 5 s.
    let before = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    let long = file("long.csv", &[0.0, 0.5, 6.5]);
    Chasles::on(port, &["stream", long.to_str().unwrap()])
        .run()
        .fails(
            2,
            &[
                "target 3 (t = 6.500 s) comes 6.000 s after",
                "4.9 s",
                "split the file",
            ],
        );
    // With --deadline, a gap as long as it.
    let fixed = file("fixed.csv", &[0.0, 0.1, 0.3]);
    Chasles::on(
        port,
        &["stream", fixed.to_str().unwrap(), "--deadline", "150"],
    )
    .run()
    .fails(
        2,
        &["comes 0.200 s after", "0.150 s deadline", "--deadline"],
    );
    let after = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    assert_eq!(after, before, "a refused file moved the arm");
}

/// A stream none of whose targets was taken (every pose out of reach) is a failure,
/// not a success that moved nothing; a deadline the device would refuse is a usage
/// error before anything is sent.
#[test]
fn a_stream_that_takes_no_target_fails_and_a_bad_deadline_is_a_usage_error() {
    let emu = start_sim();
    let port = emu.port();
    let dir = scratch("stream-none");
    let far = dir.join("far.csv");
    std::fs::write(
        &far,
        "t,x,y,z,qx,qy,qz,qw\n0,10,0,0,0,0,0,1\n0.05,10,0,0.1,0,0,0,1\n",
    )
    .unwrap();
    Chasles::on(port, &["stream", far.to_str().unwrap()])
        .run()
        .fails(
            1,
            &["no target of the stream was taken (2 sent, 2 unreachable)"],
        );
    for bad in ["0", "19", "5001"] {
        Chasles::on(port, &["stream", far.to_str().unwrap(), "--deadline", bad])
            .run()
            .fails(
                2,
                &[
                    &format!("--deadline {bad} is not a stream deadline"),
                    "20 to 5000 ms",
                ],
            );
    }
}

/// Ctrl-C in a long gap between rows (rows at 0, 3 and 6 s, each farther from the
/// start): seen at once, not when the next row is due. `chasles stream` sends no
/// further row, stops the arm with a ramp and exits 130 within a second; the arm
/// never went past the first row and is at rest.
#[test]
fn ctrl_c_in_a_gap_between_rows_stops_the_stream_at_once() {
    let emu = start_sim();
    let port = emu.port();
    let q0 = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    let dir = scratch("stream-ctrl-c");
    let csv = dir.join("gaps.csv");
    let step = [0.1, 0.3, 0.5];
    let mut text = String::from("t,q1,q2,q3,q4,q5,q6\n");
    for (t, d) in [0.0, 3.0, 6.0].iter().zip(step) {
        let row: Vec<String> = q0.iter().map(|q| (q + d).to_string()).collect();
        text.push_str(&format!("{t},{}\n", row.join(",")));
    }
    std::fs::write(&csv, text).unwrap();
    let stream = Chasles::on(port, &["stream", csv.to_str().unwrap(), "--json"]).spawn();
    std::thread::sleep(Duration::from_millis(600));
    let r = stream.signal("INT");
    assert!(
        r.elapsed < Duration::from_secs(1),
        "exited {:?} after Ctrl-C",
        r.elapsed
    );
    let out: serde_json::Value =
        serde_json::from_str(&r.stdout).unwrap_or_else(|e| panic!("{e}: {}", r.stdout));
    assert_eq!(out["sent"], 1, "a row was sent after Ctrl-C: {out}");
    assert_eq!(out["cancelled"], true, "{out}");
    r.fails(130, &["stopped by Ctrl-C"]);
    let mut c = Client::connect(port).expect("connects");
    let s = c.state().expect("state");
    assert_eq!(s.mode, Mode::Hold, "{s:?}");
    assert_eq!(s.last_move.status, MoveStatus::Stopped, "{s:?}");
    assert!(s.velocities.iter().all(|v| v.abs() < 1e-6), "{s:?}");
    for (p, q) in s.positions.iter().zip(&q0) {
        let gone = f64::from(*p) - q;
        assert!(
            (-1e-3..=step[0] + 2e-3).contains(&gone),
            "{:?}: moved {gone} toward the second row (the first is {} away)",
            s.positions,
            step[0]
        );
    }
}

/// `policy | chasles stream`: rows written to a pipe are followed as they come, the
/// arm moving while the writer still writes (before, standard input was read to its
/// end first: nothing moved until the writer exited). A bad row ends the stream there
/// with a ramp, a usage error naming its line.
#[test]
fn a_piped_stream_is_followed_while_its_writer_writes() {
    use std::io::Write as _;
    let emu = start_sim();
    let (_broker, socket) = chasles_tests::cli_harness::serve(emu.port(), "stream-pipe");
    let device = format!("unix:{socket}");
    let state = || Chasles::on(&device, &["state", "--json"]).run().json();
    let q0 = positions(&state());
    let (mut stream, mut pipe) = Chasles::on(&device, &["stream", "--rate", "30"]).spawn_piped();
    writeln!(pipe, "q1,q2,q3,q4,q5,q6").unwrap();
    let row = |k: u32| -> String {
        let d = 0.3 * f64::from(k) / 30.0;
        q0.iter()
            .enumerate()
            .map(|(i, q)| (if i == 0 { q + d } else { *q }).to_string())
            .collect::<Vec<_>>()
            .join(",")
    };
    let t0 = std::time::Instant::now();
    let mut k = 0;
    while t0.elapsed() < Duration::from_millis(900) {
        writeln!(pipe, "{}", row(k)).unwrap();
        pipe.flush().unwrap();
        k += 1;
        std::thread::sleep(Duration::from_millis(33));
    }
    // The writer is still writing: the arm follows it already.
    let s = state();
    assert_eq!(s["mode"], "Streaming", "{s}");
    let moved = s["positions"][0].as_f64().unwrap() - q0[0];
    assert!(moved > 0.05, "q1 moved {moved} rad while the rows came");
    writeln!(pipe, "{}", row(k)).unwrap();
    writeln!(pipe, "0.1,nope,0,0,0,0").unwrap();
    pipe.flush().unwrap();
    let r = stream.wait_within(Duration::from_secs(10)).code(2);
    assert!(
        r.stderr.contains(&format!(
            "line {}: `0.1,nope,0,0,0,0` is not a list of numbers",
            k + 3
        )) && r.stderr.contains(&format!(
            "the stream stopped there ({} rows before it were sent)",
            k + 1
        )),
        "{}",
        r.stderr
    );
    let s = state();
    assert_eq!(s["mode"], "Hold", "{s}");
    let v: f64 = s["velocities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap().abs())
        .fold(0.0, f64::max);
    assert!(v < 1e-6, "{s}");
}

/// A slow live writer (rows 0.6 s apart, longer than the device's 500 ms link
/// watchdog): the stream starts when the second row has given the gap, so the first
/// row's deadline covers it; the link is kept alive while the writer is quiet (it
/// faulted `LinkLost` before); the stream ends when the writer closes. Then a quiet
/// writer and Ctrl-C: seen at once, exit 130, the arm at rest.
#[test]
fn a_slow_live_writer_keeps_its_stream_and_ctrl_c_is_seen_while_it_is_quiet() {
    use std::io::Write as _;
    let emu = start_sim();
    let port = emu.port();
    let q0 = positions(&Chasles::on(port, &["state", "--json"]).run().json());
    let row = |t: f64, d: f64| -> String {
        let q: Vec<String> = q0.iter().map(|q| (q + d).to_string()).collect();
        format!("{t},{}", q.join(","))
    };
    let (mut stream, mut pipe) = Chasles::on(port, &["stream", "--json"]).spawn_piped();
    writeln!(pipe, "t,q1,q2,q3,q4,q5,q6").unwrap();
    for k in 0..4 {
        writeln!(pipe, "{}", row(0.6 * f64::from(k), 0.03 * f64::from(k))).unwrap();
        pipe.flush().unwrap();
        std::thread::sleep(Duration::from_millis(600));
    }
    drop(pipe);
    let r = stream.wait_within(Duration::from_secs(15));
    let out: serde_json::Value = serde_json::from_str(&r.stdout)
        .unwrap_or_else(|e| panic!("{e}: {} {}", r.stdout, r.stderr));
    assert_eq!(r.code, Some(0), "{out} {}", r.stderr);
    assert_eq!(
        (out["sent"].clone(), out["status"].clone()),
        (4.into(), "StreamEnded".into()),
        "{out}"
    );
    let end = out["positions"][0].as_f64().unwrap();
    assert!(
        (end - (q0[0] + 0.09)).abs() < 2e-3,
        "{out}: the last row not reached"
    );

    // A writer that says nothing after its first rows; Ctrl-C while it is quiet.
    let (stream, mut pipe) = Chasles::on(port, &["stream", "--json"]).spawn_piped();
    writeln!(
        pipe,
        "t,q1,q2,q3,q4,q5,q6\n{}\n{}",
        row(0.0, 0.09),
        row(0.05, 0.08)
    )
    .unwrap();
    pipe.flush().unwrap();
    std::thread::sleep(Duration::from_millis(700));
    let r = stream.signal("INT");
    assert!(
        r.elapsed < Duration::from_secs(2),
        "exited {:?} after Ctrl-C",
        r.elapsed
    );
    r.fails(130, &["stopped by Ctrl-C"]);
    drop(pipe);
    let mut c = Client::connect(port).expect("connects");
    let s = c.state().expect("state");
    assert!(s.fault.is_none(), "{s:?}");
    assert!(s.velocities.iter().all(|v| v.abs() < 1e-6), "{s:?}");
}
