//! `chasles run PROGRAM.toml`: a waypoint program uploaded to the device and run there
//! (segments back to back, blended through via points with a blend tolerance), each
//! segment's end reported as it happens, and the program's time. The program file is
//! shared with `chasles plan program`, which plans it offline.
//!
//! ```toml
//! speed = 0.8          # defaults for every waypoint (fraction of the limits)
//! blend = 0.05         # rad (joint-space max-norm); 0: stop at each waypoint
//! # urdf = "ur5.urdf"  # optional: joints named as in the URDF (else q1..qN)
//! # base = "base_link"
//! # tip = "tool0"
//!
//! [[waypoint]]
//! joints = [0.0, -1.2, 1.4, -0.3, 1.1, 0.4]
//!
//! [[waypoint]]
//! joints = { q1 = 0.5, q2 = -1.0, q3 = 1.2, q4 = -0.3, q5 = 1.1, q6 = 0.4 }
//! speed = 0.5
//!
//! [[waypoint]]
//! pose = { xyz = [0.4, 0.1, 0.3], rpy = [3.14, 0, 0] }   # a straight line
//! tolerance = [0.001, 0.01]
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Result};
use chasles_core::nalgebra::{Quaternion, UnitQuaternion};
use chasles_core::{Pose, Vec3};
use chasles_host::client::{ProgramProgress, WaitOptions};
use chasles_host::offline::{ik, Solver, Waypoint, WaypointGoal};
use chasles_host::text;
use chasles_host::urdf::{self, UrdfChain};
use chasles_wire::{
    MotionScale, MoveStatus, ProgramSegment, SegmentTarget, Tolerance, WirePose, MAX_BLEND,
    PROGRAM_CAPACITY,
};
use clap::Args;
use serde::Deserialize;
use serde_json::json;

use super::device::{self, DeviceArgs};
use super::{emit, emit_json, urdf_usage, Interrupted, UsageError};

/// Arguments of `chasles run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The program: a TOML file of `[[waypoint]]` entries (see `chasles run --help`).
    #[arg(value_name = "PROGRAM.toml")]
    file: PathBuf,
    #[command(flatten)]
    device: DeviceArgs,
    /// Give up (and stop the arm) after this many seconds.
    #[arg(long = "timeout", value_name = "SECONDS", default_value_t = 120.0)]
    timeout: f64,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// The program file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileDoc {
    speed: Option<f64>,
    blend: Option<f64>,
    urdf: Option<PathBuf>,
    base: Option<String>,
    tip: Option<String>,
    #[serde(default)]
    waypoint: Vec<WaypointDoc>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WaypointDoc {
    joints: Option<JointsDoc>,
    pose: Option<PoseDoc>,
    /// For a pose: a straight line (default) or, `false`, a joint move to the inverse
    /// kinematics solution nearest the waypoint before.
    line: Option<bool>,
    speed: Option<f64>,
    blend: Option<f64>,
    tolerance: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum JointsDoc {
    List(Vec<f64>),
    Named(BTreeMap<String, f64>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseDoc {
    xyz: [f64; 3],
    rpy: Option<[f64; 3]>,
    /// Scalar first: w, x, y, z.
    quat: Option<[f64; 4]>,
}

/// Where a waypoint of a read program goes.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Goal {
    Joints(Vec<f64>),
    /// A tool pose: a straight line (`line`) or a joint move to its IK solution.
    Pose {
        pose: Pose<f64>,
        line: bool,
        tolerance: [f64; 2],
    },
}

/// One waypoint of a read program.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Step {
    pub goal: Goal,
    pub speed: f64,
    pub blend: f64,
}

/// A program file, read and checked (joints by name resolved against `names`).
#[derive(Debug)]
pub(super) struct ProgramFile {
    pub steps: Vec<Step>,
    /// The URDF chain the file names, if it names one.
    pub arm: Option<UrdfChain>,
}

const FILE_HINT: &str = "see `chasles run --help` for the program file's form";

/// Reads the program at `path`; joints by name are looked up in the file's URDF chain
/// or, without one, in `names`.
pub(super) fn read_program(
    path: &Path,
    names: Option<&[String]>,
) -> Result<ProgramFile, UsageError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        UsageError::new(
            format!("cannot read the program {}: {e}", path.display()),
            "check the path",
        )
    })?;
    parse_program(&text, path.parent().unwrap_or(Path::new(".")), names)
}

