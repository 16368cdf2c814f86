//! `chasles dynamics`: inverse dynamics, gravity and Coriolis torques and the mass
//! matrix of a URDF chain at one state, from the links' `<inertial>` elements.

use std::fmt::Write as _;

use anyhow::Result;
use chasles_host::offline::{self, DynamicsInput, DynamicsReport};
use chasles_host::urdf::{self, CoupledDynamics, UrdfDynamics};
use clap::Args;

use super::{
    chain_heading, check_coordinate_count, check_joint_count, coupled_heading, emit, emit_json,
    parse_numbers, urdf_usage, ChainArgs, UsageError,
};

/// Arguments of `chasles dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Joint positions, base to tip, comma-separated (rad for revolute, m for prismatic).
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    q: String,
    /// Joint velocities [default: zero].
    #[arg(long, value_name = "QD1,QD2,...", allow_hyphen_values = true)]
    qd: Option<String>,
    /// Joint accelerations [default: zero].
    #[arg(long, value_name = "QDD1,QDD2,...", allow_hyphen_values = true)]
    qdd: Option<String>,
    /// Gravity in the base frame, m/s² [default: 0,0,-9.81].
    #[arg(long, value_name = "GX,GY,GZ", allow_hyphen_values = true)]
    gravity: Option<String>,
    /// Wrench the tool exerts on its environment, tool frame, force first (N, N m).
    #[arg(long, value_name = "FX,FY,FZ,TX,TY,TZ", allow_hyphen_values = true)]
    wrench: Option<String>,
    /// Print JSON: tau, gravity_torque, coriolis, mass_matrix, total_mass (and more keys).
    #[arg(long)]
    json: bool,
}

/// `--flag`, when given, as exactly `N` numbers.
fn fixed<const N: usize>(
    flag: &str,
    text: Option<&str>,
    example: &str,
    what: &str,
) -> Result<Option<[f64; N]>, UsageError> {
    let Some(text) = text else { return Ok(None) };
    let v = parse_numbers(flag, text, example)?;
    v.as_slice().try_into().map(Some).map_err(|_| {
        UsageError::new(
            format!(
                "--{flag} has {} value{}, not {N}",
                v.len(),
                if v.len() == 1 { "" } else { "s" }
            ),
            format!("give {what}, e.g. --{flag} {example}"),
        )
    })
}

fn joints(
    flag: &str,
    text: Option<&String>,
    arm: &UrdfDynamics,
) -> Result<Option<Vec<f64>>, UsageError> {
    let Some(text) = text else { return Ok(None) };
    let v = parse_numbers(flag, text, "0,0.5")?;
    check_joint_count(flag, &v, &arm.arm)?;
    Ok(Some(v))
}

pub fn run(args: &DynamicsArgs) -> Result<()> {
    let q = parse_numbers("q", &args.q, "0,0.5")?;
    let what = "the 3 components of gravity in the base frame";
    let gravity = fixed::<3>("gravity", args.gravity.as_deref(), "0,0,-9.81", what)?;
    let what = "the 6 components (fx,fy,fz,tx,ty,tz) of the tool's wrench in the tool frame";
    let wrench = fixed::<6>("wrench", args.wrench.as_deref(), "0,0,-10,0,0,0", what)?;
    let c = &args.chain;
    let cd = urdf::load_coupled_dynamics(&c.urdf, &c.base, &c.tip).map_err(|e| urdf_usage(&e))?;
    if cd.arm.is_coupled() {
        return run_coupled(args, &cd, &q, gravity, wrench);
    }
    let d = cd.dynamics;
    check_joint_count("q", &q, &d.arm)?;
    let qd = joints("qd", args.qd.as_ref(), &d)?;
    let qdd = joints("qdd", args.qdd.as_ref(), &d)?;
    // What an invalid <inertial> off the chain made of the model, one line each.
    for w in &d.warnings {
        eprintln!("chasles: warning: {w}");
    }
    let input = DynamicsInput {
        q: &q,
        qd: qd.as_deref(),
        qdd: qdd.as_deref(),
        gravity,
        wrench,
    };
    let report = offline::dynamics(&d, &input)
        .map_err(|e| UsageError::new(e.to_string(), "fix the URDF file's <inertial> elements"))?;
    if args.json {
        emit_json(&report)
    } else {
        emit(&table(&chain_heading(&d.arm), &input, &report))
    }
}

