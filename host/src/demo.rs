//! The demo run (`chasles demo`, driven by `cargo xtask demo`): upload a URDF model to a
//! controller, move through a short sequence of targets while recording telemetry —
//! jerk-limited joint moves with scaled limits, straight-line pose moves and one
//! joint-space pose move — and report how each move ended and how long it was planned
//! to take, the tracking error (the controller's `|θ_ref − θ|`) and the commanded jerk
//! peak; the recording is written as CSV, SVG and PNG (positions, velocities,
//! accelerations, pose error; or, [`DemoOptions::tracking_plot`], the positions
//! commanded to the drives against the measured ones and the tracking error).
//!
//! Two arms have a plan ([`DemoArm`]): the UR5 (six moves around [`READY`]) and the
//! SO-101 (five joints: its line moves stay in the arm's vertical plane at a constant
//! orientation, which its five joints can hold, and its pose targets are the forward
//! kinematics of joint configurations, so every one is reachable).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use chasles_core::{so3, Pose};
use chasles_wire::{ModelError, MotionScale, Tolerance, WirePose};

use crate::client::{model_difference, model_from_chain, Channel, Client, ClientError, PosePath};
use crate::motion::{run_move, MoveOptions, MoveResult, Target};
use crate::record::{PlotError, Recording};
use crate::urdf::{self, UrdfError};

/// A configuration of the UR5-class arm away from singularities (elbow bent, wrist
/// not aligned): where the demo starts and ends.
pub use chasles_core::robots::UR5_READY as READY;

/// What the demo does.
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct DemoOptions<'a> {
    /// The robot description to upload.
    pub urdf: PathBuf,
    /// Its base link.
    pub base: String,
    /// Its tool link.
    pub tip: String,
    /// Where `run.csv`, `run.svg` and `run.png` (no labels) go.
    pub out_dir: PathBuf,
    /// Progress bars on stderr.
    pub progress: bool,
    /// Ctrl-C.
    pub cancel: Option<&'a AtomicBool>,
    /// Telemetry period during the run (ticks).
    pub telemetry_period: u16,
    /// The arm whose plan runs.
    pub arm: DemoArm,
    /// `run.svg`/`run.png` show the commanded positions against the measured ones and
    /// the tracking error (for a physical plant), instead of positions, velocities,
    /// accelerations and pose error.
    pub tracking_plot: bool,
    /// How long to let the arm settle before the first move (wall time): a physical
    /// arm sags onto its drives when it is switched on.
    pub settle: Duration,
}

/// The arms the demo has a plan for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DemoArm {
    /// The UR5 (six joints).
    Ur5,
    /// TheRobotStudio's SO-101 (five joints, STS3215 servos).
    So101,
}

/// The SO-101's URDF (`tests/data/arms/so101.urdf` of the source tree).
#[must_use]
pub fn so101_urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/data/arms/so101.urdf")
}

/// The SO-101's base and tool links in [`so101_urdf`].
pub const SO101_LINKS: (&str, &str) = ("base_link", "gripper_frame_link");

/// Where the SO-101's demo starts and ends: upper arm raised, elbow and wrist bent,
/// the gripper pointing down and forward in the arm's vertical plane (pan and roll 0).
pub const SO101_READY: [f32; 5] = [0.0, -0.6, 0.9, 0.7, 0.0];

impl DemoOptions<'_> {
    /// The bundled UR5 model (`host/data/ur5.urdf`), output to `out_dir`.
    #[must_use]
    pub fn ur5(out_dir: &Path) -> Self {
        Self {
            urdf: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/ur5.urdf"),
            base: "base_link".into(),
            tip: "tool0".into(),
            out_dir: out_dir.to_path_buf(),
            progress: true,
            cancel: None,
            telemetry_period: 10,
            arm: DemoArm::Ur5,
            tracking_plot: false,
            settle: Duration::ZERO,
        }
    }

    /// The SO-101 ([`so101_urdf`]), output to `out_dir`, telemetry every tick.
    #[must_use]
    pub fn so101(out_dir: &Path) -> Self {
        Self {
            urdf: so101_urdf(),
            base: SO101_LINKS.0.into(),
            tip: SO101_LINKS.1.into(),
            telemetry_period: 1,
            arm: DemoArm::So101,
            ..Self::ur5(out_dir)
        }
    }
}