fn bad(what: String) -> UsageError {
    UsageError::new(what, FILE_HINT)
}

/// Parses program text; relative URDF paths are taken from `dir`.
pub(super) fn parse_program(
    text: &str,
    dir: &Path,
    names: Option<&[String]>,
) -> Result<ProgramFile, UsageError> {
    let doc: FileDoc = toml::from_str(text).map_err(|e| {
        bad(format!(
            "the program is not valid: {}",
            e.to_string().replace('\n', " ").trim()
        ))
    })?;
    let arm = match (&doc.urdf, &doc.base, &doc.tip) {
        (Some(u), Some(b), Some(t)) => {
            Some(urdf::load_chain(&dir.join(u), b, t).map_err(|e| urdf_usage(&e))?)
        }
        (None, None, None) => None,
        _ => {
            return Err(bad(
                "the program names some of `urdf`, `base` and `tip` but not all three".into(),
            ))
        }
    };
    let names: Option<Vec<String>> = match (&arm, names) {
        (Some(a), _) => Some(a.joint_names.clone()),
        (None, n) => n.map(<[String]>::to_vec),
    };
    if doc.waypoint.is_empty() {
        return Err(bad("the program has no `[[waypoint]]`".into()));
    }
    if doc.waypoint.len() > PROGRAM_CAPACITY {
        return Err(UsageError::new(
            format!(
                "the program has {} waypoints; the device holds at most {PROGRAM_CAPACITY}",
                doc.waypoint.len()
            ),
            "split it into programs of at most 16 waypoints",
        ));
    }
    let fraction = |what: &str, x: f64| -> Result<f64, UsageError> {
        match chasles_host::motion::fraction("speed", x) {
            Ok(_) => Ok(x),
            Err(_) => Err(bad(format!(
                "{what} is {x}: a fraction of the limits in [{}, 1]",
                chasles_wire::MIN_SCALE
            ))),
        }
    };
    let blend_ok = |what: &str, x: f64| -> Result<f64, UsageError> {
        if (0.0..=f64::from(MAX_BLEND)).contains(&x) {
            Ok(x)
        } else {
            Err(bad(format!(
                "{what} is {x}: a blend tolerance from 0 (stop) to {MAX_BLEND} rad"
            )))
        }
    };
    let speed = fraction("`speed`", doc.speed.unwrap_or(1.0))?;
    let blend = blend_ok("`blend`", doc.blend.unwrap_or(0.0))?;
    let mut steps = Vec::new();
    for (k, w) in doc.waypoint.iter().enumerate() {
        let at = format!("waypoint {}", k + 1);
        let goal = match (&w.joints, &w.pose) {
            (Some(j), None) => {
                if w.line.is_some() || w.tolerance.is_some() {
                    return Err(bad(format!(
                        "{at} gives `line` or `tolerance` with `joints` (they are for a pose)"
                    )));
                }
                Goal::Joints(joint_values(&at, j, names.as_deref())?)
            }
            (None, Some(p)) => {
                let rotation = match (p.rpy, p.quat) {
                    (Some(r), None) => Pose::from_xyz_rpy(p.xyz, r).rotation,
                    (None, Some([qw, qx, qy, qz])) => {
                        let n = (qw * qw + qx * qx + qy * qy + qz * qz).sqrt();
                        if (n - 1.0).abs() > 1e-3 {
                            return Err(bad(format!(
                                "{at}'s quaternion has norm {n:.4}: give a unit quaternion w, x, y, z"
                            )));
                        }
                        UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz))
                            .to_rotation_matrix()
                            .into_inner()
                    }
                    _ => {
                        return Err(bad(format!(
                            "{at}'s pose needs one orientation: `rpy = [R, P, Y]` or `quat = [W, X, Y, Z]`"
                        )))
                    }
                };
                let tolerance = w.tolerance.unwrap_or([1e-3, 1e-2]);
                if !tolerance.iter().all(|x| *x > 0.0 && x.is_finite()) {
                    return Err(bad(format!(
                        "{at}'s tolerance must be two positive numbers (m, rad)"
                    )));
                }
                Goal::Pose {
                    pose: Pose::new(rotation, Vec3::from(p.xyz)),
                    line: w.line.unwrap_or(true),
                    tolerance,
                }
            }
            _ => {
                return Err(bad(format!(
                    "{at} needs exactly one of `joints = [...]` and `pose = {{ xyz = ..., rpy = ... }}`"
                )))
            }
        };
        steps.push(Step {
            goal,
            speed: fraction(&format!("{at}'s `speed`"), w.speed.unwrap_or(speed))?,
            blend: blend_ok(&format!("{at}'s `blend`"), w.blend.unwrap_or(blend))?,
        });
    }
    Ok(ProgramFile { steps, arm })
}

