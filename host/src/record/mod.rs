//! Telemetry recordings: samples in device time, written as CSV and plotted (joint
//! positions, commanded velocities, commanded accelerations — finite differences of
//! the recorded commanded velocities — and the tool-pose error over time) with plotters —
//! SVG or PNG, each with axes, tick labels, axis labels with units and a legend (a PNG's
//! text is drawn with a font embedded in the binary, so it needs none installed).

use std::io::{self, Write};
use std::path::Path;

use chasles_wire::{Mode, MoveStatus, Telemetry, WirePose};

use crate::client::pose_errors;

mod plot;
pub(crate) use plot::{register_plot_font, PLOT_FONT};

pub use plot::PlotError;

/// One telemetry frame, as recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Seconds since the first sample (device time: ticks / tick rate).
    pub t: f64,
    /// The device tick.
    pub tick: u32,
    /// The controller's mode.
    pub mode: Mode,
    /// The latest move's id.
    pub move_id: u32,
    /// Its status.
    pub status: MoveStatus,
    /// Measured joint positions.
    pub positions: Vec<f32>,
    /// Commanded joint velocities.
    pub velocities: Vec<f32>,
    /// The tool pose.
    pub tool: WirePose,
    /// Tool position error (m) against the recording's target, else the device's.
    pub position_error: Option<f64>,
    /// Tool orientation error (rad), likewise.
    pub orientation_error: Option<f64>,
    /// The device's joint-space error (joint moves, hold).
    pub joint_error: Option<f32>,
    /// The device's largest `|θ_ref − θ|` over the joints while following a
    /// trajectory.
    pub tracking_error: Option<f32>,
}

/// A recording of telemetry frames.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    tick_hz: f64,
    first_tick: Option<u32>,
    /// Seconds added after the device restarted (its ticks began again).
    t_offset: f64,
    target: Option<WirePose>,
    /// The samples, in arrival order.
    pub samples: Vec<Sample>,
    /// Frames lost (from tick gaps), as reported by the stream.
    pub missed: u32,
}

impl Recording {
    /// An empty recording for a device ticking at `tick_hz`.
    #[must_use]
    pub fn new(tick_hz: u16) -> Self {
        Self {
            tick_hz: f64::from(tick_hz.max(1)),
            ..Self::default()
        }
    }

    /// From now on, tool-pose errors are measured against `target` (e.g. the pose a
    /// joint move goes to); `None` takes the device's own pose-move errors.
    pub fn set_target(&mut self, target: Option<WirePose>) {
        self.target = target;
    }

    /// Adds a telemetry frame.
    pub fn push(&mut self, t: &Telemetry) {
        if let Some(last) = self.samples.last() {
            if t.tick.wrapping_sub(last.tick) >= 1 << 31 {
                // The device restarted: keep the time axis going from the last sample.
                self.t_offset = last.t + 1.0 / self.tick_hz;
                self.first_tick = Some(t.tick);
            }
        }
        let first = *self.first_tick.get_or_insert(t.tick);
        let (pe, oe) = match &self.target {
            Some(target) => {
                let (p, o) = pose_errors(target, &t.tool);
                (Some(p), Some(o))
            }
            None => (
                t.position_error.map(f64::from),
                t.orientation_error.map(f64::from),
            ),
        };
        self.samples.push(Sample {
            t: self.t_offset + f64::from(t.tick.wrapping_sub(first)) / self.tick_hz,
            tick: t.tick,
            mode: t.mode,
            move_id: t.last_move.id,
            status: t.last_move.status,
            positions: t.positions.iter().copied().collect(),
            velocities: t.velocities.iter().copied().collect(),
            tool: t.tool,
            position_error: pe,
            orientation_error: oe,
            joint_error: t.joint_error,
            tracking_error: t.tracking_error,
        });
    }

    /// Joints per sample (of the first sample).
    #[must_use]
    pub fn dof(&self) -> usize {
        self.samples.first().map_or(0, |s| s.positions.len())
    }