/// One move of the demo.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// What it is, e.g. `pose: 10 cm along x`.
    pub name: String,
    /// The target.
    pub target: Target,
    /// The fractions of the limits it used.
    pub scale: MotionScale,
    /// How it went.
    pub result: MoveResult,
}

/// The demo's results.
#[derive(Clone, Debug)]
pub struct DemoReport {
    /// The controller: `firmware version on board`.
    pub device: String,
    /// Largest difference of the model read back after the upload.
    pub model_difference: f32,
    /// The moves.
    pub steps: Vec<Step>,
    /// Telemetry frames recorded.
    pub frames: usize,
    /// Frames lost (tick gaps).
    pub missed: u32,
    /// Wall-clock seconds of the whole run.
    pub seconds: f64,
    /// The CSV written.
    pub csv: PathBuf,
    /// The plot written.
    pub plot: PathBuf,
    /// The tracking error and the commanded jerk over the recording.
    pub figures: Figures,
}

/// What the recording says about how the arm followed its commands.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Figures {
    /// Largest tracking error, the controller's `|θ_ref − θ|` over the joints, of the
    /// frames that carry one (rad or m).
    pub tracking_max: f64,
    /// Its root mean square over those frames.
    pub tracking_rms: f64,
    /// The frames that carried one (following a trajectory).
    pub tracking_frames: usize,
    /// Largest commanded jerk of any joint (rad/s³ or m/s³): the second difference
    /// of the commanded velocities over [`JERK_WINDOW`] s, the jerk of the commands
    /// the drives were sent, averaged over that window.
    pub jerk_peak: f64,
}

/// The window of [`Figures::jerk_peak`]'s differences (s): 10 ms, so that the
/// encoder's quantisation in the commanded velocity (the controller's position
/// feedback) is not read as jerk at the tick rate.
pub const JERK_WINDOW: f64 = 0.01;