/// A waypoint's joints: a list (one per joint), or a table by joint name.
fn joint_values(at: &str, j: &JointsDoc, names: Option<&[String]>) -> Result<Vec<f64>, UsageError> {
    let values = match j {
        JointsDoc::List(v) => {
            if let Some(n) = names {
                if v.len() != n.len() {
                    return Err(bad(format!(
                        "{at} has {} joint values; the arm has {} joints ({})",
                        v.len(),
                        n.len(),
                        n.join(", ")
                    )));
                }
            }
            v.clone()
        }
        JointsDoc::Named(m) => {
            let Some(names) = names else {
                return Err(bad(format!(
                    "{at} names its joints, but the arm's joints are not known here"
                )));
            };
            // A joint by its name, or by its position as `q1`..`qN`.
            let index = |k: &str| {
                names.iter().position(|n| n == k).or_else(|| {
                    k.strip_prefix('q')
                        .and_then(|d| d.parse::<usize>().ok())
                        .filter(|i| (1..=names.len()).contains(i))
                        .map(|i| i - 1)
                })
            };
            let mut values: Vec<Option<f64>> = vec![None; names.len()];
            for (k, x) in m {
                let Some(i) = index(k) else {
                    return Err(bad(format!(
                        "{at} names joint `{k}`; the arm's joints are {} (or q1..q{})",
                        names.join(", "),
                        names.len()
                    )));
                };
                if values[i].replace(*x).is_some() {
                    return Err(bad(format!("{at} gives joint `{}` twice", names[i])));
                }
            }
            values
                .iter()
                .zip(names)
                .map(|(v, n)| v.ok_or_else(|| bad(format!("{at} gives no value for joint `{n}`"))))
                .collect::<Result<_, _>>()?
        }
    };
    if let Some(x) = values.iter().find(|x| !x.is_finite()) {
        return Err(bad(format!(
            "{at} has a joint value {x}, not a finite number"
        )));
    }
    Ok(values)
}

/// The program as the offline planner's waypoints: a pose that is not a line becomes
/// the joint target its IK solution gives (on `arm`, nearest the waypoint before).
pub(super) fn resolve(steps: &[Step], arm: &UrdfChain, from: &[f64]) -> Result<Vec<Waypoint>> {
    let mut prev = from.to_vec();
    let mut out = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        let goal = match &s.goal {
            Goal::Joints(q) => {
                prev.clone_from(q);
                WaypointGoal::Joints(q.clone())
            }
            Goal::Pose {
                pose, line: true, ..
            } => WaypointGoal::Line(*pose),
            Goal::Pose { pose, .. } => {
                let q = solve(arm, pose, &prev, k)?;
                prev.clone_from(&q);
                WaypointGoal::Joints(q)
            }
        };
        out.push(Waypoint {
            goal,
            speed: s.speed,
            blend: s.blend,
        });
    }
    Ok(out)
}

/// The IK solution of waypoint `k`'s pose nearest `seed`.
fn solve(arm: &UrdfChain, pose: &Pose<f64>, seed: &[f64], k: usize) -> Result<Vec<f64>> {
    let r = ik(arm, pose, Some(seed), Solver::Numeric)?;
    match r.solutions.first() {
        Some(q) => Ok(q.clone()),
        None => bail!(
            "waypoint {}: no joint configuration within the limits reaches its pose (closest: position error {:.3e} m, orientation error {:.3e} rad); give a pose the arm reaches",
            k + 1,
            r.position_error,
            r.orientation_error
        ),
    }
}

