//! `chasles ik`: inverse kinematics of a URDF chain for one tool pose.

use std::fmt::Write as _;

use anyhow::Result;
use chasles_core::nalgebra::{Quaternion, UnitQuaternion};
use chasles_core::{Mat3, Mat4, Pose, Vec3};
use chasles_host::offline::{self, Constraint, IkReport, IkRequestError, Solver};
use clap::{Args, ValueEnum};

use super::{
    check_coordinate_count, check_joint_count, coupled_heading, emit, emit_json, parse_numbers,
    ChainArgs, UsageError,
};

/// `--solver` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SolverArg {
    /// Levenberg–Marquardt within the joint limits, with restarts (any chain).
    Numeric,
    /// Closed form, all solutions (6R spherical-wrist and UR-like arms).
    Analytic,
}

/// Arguments of `chasles ik`.
#[derive(Debug, Args)]
#[command(after_help = "Examples:
  chasles ik --urdf ur5.urdf --base base_link --tip tool0 --xyz 0.4,0.1,0.3 --rpy 3.14,0,0
  chasles ik --urdf so101.urdf --base base_link --tip gripper_frame_link --xyz 0.2,0,0.1 --axis 0,0,-1
  chasles ik --urdf so101.urdf --base base_link --tip gripper_frame_link --xyz 0.2,0,0.1 --position-only")]
pub struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Target tool pose in the base frame: the 16 entries of the 4x4 homogeneous
    /// matrix, row-major, comma-separated (instead of --xyz with --rpy or --quat).
    #[arg(
        long,
        value_name = "R00,R01,...",
        allow_hyphen_values = true,
        conflicts_with_all = ["xyz", "rpy", "quat"]
    )]
    pose: Option<String>,
    /// Target tool position in the base frame (m).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    xyz: Option<String>,
    /// Target tool orientation as roll, pitch, yaw (rad; R = Rz(yaw) Ry(pitch) Rx(roll)).
    #[arg(
        long,
        value_name = "R,P,Y",
        allow_hyphen_values = true,
        conflicts_with = "quat"
    )]
    rpy: Option<String>,
    /// Target tool orientation as a unit quaternion, scalar first: W,X,Y,Z (normalised;
    /// W,X,Y,Z = 1,0,0,0 is no rotation).
    #[arg(long, value_name = "W,X,Y,Z", allow_hyphen_values = true)]
    quat: Option<String>,
    /// Solve for the tool position only, any orientation (with --xyz or --pose).
    #[arg(long, conflicts_with_all = ["rpy", "quat", "weights", "axis"])]
    position_only: bool,
    /// Per-axis weights on the error (x, y, z, rx, ry, rz; base axes), each >= 0, not
    /// all zero; a weight 0 leaves that axis free. Rotation weights need --rpy, --quat
    /// or --pose.
    #[arg(long, value_name = "WX,WY,WZ,WRX,WRY,WRZ", conflicts_with = "axis")]
    weights: Option<String>,
    /// Point the tool's axis (--tool-axis, default its z axis) along this base-frame
    /// direction, rotation about it free (with --xyz): a pointing or approach task.
    #[arg(
        long,
        value_name = "AX,AY,AZ",
        allow_hyphen_values = true,
        conflicts_with_all = ["rpy", "quat", "pose"]
    )]
    axis: Option<String>,
    /// The tool-frame axis that --axis points [default: 0,0,1].
    #[arg(
        long,
        value_name = "TX,TY,TZ",
        allow_hyphen_values = true,
        requires = "axis"
    )]
    tool_axis: Option<String>,
    /// Converged when within this position (m) and orientation (rad) error; only for
    /// --position-only, --weights and --axis (a whole pose is solved to 1e-9,1e-9). A
    /// URDF's rounded angles can leave an axis a few microradians short of exact.
    #[arg(long, value_name = "POS,ORI", default_value = "1e-9,1e-9")]
    tol: String,
    /// Start of the numeric solver (one value per joint); with the closed form, the
    /// solutions are listed nearest to it first.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    seed: Option<String>,
    /// Solver [default: closed form when the chain allows it and the whole pose is
    /// asked for, numeric otherwise].
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
    /// Print JSON: solutions, converged, iterations, position_error, orientation_error,
    /// constraint (and more keys).
    #[arg(long)]
    json: bool,
}

