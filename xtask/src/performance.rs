//! `cargo xtask performance`: writes `docs/performance.md` from one run on this tree of
//! the measurements that check their own figures.
//!
//! 1. The firmware images (`cargo xtask firmware`, QEMU and Nucleo-F446RE): sizes from
//!    the ELF's sections; the run fails when an image is over its flash or RAM budget.
//! 2. The on-target bench image under QEMU `-icount shift=0` (`cargo xtask bench-mcu`):
//!    instruction counts; the run fails when the image reports a failed check (its own
//!    bounds on the controller tick) or the control step, FK or the tick's stack is
//!    over its goal.
//! 3. `chasles demo` on the QEMU image: the summary, and its plot copied to
//!    `docs/demo-run.svg`; the demo fails unless every move reaches its target within
//!    its tolerance.
//! 4. The link benchmark (`host/examples/latency.rs`) on the simulator and on QEMU:
//!    round trips (measured, not bounded: they follow the host's load) and 1 kHz
//!    telemetry, which must arrive without a lost frame.
//!
//! Host (criterion) benchmarks assert no timing, so the document says how to run them
//! and quotes none of their figures.

use std::path::Path;
use std::process::Command;

use crate::firmware::{
    self, Board, Figure, Sizes, FK_GOAL, STACK_BUDGET, STEP_GOAL, TICK_STACK_BUDGET,
};

/// One image's row of the size table.
struct ImageRow {
    name: &'static str,
    sizes: Sizes,
    board: Board,
}

/// Thousands separated by commas: `117256` → `117,256`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The bound a figure of the bench is held to, and by whom; `None` when none is.
fn bench_bound(name: &str) -> Option<String> {
    if name == "fk" {
        Some(format!("≤ {} (`bench-mcu`)", grouped(FK_GOAL)))
    } else if name.starts_with("control step: controller tick") {
        Some(format!("≤ {} (`bench-mcu`)", grouped(STEP_GOAL)))
    } else if name.starts_with("controller tick stack") {
        Some(format!("≤ {} B (`bench-mcu`)", grouped(TICK_STACK_BUDGET)))
    } else if name.starts_with("controller tick (straight-line pose move, with inertias") {
        Some("< 20,000 (bench image)".into())
    } else if name.starts_with("controller tick (straight-line pose move, link polled") {
        Some("< 10,000 (bench image)".into())
    } else if firmware::REPLAN_FIGURES.iter().any(|p| name.starts_with(p)) {
        Some(format!(
            "≤ {} (`bench-mcu`)",
            grouped(firmware::REPLAN_GOAL)
        ))
    } else if name.starts_with("controller tick (streaming, a new joint target") {
        Some("< 150,000 (bench image)".into())
    } else {
        None
    }
}

/// The bench's goals that `cargo xtask bench-mcu` enforces, enforced here too.
fn check_bench(figures: &[Figure]) -> Result<(), String> {
    let find = |p: &str| {
        figures
            .iter()
            .find(|f| f.name.starts_with(p))
            .map(|f| f.value)
    };
    let step = find("control step: controller tick").ok_or("the bench printed no control step")?;
    let fk = figures
        .iter()
        .find(|f| f.name == "fk")
        .map(|f| f.value)
        .ok_or("the bench printed no FK figure")?;
    let stack = firmware::deepest_tick_stack(figures).ok_or("the bench printed no tick stack")?;
    let mut missed = Vec::new();
    if step > STEP_GOAL {
        missed.push(format!("control step {step} > {STEP_GOAL} instructions"));
    }
    if fk > FK_GOAL {
        missed.push(format!("FK {fk} > {FK_GOAL} instructions"));
    }
    if stack > TICK_STACK_BUDGET {
        missed.push(format!("tick stack {stack} B > {} B", TICK_STACK_BUDGET));
    }
    missed.extend(firmware::replan_missed(figures));
    if missed.is_empty() {
        Ok(())
    } else {
        Err(format!("MCU goals missed: {}", missed.join(", ")))
    }
}

/// The number after `"field":` inside the object that follows `"key":` in `json`
/// (the latency example's flat `--json` line).
fn json_number(json: &str, key: &str, field: &str) -> Option<f64> {
    let obj = json.split_once(&format!("\"{key}\":{{"))?.1;
    let obj = obj.split_once('}')?.0;
    let v = obj.split_once(&format!("\"{field}\":"))?.1;
    let end = v.find([',', '}']).unwrap_or(v.len());
    v.get(..end)?.trim().parse().ok()
}

