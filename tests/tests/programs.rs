//! Waypoint programs end to end: a blended program uploaded and run by the client
//! library on the simulator (and the QEMU image), recorded at 1 kHz, within the
//! velocity, acceleration and jerk limits on every tick, through every via point
//! within its blend tolerance without stopping there; and `chasles run` /
//! `chasles plan program` from a TOML file (joints, by name, lines blended out of their
//! end), the device's time against the planned one.

use chasles_host::client::{Client, ProgramProgress, Seen, Update, WaitOptions};
use chasles_host::emulator::Emulator;
use chasles_tests::cli_harness::{scratch, start_qemu, start_sim, ur5_urdf, Chasles};
use chasles_wire::{Mode, MotionScale, MoveStatus, ProgramSegment, SegmentTarget, Telemetry};

/// Five via points around `q0` and back, blended (the last one a stop).
fn waypoints(q0: &[f32]) -> Vec<(Vec<f32>, f32)> {
    let offsets: [([f32; 6], f32); 5] = [
        ([0.5, -0.3, 0.4, 0.3, 0.4, 0.5], 0.08),
        ([0.9, 0.1, -0.2, 0.6, -0.3, 0.2], 0.1),
        ([0.3, 0.3, -0.5, -0.2, -0.6, -0.4], 0.05),
        ([-0.4, 0.0, 0.2, -0.5, 0.2, 0.3], 0.12),
        ([0.0; 6], 0.0),
    ];
    offsets
        .iter()
        .map(|(d, b)| (q0.iter().zip(d).map(|(q, d)| q + d).collect(), *b))
        .collect()
}

fn max_norm(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).fold(0f32, |m, (x, y)| m.max((x - y).abs()))
}