/// `chasles dynamics` on a chain with coupled joints: the values are the independent
/// joints', the torques those their actuators supply with the mimic joints following.
fn run_coupled(
    args: &DynamicsArgs,
    cd: &CoupledDynamics,
    q: &[f64],
    gravity: Option<[f64; 3]>,
    wrench: Option<[f64; 6]>,
) -> Result<()> {
    let arm = &cd.arm;
    check_coordinate_count("q", q, arm)?;
    let rates = |flag: &str, text: Option<&String>| -> Result<Option<Vec<f64>>, UsageError> {
        let Some(text) = text else { return Ok(None) };
        let v = parse_numbers(flag, text, "0,0.5")?;
        check_coordinate_count(flag, &v, arm)?;
        Ok(Some(v))
    };
    let qd = rates("qd", args.qd.as_ref())?;
    let qdd = rates("qdd", args.qdd.as_ref())?;
    for w in &cd.dynamics.warnings {
        eprintln!("chasles: warning: {w}");
    }
    let input = DynamicsInput {
        q,
        qd: qd.as_deref(),
        qdd: qdd.as_deref(),
        gravity,
        wrench,
    };
    let report = offline::coupled::dynamics(cd, &input)
        .map_err(|e| UsageError::new(e.to_string(), "fix the URDF file's <inertial> elements"))?;
    if args.json {
        emit_json(&report)
    } else {
        emit(&table(&coupled_heading(arm), &input, &report))
    }
}

/// The human-readable form of a dynamics report.
fn table(heading: &str, input: &DynamicsInput<'_>, r: &DynamicsReport) -> String {
    let mut s = String::new();
    let n = r.joint_names.len();
    let (first, rest) = heading.split_once('\n').unwrap_or((heading, ""));
    let _ = writeln!(s, "{first}, moving {:.6} kg", r.total_mass);
    if !rest.is_empty() {
        let _ = writeln!(s, "{rest}");
    }
    let [gx, gy, gz] = r.gravity;
    let _ = writeln!(s, "gravity ({gx}, {gy}, {gz}) m/s^2, base frame");
    if input.wrench.is_some() {
        let w = r.wrench;
        let _ = writeln!(
            s,
            "tool wrench f ({}, {}, {}) N, tau ({}, {}, {}) N m, tool frame",
            w[0], w[1], w[2], w[3], w[4], w[5]
        );
    }
    let zero = vec![0.0; n];
    let qd = input.qd.unwrap_or(&zero);
    let qdd = input.qdd.unwrap_or(&zero);
    let _ = writeln!(
        s,
        "\n  {:<3} {:>11} {:>11} {:>11} {:>12} {:>12} {:>12}  joint",
        "", "q", "qd", "qdd", "tau", "gravity", "coriolis"
    );
    for i in 0..n {
        let _ = writeln!(
            s,
            "  q{:<2} {:>11.6} {:>11.6} {:>11.6} {:>12.6} {:>12.6} {:>12.6}  {}",
            i + 1,
            input.q[i],
            qd[i],
            qdd[i],
            r.tau[i],
            r.gravity_torque[i],
            r.coriolis[i],
            r.joint_names[i]
        );
    }
    s.push_str("  (tau = M qdd + coriolis + gravity + J^b^T wrench; N m for revolute, N for prismatic joints)\n");
    s.push_str("\nmass matrix M(q):\n");
    for row in &r.mass_matrix {
        s.push_str("  ");
        for x in row {
            let _ = write!(s, " {x:>11.6}");
        }
        s.push('\n');
    }
    s
}