/// The number after `"key":` at the top level of the Python benchmark's `--json`.
fn json_top(json: &str, key: &str) -> Option<f64> {
    let v = json.split_once(&format!("\"{key}\":"))?.1;
    let end = v.find([',', '}', '\n']).unwrap_or(v.len());
    v.get(..end)?.trim().parse().ok()
}

/// The Python benchmark's table rows, after checking its goals.
fn python_rows(json: &str) -> Result<String, String> {
    let n = |key: &str| {
        json_top(json, key).ok_or_else(|| format!("the Python benchmark's JSON has no `{key}`"))
    };
    let (batch, single) = (n("batch_ratio")?, n("single_overhead_ratio")?);
    let worst = n("worst_difference")?;
    if batch < 3.0 || single > 2.0 || worst > 1e-12 {
        return Err(format!(
            "Python goals missed: batch {batch:.2}x faster than Pinocchio (goal >= 3), \
             single call {single:.2}x Pinocchio's (goal <= 2), worst difference {worst:.1e} \
             (bound 1e-12)"
        ));
    }
    Ok(format!(
        "| batched FK + J^s + J^b, 10,000 configurations: Pinocchio loop | {:.1} ms | — |\n\
         | the same, chasles `kinematics(Q)` | {:.1} ms | — |\n\
         | **batch speed-up over Pinocchio** | **{batch:.1}x** | >= 3x |\n\
         | the same as three calls, `fk` + 2 `jacobian` | {:.1}x | — |\n\
         | one `fk(q)`, chasles | {:.2} µs | — |\n\
         | one `forwardKinematics`, Pinocchio | {:.2} µs | — |\n\
         | **single-call cost relative to Pinocchio** | **{single:.2}x** | <= 2x |\n\
         | worst difference over the batch | {worst:.1e} | <= 1e-12 |\n",
        n("batch_pinocchio_s")? * 1e3,
        n("batch_chasles_kinematics_s")? * 1e3,
        n("batch_ratio_three_calls")?,
        n("single_chasles_fk_us")?,
        n("single_pinocchio_forward_kinematics_us")?,
    ))
}