    /// The commanded acceleration of joint `j` at sample `k` (rad/s² or m/s²): the
    /// backward finite difference of the recorded commanded velocities,
    /// `(q̇ₖ − q̇ₖ₋₁) / (tₖ − tₖ₋₁)`; `None` for the first sample (or a repeated time).
    /// At one sample per control tick this is the acceleration the controller
    /// commanded; at a longer period, its average over the period.
    #[must_use]
    pub fn acceleration(&self, k: usize, j: usize) -> Option<f64> {
        let prev = self.samples.get(k.checked_sub(1)?)?;
        let cur = self.samples.get(k)?;
        let dt = cur.t - prev.t;
        if dt <= 0.0 {
            return None;
        }
        let v1 = f64::from(*cur.velocities.get(j)?);
        let v0 = f64::from(*prev.velocities.get(j)?);
        Some((v1 - v0) / dt)
    }

    /// Duration covered (s).
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.t)
    }

    /// Writes the samples as CSV with a header line.
    ///
    /// # Errors
    /// The writer's error.
    pub fn write_csv(&self, mut w: impl Write) -> io::Result<()> {
        let n = self.dof();
        let mut head = vec![
            "t_s".to_owned(),
            "tick".into(),
            "mode".into(),
            "move_id".into(),
            "move_status".into(),
        ];
        head.extend((1..=n).map(|i| format!("q{i}")));
        head.extend((1..=n).map(|i| format!("qd{i}")));
        head.extend((1..=n).map(|i| format!("qdd{i}")));
        head.extend(
            [
                "x",
                "y",
                "z",
                "position_error_m",
                "orientation_error_rad",
                "joint_error",
            ]
            .map(String::from),
        );
        writeln!(w, "{}", head.join(","))?;
        let opt = |x: Option<f64>| x.map(|v| format!("{v:.6e}")).unwrap_or_default();
        for (k, s) in self.samples.iter().enumerate() {
            let mut row = vec![
                format!("{:.4}", s.t),
                s.tick.to_string(),
                format!("{:?}", s.mode),
                s.move_id.to_string(),
                format!("{:?}", s.status),
            ];
            row.extend(s.positions.iter().map(|x| format!("{x:.6}")));
            row.extend(s.velocities.iter().map(|x| format!("{x:.6}")));
            row.extend((0..n).map(|j| opt(self.acceleration(k, j))));
            row.extend(s.tool.translation.iter().map(|x| format!("{x:.6}")));
            row.push(opt(s.position_error));
            row.push(opt(s.orientation_error));
            row.push(opt(s.joint_error.map(f64::from)));
            writeln!(w, "{}", row.join(","))?;
        }
        w.flush()
    }

    /// Writes the CSV to `path`.
    ///
    /// # Errors
    /// The file's error.
    pub fn save_csv(&self, path: &Path) -> io::Result<()> {
        let f = std::fs::File::create(path)?;
        self.write_csv(io::BufWriter::new(f))
    }
}

/// Gaps in a recording's telemetry, counted from its ticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickGaps {
    /// The telemetry period (ticks): the most common step between frames.
    pub period_ticks: u32,
    /// Steps longer than one and a half periods.
    pub gaps: u32,
    /// Frames those gaps are missing (each gap's length in periods, less one).
    pub missing_frames: u64,
    /// The longest step between two frames (s).
    pub longest_s: f64,
}

impl Recording {
    /// The gaps in the telemetry, from the ticks of the frames recorded (a device
    /// restart, where the ticks go back, is not a gap).
    #[must_use]
    pub fn tick_gaps(&self) -> TickGaps {
        let steps: Vec<u32> = self
            .samples
            .windows(2)
            .map(|w| w[1].tick.wrapping_sub(w[0].tick))
            .filter(|d| *d > 0 && *d < 1 << 31)
            .collect();
        // The most common step (the smallest of the most common): the period.
        let mut counts: std::collections::BTreeMap<u32, usize> = Default::default();
        for d in &steps {
            *counts.entry(*d).or_default() += 1;
        }
        let period = counts
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            .map_or(1, |(d, _)| *d)
            .max(1);
        let mut out = TickGaps {
            period_ticks: period,
            gaps: 0,
            missing_frames: 0,
            longest_s: 0.0,
        };
        for d in steps {
            out.longest_s = out.longest_s.max(f64::from(d) / self.tick_hz);
            if 2 * d > 3 * period {
                out.gaps += 1;
                out.missing_frames += u64::from(d.div_ceil(period).saturating_sub(1));
            }
        }
        out
    }

