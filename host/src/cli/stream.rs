//! `chasles stream`: stream timestamped targets (CSV, from a file or stdin) to the
//! device, which follows the latest of them on jerk-limited trajectories.

use std::io::{BufRead, Read as _};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use chasles_core::nalgebra::{Quaternion, UnitQuaternion};
use chasles_host::client::{check_schedule, Client, StreamOptions, StreamReport, Update};
use chasles_host::offline::{ik_path, Constraint, IkPathError};
use chasles_host::record::Recording;
use chasles_host::text;
use chasles_wire::{Mode, MotionScale, MoveStatus, WirePose};
use clap::Args;
use serde_json::json;

use super::device::{self, DeviceArgs};
use super::{emit, emit_json, Interrupted, UsageError};

/// Arguments of `chasles stream`.
#[derive(Debug, Args)]
pub struct StreamArgs {
    /// The targets: CSV with a header `t,q1,...,qN` (seconds, joint units),
    /// `t,x,y,z,qx,qy,qz,qw` (seconds, metres, a unit quaternion) or, with
    /// --position-only or --axis, `t,x,y,z`; `-` or nothing reads standard input.
    #[arg(value_name = "FILE")]
    file: Option<String>,
    /// Send the rows at this rate instead of at their `t` (the `t` column may then be
    /// left out).
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// The stream's deadline: the device ramps to a stop when the next target is later
    /// than this [default: three target periods, from 50 ms to 5 s].
    #[arg(long, value_name = "MS")]
    deadline: Option<u16>,
    #[command(flatten)]
    partial: super::ik::PartialGoalArgs,
    /// With --position-only or --axis: the most any joint may change from one row's
    /// solution to the next (rad, or m for a prismatic joint); a row only reached
    /// farther is an error, and nothing is sent.
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = 0.5,
        allow_hyphen_values = true,
        requires = "partial_goal"
    )]
    max_step: f64,
    /// Fraction of the velocity limits the stream uses.
    #[arg(long, default_value_t = 1.0)]
    speed: f32,
    /// Fraction of the acceleration limits the stream uses.
    #[arg(long, default_value_t = 1.0)]
    accel: f32,
    /// Record the device's telemetry at every tick, from the first target until the
    /// arm holds, to this CSV (as `chasles record` writes).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Plot the joint targets against the joint positions, and the commanded
    /// velocities, to this SVG or PNG (a recording as --csv's).
    #[arg(long, value_name = "FILE")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    device: DeviceArgs,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// The targets of a stream file.
#[derive(Debug, PartialEq)]
enum Targets {
    Joints(Vec<(Duration, Vec<f32>)>),
    Poses(Vec<(Duration, WirePose)>),
    /// Tool positions (m) and the line of the file each came from.
    Positions(Vec<(Duration, [f64; 3], usize)>),
}

impl Targets {
    /// The rows' times.
    fn times(&self) -> Vec<Duration> {
        match self {
            Self::Joints(v) => v.iter().map(|r| r.0).collect(),
            Self::Poses(v) => v.iter().map(|r| r.0).collect(),
            Self::Positions(v) => v.iter().map(|r| r.0).collect(),
        }
    }

    fn len(&self) -> usize {
        match self {
            Self::Joints(v) => v.len(),
            Self::Poses(v) => v.len(),
            Self::Positions(v) => v.len(),
        }
    }
}

fn usage(what: String, hint: &str) -> UsageError {
    UsageError::new(what, hint)
}

const HEADER_HINT: &str =
    "start the CSV with a header `t,q1,...,qN` (joint targets), `t,x,y,z,qx,qy,qz,qw` (tool poses) or `t,x,y,z` (tool positions, with --position-only or --axis)";

/// What a stream file's rows are.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RowKind {
    Joints,
    Poses,
    /// Tool positions (`x,y,z`, or a pose's position with --position-only/--axis).
    Positions,
}

