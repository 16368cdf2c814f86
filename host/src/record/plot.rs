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
        let fail = |message: String| PlotError {
            path: path.display().to_string(),
            message,
        };
        if self.samples.is_empty() {
            return Err(fail("no telemetry was recorded".into()));
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let size = (1000, 1200);
        // Both backends lay the text out with it (the SVG then names the family).
        register_plot_font().map_err(fail)?;
        match ext.as_deref() {
            Some("svg") => {
                let root = SVGBackend::new(path, size).into_drawing_area();
                self.draw(&root, true).map_err(fail)?;
                root.present().map_err(|e| fail(e.to_string()))
            }
            Some("png") => {
                let root = BitMapBackend::new(path, size).into_drawing_area();
                self.draw(&root, true).map_err(fail)?;
                root.present().map_err(|e| fail(e.to_string()))
            }
            _ => Err(fail("the plot file must end in .svg or .png".into())),
        }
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
        let per_joint = |values: fn(&Sample) -> &[f32]| -> Vec<Vec<(f64, f64)>> {
            (0..n)
                .map(|j| {
                    self.samples
                        .iter()
                        .filter_map(|s| values(s).get(j).map(|x| (s.t, f64::from(*x))))
                        .collect()
                })
                .collect()
        };
        let q = per_joint(|s| &s.positions);
        let qd = per_joint(|s| &s.velocities);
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
            let (lo, hi) = series
                .iter()
                .flatten()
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
            let empty = series.iter().all(Vec::is_empty);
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
            for (i, (pts, label)) in series.into_iter().zip(labels).enumerate() {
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