    /// The summary's words for the telemetry's gaps: `no gaps in the telemetry (every 20
    /// ticks)`, or `3 gaps in the telemetry (12 frames missing, longest 53 ms between
    /// frames)`.
    #[must_use]
    pub fn gap_summary(&self) -> String {
        let g = self.tick_gaps();
        if g.gaps == 0 {
            return format!(
                "no gaps in the telemetry (a frame every {} tick{})",
                g.period_ticks,
                if g.period_ticks == 1 { "" } else { "s" }
            );
        }
        format!(
            "{} gap{} in the telemetry ({} frame{} missing, longest {:.0} ms between frames)",
            g.gaps,
            if g.gaps == 1 { "" } else { "s" },
            g.missing_frames,
            if g.missing_frames == 1 { "" } else { "s" },
            g.longest_s * 1e3
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_wire::{Counters, JointVec, MoveReport};
    use plotters::prelude::{BitMapBackend, IntoDrawingArea};

    use super::plot::register_plot_font;

    fn frame(tick: u32, q: f32) -> Telemetry {
        Telemetry {
            tick,
            mode: Mode::JointMove,
            fault: None,
            flags: 0,
            positions: JointVec::from_slice(&[q, -q]).unwrap(),
            velocities: JointVec::from_slice(&[q, -2.0 * q]).unwrap(),
            tool: WirePose::IDENTITY,
            position_error: Some(0.1 / (1.0 + q)),
            orientation_error: Some(0.01),
            joint_error: Some(1.0 - q),
            sigma_min: None,
            last_move: MoveReport {
                id: 1,
                status: MoveStatus::Active,
            },
            counters: Counters::default(),
            tracking_error: None,
            gravity_torque: None,
            ready: 0b11,
            assumed: 0,
            program: None,
        }
    }

    /// Renders `r` as the PNG would be (1000 x 1200 RGB), with or without its text.
    fn render(r: &Recording, text: bool) -> Vec<u8> {
        register_plot_font().unwrap();
        let mut buf = vec![0u8; 1000 * 1200 * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (1000, 1200)).into_drawing_area();
            r.draw(&root, text).unwrap();
            root.present().unwrap();
        }
        buf
    }

    /// Pixels of `img` in `x0..x1, y0..y1` that are neutral gray or black (text, axes,
    /// the legend's border): the curves are coloured and the grid is light.
    fn ink(img: &[u8], (x0, x1): (usize, usize), (y0, y1): (usize, usize)) -> usize {
        let mut n = 0;
        for y in y0..y1 {
            for x in x0..x1 {
                let p = &img[(y * 1000 + x) * 3..][..3];
                let (lo, hi) = (p.iter().min().unwrap(), p.iter().max().unwrap());
                if hi - lo < 12 && *hi < 160 {
                    n += 1;
                }
            }
        }
        n
    }

    #[test]
    fn png_plots_have_tick_labels_axis_labels_and_legends() {
        let mut r = Recording::new(1000);
        for k in 0..50 {
            r.push(&frame(1000 + 20 * k, k as f32 * 0.02));
        }
        let with = render(&r, true);
        if let Some(dir) = std::env::var_os("CHASLES_PLOT_SAMPLE") {
            let p = std::path::Path::new(&dir).join("sample.png");
            r.plot(&p).unwrap();
        }
        let without = render(&r, false);
        // Left of the first panel's y axis: its tick labels and "position (rad)".
        let left = ((14, 75), (40, 250));
        // The first panel's upper right: the legend (q1, q2 and their line samples).
        let legend = ((600, 985), (30, 150));
        // Below the last panel: its tick labels and "time (s)".
        let bottom = ((100, 900), (1162, 1198));
        for (name, (xs, ys), least) in [
            ("y labels", left, 150),
            ("legend", legend, 150),
            ("x labels", bottom, 150),
        ] {
            let (a, b) = (ink(&with, xs, ys), ink(&without, xs, ys));
            assert!(
                a > b + least,
                "{name}: {a} dark pixels, {b} without the text"
            );
        }
        // A panel with nothing to show says so: no pose errors in this recording.
        let mut quiet = Recording::new(1000);
        for k in 0..10 {
            let mut f = frame(1000 + 20 * k, 0.1);
            f.position_error = None;
            f.orientation_error = None;
            quiet.push(&f);
        }
        let img = render(&quiet, true);
        let middle = ((380, 620), (1030, 1075));
        assert!(ink(&img, middle.0, middle.1) > 200, "no 'no data' note");
        let data = ink(&with, middle.0, middle.1);
        assert!(data < 20, "{data} dark pixels: a note on a panel with data");
    }

    #[test]
    fn gaps_are_counted_from_the_ticks() {
        let mut r = Recording::new(1000);
        // Every 20 ticks, but 53 ms between frames 10 and 11 and 101 ms after 30.
        let mut tick = 1000;
        for k in 0..50 {
            r.push(&frame(tick, 0.0));
            tick += match k {
                10 => 53,
                30 => 101,
                _ => 20,
            };
        }
        let g = r.tick_gaps();
        assert_eq!(g.period_ticks, 20);
        assert_eq!(g.gaps, 2);
        // 53 ticks: 2 frames missing (at +20, +40); 101: 5 (at +20 ... +100).
        assert_eq!(g.missing_frames, 2 + 5);
        assert!((g.longest_s - 0.101).abs() < 1e-9);
        assert_eq!(
            r.gap_summary(),
            "2 gaps in the telemetry (7 frames missing, longest 101 ms between frames)"
        );
        let mut steady = Recording::new(1000);
        for k in 0..10 {
            steady.push(&frame(20 * k, 0.0));
        }
        assert_eq!(
            steady.gap_summary(),
            "no gaps in the telemetry (a frame every 20 ticks)"
        );
    }

    #[test]
    fn csv_and_plots() {
        let mut r = Recording::new(1000);
        for k in 0..50 {
            r.push(&frame(1000 + 20 * k, k as f32 * 0.02));
        }
        assert!((r.duration() - 0.98).abs() < 1e-9);
        let mut out = Vec::new();
        r.write_csv(&mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next().unwrap(),
            "t_s,tick,mode,move_id,move_status,q1,q2,qd1,qd2,qdd1,qdd2,x,y,z,position_error_m,orientation_error_rad,joint_error"
        );
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), 50);
        // q̇1 = 0.02 k rad/s every 20 ms: q̈1 = 1 rad/s², q̈2 = −2 rad/s² (none at first).
        let cells: Vec<&str> = rows[0].split(',').collect();
        assert_eq!((cells[9], cells[10]), ("", ""));
        for row in &rows[1..] {
            let cells: Vec<&str> = row.split(',').collect();
            let a1: f64 = cells[9].parse().unwrap();
            let a2: f64 = cells[10].parse().unwrap();
            assert!((a1 - 1.0).abs() < 1e-5 && (a2 + 2.0).abs() < 1e-5, "{row}");
        }
        assert_eq!(r.acceleration(0, 0), None);
        assert_eq!(r.acceleration(1, 2), None);
        let dir = std::env::temp_dir().join(format!("chasles-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["r.svg", "r.png"] {
            let p = dir.join(name);
            r.plot(&p).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 1000, "{name}");
        }
        assert!(r.plot(&dir.join("r.jpg")).is_err());
        assert!(Recording::new(1000).plot(&dir.join("e.svg")).is_err());
        let _ = std::fs::remove_dir_all(dir);
    }
}