/// Runs `cmd`; its stdout, or an error naming `what` with its stderr.
fn output_of(mut cmd: Command, what: &str) -> Result<String, String> {
    eprintln!("xtask: {what}");
    let o = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    if !o.status.success() {
        return Err(format!(
            "{what}: failed ({}):\n{out}{}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    Ok(out)
}

/// The link benchmark's figures on one emulator: a table row, after its checks.
fn link_row(json: &str, board: &str) -> Result<String, String> {
    let n = |key: &str, field: &str| {
        json_number(json, key, field)
            .ok_or_else(|| format!("link benchmark on {board}: no {key}.{field} in {json}"))
    };
    let lost = n("telemetry", "lost")?;
    let gaps = n("telemetry", "gaps")?;
    let dropped = n("telemetry", "device_tx_dropped")?;
    if lost != 0.0 || gaps != 0.0 || dropped != 0.0 {
        return Err(format!(
            "link benchmark on {board}: 1 kHz telemetry lost {lost} frames ({gaps} gaps, \
             device tx_dropped {dropped}); none may be lost"
        ));
    }
    Ok(format!(
        "| {board} | {:.0} µs ({:.0}) | {:.1} µs ({:.1}) | {:.0} µs | {} of {} received, 0 lost |\n",
        n("ping_random_phase_us", "median")?,
        n("ping_random_phase_us", "p90")?,
        n("ping_us", "median")?,
        n("ping_us", "p90")?,
        n("get_state_us", "median")?,
        grouped(n("telemetry", "received")? as u64),
        grouped(n("telemetry", "expected")? as u64),
    ))
}

/// `cargo xtask performance`.
pub fn performance(root: &Path, args: &[String]) -> Result<(), String> {
    if let Some(a) = args.first() {
        return Err(format!("unknown argument `{a}` (performance takes none)"));
    }
    let load = load_average();
    // 1. Images and their budgets.
    let images = firmware::build(root)?;
    let qemu = firmware::report_sizes(&images.elf)?;
    firmware::nucleo(root)?;
    let cross = root.join("target").join("cross");
    let mut rows = vec![ImageRow {
        name: "QEMU mps2-an386 (`chasles-qemu`)",
        sizes: qemu,
        board: Board::Qemu,
    }];
    for (name, file) in [
        (
            "Nucleo-F446RE, steppers (`chasles-nucleo`)",
            "chasles-nucleo-steppers",
        ),
        (
            "Nucleo-F446RE, Feetech servos (`--features feetech`)",
            "chasles-nucleo-feetech",
        ),
    ] {
        rows.push(ImageRow {
            name,
            sizes: firmware::report_sizes_for(&cross.join(file), Board::NucleoF446re)?,
            board: Board::NucleoF446re,
        });
    }

    // 2. Instruction counts on the Cortex-M4F.
    let figures = firmware::run_bench(&images.bench)?;
    check_bench(&figures)?;

    // 3. The demo on the QEMU image.
    let bin = crate::demo::build_host_tools(root)?;
    crate::demo::build_latency(root)?;
    let mut d = Command::new(bin.join("chasles"));
    d.current_dir(root)
        .env("CHASLES_SIM", bin.join("chasles-sim"))
        .env("CHASLES_QEMU_ELF", &images.elf)
        .args(["demo", "--qemu", "--out"])
        .arg(root.join("target").join("demo"));
    let demo = output_of(d, "chasles demo on the QEMU image")?;
    // The README's plot is this run's.
    let plot = root.join("target").join("demo").join("run.svg");
    let docs_plot = root.join("docs").join("demo-run.svg");
    std::fs::copy(&plot, &docs_plot)
        .map_err(|e| format!("{} -> {}: {e}", plot.display(), docs_plot.display()))?;
    // The README's streamed path: a 30 Hz stream on the QEMU image.
    stream_plot(
        &bin,
        &images.elf,
        &root.join("docs").join("stream-path.svg"),
    )?;

    // 4. The serial link, on the simulator and on QEMU.
    let mut link = String::new();
    for (flag, board) in [("--host", "host simulator"), ("--qemu", "QEMU image")] {
        let mut c = Command::new(bin.join("examples").join("latency"));
        c.current_dir(root)
            .env("CHASLES_SIM", bin.join("chasles-sim"))
            .env("CHASLES_QEMU_ELF", &images.elf)
            .args([flag, "--json"]);
        let json = output_of(c, &format!("link benchmark on the {board}"))?;
        link.push_str(&link_row(json.trim(), board)?);
    }

    // 5. Python against Pinocchio's Python API.
    let (_, py_json) = crate::python::bench_figures(root)?;
    let python = python_rows(&py_json)?;

    let md = render(&rows, &figures, &demo, &link, &python, &load);
    let p = root.join("docs").join("performance.md");
    std::fs::write(&p, md).map_err(|e| format!("{}: {e}", p.display()))?;
    eprintln!("xtask: wrote {}", p.display());
    Ok(())
}

/// The demo's summary without the line naming where it wrote its files (a path of
/// this machine).
fn demo_summary(out: &str) -> String {
    let mut s = String::new();
    for l in out.trim_matches('\n').lines() {
        if !l.starts_with("wrote ") {
            s.push_str(l.trim_end());
            s.push('\n');
        }
    }
    s
}

/// The machine's 1, 5 and 15 minute load averages, as `/proc/loadavg` gives them.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|l| {
            let v: Vec<&str> = l.split_whitespace().take(3).collect();
            (v.len() == 3).then(|| v.join(", "))
        })
        .unwrap_or_else(|| "unknown".into())
}