/// Runs the blended program with telemetry every tick and checks it tick by tick.
fn program_within_limits(emu: &Emulator) {
    let mut c = Client::connect(emu.port()).expect("connects");
    let model = c.model().expect("the model");
    let q0 = c.state().expect("state").positions.to_vec();
    let wps = waypoints(&q0);
    let segs: Vec<ProgramSegment> = wps
        .iter()
        .map(|(q, blend)| ProgramSegment {
            target: SegmentTarget::Joints(q.iter().copied().collect()),
            scale: MotionScale {
                speed: 0.8,
                accel: 1.0,
            },
            blend: *blend,
        })
        .collect();
    let program = c.upload_program(&segs).expect("the upload");
    assert_eq!(program.segments, 5);
    c.set_telemetry(1).expect("every tick");
    c.clear_updates();
    let mut frames: Vec<Telemetry> = Vec::new();
    let report = c
        .run_program(&program, &WaitOptions::default(), |p| {
            if let ProgramProgress::Seen(Seen::Update(Update::Telemetry(t))) = p {
                frames.push(t.clone());
            }
        })
        .expect("the program runs");
    let _ = c.set_telemetry(20);
    assert_eq!(report.status, MoveStatus::Reached);
    let ends: Vec<(u8, bool)> = report
        .segments
        .iter()
        .map(|s| (s.segment, s.blended))
        .collect();
    let all = [(0, true), (1, true), (2, true), (3, true), (4, false)];
    // Every segment's end, in order (events are replies: telemetry never crowds them
    // out of the device's transmit queue).
    assert_eq!(ends, all, "each segment's end reported in order");
    let running: Vec<&Telemetry> = frames.iter().filter(|f| f.mode == Mode::Program).collect();
    assert!(running.len() > 1000, "{} program frames", running.len());
    // Every running frame names its segment; they come in order.
    let segs_seen: Vec<u8> = running
        .iter()
        .map(|f| f.program.expect("the program's progress").segment)
        .collect();
    assert!(segs_seen.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(segs_seen.last(), Some(&4));
    // Each blended via point passed within its tolerance (the measured joints), and
    // the arm never stopped between the start and the last segment.
    for (k, (w, blend)) in wps.iter().enumerate().take(4) {
        let closest = running
            .iter()
            .filter(|f| f.program.is_some_and(|p| usize::from(p.segment) <= k + 1))
            .map(|f| max_norm(&f.positions, w))
            .fold(f32::INFINITY, f32::min);
        assert!(
            closest <= blend + 2e-3,
            "via point {k}: closest {closest} rad, tolerance {blend}"
        );
    }
    let slowest = running
        .iter()
        .skip(100)
        .filter(|f| f.program.is_some_and(|p| p.segment < 4))
        .map(|f| f.velocities.iter().fold(0f32, |m, v| m.max(v.abs())))
        .fold(f32::INFINITY, f32::min);
    assert!(
        slowest > 1e-2,
        "the arm stopped at a blended via point: {slowest}"
    );
    let lim = &model.limits;
    let dt = 1e-3f32;
    let (mut v_worst, mut a_worst, mut j_worst) = (0f32, 0f32, 0f32);
    for f in &frames {
        for (v, l) in f.velocities.iter().zip(lim) {
            v_worst = v_worst.max(v.abs() / l.velocity);
        }
    }
    let mut triples = 0;
    for w in frames.windows(3) {
        if w[1].tick.wrapping_sub(w[0].tick) != 1 || w[2].tick.wrapping_sub(w[1].tick) != 1 {
            continue;
        }
        triples += 1;
        for (i, l) in lim.iter().enumerate() {
            let (v0, v1, v2) = (w[0].velocities[i], w[1].velocities[i], w[2].velocities[i]);
            a_worst = a_worst.max((v2 - v1).abs() / dt / l.acceleration);
            j_worst = j_worst.max(((v2 - v1) - (v1 - v0)).abs() / (dt * dt) / l.jerk);
        }
    }
    eprintln!(
        "{} frames ({triples} consecutive triples), program {:.3} s: velocity {v_worst:.3}, \
         acceleration {a_worst:.3}, jerk {j_worst:.3} of the limits",
        frames.len(),
        report.total.as_secs_f64()
    );
    assert!(triples > 1000);
    assert!(v_worst <= 1.01 && a_worst <= 1.01 && j_worst <= 1.01);
    // Back at the start, holding.
    let end = c.state().expect("state");
    assert_eq!(end.mode, Mode::Hold);
    assert!(max_norm(&end.positions, &q0) < 2e-3);
    assert_eq!(end.program, None);
}

#[test]
fn a_blended_program_on_the_sim_stays_within_the_limits() {
    program_within_limits(&start_sim());
}

#[test]
#[cfg_attr(chasles_no_qemu, ignore = "no QEMU image: CHASLES_QEMU_ELF unset")]
fn qemu_a_blended_program_stays_within_the_limits() {
    program_within_limits(&start_qemu());
}

#[test]
fn chasles_run_and_plan_program_from_a_toml_file() {
    let sim = start_sim();
    let port = sim.port();
    let q0: Vec<f64> = Chasles::on(port, &["state", "--json"]).run().json()["positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let wps = waypoints(&q0.iter().map(|x| *x as f32).collect::<Vec<_>>());
    let dir = scratch("program-cli");
    let file = dir.join("program.toml");
    let mut text = String::from("speed = 0.8\n");
    for (k, (q, blend)) in wps.iter().enumerate() {
        let list: Vec<String> = q.iter().map(|x| x.to_string()).collect();
        if k == 1 {
            // By name (the device's joints are q1..q6).
            let named: Vec<String> = q
                .iter()
                .enumerate()
                .map(|(i, x)| format!("q{} = {x}", i + 1))
                .collect();
            text.push_str(&format!(
                "[[waypoint]]\njoints = {{ {} }}\nblend = {blend}\n",
                named.join(", ")
            ));
        } else {
            text.push_str(&format!(
                "[[waypoint]]\njoints = [{}]\nblend = {blend}\n",
                list.join(", ")
            ));
        }
    }
    std::fs::write(&file, &text).unwrap();
    let out = Chasles::on(port, &["run", file.to_str().unwrap(), "--json"])
        .run()
        .json();
    assert_eq!(out["status"], "Reached", "{out}");
    assert_eq!(out["segments"], 5, "{out}");
    assert_eq!(out["blended"], 4, "{out}");
    let ends = out["segment_ends"].as_array().unwrap();
    assert_eq!(ends.len(), 5);
    let run_s = out["total_seconds"].as_f64().unwrap();
    // The same program offline on the UR5's URDF (the sim's arm), and stop-and-go.
    let from: Vec<String> = q0.iter().map(|x| x.to_string()).collect();
    let urdf = ur5_urdf();
    // `chasles plan program FILE` on the sim's arm from `from`, as JSON or as text.
    let plan_program = |file: &std::path::Path, from: &str, json: bool| {
        let from = format!("--from={from}");
        let mut args = vec![
            "plan",
            "program",
            file.to_str().unwrap(),
            "--urdf",
            urdf.to_str().unwrap(),
            "--base",
            "base_link",
            "--tip",
            "tool0",
            &from,
        ];
        if json {
            args.push("--json");
        }
        Chasles::new(args).run()
    };
    let plan = plan_program(&file, &from.join(","), true).json();
    let total = plan["total_seconds"].as_f64().unwrap();
    let stop_and_go = plan["stop_and_go_seconds"].as_f64().unwrap();
    assert_eq!(plan["blended"], 4, "{plan}");
    eprintln!("run {run_s:.3} s; planned {total:.3} s, stop-and-go {stop_and_go:.3} s");
    assert!(total < stop_and_go, "{plan}");
    // The device's run took about the planned time (its host polls at 50 ms).
    assert!(
        (run_s - total).abs() < 0.1 * total + 0.2,
        "ran {run_s} s, planned {total} s"
    );
    // Text output: one line per segment and the total.
    let text_out = Chasles::on(port, &["run", file.to_str().unwrap()])
        .run()
        .ok();
    assert!(
        text_out.contains("segment 1 blended into the next"),
        "{text_out}"
    );
    assert!(text_out.contains("segment 5 reached"), "{text_out}");
    assert!(text_out.contains("5 segments, 4 blended"), "{text_out}");
    // Lines: the via point before a line is a stop; the line's end blends (2 cm of
    // the tool's origin) into the joint move to a pose's IK solution after it, which
    // blends into the last waypoint. The sim starts at the UR5's ready pose, whose tool
    // orientation these poses keep.
    let lines = dir.join("lines.toml");
    std::fs::write(
        &lines,
        "speed = 0.8\nblend = 0.02\n\
         [[waypoint]]\njoints = [0.3, -1.4, 1.6, -0.1, 1.3, 0.6]\n\
         [[waypoint]]\npose = { xyz = [-0.55, -0.1, 0.35], rpy = [1.4758, -0.3531, -1.0650] }\nspeed = 0.5\n\
         [[waypoint]]\npose = { xyz = [-0.6, -0.2, 0.3], rpy = [1.4758, -0.3531, -1.0650] }\nline = false\n\
         [[waypoint]]\njoints = [0, -1.2, 1.4, -0.3, 1.1, 0.4]\nblend = 0\n",
    )
    .unwrap();
    let out = Chasles::on(port, &["run", lines.to_str().unwrap(), "--json"])
        .run()
        .json();
    assert_eq!(out["status"], "Reached", "{out}");
    let blended: Vec<bool> = out["segment_ends"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["blended"].as_bool().unwrap())
        .collect();
    assert_eq!(blended, [false, true, true, false], "{out}");
    let run_s = out["total_seconds"].as_f64().unwrap();
    // The same program offline from the sim's start, as JSON and as text.
    let plan_lines = |json: bool| plan_program(&lines, "0,-1.2,1.4,-0.3,1.1,0.4", json);
    let plan = plan_lines(true).json();
    let total = plan["total_seconds"].as_f64().unwrap();
    eprintln!("lines: run {run_s:.3} s; planned {total:.3} s");
    assert!(
        total < plan["stop_and_go_seconds"].as_f64().unwrap(),
        "{plan}"
    );
    assert!(
        (run_s - total).abs() < 0.1 * total + 0.2,
        "ran {run_s} s, planned {total} s"
    );
    // The text says why the via point before the line, blend 0.02 asked for, stops.
    let text = plan_lines(false).ok();
    assert!(
        text.contains("segment 1 reached, stopped there (a line starts at rest")
            && text.contains("segment 2 blended into the next"),
        "{text}"
    );
    // A bad file is a usage error naming the waypoint; nothing runs.
    std::fs::write(&file, "[[waypoint]]\njoints = [0, 0]\n").unwrap();
    Chasles::on(port, &["run", file.to_str().unwrap()])
        .run()
        .fails(2, &["waypoint 1 has 2 joint values"]);
}
