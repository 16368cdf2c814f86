//! The demo run (`chasles demo`, driven by `cargo xtask demo`): upload a URDF model to a
//! controller, move through a short sequence of targets while recording telemetry —
//! jerk-limited joint moves with scaled limits, straight-line pose moves and one
//! joint-space pose move — and report how each move ended and how long it was planned
//! to take; the recording is written as CSV, SVG and PNG (positions, velocities,
//! accelerations, pose error).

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
}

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
    if arm.dof() != usize::from(info.dof) || arm.dof() != READY.len() {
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
    client.set_telemetry(opts.telemetry_period)?;
    client.clear_updates();

    // 2. The targets, around the ready configuration.
    let ready_pose = client.compute_fk(&READY)?;
    let tol = Tolerance {
        position: 5e-4,
        orientation: 5e-3,
    };
    let pose = |p: WirePose, path: PosePath| Target::Pose {
        pose: p,
        tolerance: tol,
        path,
    };
    let scale = |speed: f32, accel: f32| MotionScale { speed, accel };
    let plan: Vec<(String, Target, MotionScale)> = vec![
        (
            "joints: to the ready configuration (full limits)".into(),
            Target::Joints(READY.to_vec()),
            MotionScale::FULL,
        ),
        (
            "line: 10 cm along x, 5 cm along y, 5 cm down".into(),
            pose(
                offset(&ready_pose, [0.10, 0.05, -0.05], 0.0, 0.0),
                PosePath::Line,
            ),
            MotionScale::FULL,
        ),
        (
            "line: 15 cm back in x, turned 0.4 rad about tool z (half speed)".into(),
            pose(
                offset(&ready_pose, [-0.05, 0.05, 0.0], 0.4, 0.0),
                PosePath::Line,
            ),
            scale(0.5, 1.0),
        ),
        (
            "joint-space pose: 8 cm up, tilted 0.25 rad about tool y".into(),
            pose(
                offset(&ready_pose, [0.0, -0.05, 0.08], 0.0, 0.25),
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
    ];

    // 3. The moves, recorded.
    let mut rec = Recording::new(info.tick_hz);
    let mut steps = Vec::new();
    let count = plan.len();
    for (i, (name, target, scale)) in plan.into_iter().enumerate() {
        let label = format!("[{}/{count}]", i + 1);
        let mopts = MoveOptions {
            timeout: Duration::from_secs(20),
            progress: opts.progress,
            cancel: opts.cancel,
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
    rec.plot(&plot)?;
    rec.plot(&opts.out_dir.join("run.png"))?;
    Ok(DemoReport {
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