/// The target pose from `--pose`, checked to be a rigid transform.
fn parse_pose(text: &str) -> Result<Pose<f64>, UsageError> {
    let v = parse_numbers("pose", text, "1,0,0,0.5,0,1,0,0,0,0,1,0.2,0,0,0,1")?;
    if v.len() != 16 {
        return Err(UsageError::new(
            format!("--pose has {} values, not 16", v.len()),
            "give the 16 entries of the 4x4 homogeneous matrix [[R, p], [0, 0, 0, 1]], row-major",
        ));
    }
    Pose::try_from_homogeneous(&Mat4::from_row_slice(&v)).map_err(|e| {
        UsageError::new(
            format!("--pose is not a rigid transform: {e}"),
            "give [[R, p], [0, 0, 0, 1]] row-major, with R orthonormal and det R = +1",
        )
    })
}

/// Exactly `N` numbers from `--flag`.
pub(super) fn fixed<const N: usize>(
    flag: &str,
    text: &str,
    example: &str,
) -> Result<[f64; N], UsageError> {
    let v = parse_numbers(flag, text, example)?;
    <[f64; N]>::try_from(v.as_slice()).map_err(|_| {
        UsageError::new(
            format!("--{flag} has {} values, not {N}", v.len()),
            format!("give {N}, e.g. --{flag} {example}"),
        )
    })
}

/// A non-zero direction from `--flag`.
pub(super) fn direction(flag: &str, text: &str) -> Result<[f64; 3], UsageError> {
    let v = fixed::<3>(flag, text, "0,0,-1")?;
    if v.iter().all(|x| *x == 0.0) {
        return Err(UsageError::new(
            format!("--{flag} is 0,0,0, which has no direction"),
            format!("give a non-zero vector, e.g. --{flag} 0,0,-1"),
        ));
    }
    Ok(v)
}

/// A partial goal of the device commands (`move pose`, `stream`), solved on the host.
#[derive(Debug, Args)]
#[group(id = "partial_goal", multiple = true)]
pub struct PartialGoalArgs {
    /// Reach the target position in any orientation: solved on the host (see --help).
    #[arg(long, conflicts_with = "axis")]
    position_only: bool,
    /// Reach the target position with the tool's z axis (or --tool-axis) along this
    /// base-frame direction, rotation about it free: solved on the host (see --help).
    #[arg(long, value_name = "AX,AY,AZ", allow_hyphen_values = true)]
    axis: Option<String>,
    /// The tool-frame axis that --axis points [default: 0,0,1].
    #[arg(
        long,
        value_name = "TX,TY,TZ",
        allow_hyphen_values = true,
        requires = "axis"
    )]
    tool_axis: Option<String>,
}

impl PartialGoalArgs {
    /// The partial goal asked for; `None` for neither flag.
    pub(super) fn constraint(&self) -> Result<Option<Constraint>, UsageError> {
        Ok(if self.position_only {
            Some(Constraint::PositionOnly)
        } else if let Some(ax) = &self.axis {
            Some(Constraint::Axis {
                tool_axis: match &self.tool_axis {
                    Some(t) => direction("tool-axis", t)?,
                    None => [0.0, 0.0, 1.0],
                },
                direction: direction("axis", ax)?,
            })
        } else {
            None
        })
    }
}

/// The rotation from `--quat W,X,Y,Z` (normalised).
pub(super) fn parse_quat(text: &str) -> Result<Mat3<f64>, UsageError> {
    let [w, x, y, z] = fixed::<4>("quat", text, "1,0,0,0")?;
    let q = Quaternion::new(w, x, y, z);
    let n = q.norm();
    if !(n > 1e-9 && n.is_finite()) {
        return Err(UsageError::new(
            format!("--quat {text} has norm {n:e}, which is not a rotation"),
            "give a unit quaternion W,X,Y,Z (scalar first), e.g. --quat 1,0,0,0",
        ));
    }
    Ok(UnitQuaternion::from_quaternion(q)
        .to_rotation_matrix()
        .into_inner())
}