/// The document.
fn render(
    rows: &[ImageRow],
    figures: &[Figure],
    demo: &str,
    link: &str,
    python: &str,
    load: &str,
) -> String {
    let mut md = String::from(
        "# Performance: measured figures\n\n\
         Generated by `cargo xtask performance` (do not edit by hand) from one run on this\n\
         tree. Each figure below comes from a run that checks it: the run fails, and this\n\
         file is not written, when an image is over its budget, the on-target bench\n\
         reports a failed check or misses a goal, a demo move misses its target, or the\n\
         1 kHz telemetry loses a frame. A figure with no bound in its row is measured by\n\
         such a run but not held to a number. Robustness figures (stop times after link\n\
         loss, e-stop latencies through the broker, floods) are in [robustness.md](robustness.md),\n\
         written the same way by `cargo xtask robustness`.\n\n",
    );
    md.push_str(&format!(
        "The host's load average (1, 5, 15 min) when the run started: {load}; \
         {} CPUs. Timings on the emulators follow it.\n\n",
        std::thread::available_parallelism().map_or(0, usize::from)
    ));

    md.push_str(&format!(
        "## 1. Firmware images\n\n\
         `cargo xtask firmware` and `cargo xtask firmware --board nucleo-f446re`: sizes from\n\
         the ELF's sections, release build (`lto`, one codegen unit). Static RAM is\n\
         data + bss + the {} KiB stack budget. The task fails above either budget.\n\n\
         | image | text | data | bss | flash (text + data) | flash budget | static RAM | RAM budget |\n\
         |---|---|---|---|---|---|---|---|\n",
        STACK_BUDGET / 1024
    ));
    for r in rows {
        let (fb, rb) = r.board.budgets();
        let s = r.sizes;
        md.push_str(&format!(
            "| {} | {} B | {} B | {} B | **{} B** | {} B | {} B | {} B |\n",
            r.name,
            grouped(s.text),
            grouped(s.data),
            grouped(s.bss),
            grouped(s.text + s.data),
            grouped(fb),
            grouped(s.data + s.bss + STACK_BUDGET),
            grouped(rb),
        ));
    }

    md.push_str(
        "\n## 2. Cortex-M4F instruction counts\n\n\
         `cargo xtask bench-mcu`: the bench image (`firmware/src/bin/qemu_bench.rs`) under\n\
         QEMU `-icount shift=0`, which counts one per Thumb-2 instruction (not cycles),\n\
         calibrated against a loop of known length; 6-DoF, `f32`, the built-in UR5-class\n\
         model. The image checks its own results (FK against the body form, a finite\n\
         command, the dynamics' identities, the receive ring on the target's atomics, the\n\
         pose move reaching its target within 1.5 mm) and exits with failure when one\n\
         fails.\n\n\
         | routine | instructions | asserted bound |\n|---|---|---|\n",
    );
    for f in figures {
        let (name, goal) = match f.name.split_once(" (goal <= ") {
            Some((n, g)) => (n, g.strip_suffix(')').map(str::to_owned)),
            None => (f.name.as_str(), None),
        };
        let bound = match (bench_bound(name), goal) {
            (Some(b), _) => b,
            (None, Some(g)) => format!("goal {g}, not asserted"),
            (None, None) => "—".into(),
        };
        let unit = if name.contains("stack") { " B" } else { "" };
        md.push_str(&format!(
            "| {name} | {}{unit} | {bound} |\n",
            grouped(f.value)
        ));
    }

    md.push_str(
        "\n## 3. The demo\n\n\
         `chasles demo --qemu` (what `cargo xtask demo` runs): the bundled UR5 uploaded to\n\
         the QEMU image and driven through joint moves, straight lines and a joint-space\n\
         pose move. The demo fails unless every move ends `Reached`: pose moves within\n\
         0.5 mm and 5 mrad of their targets, joint moves at their targets.\n\n```text\n",
    );
    md.push_str(&demo_summary(demo));
    md.push_str("```\n");

    md.push_str(
        "\n## 4. Serial link\n\n\
         `cargo xtask bench-link` (`host/examples/latency.rs`, release build, over the\n\
         pseudo-terminal): 2,000 pings at random moments of the control period, 2,000 back\n\
         to back, 501 `GetState`s, then telemetry at 1 kHz (every control tick) for 10 s.\n\
         Checked: no telemetry frame lost, no gap, nothing dropped by the device. The\n\
         round trips are measured only: they follow the host's load (QEMU's\n\
         pseudo-terminal sets its figure, not the firmware).\n\n\
         | emulator | ping at random moments, median (p90) | ping back to back, median (p90) | GetState, median | 1 kHz telemetry, 10 s |\n\
         |---|---|---|---|---|\n",
    );
    md.push_str(link);

    md.push_str(
        "\n## 5. Python against Pinocchio\n\n\
         `cargo xtask bench-python` (`python/bench/bench_pinocchio.py`): `import chasles`\n\
         beside Pinocchio's Python API (`pin` from PyPI) in the same run, on the bundled\n\
         UR5, medians of repeated runs. Batched: the tool pose and the space and body\n\
         Jacobians of 10,000 random configurations (chasles: one `Robot.kinematics(Q)`\n\
         call; Pinocchio: its faster of two Python loops). Single call: one `fk(q)`\n\
         against one `pinocchio.forwardKinematics`. Checked: both agree to 1e-12 on the\n\
         batch, the batch is at least 3x faster, a single call costs at most 2x\n\
         Pinocchio's.\n\n\
         | figure | value | asserted bound |\n|---|---|---|\n",
    );
    md.push_str(python);

    md.push_str(
        "\n## 6. Host benchmarks (not asserted, so not quoted)\n\n\
         Criterion timings depend on the machine and its load and no test holds them to a\n\
         bound, so none is quoted here. To measure on your machine (the bench crate builds\n\
         C++ peers and needs `cmake`; it is outside `cargo xtask test`):\n\n\
         ```sh\n\
         cargo bench -p chasles-bench --bench kinematics   # FK, FK + J^s + J^b vs the k crate\n\
         cargo bench -p chasles-bench --bench ik           # closed-form IK vs ik-geo; numeric IK vs k\n\
         cargo bench -p chasles-bench --bench trajectory   # jerk-limited plans and samples, f64 and f32\n\
         cargo bench -p chasles-bench --bench dynamics     # RNEA, CRBA, g(q)\n\
         cargo xtask crosscheck --bench                    # Pinocchio's C++ FK/Jacobian timed beside chasles\n\
         ```\n\n\
         The IK bench checks before it times: the closed-form and `ik-geo` solution sets\n\
         agree on its UR5 and PUMA-560 targets, and the numeric solver reaches all 1,000\n\
         targets of each set near the joint limits. `bench/examples/count.rs` and\n\
         `ik_count.rs` run the same work under `valgrind --tool=callgrind` for exact\n\
         instruction counts on the host.\n",
    );
    md
}

