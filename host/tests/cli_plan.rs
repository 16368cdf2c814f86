//! End-to-end tests of `chasles plan joints`: the planned trajectory of a joint move,
//! offline. The JSON summary against the CSV samples: the limits hold at every sample,
//! the samples integrate (q from q̇ by the trapezoid rule), the move starts at `--from`
//! and ends at `--to` at rest, scaling and `--joint-limits` change what they should,
//! and the duration is no shorter than independent lower bounds.

mod util;

use serde_json::Value;
use util::{csv, numbers, ur5, TestCommand};

const FROM: [f64; 6] = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4];
const TO: [f64; 6] = [1.5, -0.4, 0.2, -1.3, 1.6, -0.8];

fn plan(extra: &[&str]) -> TestCommand {
    let (from, to) = (
        format!("--from={}", csv(&FROM)),
        format!("--to={}", csv(&TO)),
    );
    let args = [from.as_str(), to.as_str()]
        .into_iter()
        .chain(extra.iter().copied());
    TestCommand::offline("plan joints", &ur5(), "base_link", "tool0", args)
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("chasles-cli-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The CSV: header and rows of numbers.
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect())
        .collect();
    (head, rows)
}

/// Checks a plan's CSV against its JSON summary; returns the largest |q̇|/v_max and
/// |q̈|/a_max seen.
fn check(v: &Value, path: &std::path::Path, period: f64) -> (f64, f64) {
    let n = 6;
    let (head, rows) = read_csv(path);
    assert_eq!(head.len(), 1 + 3 * n, "{head:?}");
    assert_eq!(head[0], "t_s");
    assert_eq!(head[1], "q1");
    assert_eq!(head[1 + n], "qd1");
    assert_eq!(head[1 + 2 * n], "qdd1");
    assert_eq!(rows.len() as u64, v["samples"].as_u64().unwrap());
    let duration = v["duration"].as_f64().unwrap();
    assert!(duration > 0.0, "{v}");
    let vmax: Vec<f64> = (0..n)
        .map(|j| v["limits"][j]["velocity"].as_f64().unwrap())
        .collect();
    let amax: Vec<f64> = (0..n)
        .map(|j| v["limits"][j]["acceleration"].as_f64().unwrap())
        .collect();
    let jmax: Vec<f64> = (0..n)
        .map(|j| v["limits"][j]["jerk"].as_f64().unwrap())
        .collect();
    // Starts at --from at rest, ends at --to at rest, at `duration`.
    let first = &rows[0];
    let last = rows.last().unwrap();
    assert_eq!(first[0], 0.0);
    assert!(
        (last[0] - duration).abs() < 1e-12,
        "{} vs {duration}",
        last[0]
    );
    for j in 0..n {
        assert!((first[1 + j] - FROM[j]).abs() < 1e-12, "{first:?}");
        assert_eq!(last[1 + j], TO[j], "final sample = target: {last:?}");
        assert!(first[1 + n + j].abs() < 1e-12 && last[1 + n + j].abs() < 1e-9);
        assert!(last[1 + 2 * n + j].abs() < 1e-6, "{last:?}");
    }
    // Evenly spaced samples, then the final one.
    for (k, r) in rows[..rows.len() - 1].iter().enumerate() {
        assert!((r[0] - k as f64 * period).abs() < 1e-9, "row {k}: {}", r[0]);
    }
    let (mut rv, mut ra) = (0.0f64, 0.0f64);
    let mut peak_v = vec![0.0f64; n];
    let mut peak_a = vec![0.0f64; n];
    for w in rows.windows(2) {
        let dt = w[1][0] - w[0][0];
        for j in 0..n {
            // q(t) from q̇ by the trapezoid rule: the error is O(jerk dt³).
            let dq = w[1][1 + j] - w[0][1 + j];
            let avg = 0.5 * (w[0][1 + n + j] + w[1][1 + n + j]) * dt;
            assert!(
                (dq - avg).abs() < 1e-6,
                "joint {j} at t={}: {dq} vs {avg}",
                w[0][0]
            );
            // q̇ from q̈ likewise: q̈ is piecewise linear, so the rule is exact but for
            // an interval holding a jerk switch, where it is off by at most j_max dt²/4.
            let dv = w[1][1 + n + j] - w[0][1 + n + j];
            let avg_a = 0.5 * (w[0][1 + 2 * n + j] + w[1][1 + 2 * n + j]) * dt;
            assert!(
                (dv - avg_a).abs() <= jmax[j] * dt * dt / 4.0 + 1e-12,
                "joint {j} at t={}: {dv} vs {avg_a}",
                w[0][0]
            );
            // The jerk limit between samples.
            let da = (w[1][1 + 2 * n + j] - w[0][1 + 2 * n + j]).abs();
            assert!(
                da <= jmax[j] * dt * (1.0 + 1e-9) + 1e-12,
                "joint {j}: jerk {}",
                da / dt
            );
        }
    }
    for r in &rows {
        for j in 0..n {
            let qd = r[1 + n + j].abs();
            let qdd = r[1 + 2 * n + j].abs();
            peak_v[j] = peak_v[j].max(qd);
            peak_a[j] = peak_a[j].max(qdd);
            rv = rv.max(qd / vmax[j]);
            ra = ra.max(qdd / amax[j]);
        }
    }
    assert!(rv <= 1.0 + 1e-9, "velocity limit exceeded: {rv}");
    assert!(ra <= 1.0 + 1e-9, "acceleration limit exceeded: {ra}");
    // The summary's peaks are the samples'.
    for (a, b) in numbers(&v["peak_velocity"]).iter().zip(&peak_v) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    for (a, b) in numbers(&v["peak_acceleration"]).iter().zip(&peak_a) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    // No joint can do better than its rest-to-rest bounds: distance over top speed,
    // and 2√(d/a) (accelerate half way, brake half way, no jerk limit).
    for j in 0..n {
        let d = (TO[j] - FROM[j]).abs();
        assert!(duration >= d / vmax[j] - 1e-9, "{v}");
        assert!(duration >= 2.0 * (d / amax[j]).sqrt() - 1e-9, "{v}");
    }
    (rv, ra)
}