/// A stream file's header: its columns and what its rows are.
#[derive(Clone, Copy, Debug)]
struct Header {
    columns: usize,
    /// A `t` column first.
    timed: bool,
    kind: RowKind,
    /// `--rate`: the rows' times are `k / rate` instead.
    rate: Option<f64>,
}

/// One parsed row.
enum Row {
    Joints(Duration, Vec<f32>),
    Poses(Duration, WirePose),
    /// Its position and its line in the file.
    Positions(Duration, [f64; 3], usize),
}

/// The lines of a CSV that carry something: numbered from 1, trimmed, without blank
/// lines and `#` comments.
fn content_line(number: usize, line: &str) -> Option<(usize, &str)> {
    let l = line.trim();
    (!l.is_empty() && !l.starts_with('#')).then_some((number, l))
}

/// Reads the header; `rate` replaces the time column. With `partial` (--position-only,
/// --axis) the rows are tool positions: `x,y,z`, or poses whose orientation is unused.
fn header(header: &str, rate: Option<f64>, partial: bool) -> Result<Header, UsageError> {
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    let timed = cols.first() == Some(&"t");
    if !timed && rate.is_none() {
        return Err(usage(
            format!("the header `{header}` has no `t` column"),
            "give each row a time (`t,...`) or send the rows at a fixed rate with --rate HZ",
        ));
    }
    let values = &cols[usize::from(timed)..];
    let pose = values == ["x", "y", "z", "qx", "qy", "qz", "qw"];
    let position = values == ["x", "y", "z"];
    let joints = !values.is_empty()
        && values
            .iter()
            .enumerate()
            .all(|(i, c)| *c == format!("q{}", i + 1));
    if !pose && !joints && !position {
        return Err(usage(
            format!("the header `{header}` is none of the forms"),
            HEADER_HINT,
        ));
    }
    if position && !partial {
        return Err(usage(
            format!("the header `{header}` gives positions without an orientation"),
            "add --position-only (any orientation) or --axis AX,AY,AZ (the tool's axis along a direction), or give `t,x,y,z,qx,qy,qz,qw`",
        ));
    }
    if joints && partial {
        return Err(usage(
            format!("--position-only and --axis take tool positions, the header `{header}` joints"),
            "give `t,x,y,z` rows, or leave the flag out to stream the joints",
        ));
    }
    let kind = if position || (pose && partial) {
        RowKind::Positions
    } else if pose {
        RowKind::Poses
    } else {
        RowKind::Joints
    };
    Ok(Header {
        columns: cols.len(),
        timed,
        kind,
        rate,
    })
}

/// Reads row `k` (from 0), on line `line`; `last` is the time of the row before, and
/// becomes this one's.
fn row(
    h: &Header,
    k: usize,
    line: usize,
    text: &str,
    last: &mut Duration,
) -> Result<Row, UsageError> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| {
            usage(
                format!("line {line}: `{text}` is not a list of numbers ({e})"),
                "give comma-separated numbers, one row per target",
            )
        })?;
    if v.len() != h.columns {
        return Err(usage(
            format!(
                "line {line} has {} values, the header {}",
                v.len(),
                h.columns
            ),
            "give one value per header column",
        ));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(usage(
            format!("line {line}: {bad} is not a finite number"),
            "give finite values",
        ));
    }
    #[allow(clippy::cast_precision_loss)]
    let t = match h.rate {
        Some(hz) => k as f64 / hz,
        None => v[0],
    };
    let t = Duration::try_from_secs_f64(t).map_err(|_| {
        usage(
            format!("line {line}: t = {t} is not a time"),
            "give t in seconds, from 0",
        )
    })?;
    if t < *last {
        return Err(usage(
            format!(
                "line {line}: t = {:.6} s is before the row above ({:.6} s)",
                t.as_secs_f64(),
                last.as_secs_f64()
            ),
            "sort the rows by time",
        ));
    }
    *last = t;
    let x = &v[usize::from(h.timed)..];
    Ok(match h.kind {
        RowKind::Positions => Row::Positions(t, [x[0], x[1], x[2]], line),
        RowKind::Poses => {
            let q = Quaternion::new(x[6], x[3], x[4], x[5]);
            let n = q.norm();
            if (n - 1.0).abs() > 1e-3 {
                return Err(usage(
                    format!("line {line}: the quaternion (qx,qy,qz,qw) has norm {n:.6}, not 1"),
                    "give a unit quaternion",
                ));
            }
            let r = UnitQuaternion::from_quaternion(q).to_rotation_matrix();
            let m = r.matrix();
            #[allow(clippy::cast_possible_truncation)]
            let rotation = core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)] as f32));
            #[allow(clippy::cast_possible_truncation)]
            let translation = [x[0] as f32, x[1] as f32, x[2] as f32];
            Row::Poses(
                t,
                WirePose {
                    rotation,
                    translation,
                },
            )
        }
        RowKind::Joints =>
        {
            #[allow(clippy::cast_possible_truncation)]
            Row::Joints(t, x.iter().map(|a| *a as f32).collect())
        }
    })
}