/// The target (its rotation the identity when no orientation is given), whether an
/// orientation was given, and the constraint.
fn goal(args: &IkArgs) -> Result<(Pose<f64>, Constraint), UsageError> {
    let (target, oriented) = match (&args.pose, &args.xyz) {
        (Some(p), _) => (parse_pose(p)?, true),
        (None, Some(xyz)) => {
            let p = Vec3::from(fixed::<3>("xyz", xyz, "0.4,0.1,0.3")?);
            let r = match (&args.rpy, &args.quat) {
                (Some(rpy), _) => {
                    let [r, pi, y] = fixed::<3>("rpy", rpy, "3.14,0,0")?;
                    Some(Pose::from_xyz_rpy([0.0; 3], [r, pi, y]).rotation)
                }
                (None, Some(q)) => Some(parse_quat(q)?),
                (None, None) => None,
            };
            (
                Pose::new(r.unwrap_or_else(Mat3::identity), p),
                r.is_some(),
            )
        }
        (None, None) => {
            return Err(UsageError::new(
                "no target given",
                "give --xyz X,Y,Z with --rpy, --quat, --axis or --position-only, or --pose with 16 numbers",
            ))
        }
    };
    if args.xyz.is_none() && (args.rpy.is_some() || args.quat.is_some()) {
        return Err(UsageError::new(
            "an orientation without --xyz",
            "give the position too: --xyz X,Y,Z",
        ));
    }
    let constraint = if args.position_only {
        Constraint::PositionOnly
    } else if let Some(w) = &args.weights {
        let w = fixed::<6>("weights", w, "1,1,1,0,0,0.5")?;
        if w.iter().any(|x| *x < 0.0) || w.iter().all(|x| *x == 0.0) {
            return Err(UsageError::new(
                format!(
                    "--weights {} has a negative weight or all zero",
                    args.weights.as_deref().unwrap_or_default()
                ),
                "give six weights >= 0 on x,y,z,rx,ry,rz, not all zero, e.g. --weights 1,1,1,0,0,0.5",
            ));
        }
        if !oriented && w[3..].iter().any(|x| *x > 0.0) {
            return Err(UsageError::new(
                "--weights weights the rotation but no orientation is given",
                "give --rpy or --quat (or --pose), or set WRX,WRY,WRZ to 0",
            ));
        }
        Constraint::Weights(w)
    } else if let Some(a) = &args.axis {
        if args.xyz.is_none() {
            return Err(UsageError::new(
                "--axis without --xyz",
                "give the tool position with --xyz X,Y,Z",
            ));
        }
        let tool_axis = match &args.tool_axis {
            Some(t) => direction("tool-axis", t)?,
            None => [0.0, 0.0, 1.0],
        };
        Constraint::Axis {
            tool_axis,
            direction: direction("axis", a)?,
        }
    } else {
        if !oriented {
            return Err(UsageError::new(
                "--xyz without an orientation",
                "add --rpy R,P,Y or --quat W,X,Y,Z, or --position-only, --axis AX,AY,AZ or --weights",
            ));
        }
        Constraint::Pose
    };
    Ok((target, constraint))
}