#[test]
fn plan_joints_keeps_the_limits_and_ends_on_the_target() {
    let csv = scratch("full.csv");
    let v = plan(&["--csv", csv.to_str().unwrap(), "--json"]).json();
    let (rv, ra) = check(&v, &csv, 1e-3);
    // Time-optimal for the slowest joint: some limit is reached.
    assert!(rv > 0.9 || ra > 0.9, "no limit is used: {rv} {ra}");
    assert_eq!(v["joint_names"][0], "shoulder_pan_joint");
    assert_eq!(v["limits"][0]["velocity"], 3.15);
    assert_eq!(v["limits"][0]["acceleration"], 10.0);
    assert_eq!(v["limits"][0]["jerk"], 100.0);
    let full = v["duration"].as_f64().unwrap();

    // Half speed, half acceleration: the limits are halved and the move is longer.
    let csv = scratch("half.csv");
    let h = plan(&[
        "--speed",
        "0.5",
        "--accel",
        "0.5",
        "--period-ms",
        "2",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ])
    .json();
    check(&h, &csv, 2e-3);
    assert_eq!(h["limits"][0]["velocity"], 1.575);
    assert_eq!(h["limits"][0]["acceleration"], 5.0);
    assert!(
        h["duration"].as_f64().unwrap() > full * 1.2,
        "{h} vs {full}"
    );

    // The text form.
    let text = plan(&[]).stdout();
    assert!(text.starts_with("planned duration "), "{text}");
    assert!(text.contains("shoulder_pan_joint") && text.contains("wrist_3_joint"));
}

#[test]
fn plan_joints_uses_a_joint_limits_file() {
    let jl = scratch("joint_limits.yaml");
    std::fs::write(
        &jl,
        "joint_limits:\n  shoulder_pan_joint:\n    has_velocity_limits: true\n    max_velocity: 1.0\n    has_acceleration_limits: true\n    max_acceleration: 2.0\n    has_jerk_limits: true\n    max_jerk: 20\n",
    )
    .unwrap();
    let csv = scratch("limited.csv");
    let v = plan(&[
        "--joint-limits",
        jl.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ])
    .json();
    check(&v, &csv, 1e-3);
    assert_eq!(v["limits"][0]["velocity"], 1.0);
    assert_eq!(v["limits"][0]["acceleration"], 2.0);
    assert_eq!(v["limits"][0]["jerk"], 20.0);
    assert_eq!(v["limits"][1]["acceleration"], 10.0);
    // Joint 1 travels 1.5 rad at ≤ 1 rad/s: at least 1.5 s.
    assert!(v["duration"].as_f64().unwrap() > 1.5, "{v}");
    let peak = numbers(&v["peak_velocity"]);
    assert!(peak[0] <= 1.0 + 1e-9 && peak[0] > 0.9, "{peak:?}");

    // A file naming a joint the chain does not have.
    std::fs::write(
        &jl,
        "joint_limits:\n  nope_joint:\n    has_velocity_limits: true\n    max_velocity: 1.0\n",
    )
    .unwrap();
    plan(&["--joint-limits", jl.to_str().unwrap()])
        .assert_usage_error(&["names joint `nope_joint`", "shoulder_pan_joint"]);
}

