//! `chasles ik`: inverse kinematics of a URDF chain for one tool pose.

use std::fmt::Write as _;

use anyhow::Result;
use chasles_core::{Mat4, Pose};
use chasles_host::offline::{self, IkReport, IkRequestError, Solver};
use chasles_host::UrdfChain;
use clap::{Args, ValueEnum};

use super::{check_joint_count, emit, emit_json, parse_numbers, ChainArgs, UsageError};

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
pub struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Target tool pose in the base frame: the 16 entries of the 4x4 homogeneous
    /// matrix, row-major, comma-separated.
    #[arg(long, value_name = "R00,R01,...", allow_hyphen_values = true)]
    pose: String,
    /// Start of the numeric solver (one value per joint); with the closed form, the
    /// solutions are listed nearest to it first.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    seed: Option<String>,
    /// Solver [default: closed form when the chain allows it, numeric otherwise].
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
    /// Print JSON: solutions, converged, iterations, position_error, orientation_error
    /// (and more keys).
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

pub fn run(args: &IkArgs) -> Result<()> {
    let target = parse_pose(&args.pose)?;
    let seed = match &args.seed {
        Some(s) => Some(parse_numbers("seed", s, "0,0.5")?),
        None => None,
    };
    let arm = args.chain.load()?;
    if let Some(s) = &seed {
        check_joint_count("seed", s, &arm)?;
    }
    let solver = match args.solver {
        None => Solver::Auto,
        Some(SolverArg::Numeric) => Solver::Numeric,
        Some(SolverArg::Analytic) => Solver::Analytic,
    };
    let report = offline::ik(&arm, &target, seed.as_deref(), solver).map_err(|e| match e {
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
        emit(&table(&arm, &report))
    }
}

/// The human-readable form of an IK report.
fn table(arm: &UrdfChain, r: &IkReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "chain  {} -> {} ({}, {} joints)",
        arm.base,
        arm.tip,
        arm.robot,
        arm.dof()
    );
    let _ = write!(s, "solver {}", r.solver);
    if let Some(f) = r.family {
        let _ = write!(s, " ({f})");
    }
    let _ = writeln!(
        s,
        "\nconverged {}  iterations {}  position error {:.3e} m  orientation error {:.3e} rad",
        r.converged, r.iterations, r.position_error, r.orientation_error
    );
    let header: Vec<String> = (1..=arm.dof())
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
    let _ = writeln!(s, "\njoints: {}", arm.joint_names.join(", "));
    s
}