/// Parses the whole CSV; `rate` replaces the time column, `partial` as in [`header`].
fn parse(text: &str, rate: Option<f64>, partial: bool) -> Result<Targets, UsageError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter_map(|(i, l)| content_line(i + 1, l));
    let Some((_, first)) = lines.next() else {
        return Err(usage(
            "the stream has no header and no targets".into(),
            HEADER_HINT,
        ));
    };
    let h = header(first, rate, partial)?;
    let mut joint_rows = Vec::new();
    let mut pose_rows = Vec::new();
    let mut position_rows = Vec::new();
    let mut last = Duration::ZERO;
    for (k, (line, text)) in lines.enumerate() {
        match row(&h, k, line, text, &mut last)? {
            Row::Joints(t, q) => joint_rows.push((t, q)),
            Row::Poses(t, p) => pose_rows.push((t, p)),
            Row::Positions(t, x, line) => position_rows.push((t, x, line)),
        }
    }
    Ok(match h.kind {
        RowKind::Positions => Targets::Positions(position_rows),
        RowKind::Poses => Targets::Poses(pose_rows),
        RowKind::Joints => Targets::Joints(joint_rows),
    })
}

/// Where the rows come from.
enum Source {
    /// A file read whole (a regular file, or standard input redirected from one): its
    /// deadlines from the gaps to the next row, its gaps checked before anything moves.
    Whole(Targets),
    /// A pipe, FIFO or terminal (a policy writing targets as it goes): each row sent as
    /// its line arrives.
    Live(LiveRows),
}

/// The rows of a live source, each parsed when its line arrives. A bad row (or a read
/// error) ends them; its error is kept for after the stream.
struct LiveRows {
    lines: std::iter::Enumerate<std::io::Lines<Box<dyn BufRead + Send>>>,
    header: Header,
    /// Rows given so far.
    rows: usize,
    last: Duration,
    error: Option<UsageError>,
}

impl LiveRows {
    fn next_row(&mut self) -> Option<Row> {
        loop {
            let (i, line) = self.lines.next()?;
            let line = match line {
                Ok(l) => l,
                Err(e) => {
                    self.error = Some(usage(
                        format!("line {}: cannot be read ({e})", i + 1),
                        "give the rows as UTF-8 text",
                    ));
                    return None;
                }
            };
            let Some((n, text)) = content_line(i + 1, &line) else {
                continue;
            };
            match row(&self.header, self.rows, n, text, &mut self.last) {
                Ok(r) => {
                    self.rows += 1;
                    return Some(r);
                }
                Err(e) => {
                    self.error = Some(e);
                    return None;
                }
            }
        }
    }
}

/// A live source's rows, read on a thread of their own into a channel, so that the
/// stream keeps the link alive and sees Ctrl-C while the writer is quiet.
struct LiveFeed<T> {
    rows: std::sync::mpsc::Receiver<(Duration, T)>,
    /// The gap between the first two rows (a fixed rate's period), if known.
    first_gap: Option<Duration>,
    error: std::sync::Arc<std::sync::Mutex<Option<UsageError>>>,
}