impl Figures {
    /// The figures of `rec`.
    #[must_use]
    pub fn of(rec: &Recording) -> Self {
        let errs: Vec<f64> = rec
            .samples
            .iter()
            .filter_map(|s| s.tracking_error.map(f64::from))
            .filter(|e| e.is_finite())
            .collect();
        let tracking_max = errs.iter().copied().fold(0.0, f64::max);
        #[allow(clippy::cast_precision_loss)]
        let tracking_rms = if errs.is_empty() {
            0.0
        } else {
            (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt()
        };
        Self {
            tracking_max,
            tracking_rms,
            tracking_frames: errs.len(),
            jerk_peak: jerk_peak(rec, JERK_WINDOW),
        }
    }
}

/// The largest `|v(t+w) − 2 v(t) + v(t−w)| / w²` over the joints and the samples of
/// `rec` (samples `w` apart, at the recording's own spacing when it is coarser).
fn jerk_peak(rec: &Recording, w: f64) -> f64 {
    let s = &rec.samples;
    if s.len() < 3 {
        return 0.0;
    }
    let dt = (s.last().map_or(0.0, |l| l.t) - s[0].t) / (s.len() - 1) as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let k = if dt > 0.0 {
        ((w / dt).round() as usize).max(1)
    } else {
        1
    };
    let mut peak: f64 = 0.0;
    for i in k..s.len().saturating_sub(k) {
        let (a, b, c) = (&s[i - k], &s[i], &s[i + k]);
        let (h1, h2) = (b.t - a.t, c.t - b.t);
        // A gap (lost frames, a restart) or uneven spacing is not a difference.
        if h1 <= 0.0 || (h1 - h2).abs() > 0.25 * h1 {
            continue;
        }
        for j in 0..b.velocities.len() {
            let v = |x: &crate::record::Sample| x.velocities.get(j).map_or(0.0, |v| f64::from(*v));
            let jerk = (v(c) - 2.0 * v(b) + v(a)) / (h1 * h2);
            if jerk.is_finite() {
                peak = peak.max(jerk.abs());
            }
        }
    }
    peak
}

impl DemoReport {
    /// Every move reached its target.
    #[must_use]
    pub fn all_reached(&self) -> bool {
        self.steps.iter().all(|s| s.result.reached)
    }
}

/// Why the demo could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemoError {
    /// The URDF did not load.
    #[error("loading the demo's robot model: {0}")]
    Urdf(#[from] UrdfError),
    /// The model cannot go to the device.
    #[error("the demo's robot model is not valid for the device: {0:?}")]
    Model(ModelError),
    /// The model has another joint count than the device.
    #[error("the demo's model has {model} joints but the device has {device}")]
    JointCount {
        /// The model's.
        model: usize,
        /// The device's.
        device: usize,
    },
    /// The model read back differs.
    #[error("the model read back differs from the one uploaded by {0:e}")]
    Readback(f32),
    /// Talking to the device failed.
    #[error(transparent)]
    Client(#[from] ClientError),
    /// Writing the outputs failed.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// Plotting failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

fn offset(base: &WirePose, dxyz: [f64; 3], rz: f64, ry: f64) -> WirePose {
    let g = base.to_pose_unchecked::<f64>();
    let r = g.rotation * so3::rot_z(rz) * so3::rot_y(ry);
    let mut p = g.translation;
    p.x += dxyz[0];
    p.y += dxyz[1];
    p.z += dxyz[2];
    WirePose::from_pose(&Pose::new(r, p))
}

/// Runs the demo on a connected controller (see the module docs).
///
/// # Errors
/// [`DemoError`] for a bad model, a device failure, or outputs that cannot be written.
pub fn run<L: Channel>(
    client: &mut Client<L>,
    opts: &DemoOptions<'_>,
) -> Result<DemoReport, DemoError> {
    let t0 = Instant::now();
    let info = client.info().clone();
    let device = format!(
        "{} {} on {}",
        info.firmware,
        info.version.map(|v| v.to_string()).join("."),
        info.board
    );
    // 1. The model: URDF -> POE on the host, validated, uploaded, read back.
    let arm = urdf::load_chain(&opts.urdf, &opts.base, &opts.tip)?;
    let model = model_from_chain(&arm.chain).map_err(DemoError::Model)?;
    let ready: Vec<f32> = match opts.arm {
        DemoArm::Ur5 => READY.to_vec(),
        DemoArm::So101 => SO101_READY.to_vec(),
    };
    if arm.dof() != usize::from(info.dof) || arm.dof() != ready.len() {
        return Err(DemoError::JointCount {
            model: arm.dof(),
            device: usize::from(info.dof),
        });
    }
    let _ = client.stop();
    let _ = client.clear_active_fault();
    client.set_model(&model)?;
    let diff = model_difference(&model, &client.model()?);
    if diff > 1e-6 {
        return Err(DemoError::Readback(diff));
    }
    if !opts.settle.is_zero() {
        std::thread::sleep(opts.settle);
    }
    client.set_telemetry(opts.telemetry_period)?;
    client.clear_updates();

    // 2. The targets, around the ready configuration.
    let tol = Tolerance {
        position: 5e-4,
        orientation: 5e-3,
    };
    let plan = match opts.arm {
        DemoArm::Ur5 => ur5_plan(&client.compute_fk(&READY)?, tol),
        DemoArm::So101 => {
            let ready_pose = client.compute_fk(&SO101_READY)?;
            let elsewhere = client.compute_fk(&SO101_ELSEWHERE)?;
            so101_plan(&ready_pose, &elsewhere, tol)
        }
    };

    // 3. The moves, recorded.
    let mut rec = Recording::new(info.tick_hz);
    let mut steps = Vec::new();
    let count = plan.len();
    for (i, (name, target, scale)) in plan.into_iter().enumerate() {
        let label = format!("[{}/{count}]", i + 1);
        let mopts = MoveOptions {
            timeout: Duration::from_secs(20),
            progress: opts.progress,
            cancel: opts.cancel.map(|c| c as &dyn crate::client::Cancel),
            label: &label,
            scale,
        };
        let result = run_move(client, &target, &mopts, Some(&mut rec))?;
        let cancelled = result.cancelled;
        steps.push(Step {
            name,
            target,
            scale,
            result,
        });
        if cancelled {
            break;
        }
    }

    // 4. The outputs.
    std::fs::create_dir_all(&opts.out_dir).map_err(|source| DemoError::Io {
        path: opts.out_dir.display().to_string(),
        source,
    })?;
    let csv = opts.out_dir.join("run.csv");
    rec.save_csv(&csv).map_err(|source| DemoError::Io {
        path: csv.display().to_string(),
        source,
    })?;
    let plot = opts.out_dir.join("run.svg");
    if opts.tracking_plot {
        tracking_plot(&rec, &plot)?;
        tracking_plot(&rec, &opts.out_dir.join("run.png"))?;
    } else {
        rec.plot(&plot)?;
        rec.plot(&opts.out_dir.join("run.png"))?;
    }
    let figures = Figures::of(&rec);
    Ok(DemoReport {
        figures,
        device,
        model_difference: diff,
        steps,
        frames: rec.samples.len(),
        missed: rec.missed,
        seconds: t0.elapsed().as_secs_f64(),
        csv,
        plot,
    })
}

/// A move of a plan: what it is, its target, its scale.
type PlanStep = (String, Target, MotionScale);

fn pose_target(p: WirePose, path: PosePath, tolerance: Tolerance) -> Target {
    Target::Pose {
        pose: p,
        tolerance,
        path,
    }
}

fn scale(speed: f32, accel: f32) -> MotionScale {
    MotionScale { speed, accel }
}

/// The UR5's six moves around [`READY`] (its pose there: `ready_pose`).
fn ur5_plan(ready_pose: &WirePose, tol: Tolerance) -> Vec<PlanStep> {
    let pose = |p, path| pose_target(p, path, tol);
    vec![
        (
            "joints: to the ready configuration (full limits)".into(),
            Target::Joints(READY.to_vec()),
            MotionScale::FULL,
        ),
        (
            "line: 10 cm along x, 5 cm along y, 5 cm down".into(),
            pose(
                offset(ready_pose, [0.10, 0.05, -0.05], 0.0, 0.0),
                PosePath::Line,
            ),
            MotionScale::FULL,
        ),
        (
            "line: 15 cm back in x, turned 0.4 rad about tool z (half speed)".into(),
            pose(
                offset(ready_pose, [-0.05, 0.05, 0.0], 0.4, 0.0),
                PosePath::Line,
            ),
            scale(0.5, 1.0),
        ),
        (
            "joint-space pose: 8 cm up, tilted 0.25 rad about tool y".into(),
            pose(
                offset(ready_pose, [0.0, -0.05, 0.08], 0.0, 0.25),
                PosePath::JointSpace,
            ),
            scale(0.5, 0.5),
        ),
        (
            "joints: a second configuration (60 % speed, 40 % acceleration)".into(),
            Target::Joints(vec![0.4, -1.0, 1.2, -0.7, 1.3, -0.2]),
            scale(0.6, 0.4),
        ),
        (
            "joints: back to ready (full limits)".into(),
            Target::Joints(READY.to_vec()),
            MotionScale::FULL,
        ),
    ]
}

/// The SO-101's joint-space pose target: the forward kinematics of this configuration
/// (panned and rolled: out of the ready configuration's plane).
pub const SO101_ELSEWHERE: [f32; 5] = [0.4, -0.4, 0.7, 0.5, 0.5];

/// The SO-101's second joint configuration.
pub const SO101_SECOND: [f32; 5] = [-0.5, -0.3, 0.6, 0.9, -0.6];

/// The SO-101's six moves around [`SO101_READY`] (its pose there: `ready_pose`; the
/// joint-space pose target: `elsewhere`, the pose of [`SO101_ELSEWHERE`]). Its servos
/// turn at 4.7 rad/s unloaded and its URDF allows 10: the moves take 25 to 30 % of the
/// velocity limits. The lines translate in the base's x–z plane, the arm's plane at
/// pan 0, at the ready orientation: reachable by its five joints all along.
fn so101_plan(ready_pose: &WirePose, elsewhere: &WirePose, tol: Tolerance) -> Vec<PlanStep> {
    let pose = |p, path| pose_target(p, path, tol);
    vec![
        (
            "joints: to the ready configuration (15 % speed)".into(),
            Target::Joints(SO101_READY.to_vec()),
            scale(0.15, 0.3),
        ),
        (
            "line: 4 cm forward, 3 cm down (in the arm's plane)".into(),
            pose(
                offset(ready_pose, [0.04, 0.0, -0.03], 0.0, 0.0),
                PosePath::Line,
            ),
            scale(0.3, 0.5),
        ),
        (
            "line: 6 cm back, 5 cm up (half of that speed)".into(),
            pose(
                offset(ready_pose, [-0.02, 0.0, 0.02], 0.0, 0.0),
                PosePath::Line,
            ),
            scale(0.15, 0.5),
        ),
        (
            "joint-space pose: panned 0.4 rad, rolled 0.5 rad (an FK pose)".into(),
            pose(*elsewhere, PosePath::JointSpace),
            scale(0.25, 0.4),
        ),
        (
            "joints: a second configuration (25 % speed, 40 % acceleration)".into(),
            Target::Joints(SO101_SECOND.to_vec()),
            scale(0.25, 0.4),
        ),
        (
            "joints: back to ready (30 % speed)".into(),
            Target::Joints(SO101_READY.to_vec()),
            scale(0.3, 0.5),
        ),
    ]
}

/// Plots `rec` to `path` (`.svg` or `.png`): per joint the position commanded to the
/// drives (the integral of the commanded velocities from the first measured position:
/// what a position-controlled drive such as a bus servo is sent as its goal) dashed
/// against the measured one, and the controller's tracking error `|θ_ref − θ|`.
///
/// # Errors
/// [`PlotError`] for another extension, an empty recording or a drawing failure.
pub fn tracking_plot(rec: &Recording, path: &Path) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let fail = |message: String| PlotError {
        path: path.display().to_string(),
        message,
    };
    if rec.samples.is_empty() {
        return Err(fail("no telemetry was recorded".into()));
    }
    crate::record::register_plot_font().map_err(fail)?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let size = (1000, 800);
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw_tracking(rec, &root).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw_tracking(rec, &root).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        _ => Err(fail("the plot file must end in .svg or .png".into())),
    }
}

/// Per joint, the commanded positions: the first measured position plus the
/// trapezoidal integral of the commanded velocities.
#[must_use]
pub fn commanded_positions(rec: &Recording) -> Vec<Vec<(f64, f64)>> {
    let n = rec.dof();
    let s = &rec.samples;
    (0..n)
        .map(|j| {
            let mut out = Vec::with_capacity(s.len());
            let Some(first) = s.first() else {
                return out;
            };
            let mut q = first.positions.get(j).map_or(0.0, |x| f64::from(*x));
            out.push((first.t, q));
            for w in s.windows(2) {
                let v =
                    |x: &crate::record::Sample| x.velocities.get(j).map_or(0.0, |v| f64::from(*v));
                q += 0.5 * (v(&w[0]) + v(&w[1])) * (w[1].t - w[0].t);
                out.push((w[1].t, q));
            }
            out
        })
        .collect()
}

fn draw_tracking<DB: plotters::prelude::DrawingBackend>(
    rec: &Recording,
    root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), String> {
    use crate::record::PLOT_FONT;
    use plotters::prelude::*;
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (top, bottom) = root.split_vertically(520);
    let t_end = rec.duration().max(1e-3);
    let n = rec.dof();
    let measured: Vec<Vec<(f64, f64)>> = (0..n)
        .map(|j| {
            rec.samples
                .iter()
                .filter_map(|s| s.positions.get(j).map(|x| (s.t, f64::from(*x))))
                .collect()
        })
        .collect();
    let commanded = commanded_positions(rec);
    let measured: Vec<_> = measured.iter().map(|s| thin(s, PLOT_POINTS)).collect();
    let commanded: Vec<_> = commanded.iter().map(|s| thin(s, PLOT_POINTS)).collect();
    let range = |series: &[Vec<(f64, f64)>]| {
        let (lo, hi) = series
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, y)| {
                (lo.min(*y), hi.max(*y))
            });
        if lo.is_finite() && hi.is_finite() {
            let pad = ((hi - lo) * 0.05).max(1e-3);
            (lo - pad, hi + pad)
        } else {
            (-1.0, 1.0)
        }
    };
    let (lo, hi) = range(&[measured.clone(), commanded.clone()].concat());
    let mut chart = ChartBuilder::on(&top)
        .margin(12)
        .caption(
            "joint positions: commanded to the drives (dashed) and measured (solid)",
            (PLOT_FONT, 18),
        )
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_labels(10)
        .y_labels(8)
        .x_desc("time (s)")
        .y_desc("position (rad)")
        .label_style((PLOT_FONT, 13))
        .axis_desc_style((PLOT_FONT, 14))
        .draw()
        .map_err(e)?;
    for (j, (m, c)) in measured.into_iter().zip(commanded).enumerate() {
        let color = Palette99::pick(j).to_rgba();
        chart
            .draw_series(DashedLineSeries::new(c, 6, 4, color.stroke_width(2)))
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(m, color.stroke_width(1)))
            .map_err(e)?
            .label(format!("q{}", j + 1))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .label_font((PLOT_FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(e)?;
    let err: Vec<(f64, f64)> = rec
        .samples
        .iter()
        .filter_map(|s| s.tracking_error.map(|x| (s.t, f64::from(x) * 1e3)))
        .collect();
    let err = thin(&err, PLOT_POINTS);
    let top_err = err.iter().fold(0.0f64, |m, (_, y)| m.max(*y)).max(1e-3) * 1.1;
    let f = Figures::of(rec);
    let mut chart = ChartBuilder::on(&bottom)
        .margin(12)
        .caption(
            format!(
                "tracking error |θ_ref − θ| (largest joint): max {:.2} mrad, RMS {:.2} mrad",
                f.tracking_max * 1e3,
                f.tracking_rms * 1e3
            ),
            (PLOT_FONT, 18),
        )
        .x_label_area_size(40)
        .y_label_area_size(75)
        .build_cartesian_2d(0.0..t_end, 0.0..top_err)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_labels(10)
        .y_labels(6)
        .x_desc("time (s)")
        .y_desc("error (mrad)")
        .label_style((PLOT_FONT, 13))
        .axis_desc_style((PLOT_FONT, 14))
        .draw()
        .map_err(e)?;
    chart
        .draw_series(LineSeries::new(err, RED.stroke_width(2)))
        .map_err(e)?;
    Ok(())
}

/// Most points per curve of [`tracking_plot`] (a 1 kHz recording is thinned).
const PLOT_POINTS: usize = 2000;

/// At most about `max` points of `pts`: each run of `k` consecutive points becomes
/// its first and its extreme (the largest deviation from the first), so peaks stay.
fn thin(pts: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    let k = pts.len().div_ceil(max.max(2) / 2).max(1);
    if k <= 1 {
        return pts.to_vec();
    }
    let mut out = Vec::with_capacity(2 * pts.len() / k + 2);
    for run in pts.chunks(k) {
        let first = run[0];
        out.push(first);
        if let Some(far) = run
            .iter()
            .skip(1)
            .max_by(|a, b| (a.1 - first.1).abs().total_cmp(&(b.1 - first.1).abs()))
        {
            out.push(*far);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use chasles_wire::{Counters, JointVec, Mode, MoveReport, MoveStatus, Telemetry};

    /// Frame `k` of a 1 kHz recording: joint 0 commanded `v = ½ J t²` (constant jerk
    /// `J`), measured at `q`, with tracking error `e`.
    fn frame(k: u32, v: f32, q: f32, e: Option<f32>) -> Telemetry {
        Telemetry {
            tick: k,
            mode: Mode::JointMove,
            fault: None,
            flags: 0,
            positions: JointVec::from_slice(&[q, 0.0]).unwrap(),
            velocities: JointVec::from_slice(&[v, 0.0]).unwrap(),
            tool: WirePose::IDENTITY,
            position_error: None,
            orientation_error: None,
            joint_error: None,
            sigma_min: None,
            last_move: MoveReport {
                id: 1,
                status: MoveStatus::Active,
            },
            counters: Counters::default(),
            tracking_error: e,
            gravity_torque: None,
            ready: 0b11,
            assumed: 0,
            program: None,
        }
    }

    const JERK: f64 = 50.0;

    fn ramp() -> Recording {
        let mut rec = Recording::new(1000);
        for k in 0..1000u32 {
            let t = f64::from(k) * 1e-3;
            #[allow(clippy::cast_possible_truncation)]
            let v = (0.5 * JERK * t * t) as f32;
            let e = (k >= 500).then_some(if k % 2 == 0 { 0.01 } else { 0.03 });
            rec.push(&frame(k, v, 0.2, e));
        }
        rec
    }

    #[test]
    fn the_figures_are_the_tracking_errors_and_the_commanded_jerk() {
        let f = Figures::of(&ramp());
        assert_eq!(f.tracking_frames, 500);
        assert!((f.tracking_max - 0.03).abs() < 1e-6, "{f:?}");
        let rms = (0.5f64 * (0.01 * 0.01 + 0.03 * 0.03)).sqrt();
        assert!((f.tracking_rms - rms).abs() < 1e-6, "{f:?}");
        // v'' = J exactly for a quadratic; f32 rounding over a 10 ms window.
        assert!((f.jerk_peak - JERK).abs() < 0.5, "{f:?}");
    }

    #[test]
    fn the_commanded_positions_integrate_the_commanded_velocities() {
        let rec = ramp();
        let q = commanded_positions(&rec);
        assert_eq!(q.len(), 2);
        let (t, end) = *q[0].last().unwrap();
        // q = 0.2 + J t³ / 6, the trapezoid within 1e-4 rad.
        let want = 0.2 + JERK * t.powi(3) / 6.0;
        assert!((end - want).abs() < 1e-4, "{end} vs {want}");
        assert!(q[1].iter().all(|(_, x)| *x == 0.0));
    }

    #[test]
    fn thinning_keeps_the_peaks_and_the_time_order() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (f64::from(k), if k == 4321 { 9.0 } else { 0.0 }))
            .collect();
        let out = thin(&pts, 2000);
        assert!(out.len() <= 2100, "{}", out.len());
        assert!(out.contains(&(4321.0, 9.0)));
        assert!(out.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(thin(&pts[..100], 2000).len(), 100);
    }

    #[test]
    fn the_tracking_plot_is_written_and_names_its_panels() {
        let dir = std::env::temp_dir().join(format!("chasles-demo-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let svg = dir.join("t.svg");
        tracking_plot(&ramp(), &svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("commanded to the drives"), "no title");
        assert!(text.contains("max 30.00 mrad"), "no figures");
        assert!(tracking_plot(&Recording::new(1000), &svg).is_err());
        assert!(tracking_plot(&ramp(), &dir.join("t.txt")).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
