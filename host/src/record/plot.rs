//! The plots of a recording: four panels over time, drawn with plotters as SVG or PNG.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Recording, Sample};

impl Recording {
    /// Plots the recording to `path`: SVG for `.svg`, PNG for `.png`.
    ///
    /// # Errors
    /// [`PlotError`] for another extension, an empty recording or a drawing failure.
    pub fn plot(&self, path: &Path) -> Result<(), PlotError> {
        render(self, path, (1000, 1200))
    }

    /// Plots a stream: its joint targets (dots, at their times from the first
    /// streaming tick) over the joint positions, and the commanded velocities.
    ///
    /// # Errors
    /// As [`plot`](Self::plot).
    pub fn plot_stream(&self, targets: &[(f64, Vec<f32>)], path: &Path) -> Result<(), PlotError> {
        render(&StreamFigure { rec: self, targets }, path, (1000, 700))
    }

    /// Joint `j`'s `values` over time, one series per joint.
    fn per_joint(&self, values: fn(&Sample) -> &[f32]) -> Vec<Series> {
        (0..self.dof())
            .map(|j| {
                self.samples
                    .iter()
                    .filter_map(|s| values(s).get(j).map(|x| (s.t, f64::from(*x))))
                    .collect()
            })
            .collect()
    }

    pub(super) fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        text: bool,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let panels = root.split_evenly((4, 1));
        let n = self.dof();
        let t_end = self.duration().max(1e-3);
        let q = self.per_joint(|s| &s.positions);
        let qd = self.per_joint(|s| &s.velocities);
        let qdd: Vec<Vec<(f64, f64)>> = (0..n)
            .map(|j| {
                (0..self.samples.len())
                    .filter_map(|k| Some((self.samples[k].t, self.acceleration(k, j)?)))
                    .collect()
            })
            .collect();
        let pe: Vec<(f64, f64)> = self
            .samples
            .iter()
            .filter_map(|s| s.position_error.map(|x| (s.t, x * 1e3)))
            .collect();
        let oe: Vec<(f64, f64)> = self
            .samples
            .iter()
            .filter_map(|s| s.orientation_error.map(|x| (s.t, x.to_degrees())))
            .collect();
        let names = |prefix: &str| (1..=n).map(|i| format!("{prefix}{i}")).collect::<Vec<_>>();
        let panel_specs: [(&str, &str, Vec<Series>, Vec<String>); 4] = [
            ("joint positions", "position (rad)", q, names("q")),
            (
                "commanded joint velocities",
                "velocity (rad/s)",
                qd,
                names("qd"),
            ),
            (
                "commanded joint accelerations (finite differences)",
                "acceleration (rad/s²)",
                qdd,
                names("qdd"),
            ),
            (
                "tool pose error",
                "mm | deg",
                vec![pe, oe],
                vec!["position (mm)".into(), "orientation (deg)".into()],
            ),
        ];
        for (area, (title, y_desc, series, labels)) in panels.iter().zip(panel_specs) {
            let panel = Panel {
                title,
                y_desc,
                lines: series.into_iter().zip(labels).collect(),
                dots: Vec::new(),
            };
            panel.draw(area, t_end, text)?;
        }
        Ok(())
    }
}

/// The font family the plots' text is drawn in: registered from the embedded TTF for
/// the bitmap backend; an SVG names it and the viewer picks a sans-serif.
pub(crate) const PLOT_FONT: &str = "sans-serif";

/// Makes [`PLOT_FONT`] drawable by the bitmap backend (once per process).
pub(crate) fn register_plot_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(
            PLOT_FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .map_err(|_| "the embedded plot font does not load".to_owned())
    })
    .clone()
}

/// One curve: `(t, y)` points.
type Series = Vec<(f64, f64)>;

/// A plot could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot plot to {path}: {message}")]
pub struct PlotError {
    /// The file.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// Draws a figure on any plotters backend.
trait Figure {
    /// Whether there is anything to draw.
    fn is_empty(&self) -> bool;
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        text: bool,
    ) -> Result<(), String>;
}

impl Figure for Recording {
    fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        text: bool,
    ) -> Result<(), String> {
        self.draw(root, text)
    }
}

/// Writes `figure` to `path`: SVG for `.svg`, PNG for `.png`.
fn render(figure: &impl Figure, path: &Path, size: (u32, u32)) -> Result<(), PlotError> {
    let fail = |message: String| PlotError {
        path: path.display().to_string(),
        message,
    };
    if figure.is_empty() {
        return Err(fail("no telemetry was recorded".into()));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    // Both backends lay the text out with it (the SVG then names the family).
    register_plot_font().map_err(fail)?;
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            figure.draw_on(&root, true).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            figure.draw_on(&root, true).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        _ => Err(fail("the plot file must end in .svg or .png".into())),
    }
}

