//! `chasles urdf show FILE`: what a URDF file holds — links, joints with their limits,
//! and the serial chains from each root to each leaf with how `chasles ik` solves them.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Result;
use chasles_host::urdf::{self, UrdfSummary};
use clap::{Args, Subcommand};

use super::{emit, emit_json, urdf_usage};

/// Arguments of `chasles urdf`.
#[derive(Debug, Args)]
pub struct UrdfArgs {
    #[command(subcommand)]
    command: UrdfCommand,
}

#[derive(Debug, Subcommand)]
enum UrdfCommand {
    /// Links, joints (type, parent -> child, axis, position/velocity/effort limits) and
    /// the serial chains from each root link to each leaf link, with their IK family:
    /// the --base and --tip to give the other commands.
    #[command(
        after_help = "Examples:\n  chasles urdf show ur5.urdf\n  chasles urdf show so101.urdf --json"
    )]
    Show(ShowArgs),
}

#[derive(Debug, Args)]
struct ShowArgs {
    /// The URDF file.
    #[arg(value_name = "FILE")]
    file: PathBuf,
    /// Print it as one JSON object.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &UrdfArgs) -> Result<()> {
    match &args.command {
        UrdfCommand::Show(a) => {
            let s = urdf::summary(&a.file).map_err(|e| urdf_usage(&e))?;
            if a.json {
                emit_json(&s)
            } else {
                emit(&text(&s))
            }
        }
    }
}

fn limit(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_owned(), |v| format!("{v}"))
}

/// The summary as text for people.
fn text(s: &UrdfSummary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "robot {}: {} links, {} joints ({} movable)",
        s.robot,
        s.links.len(),
        s.joints.len(),
        s.joints.iter().filter(|j| j.axis.is_some()).count()
    );
    let _ = writeln!(out, "\nlinks  {}", s.links.join(", "));
    let _ = writeln!(
        out,
        "\njoints  (limits: position rad or m, velocity rad/s or m/s, effort N m or N)"
    );
    for j in &s.joints {
        let mut line = format!(
            "  {:<20} {:<10} {} -> {}",
            j.name, j.kind, j.parent, j.child
        );
        if let Some(a) = j.axis {
            let _ = write!(
                line,
                "   axis {} {} {}   position [{}, {}]   velocity {}   effort {}",
                a[0],
                a[1],
                a[2],
                limit(j.lower),
                limit(j.upper),
                limit(j.velocity),
                limit(j.effort)
            );
        }
        if let Some(m) = &j.mimics {
            let _ = write!(line, "   mimics {m}");
        }
        let _ = writeln!(out, "{}", line.trim_end());
    }
    let _ = writeln!(out, "\nchains  (--base ROOT --tip LEAF)");
    if s.chains.is_empty() {
        let _ = writeln!(out, "  none: no joint links a root to a leaf");
    }
    for c in &s.chains {
        match (&c.ik, &c.problem) {
            (Some(ik), _) => {
                let _ = writeln!(
                    out,
                    "  {} -> {}: {} joint{} ({}), IK {ik}",
                    c.base,
                    c.tip,
                    c.joints.len(),
                    if c.joints.len() == 1 { "" } else { "s" },
                    c.joints.join(", ")
                );
                for m in &c.coupled {
                    let _ = writeln!(
                        out,
                        "    coupled  {} = {} * {} + {} (give values for the other joints)",
                        m.joint, m.multiplier, m.coordinate, m.offset
                    );
                }
            }
            (None, Some(p)) => {
                let _ = writeln!(out, "  {} -> {}: not usable: {p}", c.base, c.tip);
            }
            (None, None) => {}
        }
    }
    out
}
