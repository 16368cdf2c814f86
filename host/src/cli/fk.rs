//! `chasles fk`: forward kinematics of a URDF chain at one configuration.

use std::fmt::Write as _;

use anyhow::Result;
use chasles_core::JointLimits;
use chasles_host::offline::{self, FkReport};
use clap::Args;

use super::{
    chain_heading, check_coordinate_count, check_joint_count, coupled_heading, emit, emit_json,
    parse_numbers, ChainArgs,
};

/// Arguments of `chasles fk`.
#[derive(Debug, Args)]
pub struct FkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Joint values, base to tip, comma-separated (rad for revolute, m for prismatic).
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true)]
    q: String,
    /// Print JSON: pose, jacobian_space, jacobian_body, twist_order (and more keys).
    #[arg(long)]
    json: bool,
}

pub fn run(args: &FkArgs) -> Result<()> {
    let q = parse_numbers("q", &args.q, "0,0.5")?;
    let coupled = args.chain.load_coupled()?;
    if coupled.is_coupled() {
        // The values are the independent joints'; the mimic joints follow them.
        check_coordinate_count("q", &q, &coupled)?;
        let report = offline::coupled::fk(&coupled, &q)?;
        let outside = outside(&coupled.limits, &q);
        return if args.json {
            emit_json(&report)
        } else {
            let heading = coupled_heading(&coupled);
            let limits = &coupled.limits;
            emit(&table(
                &heading,
                &coupled.coordinate_names,
                limits,
                &outside,
                &q,
                &report,
            ))
        };
    }
    let arm = coupled.joints;
    check_joint_count("q", &q, &arm)?;
    let report = offline::fk(&arm, &q)?;
    if args.json {
        emit_json(&report)
    } else {
        let outside = offline::outside_limits(&arm, &q);
        emit(&table(
            &chain_heading(&arm),
            &arm.joint_names,
            arm.chain.limits(),
            &outside,
            &q,
            &report,
        ))
    }
}

/// The indices of the values of `q` outside `limits`.
fn outside(limits: &[JointLimits<f64>], q: &[f64]) -> Vec<usize> {
    (0..q.len())
        .filter(|&i| !limits[i].contains(q[i]))
        .collect()
}

/// Appends a matrix given as rows, with a label column.
fn matrix(out: &mut String, labels: &[&str], rows: &[Vec<f64>]) {
    for (label, row) in labels.iter().zip(rows) {
        let _ = write!(out, "  {label:<4}");
        for x in row {
            let _ = write!(out, " {x:>11.6}");
        }
        out.push('\n');
    }
}

/// The human-readable form of a forward-kinematics report.
fn table(
    heading: &str,
    names: &[String],
    limits: &[JointLimits<f64>],
    outside: &[usize],
    q: &[f64],
    r: &FkReport,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{heading}");
    for (i, (name, x)) in names.iter().zip(q).enumerate() {
        let _ = writeln!(s, "  q{:<2} {x:>11.6}  {name}", i + 1);
    }
    for &i in outside {
        let l = limits[i];
        let _ = writeln!(
            s,
            "  note: q{} is outside the joint's limits [{}, {}]",
            i + 1,
            l.lower,
            l.upper
        );
    }
    s.push_str("\npose g_st (tool frame in base frame):\n");
    let pose: Vec<Vec<f64>> = r.pose.iter().map(|row| row.to_vec()).collect();
    matrix(&mut s, &["", "", "", ""], &pose);
    let p = r.translation();
    let [roll, pitch, yaw] = r.rpy();
    let _ = writeln!(s, "  xyz  {:>11.6} {:>11.6} {:>11.6}  m", p.x, p.y, p.z);
    let _ = writeln!(
        s,
        "  rpy  {roll:>11.6} {pitch:>11.6} {yaw:>11.6}  rad  (R = Rz(yaw) Ry(pitch) Rx(roll))"
    );
    let twist_rows = ["v_x", "v_y", "v_z", "w_x", "w_y", "w_z"];
    s.push_str("\nspatial Jacobian J^s (base frame, twist (v, w)):\n");
    matrix(&mut s, &twist_rows, &r.jacobian_space);
    s.push_str("\nbody Jacobian J^b (tool frame, twist (v, w)):\n");
    matrix(&mut s, &twist_rows, &r.jacobian_body);
    let m = &r.manipulability;
    s.push_str("\nmanipulability (J^b):\n");
    let _ = writeln!(s, "  sigma_min          {:.6e}", m.sigma_min);
    let _ = writeln!(s, "  inverse condition  {:.6e}", m.inverse_condition);
    let _ = writeln!(s, "  Yoshikawa          {:.6e}", m.yoshikawa);
    let sv: Vec<String> = m
        .singular_values
        .iter()
        .map(|x| format!("{x:.6e}"))
        .collect();
    let _ = writeln!(s, "  singular values    {}", sv.join(" "));
    s
}
