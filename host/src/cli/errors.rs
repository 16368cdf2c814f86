//! The errors the subcommands report, and how `main` prints them: a [`UsageError`]
//! exits 2, an [`Interrupted`] run 130, anything else 1.

use std::fmt;
use std::io;

use chasles_host::urdf::UrdfError;

/// An error the user can fix by changing the command line or its input files.
#[derive(Debug)]
pub struct UsageError {
    pub(super) what: String,
    pub(super) todo: String,
}

impl UsageError {
    pub(super) fn new(what: impl Into<String>, todo: impl Into<String>) -> Self {
        Self {
            what: what.into(),
            todo: todo.into(),
        }
    }
}

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}; {}", self.what, self.todo)
    }
}

impl std::error::Error for UsageError {}

/// Work that Ctrl-C (or SIGTERM) ended after the arm was stopped: exit code 130, as
/// shells expect of an interrupted program (128 + SIGINT).
#[derive(Debug)]
pub struct Interrupted(String);

impl Interrupted {
    pub(super) fn new(what: impl Into<String>) -> Self {
        Self(what.into())
    }
}

impl fmt::Display for Interrupted {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// A list of names for a hint, cut after a dozen.
fn name_list(names: &[String]) -> String {
    const SHOWN: usize = 12;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(", ... ({} links)", names.len()));
    }
    s
}

pub(super) fn urdf_usage(e: &UrdfError) -> UsageError {
    let todo = match e {
        UrdfError::Read { .. } => "check the --urdf path".to_owned(),
        UrdfError::Parse { .. } => "give --urdf a well-formed URDF file".to_owned(),
        UrdfError::NotUrdf {
            origin,
            xacro: true,
            ..
        } => format!("expand it first with `xacro {origin} > robot.urdf` and give --urdf robot.urdf"),
        UrdfError::NotUrdf { .. } => {
            "give --urdf a URDF file (an XML file whose root element is <robot> with <link> and <joint> elements)".to_owned()
        }
        UrdfError::MissingBase { known, .. } => {
            format!("choose --base from the URDF's links: {}", name_list(known))
        }
        UrdfError::MissingTip { known, .. } => {
            format!("choose --tip from the URDF's links: {}", name_list(known))
        }
        UrdfError::NotDescendant { reversed: true, .. } => "swap --base and --tip".to_owned(),
        UrdfError::NotDescendant { .. } => {
            "choose a --tip reached from --base by going from parent to child links".to_owned()
        }
        UrdfError::UnsupportedJoint { .. } | UrdfError::MimicJoint { .. } => {
            "choose --base and --tip so the chain avoids that joint".to_owned()
        }
        UrdfError::Coupling { joint, .. } => format!("fix joint `{joint}`'s <mimic> or limits"),
        UrdfError::NoJoints { .. } => {
            "choose --base and --tip with at least one revolute, continuous or prismatic joint between them".to_owned()
        }
        UrdfError::NoInertia { .. } => {
            "give the links the chain moves <inertial> elements with their mass and inertia"
                .to_owned()
        }
        UrdfError::Inertial { .. } => {
            "fix that link's <inertial>: mass >= 0, a positive semi-definite tensor whose principal moments satisfy the triangle inequality".to_owned()
        }
        UrdfError::TooManyJoints { .. } => format!(
            "choose --base and --tip spanning at most {} movable joints",
            chasles_host::MAX_JOINTS
        ),
        _ => "fix the URDF file".to_owned(),
    };
    UsageError::new(e.to_string(), todo)
}

/// A clap error as a one-line usage error.
pub(super) fn clap_usage(e: &clap::Error) -> UsageError {
    let todo = "run `chasles --help` or `chasles <command> --help` for usage";
    if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        // clap would print the whole help text here.
        return UsageError::new("no command given", todo);
    }
    let rendered = e.render().to_string();
    // clap's message runs up to the first blank line (it may list missing arguments
    // on indented lines); the rest is the usage block and a "--help" tip.
    let what = rendered
        .split("\n\n")
        .next()
        .unwrap_or_default()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let what = what.strip_prefix("error: ").unwrap_or(&what).to_owned();
    UsageError::new(what, todo)
}

/// True when `err` is a write to a closed stdout.
pub fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.downcast_ref::<io::Error>()
            .is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    })
}

/// The process exit code for `err`: 2 for a usage error, 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> u8 {
    if err.downcast_ref::<UsageError>().is_some() {
        2
    } else if err.downcast_ref::<Interrupted>().is_some() {
        130
    } else {
        1
    }
}

/// `err` with its causes, on one line.
pub fn one_line(err: &anyhow::Error) -> String {
    format!("{err:#}")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}