pub fn run(args: &IkArgs) -> Result<()> {
    let (target, constraint) = goal(args)?;
    let seed = match &args.seed {
        Some(s) => Some(parse_numbers("seed", s, "0,0.5")?),
        None => None,
    };
    let solver = match args.solver {
        None => Solver::Auto,
        Some(SolverArg::Numeric) => Solver::Numeric,
        Some(SolverArg::Analytic) => Solver::Analytic,
    };
    if solver == Solver::Analytic && constraint != Constraint::Pose {
        return Err(UsageError::new(
            format!("--solver analytic with a {} goal", constraint.name()),
            "the closed form solves whole poses: leave --solver out, or give --solver numeric",
        )
        .into());
    }
    let tol = fixed::<2>("tol", &args.tol, "1e-6,1e-5")?;
    if tol.iter().any(|x| *x <= 0.0) {
        return Err(UsageError::new(
            format!("--tol {} has a tolerance <= 0", args.tol),
            "give two positive tolerances POS,ORI (m, rad), e.g. --tol 1e-6,1e-5",
        )
        .into());
    }
    let coupled = args.chain.load_coupled()?;
    if coupled.is_coupled() {
        // Solved numerically in the independent joints; the mimic joints follow them.
        if solver == Solver::Analytic {
            return Err(UsageError::new(
                format!(
                    "--solver analytic on the chain {} -> {}, whose coupled joints no closed form covers",
                    coupled.joints.base, coupled.joints.tip
                ),
                "use --solver numeric, or leave --solver out",
            )
            .into());
        }
        if let Some(s) = &seed {
            check_coordinate_count("seed", s, &coupled)?;
        }
        let report = offline::coupled::ik(&coupled, &target, &constraint, seed.as_deref(), tol)?;
        return if args.json {
            emit_json(&report)
        } else {
            emit(&table(&coupled_heading(&coupled), &report))
        };
    }
    let arm = coupled.joints;
    if let Some(s) = &seed {
        check_joint_count("seed", s, &arm)?;
    }
    let report = offline::ik_constrained(&arm, &target, &constraint, seed.as_deref(), solver, tol)
        .map_err(|e| match e {
            IkRequestError::AnalyticDof { .. } | IkRequestError::NotClosedForm(_) => {
                anyhow::Error::new(UsageError::new(
                    format!(
                        "the chain {} -> {} has no closed-form IK: {e}",
                        arm.base, arm.tip
                    ),
                    "use --solver numeric, or leave --solver out",
                ))
            }
            e => anyhow::Error::new(e),
        })?;
    if args.json {
        emit_json(&report)
    } else {
        let heading = format!(
            "chain  {} -> {} ({}, {} joints)",
            arm.base,
            arm.tip,
            arm.robot,
            arm.dof()
        );
        emit(&table(&heading, &report))
    }
}

/// The human-readable form of an IK report.
fn table(heading: &str, r: &IkReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{heading}");
    let _ = write!(s, "solver {}", r.solver);
    if let Some(f) = r.family {
        let _ = write!(s, " ({f})");
    }
    let _ = write!(s, "  goal {}", r.constraint);
    if let Some(w) = r.weights {
        let w: Vec<String> = w.iter().map(|x| format!("{x}")).collect();
        let _ = write!(s, " ({})", w.join(","));
    }
    if let (Some(t), Some(a)) = (r.tool_axis, r.axis) {
        let _ = write!(
            s,
            " (tool {:.4},{:.4},{:.4} along {:.4},{:.4},{:.4})",
            t[0], t[1], t[2], a[0], a[1], a[2]
        );
    }
    let ori = if r.constraint == "axis" {
        "axis error"
    } else {
        "orientation error"
    };
    let _ = writeln!(
        s,
        "\nconverged {}  iterations {}  position error {:.3e} m  {ori} {:.3e} rad",
        r.converged, r.iterations, r.position_error, r.orientation_error
    );
    let header: Vec<String> = (1..=r.joint_names.len())
        .map(|i| format!("{:>11}", format!("q{i}")))
        .collect();
    let _ = writeln!(s, "\n      {}", header.join(" "));
    let mut line = |label: &str, q: &[f64]| {
        let _ = write!(s, "  {label:<4}");
        for x in q {
            let _ = write!(s, " {x:>11.6}");
        }
        s.push('\n');
    };
    for (i, q) in r.solutions.iter().enumerate() {
        line(&format!("{}", i + 1), q);
    }
    if let Some(q) = &r.closest {
        line("best", q);
    }
    if r.solutions.is_empty() {
        s.push_str("\nno solution within tolerance; `best` is the closest configuration found\n");
    }
    let _ = writeln!(s, "\njoints: {}", r.joint_names.join(", "));
    s
}