/// Streams a 3 s smooth path at 30 Hz to the QEMU image (`chasles sim --qemu`, then
/// `chasles stream --plot`) and writes the plot of its targets and joint positions to
/// `out`.
fn stream_plot(bin: &Path, elf: &Path, out: &Path) -> Result<(), String> {
    use std::io::BufRead as _;
    let mut sim = Command::new(bin.join("chasles"))
        .env("CHASLES_QEMU_ELF", elf)
        .args(["sim", "--qemu", "--for", "60"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .map_err(|e| format!("chasles sim --qemu: {e}"))?;
    let mut port = String::new();
    let read = sim
        .stdout
        .take()
        .map(|o| std::io::BufReader::new(o).read_line(&mut port));
    let result = (|| {
        if !matches!(read, Some(Ok(n)) if n > 0) {
            return Err("chasles sim --qemu printed no port".to_owned());
        }
        let port = port.trim();
        let state = output_of(
            {
                let mut c = Command::new(bin.join("chasles"));
                c.args(["state", "--json", "--port", port]);
                c
            },
            "chasles state on the QEMU image",
        )?;
        let q0 = json_numbers(&state, "positions")
            .ok_or_else(|| format!("chasles state --json has no positions: {state}"))?;
        let mut csv = String::from("t");
        for j in 1..=q0.len() {
            csv.push_str(&format!(",q{j}"));
        }
        csv.push('\n');
        for k in 0..=90 {
            let t = f64::from(k) / 30.0;
            csv.push_str(&format!("{t}"));
            for (i, q) in q0.iter().enumerate() {
                let (f, a) = (0.25 + 0.05 * i as f64, 0.25 + 0.03 * i as f64);
                let x = q + a * (std::f64::consts::TAU * f * t).sin();
                csv.push_str(&format!(",{x:.6}"));
            }
            csv.push('\n');
        }
        let file = std::env::temp_dir().join(format!("chasles-stream-{}.csv", std::process::id()));
        std::fs::write(&file, csv).map_err(|e| format!("{}: {e}", file.display()))?;
        let mut c = Command::new(bin.join("chasles"));
        c.arg("stream")
            .arg(&file)
            .args(["--port", port, "--plot"])
            .arg(out);
        let said = output_of(c, "chasles stream on the QEMU image");
        let _ = std::fs::remove_file(&file);
        eprintln!("xtask: {}", said?.trim());
        Ok(())
    })();
    let _ = sim.kill();
    let _ = sim.wait();
    result
}

/// The array of numbers under `"key"` in a one-level JSON object (`chasles state
/// --json`'s `positions`).
fn json_numbers(json: &str, key: &str) -> Option<Vec<f64>> {
    let at = json.find(&format!("\"{key}\""))?;
    let rest = &json[at..];
    let open = rest.find('[')?;
    let close = rest[open..].find(']')? + open;
    rest[open + 1..close]
        .split(',')
        .map(|x| x.trim().parse().ok())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grouped_inserts_commas_every_three_digits() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1000), "1,000");
        assert_eq!(grouped(117_256), "117,256");
        assert_eq!(grouped(1_234_567), "1,234,567");
    }

    #[test]
    fn state_positions_are_read() {
        let j = r#"{"mode":"holding","positions":[0.0, -1.2,1.4],"velocities":[0,0,0]}"#;
        assert_eq!(
            super::json_numbers(j, "positions"),
            Some(vec![0.0, -1.2, 1.4])
        );
        assert_eq!(super::json_numbers(j, "tool"), None);
    }

    #[test]
    fn python_rows_hold_the_goals() {
        let ok = r#"{
  "worst_difference": 2.2e-16,
  "batch_pinocchio_s": 0.1,
  "batch_chasles_kinematics_s": 0.003,
  "batch_ratio": 33.3,
  "batch_ratio_three_calls": 12.0,
  "single_chasles_fk_us": 1.5,
  "single_pinocchio_forward_kinematics_us": 1.0,
  "single_overhead_ratio": 1.5
}"#;
        let rows = python_rows(ok).unwrap();
        assert!(rows.contains("**33.3x**"), "{rows}");
        assert!(rows.contains("**1.50x**"), "{rows}");
        let slow = ok.replace("\"batch_ratio\": 33.3", "\"batch_ratio\": 2.9");
        assert!(python_rows(&slow).unwrap_err().contains("batch 2.90x"));
        let heavy = ok.replace(
            "\"single_overhead_ratio\": 1.5",
            "\"single_overhead_ratio\": 2.1",
        );
        assert!(python_rows(&heavy).is_err());
        assert!(python_rows("{}").unwrap_err().contains("no `batch_ratio`"));
    }

    #[test]
    fn json_number_reads_a_field_of_a_nested_object() {
        let j = r#"{"board":"sim","ping_us":{"median":11.6,"p90":22.6},"telemetry":{"hz":1000,"lost":0}}"#;
        assert_eq!(json_number(j, "ping_us", "median"), Some(11.6));
        assert_eq!(json_number(j, "ping_us", "p90"), Some(22.6));
        assert_eq!(json_number(j, "telemetry", "lost"), Some(0.0));
        assert_eq!(json_number(j, "telemetry", "median"), None);
        assert_eq!(json_number(j, "missing", "lost"), None);
    }

    #[test]
    fn link_row_refuses_lost_telemetry() {
        let ok = r#"{"ping_random_phase_us":{"median":121.0,"p90":166.0},"ping_us":{"median":11.6,"p90":22.6},"get_state_us":{"median":90.0},"telemetry":{"received":9816,"expected":9816,"lost":0,"gaps":0,"device_tx_dropped":0}}"#;
        let row = link_row(ok, "sim").expect("no frame lost");
        assert!(row.contains("9,816 of 9,816 received, 0 lost"), "{row}");
        let lost = ok.replace("\"lost\":0", "\"lost\":3");
        assert!(link_row(&lost, "sim").is_err());
    }

    #[test]
    fn demo_summary_drops_the_machine_paths() {
        let out =
            "\nchasles demo on x\n  1  joints  Reached  \n\nwrote /a/run.csv and /a/run.svg\n";
        assert_eq!(
            demo_summary(out),
            "chasles demo on x\n  1  joints  Reached\n\n"
        );
    }

    #[test]
    fn bench_goals_fail_above_their_bounds() {
        let fig = |name: &str, value| Figure {
            name: name.into(),
            value,
        };
        let mut f = vec![
            fig("fk", FK_GOAL),
            fig(
                "control step: controller tick (straight-line pose move, ...)",
                STEP_GOAL,
            ),
            fig("controller tick stack (model upload)", TICK_STACK_BUDGET),
            fig(firmware::REPLAN_FIGURES[0], firmware::REPLAN_GOAL),
            fig(
                &format!("{} (6 joints, ...)", firmware::REPLAN_FIGURES[1]),
                firmware::REPLAN_GOAL,
            ),
        ];
        assert!(check_bench(&f).is_ok());
        f[4].value = firmware::REPLAN_GOAL + 1;
        assert!(check_bench(&f).is_err(), "a re-plan over its goal");
        f[4].value = firmware::REPLAN_GOAL;
        assert!(
            check_bench(&f[..4]).is_err(),
            "a missing re-plan figure is an error"
        );
        f[0].value = FK_GOAL + 1;
        assert!(check_bench(&f).is_err());
        assert!(
            check_bench(&f[1..]).is_err(),
            "a missing FK figure is an error"
        );
    }
}