/// The device's segments for `steps`: poses that are not lines solved by IK on the
/// device's model, from the arm's joints `now`.
fn segments(steps: &[Step], arm: &UrdfChain, now: &[f64]) -> Result<Vec<ProgramSegment>> {
    let mut prev = now.to_vec();
    let mut out = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        let target = match &s.goal {
            Goal::Joints(q) => {
                prev.clone_from(q);
                SegmentTarget::Joints(joint_vec(q))
            }
            Goal::Pose {
                pose,
                line: true,
                tolerance,
            } => SegmentTarget::Line {
                target: WirePose::from_pose(pose),
                tolerance: Tolerance {
                    position: tolerance[0] as f32,
                    orientation: tolerance[1] as f32,
                },
            },
            Goal::Pose { pose, .. } => {
                let q = solve(arm, pose, &prev, k)?;
                prev.clone_from(&q);
                SegmentTarget::Joints(joint_vec(&q))
            }
        };
        out.push(ProgramSegment {
            target,
            scale: MotionScale {
                speed: s.speed as f32,
                accel: 1.0,
            },
            blend: s.blend as f32,
        });
    }
    Ok(out)
}

fn joint_vec(q: &[f64]) -> chasles_wire::JointVec {
    q.iter().map(|x| *x as f32).collect()
}