impl<T> LiveFeed<T> {
    fn options<'a>(&self, opts: &StreamOptions<'a>) -> StreamOptions<'a> {
        match self.first_gap {
            Some(g) => opts.first_gap(g),
            None => *opts,
        }
    }

    /// The bad row that ended the rows, if one did (read after the stream).
    fn error(&self) -> Option<UsageError> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }
}

/// Starts reading `live` (its rows made targets by `take`); waits for the first gap
/// (the second row, or the end) unless `rate_gap` gives it.
fn feed<T: Send + 'static>(
    mut live: LiveRows,
    rate_gap: Option<Duration>,
    mut take: impl FnMut(Row) -> Option<(Duration, T)> + Send + 'static,
) -> LiveFeed<T> {
    let (tx, rows) = std::sync::mpsc::channel();
    let (gap_tx, gap_rx) = std::sync::mpsc::channel();
    let error = std::sync::Arc::new(std::sync::Mutex::new(None));
    let kept = error.clone();
    std::thread::spawn(move || {
        let (mut first, mut gap_tx) = (None, Some(gap_tx));
        while let Some((t, x)) = live.next_row().and_then(&mut take) {
            match first {
                None => first = Some(t),
                Some(t0) => {
                    if let Some(g) = gap_tx.take() {
                        let _ = g.send(t.saturating_sub(t0));
                    }
                }
            }
            if tx.send((t, x)).is_err() {
                return;
            }
        }
        // Kept before the rows' channel closes: the stream reads it after its end.
        if let Ok(mut e) = kept.lock() {
            *e = live.error.take();
        }
    });
    let first_gap = rate_gap.or_else(|| gap_rx.recv().ok());
    LiveFeed {
        rows,
        first_gap,
        error,
    }
}

/// Opens the rows of `file` (`None` or `-`: standard input): a regular file is read
/// whole; anything else (a pipe: `policy | chasles stream`) is live, its header read now
/// and its rows as they come — tool positions excepted, which are solved as a whole
/// path before anything is sent, so are read to the end first.
fn open_source(file: Option<&str>, rate: Option<f64>, partial: bool) -> Result<Source> {
    use std::os::fd::AsFd as _;
    let (reader, regular): (Box<dyn BufRead + Send>, bool) = match file {
        None | Some("-") => {
            let stdin = std::io::stdin();
            let regular = stdin
                .as_fd()
                .try_clone_to_owned()
                .map(std::fs::File::from)
                .and_then(|f| f.metadata())
                .is_ok_and(|m| m.is_file());
            (Box::new(std::io::BufReader::new(stdin)), regular)
        }
        Some(path) => {
            let f = std::fs::File::open(path).with_context(|| format!("reading {path}"))?;
            let regular = f.metadata().is_ok_and(|m| m.is_file());
            (Box::new(std::io::BufReader::new(f)), regular)
        }
    };
    let what = file.filter(|f| *f != "-").unwrap_or("standard input");
    let mut reader = reader;
    if regular {
        let mut text = String::new();
        reader
            .read_to_string(&mut text)
            .with_context(|| format!("reading the targets from {what}"))?;
        return Ok(Source::Whole(parse(&text, rate, partial)?));
    }
    let mut lines = reader.lines().enumerate();
    let first = loop {
        let Some((i, line)) = lines.next() else {
            return Err(usage(
                "the stream has no header and no targets".into(),
                HEADER_HINT,
            )
            .into());
        };
        let line = line.with_context(|| format!("reading the targets from {what}"))?;
        if let Some((_, text)) = content_line(i + 1, &line) {
            break text.to_owned();
        }
    };
    let header = header(&first, rate, partial)?;
    if header.kind == RowKind::Positions {
        let mut text = first;
        text.push('\n');
        for (_, line) in lines {
            text.push_str(&line.with_context(|| format!("reading the targets from {what}"))?);
            text.push('\n');
        }
        return Ok(Source::Whole(parse(&text, rate, partial)?));
    }
    Ok(Source::Live(LiveRows {
        lines,
        header,
        rows: 0,
        last: Duration::ZERO,
        error: None,
    }))
}