/// A stream's targets over the recording of its motion.
struct StreamFigure<'a> {
    rec: &'a Recording,
    /// `(t, joint targets)`, `t` from the first streaming tick.
    targets: &'a [(f64, Vec<f32>)],
}

impl Figure for StreamFigure<'_> {
    fn is_empty(&self) -> bool {
        self.rec.samples.is_empty()
    }
    fn draw_on<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        text: bool,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let areas = root.split_evenly((2, 1));
        let rec = self.rec;
        let t0 = rec
            .samples
            .iter()
            .find(|s| s.mode == chasles_wire::Mode::Streaming)
            .map_or(0.0, |s| s.t);
        let t_end = rec.duration().max(1e-3);
        let n = rec.dof();
        let q = rec.per_joint(|s| &s.positions);
        let dots = (0..n)
            .map(|j| {
                let pts = self
                    .targets
                    .iter()
                    .filter_map(|(t, q)| q.get(j).map(|x| (t0 + t, f64::from(*x))))
                    .collect();
                (pts, format!("target q{}", j + 1))
            })
            .collect();
        Panel {
            title: "streamed targets (dots) and joint positions (lines)",
            y_desc: "position (rad)",
            lines: q
                .into_iter()
                .enumerate()
                .map(|(j, s)| (s, format!("q{}", j + 1)))
                .collect(),
            dots,
        }
        .draw(&areas[0], t_end, text)?;
        Panel {
            title: "commanded joint velocities",
            y_desc: "velocity (rad/s)",
            lines: rec
                .per_joint(|s| &s.velocities)
                .into_iter()
                .enumerate()
                .map(|(j, s)| (s, format!("qd{}", j + 1)))
                .collect(),
            dots: Vec::new(),
        }
        .draw(&areas[1], t_end, text)
    }
}

/// One panel of a figure: lines and dots over time, series `i` in colour `i`.
struct Panel {
    title: &'static str,
    y_desc: &'static str,
    lines: Vec<(Series, String)>,
    /// Drawn as dots in the colour of the line of the same index, labelled only when
    /// there is no line of that index.
    dots: Vec<(Series, String)>,
}

impl Panel {
    fn draw<DB: DrawingBackend>(
        self,
        area: &DrawingArea<DB, Shift>,
        t_end: f64,
        text: bool,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (title, y_desc) = (self.title, self.y_desc);
        let (lo, hi) = self
            .lines
            .iter()
            .chain(&self.dots)
            .flat_map(|(s, _)| s)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, y)| {
                (lo.min(*y), hi.max(*y))
            });
        let (lo, hi) = if lo.is_finite() && hi.is_finite() {
            let pad = ((hi - lo) * 0.05).max(1e-3);
            (lo - pad, hi + pad)
        } else {
            (-1.0, 1.0)
        };
        let mut b = ChartBuilder::on(area);
        b.margin(12);
        if text {
            b.caption(title, (PLOT_FONT, 18))
                .x_label_area_size(40)
                .y_label_area_size(75);
        }
        let mut chart = b.build_cartesian_2d(0.0..t_end, lo..hi).map_err(e)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_labels(10).y_labels(6);
        if text {
            mesh.x_desc("time (s)")
                .y_desc(y_desc)
                .label_style((PLOT_FONT, 13))
                .axis_desc_style((PLOT_FONT, 14));
        }
        mesh.draw().map_err(e)?;
        let empty = self
            .lines
            .iter()
            .chain(&self.dots)
            .all(|(s, _)| s.is_empty());
        if text && empty {
            // A panel with nothing to show says so (e.g. no pose error outside a
            // pose move).
            let style = (PLOT_FONT, 16).into_font().color(&BLACK.mix(0.6)).pos(
                plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                ),
            );
            chart
                .plotting_area()
                .draw(&Text::new(
                    "no data in this recording",
                    (t_end * 0.5, (lo + hi) * 0.5),
                    style,
                ))
                .map_err(e)?;
        }
        let n_lines = self.lines.len();
        for (i, (pts, label)) in self.lines.into_iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let s = chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(e)?;
            if text {
                s.label(label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
            }
        }
        for (i, (pts, label)) in self.dots.into_iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let s = chart
                .draw_series(
                    pts.into_iter()
                        .map(move |p| Circle::new(p, 3, color.filled())),
                )
                .map_err(e)?;
            if text && i >= n_lines {
                s.label(label)
                    .legend(move |(x, y)| Circle::new((x + 9, y), 3, color.filled()));
            }
        }
        if text && !empty {
            chart
                .configure_series_labels()
                .label_font((PLOT_FONT, 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(e)?;
        }
        Ok(())
    }
}