#[test]
fn plan_joints_usage_errors() {
    let urdf = ur5();
    let u = urdf.to_str().unwrap();
    let base = [
        "plan",
        "joints",
        "--urdf",
        u,
        "--base",
        "base_link",
        "--tip",
        "tool0",
    ];
    let cases: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (
            vec!["--from=0,0,0", "--to=0,0,0,0,0,0"],
            vec!["--from has 3 values"],
        ),
        (
            vec!["--from=0,0,0,0,0,0", "--to=0,0,x,0,0,0"],
            vec!["value 3 of --to is `x`"],
        ),
        (
            vec!["--from=0,0,0,0,0,0", "--to=0,0,9,0,0,0"],
            vec![
                "to is outside the position limits of joint 3",
                "elbow_joint",
            ],
        ),
        (
            vec!["--from=0,0,0,0,0,0", "--to=0,0,1,0,0,0", "--speed", "0"],
            vec!["--speed 0 is not a fraction of the limits in [0.01, 1]"],
        ),
        (
            vec!["--from=0,0,0,0,0,0", "--to=0,0,1,0,0,0", "--accel", "1.01"],
            vec!["--accel 1.01 is not a fraction"],
        ),
        (
            vec!["--from=0,0,0,0,0,0", "--to=0,0,1,0,0,0", "--period-ms", "0"],
            vec!["--period-ms 0 is not a sample period"],
        ),
        (
            vec![
                "--from=0,0,0,0,0,0",
                "--to=0,0,1,0,0,0",
                "--period-ms",
                "-1",
            ],
            vec!["--period-ms -1"],
        ),
        (vec!["--to=0,0,1,0,0,0"], vec!["--from"]),
        // Refused before any sample is built (it used to build them all first: this
        // one would be 10^10 samples).
        (
            vec![
                "--from=0,0,0,0,0,0",
                "--to=0,0,1,0,0,0",
                "--period-ms",
                "0.0000001",
            ],
            vec!["more than 10000000 samples", "give a longer --period-ms"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend(extra);
        TestCommand::new(&args).assert_usage_error(&needles);
    }
}

#[test]
fn a_move_to_where_it_is_takes_no_time() {
    let q = csv(&FROM);
    let args = [format!("--from={q}"), format!("--to={q}"), "--json".into()];
    let v = TestCommand::offline("plan joints", &ur5(), "base_link", "tool0", args).json();
    assert_eq!(v["duration"], 0.0, "{v}");
    assert_eq!(v["samples"], 1, "{v}");
}

fn plan_pose(target: &[&str], extra: &[&str]) -> TestCommand {
    let from = format!("--from={}", csv(&FROM));
    let args = std::iter::once(from.as_str()).chain(target.iter().chain(extra).copied());
    TestCommand::offline("plan pose", &ur5(), "base_link", "tool0", args)
}

/// `chasles fk` of `q`: the 4×4 pose rows.
fn fk_pose(q: &[f64]) -> Vec<Vec<f64>> {
    let v = TestCommand::fk(&ur5(), "base_link", "tool0", q, &["--json"]).json();
    util::matrix(&v["pose"], 4, 4)
}

#[test]
fn plan_pose_stays_on_the_segment_and_ends_on_the_pose() {
    let start = fk_pose(&FROM);
    let p0 = [start[0][3], start[1][3], start[2][3]];
    // 12 cm along x, 6 cm down, same orientation.
    let p1 = [p0[0] + 0.12, p0[1], p0[2] - 0.06];
    let m: Vec<String> = (0..4)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| {
            let x = if c == 3 && r < 3 { p1[r] } else { start[r][c] };
            format!("{x:?}")
        })
        .collect();
    let pose_arg = format!("--pose={}", m.join(","));
    let csv = scratch("line.csv");
    let v = plan_pose(&[&pose_arg], &["--csv", csv.to_str().unwrap(), "--json"]).json();
    let duration = v["duration"].as_f64().unwrap();
    let length = ((0.12f64).powi(2) + (0.06f64).powi(2)).sqrt();
    assert!(
        (v["length"].as_f64().unwrap() - length).abs() < 1e-12,
        "{v}"
    );
    assert!(v["angle"].as_f64().unwrap() < 1e-9, "{v}");
    // At 0.25 m/s the line takes at least length / 0.25 s, and 2√(L/1 m/s²).
    assert!(duration >= length / 0.25 - 1e-9, "{v}");
    assert!(duration >= 2.0 * length.sqrt() - 1e-9, "{v}");
    assert_eq!(v["within_joint_limits"], true, "{v}");

    let (head, rows) = read_csv(&csv);
    assert_eq!(&head[..5], ["t_s", "s", "x", "y", "z"]);
    assert_eq!(rows.len() as u64, v["samples"].as_u64().unwrap());
    let d = [p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]];
    let mut worst = 0.0f64;
    for r in &rows {
        // Distance of the sampled tool origin from the segment's point at s.
        let s = r[1];
        assert!((0.0..=1.0).contains(&s));
        let off: f64 = (0..3)
            .map(|i| (r[2 + i] - (p0[i] + s * d[i])).powi(2))
            .sum::<f64>()
            .sqrt();
        worst = worst.max(off);
    }
    assert!(worst < 1e-9, "off the segment by {worst} m");
    for w in rows.windows(2) {
        let dt = w[1][0] - w[0][0];
        assert!(w[1][1] >= w[0][1] - 1e-12, "s goes back");
        let step: f64 = (0..3)
            .map(|i| (w[1][2 + i] - w[0][2 + i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            step <= 0.25 * dt * (1.0 + 1e-6) + 1e-12,
            "faster than 0.25 m/s"
        );
    }
    let first = &rows[0];
    let last = rows.last().unwrap();
    assert_eq!(last[1], 1.0);
    for j in 0..6 {
        assert!((first[5 + j] - FROM[j]).abs() < 1e-12);
    }
    // The joints along the way reach the line: FK (independently, by `chasles fk`) of
    // the joints at five samples, the last one included.
    for r in (1..=5).map(|k| &rows[(rows.len() - 1) * k / 5]) {
        let q: Vec<f64> = r[5..11].to_vec();
        let g = fk_pose(&q);
        for i in 0..3 {
            assert!((g[i][3] - r[2 + i]).abs() < 1e-8, "{g:?} vs {r:?}");
            for c in 0..3 {
                assert!((g[i][c] - start[i][c]).abs() < 1e-8, "orientation kept");
            }
        }
    }
    // At rest at both ends; the CSV's velocities integrate to the positions.
    for j in 0..6 {
        assert!(first[11 + j].abs() < 1e-12 && last[11 + j].abs() < 1e-9);
    }
    for w in rows.windows(2) {
        let dt = w[1][0] - w[0][0];
        for j in 0..6 {
            let dq = w[1][5 + j] - w[0][5 + j];
            let avg = 0.5 * (w[0][11 + j] + w[1][11 + j]) * dt;
            assert!((dq - avg).abs() < 1e-7, "joint {j}: {dq} vs {avg}");
        }
    }

    // The same target as --xyz/--rpy plans the same move; half speed takes longer.
    // R = Rz(yaw) Ry(pitch) Rx(roll) read off the start rotation.
    let rpy = [
        start[2][1].atan2(start[2][2]),
        -start[2][0].asin(),
        start[1][0].atan2(start[0][0]),
    ];
    let xyz = format!("--xyz={}", util::csv(&p1));
    let rpy = format!("--rpy={}", util::csv(&rpy));
    let same = plan_pose(&[&xyz, &rpy], &["--json"]).json();
    assert!(
        (same["duration"].as_f64().unwrap() - duration).abs() < 1e-9,
        "{same}"
    );
    let slow = plan_pose(&[&xyz, &rpy], &["--speed", "0.5", "--json"]).json();
    assert!(
        slow["duration"].as_f64().unwrap() > duration * 1.3,
        "{slow}"
    );
    let text = plan_pose(&[&xyz, &rpy], &[]).stdout();
    assert!(
        text.starts_with("planned duration ") && text.contains("straight line"),
        "{text}"
    );
}

#[test]
fn plan_pose_refuses_what_a_line_cannot_do() {
    plan_pose(&["--xyz=3,0,0.5", "--rpy=0,0,0"], &[])
        .assert_usage_error(&["leaves the workspace", "plan joints"]);
    plan_pose(&[], &[]).assert_usage_error(&["no target pose", "--xyz"]);
    plan_pose(&["--pose=1,0,0,0,0,1,0,0,0,0,2,0,0,0,0,1"], &[])
        .assert_usage_error(&["--pose is not a rigid transform"]);
    plan_pose(&["--pose=1,0,0"], &[]).assert_usage_error(&["--pose has 3 values"]);
    plan_pose(&["--xyz=0.3,0,0.5", "--rpy=0,0,0"], &["--accel", "0"])
        .assert_usage_error(&["--accel 0 is not a fraction"]);
}