pub fn run(args: &StreamArgs) -> Result<()> {
    if let Some(hz) = args.rate {
        if !(hz.is_finite() && hz > 0.0 && hz <= 1000.0) {
            return Err(usage(
                format!("--rate {hz} is not a rate"),
                "give 0 < HZ <= 1000, e.g. --rate 30",
            )
            .into());
        }
    }
    for (flag, x) in [("speed", args.speed), ("accel", args.accel)] {
        if let Err(e) = chasles_host::motion::fraction(flag, f64::from(x)) {
            return Err(usage(format!("--{e}"), &format!("give e.g. --{flag} 0.5")).into());
        }
    }
    if let Some(ms) = args.deadline {
        let (lo, hi) = (
            chasles_wire::MIN_STREAM_DEADLINE_MS,
            chasles_wire::MAX_JOG_MS,
        );
        if !(lo..=hi).contains(&ms) {
            return Err(usage(
                format!("--deadline {ms} is not a stream deadline"),
                &format!("give {lo} to {hi} ms, e.g. --deadline 100"),
            )
            .into());
        }
    }
    let constraint = args.partial.constraint()?;
    if !(args.max_step.is_finite() && args.max_step > 0.0) {
        return Err(usage(
            format!("--max-step {} is not a joint step", args.max_step),
            "give a positive step in rad, e.g. --max-step 0.5",
        )
        .into());
    }
    let source = open_source(args.file.as_deref(), args.rate, constraint.is_some())?;
    let deadline = args.deadline.map(|ms| Duration::from_millis(u64::from(ms)));
    if let Source::Whole(targets) = &source {
        if targets.len() == 0 {
            return Err(usage(
                "the stream has a header but no targets".into(),
                "add one row per target",
            )
            .into());
        }
        // The whole file is read: each row's deadline is three times the gap to the
        // next, and a gap the stream would not live through is refused before
        // anything moves.
        check_schedule(&targets.times(), deadline).map_err(|gap| {
            usage(
                gap.to_string(),
                if deadline.is_some() {
                    "raise --deadline (milliseconds, up to 5000) or add rows in the gap"
                } else {
                    "split the file at the gap (stream each part), or add rows in the gap"
                },
            )
        })?;
    }
    let opts = StreamOptions {
        scale: MotionScale {
            speed: args.speed,
            accel: args.accel,
        },
        deadline,
        look_ahead: matches!(source, Source::Whole(_)),
        cancel: None,
        first_deadline: None,
    };
    let mut client = args.device.connect()?;
    // Tool positions are solved into joint targets before anything is sent (`parse`
    // reads them only with a constraint).
    let source = match source {
        Source::Whole(Targets::Positions(rows)) => {
            let c = constraint.unwrap_or(Constraint::PositionOnly);
            Source::Whole(Targets::Joints(solve_positions(
                &mut client,
                &rows,
                &c,
                args.max_step,
            )?))
        }
        s => s,
    };
    let recording = args.csv.is_some() || args.plot.is_some();
    let period = client.info().telemetry_period;
    let mut rec = Recording::new(client.info().tick_hz);
    if recording {
        client.set_telemetry(1)?;
        client.clear_updates();
    }
    let mut joint_targets: Vec<(f64, Vec<f32>)> = match &source {
        Source::Whole(Targets::Joints(rows)) if recording => rows
            .iter()
            .map(|(t, q)| (t.as_secs_f64(), q.clone()))
            .collect(),
        _ => Vec::new(),
    };
    let stop = device::interrupted();
    let cancelled = || device::was_interrupted(&stop);
    // Ctrl-C is seen within 10 ms, in a gap between rows too: the stream stops the arm
    // with a ramp and sends no further row.
    let opts = StreamOptions {
        cancel: Some(&*stop),
        ..opts
    };
    let started = Instant::now();
    let mut bad_row = None;
    let report: StreamReport = match source {
        Source::Whole(Targets::Joints(rows)) => client.stream_joints(rows, &opts)?,
        Source::Whole(Targets::Poses(rows)) => client.stream_poses(rows, &opts)?,
        Source::Whole(Targets::Positions(_)) => anyhow::bail!("tool positions left unsolved"),
        Source::Live(live) => {
            // A fixed rate gives the first gap; else the second row does (the stream
            // starts when it has come, so a slow writer's first row does not end it).
            let rate_gap = args.rate.map(|hz| Duration::from_secs_f64(1.0 / hz));
            let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
            let r = match live.header.kind {
                RowKind::Joints => {
                    let seen = recording.then(|| seen.clone());
                    let f = feed(live, rate_gap, move |r| match r {
                        Row::Joints(t, q) => {
                            if let Some(v) = &seen {
                                if let Ok(mut v) = v.lock() {
                                    v.push((t.as_secs_f64(), q.clone()));
                                }
                            }
                            Some((t, q))
                        }
                        _ => None,
                    });
                    let r = client.stream_joints_from(&f.rows, &f.options(&opts))?;
                    bad_row = f.error();
                    r
                }
                RowKind::Poses => {
                    let f = feed(live, rate_gap, |r| match r {
                        Row::Poses(t, p) => Some((t, p)),
                        _ => None,
                    });
                    let r = client.stream_poses_from(&f.rows, &f.options(&opts))?;
                    bad_row = f.error();
                    r
                }
                RowKind::Positions => anyhow::bail!("tool positions read live"),
            };
            if let Ok(mut v) = seen.lock() {
                joint_targets.append(&mut v);
            }
            r
        }
    };
    if bad_row.is_some() && !report.cancelled {
        // A live source's bad row: nothing after it is sent; the arm stops now.
        client.stop()?;
    }
    let mut stopped = report.cancelled || bad_row.is_some();
    // The stream has ended: the device ramps to a stop at the deadline. Wait for the
    // stop to finish.
    let wait_until = Instant::now() + Duration::from_secs(10);
    let state = loop {
        // Ctrl-C after the last row: stopped with a ramp now, not at the deadline.
        if cancelled() && !stopped {
            client.stop()?;
            stopped = true;
        }
        // The deadline may outlast the device's link watchdog (a slow stream's is up
        // to 5 s): keep the link alive until the stream has ended.
        client.heartbeat()?;
        let s = client.state()?;
        let moving = matches!(s.mode, Mode::Streaming | Mode::Stopping);
        if !moving || Instant::now() > wait_until {
            break s;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    if recording {
        // What was queued while the targets went out, up to the hold after them.
        let mut moved = false;
        while let Some(u) = client.next_update(Duration::from_millis(20))? {
            match u {
                Update::Telemetry(t) => {
                    rec.push(&t);
                    let moving = matches!(t.mode, Mode::Streaming | Mode::Stopping);
                    if moved && !moving {
                        break;
                    }
                    moved |= moving;
                }
                Update::Gap(g) => rec.missed += g.missed,
                _ => {}
            }
        }
        client.set_telemetry(period)?;
        if let Some(p) = &args.csv {
            rec.save_csv(p)
                .with_context(|| format!("writing {}", p.display()))?;
        }
        if let Some(p) = &args.plot {
            rec.plot_stream(&joint_targets, p)?;
        }
    }
    let status = if state.last_move.id == report.move_id {
        state.last_move.status
    } else {
        MoveStatus::None
    };
    let seconds = started.elapsed().as_secs_f64();
    if args.json {
        emit_json(&json!({
            "move_id": report.move_id,
            "sent": report.sent,
            "clamped": report.clamped,
            "unreachable": report.unreachable,
            "stale": report.stale,
            "worst_late_ms": report.worst_late.as_secs_f64() * 1e3,
            "span_s": report.span.as_secs_f64(),
            "status": format!("{status:?}"),
            "mode": text::mode(state.mode),
            "positions": device::nice_all(&state.positions),
            "cancelled": cancelled(),
            "frames": rec.samples.len(),
        }))?;
    } else {
        emit(&format!(
            "stream #{}: {} targets over {:.2} s ({} clamped to the limits, {} unreachable, {} late), {}; {} after {seconds:.2} s\n",
            report.move_id,
            report.sent,
            report.span.as_secs_f64(),
            report.clamped,
            report.unreachable,
            report.stale,
            text::move_status(status),
            text::mode(state.mode),
        ))?;
    }
    if state.mode == Mode::Faulted {
        anyhow::bail!(
            "the device faulted during the stream: {:?}; see `chasles state`, then `chasles clear`",
            state.fault
        );
    }
    if let Some(e) = bad_row {
        return Err(usage(
            format!(
                "{}; the stream stopped there ({} rows before it were sent)",
                e.what, report.sent
            ),
            &e.todo,
        )
        .into());
    }
    if report.sent == 0 && !cancelled() {
        return Err(usage(
            "the stream has a header but no targets".into(),
            "add one row per target",
        )
        .into());
    }
    if report.move_id == 0 && report.sent > 0 && !cancelled() {
        anyhow::bail!(
            "no target of the stream was taken ({} sent, {} unreachable): the arm did not move; check the targets against the arm's reach (`chasles ik`) and its limits",
            report.sent,
            report.unreachable
        );
    }
    if cancelled() {
        return Err(
            Interrupted::new(format!("stream #{} stopped by Ctrl-C", report.move_id)).into(),
        );
    }
    Ok(())
}

/// The joint targets of tool-position rows: IK on the host, on the device's model,
/// row after row from the arm's joints now ([`ik_path`]); a row that cannot be
/// reached, or only with a joint jumping more than `max_step` from the row before, is
/// an error naming its line, and nothing is sent.
fn solve_positions(
    client: &mut Client,
    rows: &[(Duration, [f64; 3], usize)],
    constraint: &Constraint,
    max_step: f64,
) -> Result<Vec<(Duration, Vec<f32>)>> {
    let (arm, now) = device::device_arm(client, None)?;
    let positions: Vec<[f64; 3]> = rows.iter().map(|r| r.1).collect();
    // Each row to 1e-7 m, or within 1 mm and 0.01 rad (`chasles move pose`'s --tol).
    let solved = ik_path(&arm, &positions, constraint, &now, [1e-3, 1e-2], max_step)
        .map_err(|e| solve_error(&e, rows, constraint, max_step))?;
    #[allow(clippy::cast_possible_truncation)]
    Ok(rows
        .iter()
        .zip(solved)
        .map(|(r, q)| (r.0, q.iter().map(|x| *x as f32).collect()))
        .collect())
}

/// What a row that cannot be solved gets: one line naming its line of the file, the
/// joint and the step, and what to do.
fn solve_error(
    e: &IkPathError,
    rows: &[(Duration, [f64; 3], usize)],
    constraint: &Constraint,
    max_step: f64,
) -> anyhow::Error {
    let line = |i: usize| rows.get(i).map_or(0, |r| r.2);
    let goal = match constraint {
        Constraint::Axis { direction, .. } => format!(
            "with the tool axis along {},{},{}",
            direction[0], direction[1], direction[2]
        ),
        _ => "in any orientation".to_owned(),
    };
    match *e {
        IkPathError::Unreachable {
            index,
            position_error,
            orientation_error,
        } => {
            let [x, y, z] = rows.get(index).map_or([f64::NAN; 3], |r| r.1);
            anyhow::anyhow!(
                "line {}: no joint configuration within the limits reaches {x},{y},{z} {goal} (closest: position error {position_error:.3e} m, orientation error {orientation_error:.3e} rad); nothing was sent — give positions the arm reaches",
                line(index),
            )
        }
        IkPathError::Jump {
            index, joint, step, ..
        } => {
            let name = text::JointNames::numbered().name(joint);
            let from = if index == 0 {
                "where the arm is".to_owned()
            } else {
                format!("line {}'s solution", line(index - 1))
            };
            let what = if index == 0 {
                "move the arm near the first row first (`chasles move pose --xyz ...`)"
            } else if step > 1.0 {
                "the path leaves the arm's reach there or crosses to another branch of its inverse kinematics: keep it inside the reach"
            } else {
                "the path moves fast there: add rows, or raise --max-step"
            };
            anyhow::anyhow!(
                "line {}: reached {goal} only with {name} moving {step:.3} from {from}, more than --max-step {max_step}; nothing was sent — {what}",
                line(index),
            )
        }
        IkPathError::Request(ref e) => {
            anyhow::anyhow!("the positions cannot be solved on the device's model: {e}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_rows_are_read_with_their_times() {
        let t = parse(
            "t,q1,q2\n0,0.1,0.2\n# a comment\n0.5,0.3,-0.4\n",
            None,
            false,
        )
        .unwrap();
        assert_eq!(
            t,
            Targets::Joints(vec![
                (Duration::ZERO, vec![0.1, 0.2]),
                (Duration::from_millis(500), vec![0.3, -0.4]),
            ])
        );
    }

    #[test]
    fn a_rate_replaces_the_time_column() {
        let t = parse("q1\n1\n2\n3\n", Some(20.0), false).unwrap();
        let Targets::Joints(rows) = t else { panic!() };
        assert_eq!(rows[2].0, Duration::from_millis(100));
        assert!(parse("q1\n1\n", None, false)
            .unwrap_err()
            .to_string()
            .contains("no `t` column"));
    }

    #[test]
    fn position_rows_need_a_constraint_and_keep_their_lines() {
        let csv = "t,x,y,z\n0,0.4,0.1,0.3\n\n0.1,0.41,0.1,0.3\n";
        let Targets::Positions(rows) = parse(csv, None, true).unwrap() else {
            panic!()
        };
        assert_eq!(rows[1], (Duration::from_millis(100), [0.41, 0.1, 0.3], 4));
        let e = parse(csv, None, false).unwrap_err().to_string();
        assert!(
            e.contains("without an orientation") && e.contains("--position-only"),
            "{e}"
        );
        // A pose file with --position-only: its positions, the orientation unused.
        let poses = "t,x,y,z,qx,qy,qz,qw\n0,0.4,0.1,0.3,0,0,0,1\n";
        let Targets::Positions(rows) = parse(poses, None, true).unwrap() else {
            panic!()
        };
        assert_eq!(rows[0].1, [0.4, 0.1, 0.3]);
        let e = parse("t,q1\n0,1\n", None, true).unwrap_err().to_string();
        assert!(e.contains("take tool positions"), "{e}");
    }

    #[test]
    fn pose_rows_become_rotations() {
        let h = 0.5f64.sqrt();
        let t = parse(
            &format!("t,x,y,z,qx,qy,qz,qw\n0,0.4,0.1,0.3,0,0,{h},{h}\n"),
            None,
            false,
        )
        .unwrap();
        let Targets::Poses(rows) = t else { panic!() };
        let p = rows[0].1;
        assert_eq!(p.translation, [0.4, 0.1, 0.3]);
        // 90° about z.
        assert!((p.rotation[0][1] + 1.0).abs() < 1e-6 && (p.rotation[1][0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn bad_files_name_the_line_and_the_value() {
        let e = |s: &str| parse(s, None, false).unwrap_err().to_string();
        assert!(e("t,a,b\n").contains("none of the forms"));
        assert!(e("t,q1\n0,1,2\n").contains("line 2 has 3 values"));
        assert!(e("t,q1\n0,x\n").contains("line 2"));
        assert!(e("t,q1\n1,0\n0.5,0\n").contains("before the row above"));
        assert!(e("t,q1\n0,inf\n").contains("not a finite number"));
        assert!(e("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,2\n").contains("norm 2"));
        assert!(e("").contains("no header"));
    }
}