pub fn run(args: &RunArgs) -> Result<()> {
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        return Err(UsageError::new(
            format!("--timeout {} is not a duration", args.timeout),
            "give a number of seconds, e.g. --timeout 120",
        )
        .into());
    }
    let mut client = args.device.connect()?;
    let dof = usize::from(client.info().dof);
    let numbered: Vec<String> = (1..=dof).map(|i| format!("q{i}")).collect();
    let file = read_program(&args.file, Some(&numbered))?;
    if let Some(a) = &file.arm {
        if a.dof() != dof {
            return Err(UsageError::new(
                format!(
                    "the program's URDF chain has {} joints, the device {dof}",
                    a.dof()
                ),
                "name the chain of the arm the device drives",
            )
            .into());
        }
    }
    let names = file.arm.as_ref().map(|a| a.joint_names.clone());
    let (arm, now) = device::device_arm(&mut client, names.as_deref())?;
    let segs = segments(&file.steps, &arm, &now)?;
    let uploaded = client.upload_program(&segs)?;
    let stop = device::interrupted();
    let mut opts = WaitOptions::default();
    opts.timeout = Duration::from_secs_f64(args.timeout);
    opts.cancel = Some(&stop);
    let json = args.json;
    let report = client.run_program(&uploaded, &opts, |p| {
        let ProgramProgress::Segment(s) = p else {
            return;
        };
        if !json {
            // A blend asked for before a line is not taken: a line starts at rest.
            let k = usize::from(s.segment);
            let before_line = segs.get(k).is_some_and(|w| w.blend > 0.0)
                && matches!(
                    segs.get(k + 1).map(|w| &w.target),
                    Some(SegmentTarget::Line { .. })
                );
            let _ = emit(&format!(
                "segment {} {} at {:.3} s\n",
                s.segment + 1,
                if s.blended {
                    "blended into the next"
                } else if before_line {
                    "reached, stopped there (a line starts at rest: its blend is not taken)"
                } else {
                    "reached"
                },
                s.at.as_secs_f64()
            ));
        }
    })?;
    let total = report.total.as_secs_f64();
    if json {
        emit_json(&json!({
            "move_id": report.move_id,
            "program": uploaded.program,
            "segments": uploaded.segments,
            "status": format!("{:?}", report.status),
            "first_planned_duration": report.first_planned.as_secs_f64(),
            "segment_ends": report.segments.iter().map(|s| json!({
                "segment": s.segment + 1,
                "blended": s.blended,
                "t": s.at.as_secs_f64(),
            })).collect::<Vec<_>>(),
            "blended": report.segments.iter().filter(|s| s.blended).count(),
            "total_seconds": total,
            "cancelled": report.cancelled,
            "positions": device::nice_all(&report.state.positions),
        }))?;
    } else {
        emit(&format!(
            "program #{} ({} segments, {} blended): {} in {total:.3} s\n",
            report.move_id,
            uploaded.segments,
            report.segments.iter().filter(|s| s.blended).count(),
            text::move_status(report.status),
        ))?;
    }
    if report.cancelled {
        return Err(
            Interrupted::new(format!("program #{} stopped by Ctrl-C", report.move_id)).into(),
        );
    }
    if report.status != MoveStatus::Reached {
        bail!(
            "program #{} ended {} after {} of its {} segments; see `chasles state`",
            report.move_id,
            text::move_status(report.status),
            report.segments.len(),
            uploaded.segments
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<ProgramFile, UsageError> {
        let names = ["q1", "q2", "q3"].map(String::from);
        parse_program(s, Path::new("."), Some(&names))
    }

    #[test]
    fn waypoints_take_the_defaults_and_joints_by_name() {
        let p = parse(
            "speed = 0.5\nblend = 0.1\n[[waypoint]]\njoints = [1, 2, 3]\n\
             [[waypoint]]\njoints = { q3 = 0.3, q1 = 0.1, q2 = 0.2 }\nspeed = 1.0\nblend = 0\n\
             [[waypoint]]\npose = { xyz = [0.4, 0, 0.3], rpy = [3.14159, 0, 0] }\n",
        )
        .unwrap();
        assert_eq!(p.steps.len(), 3);
        assert_eq!(p.steps[0].goal, Goal::Joints(vec![1.0, 2.0, 3.0]));
        assert_eq!((p.steps[0].speed, p.steps[0].blend), (0.5, 0.1));
        assert_eq!(p.steps[1].goal, Goal::Joints(vec![0.1, 0.2, 0.3]));
        assert_eq!((p.steps[1].speed, p.steps[1].blend), (1.0, 0.0));
        let Goal::Pose {
            pose,
            line,
            tolerance,
        } = &p.steps[2].goal
        else {
            panic!()
        };
        assert!(*line);
        assert_eq!(*tolerance, [1e-3, 1e-2]);
        assert_eq!(pose.translation, Vec3::new(0.4, 0.0, 0.3));
    }

    #[test]
    fn bad_programs_say_which_waypoint_and_what() {
        let e = |s: &str| parse(s).unwrap_err().to_string();
        assert!(e("").contains("no `[[waypoint]]`"));
        assert!(e("[[waypoint]]\njoints = [1, 2]\n").contains("waypoint 1 has 2 joint values"));
        assert!(
            e("[[waypoint]]\njoints = { q1 = 0, q2 = 0 }\n").contains("no value for joint `q3`")
        );
        assert!(e("[[waypoint]]\njoints = { q9 = 0 }\n").contains("names joint `q9`"));
        assert!(e("[[waypoint]]\njoints = { q1 = 0, q2 = 0, q3 = 0, x = 1 }\n").contains("`x`"));
        assert!(e("[[waypoint]]\njoints = [0, 0, 0]\nblend = 2\n").contains("blend tolerance"));
        assert!(e("[[waypoint]]\njoints = [0, 0, 0]\nspeed = 0\n").contains("[0.01, 1]"));
        // Below what the device takes: named here, not refused by the device.
        let slow = e(
            "[[waypoint]]\njoints = [0, 0, 0]\n[[waypoint]]\njoints = [1, 0, 0]\nspeed = 1e-9\n",
        );
        assert!(
            slow.contains("waypoint 2")
                && slow.contains("is 0.000000001: a fraction of the limits in [0.01, 1]"),
            "{slow}"
        );
        assert!(e("[[waypoint]]\npose = { xyz = [0, 0, 0] }\n").contains("one orientation"));
        assert!(e("[[waypoint]]\n").contains("exactly one of"));
        assert!(e("[[waypoint]]\njoints = [0, 0, 0]\nfoo = 1\n").contains("not valid"));
        let many = "[[waypoint]]\njoints = [0, 0, 0]\n".repeat(17);
        assert!(e(&many).contains("at most 16"));
    }
}
