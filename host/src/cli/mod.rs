//! Argument parsing, error reporting and output shared by the `chasles` subcommands.
//!
//! One file per subcommand (`fk.rs`, `ik.rs`, ...): each defines its clap `Args` and a
//! `run` that only calls the `chasles_host` library and formats the result. Device
//! subcommands are added the same way: a file, a variant of [`Command`], an arm in
//! [`run`].
//!
//! Errors: a [`UsageError`] (exit code 2) is the user's to fix — arguments, values,
//! input files; anything else is a runtime failure (exit code 1). Both are printed as a
//! single line by `main`.

// The subcommands' doc comments are their `--help` text (clap), written for a
// terminal, not rustdoc: `[vx, …]` and `<inertial>` are meant literally there.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

mod args;
mod calibrate;
mod clear;
mod config;
mod dashboard;
mod demo;
mod device;
mod dynamics;
mod errors;
mod estop;
mod fk;
mod gains;
mod home;
mod ik;
mod info;
mod inspect;
mod jog;
mod model;
mod r#move;
mod plan;
mod ports;
mod record;
mod run;
mod serve;
mod sim;
mod state;
mod stop;
mod stream;
mod teleop;

use std::ffi::OsString;
use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};

use args::{
    chain_heading, check_coordinate_count, check_joint_count, coupled_heading, parse_numbers,
    xyz_rpy_pose, ChainArgs, ScaleArgs, XyzRpyArgs,
};
use errors::{clap_usage, urdf_usage};
pub use errors::{exit_code, is_broken_pipe, one_line, Interrupted, UsageError};

/// Kinematics and controller tool for serial robot arms.
#[derive(Debug, Parser)]
#[command(name = "chasles", version)]
#[command(propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Forward kinematics of a URDF chain: pose, spatial and body Jacobians.
    #[command(
        after_help = "Example:\n  chasles fk --urdf ur5.urdf --base base_link --tip tool0 --q 0,-1.57,1.57,0,1.57,0"
    )]
    Fk(fk::FkArgs),
    /// Inverse kinematics of a URDF chain: joint values that reach a tool pose.
    #[command(
        after_help = "Example:\n  chasles ik --urdf ur5.urdf --base base_link --tip tool0 --pose 1,0,0,0.4,0,1,0,0.1,0,0,1,0.3,0,0,0,1"
    )]
    Ik(ik::IkArgs),
    /// Dynamics of a URDF chain: joint torques, gravity, Coriolis, mass matrix.
    #[command(
        after_help = "Example:\n  chasles dynamics --urdf ur5.urdf --base base_link --tip tool0 --q 0,-1.57,1.57,0,1.57,0 --qd 0.1,0,0,0,0,0"
    )]
    Dynamics(dynamics::DynamicsArgs),
    /// List the serial ports of this machine.
    #[command(after_help = "Example:\n  chasles ports")]
    Ports(ports::PortsArgs),
    /// Show the controller's identity: firmware, board, protocol, rates.
    #[command(after_help = "Example:\n  chasles info --port /dev/ttyACM0")]
    Info(info::InfoArgs),
    /// Show the controller's state: joints, tool pose, mode, faults, counters.
    #[command(
        after_help = "Examples:\n  chasles state --port /dev/ttyACM0\n  chasles state --watch   (port from CHASLES_PORT)"
    )]
    State(state::StateArgs),
    /// Upload a robot model from a URDF file, or show the device's model.
    #[command(
        after_help = "Examples:\n  chasles model upload --urdf ur5.urdf --base base_link --tip tool0 --port /dev/ttyACM0\n  chasles model show --port /dev/ttyACM0"
    )]
    Model(model::ModelArgs),
    /// Move the arm to joint positions or a tool pose, with progress until done.
    #[command(
        after_help = "Examples:\n  chasles move joints 0 -1.57 1.57 0 1.57 0 --speed 0.5 --port /dev/ttyACM0\n  chasles move pose --xyz 0.4,0.1,0.3 --rpy 3.14,0,0 --port /dev/ttyACM0"
    )]
    Move(r#move::MoveArgs),
    /// Move the tool with a constant twist for a while.
    #[command(
        after_help = "Example:\n  chasles jog --twist 0.02,0,0,0,0,0 --for 1 --frame tool --port /dev/ttyACM0"
    )]
    Jog(jog::JogArgs),
    /// Stream timestamped joint targets, tool poses or tool positions (CSV) for the
    /// device to follow.
    #[command(
        after_long_help = "Joint targets and whole poses go to the device as they are (poses are solved on the device, from where the arm is). Tool positions (`t,x,y,z`, with --position-only or --axis) are solved on the host before anything is sent: the first row from the arm's joints now, each later row from the row before, so consecutive targets stay on one solution branch. A row the arm cannot reach, or reaches only with a joint jumping more than --max-step from the row before (the path left the reach, or crossed to the arm's other branch), is an error naming its line, and nothing moves.\n\nExamples:\n  chasles stream targets.csv --port /dev/ttyACM0\n  chasles stream circle.csv --axis 0,0,-1 --port /dev/ttyACM0\n  policy | chasles stream --rate 30 --port /dev/ttyACM0",
        after_help = "Examples:\n  chasles stream targets.csv --port /dev/ttyACM0\n  chasles stream circle.csv --axis 0,0,-1 --port /dev/ttyACM0\n  policy | chasles stream --rate 30 --port /dev/ttyACM0"
    )]
    Stream(stream::StreamArgs),
    /// Run a waypoint program (TOML) on the device: segments back to back, blended
    /// through via points, each segment's end reported.
    #[command(
        after_help = "Example:\n  chasles run pick.toml --port /dev/ttyACM0\n\nThe file:\n  speed = 0.8        # defaults for every waypoint: fraction of the limits,\n  blend = 0.05       # and blend tolerance (rad, joint-space max-norm; 0 = stop)\n  [[waypoint]]\n  joints = [0, -1.2, 1.4, -0.3, 1.1, 0.4]     # or { q1 = 0, q2 = -1.2, ... }\n  [[waypoint]]\n  pose = { xyz = [0.4, 0.1, 0.3], rpy = [3.14, 0, 0] }   # or quat = [w, x, y, z]\n  line = true        # a straight line (starts and ends at rest); false: a joint move to its IK solution\n  tolerance = [0.001, 0.01]\n  speed = 0.5\n\n`urdf`, `base` and `tip` at the top name the joints as the URDF does. At most 16 waypoints. `chasles plan program` plans the same file offline."
    )]
    Run(run::RunArgs),
    /// A leader arm's joints drive a follower arm, streamed.
    #[command(
        after_help = "Example:\n  chasles teleop --leader /dev/ttyACM0 --follower /dev/ttyACM1 --rate 50"
    )]
    Teleop(teleop::TeleopArgs),
    /// Decelerate to a stop and hold.
    #[command(after_help = "Example:\n  chasles stop --port /dev/ttyACM0")]
    Stop(stop::StopArgs),
    /// Emergency stop: zero velocity now, latched until `chasles clear`.
    #[command(after_help = "Example:\n  chasles estop --port /dev/ttyACM0")]
    Estop(estop::EstopArgs),
    /// Clear a fault or a latched emergency stop.
    #[command(after_help = "Example:\n  chasles clear --port /dev/ttyACM0")]
    Clear(clear::ClearArgs),
    /// Show or change the controller gains.
    #[command(
        after_help = "Examples:\n  chasles gains --port /dev/ttyACM0\n  chasles gains --linear 3.5 --port /dev/ttyACM0"
    )]
    Gains(gains::GainsArgs),
    /// Record telemetry to CSV (and a plot), optionally while a move runs.
    #[command(
        after_help = "Examples:\n  chasles record --seconds 5 --csv run.csv --plot run.png --port /dev/ttyACM0\n  chasles record --seconds 3 --csv move.csv --joints 0,-1.2,1.2,0,1.57,0 --port /dev/ttyACM0"
    )]
    Record(record::RecordArgs),
    /// Start an emulated controller (QEMU or the host simulator) and print its port.
    #[command(after_help = "Example:\n  chasles sim --host --for 60")]
    Sim(sim::SimArgs),
    /// Hold the port and share it between chasles commands: one controls, the others
    /// watch and may e-stop.
    #[command(
        after_help = "Example:\n  chasles serve --port /dev/ttyACM0   (then, in another shell: chasles state --port /dev/ttyACM0)"
    )]
    Serve(serve::ServeArgs),
    /// Print a shell completion script (e.g. `chasles completions bash >
    /// /etc/bash_completion.d/chasles`).
    #[command(
        after_help = "Example:\n  chasles completions bash > /etc/bash_completion.d/chasles"
    )]
    Completions(CompletionsArgs),
    /// Print the man page (roff; `chasles man | man -l -`), or write the pages of
    /// every command to a directory.
    #[command(
        after_help = "Examples:\n  chasles man | man -l -\n  chasles man --out /usr/local/share/man/man1"
    )]
    Man(ManArgs),
    /// Drive the bundled UR5 arm (or, --plant servo, the SO-101 on the simulator's servo
    /// plant) through joint and pose moves on an emulated controller.
    #[command(
        after_help = "Examples:\n  chasles demo --host\n  chasles demo --plant servo --payload 0.2 --speed-up 2"
    )]
    Demo(demo::DemoArgs),
    /// Serve a live dashboard to a browser: the arm in 3D, telemetry plots, jog and
    /// e-stop (or, with --urdf alone, a kinematics viewer).
    #[command(
        after_help = "Examples:\n  chasles dashboard --port /dev/ttyACM0 --urdf ur5.urdf --base base_link --tip tool0\n  chasles dashboard --urdf ur5.urdf --base base_link --tip tool0   (a viewer, no device)"
    )]
    Dashboard(dashboard::DashboardArgs),
    /// Plan a move offline (no device): its duration, peak velocities and accelerations,
    /// and its samples as CSV.
    #[command(
        after_help = "Examples:\n  chasles plan joints --urdf ur5.urdf --base base_link --tip tool0 --from 0,0,0,0,0,0 --to 0.5,-1,1,0,1.57,0\n  chasles plan pose --urdf ur5.urdf --base base_link --tip tool0 --from 0,-1.57,1.57,0,1.57,0 --xyz 0.4,0.1,0.3 --rpy 3.14,0,0"
    )]
    Plan(plan::PlanArgs),
    /// Inspect a URDF file: links, joints and their limits, and the chains from each
    /// root to each leaf with their IK family.
    #[command(after_help = "Example:\n  chasles urdf show ur5.urdf")]
    Urdf(inspect::UrdfArgs),
    /// The device's configuration: show it, change a value, save it, back it up to a
    /// file, restore it, or reset it to the factory's.
    #[command(
        after_help = "Examples:\n  chasles config show --port /dev/ttyACM0\n  chasles config backup arm.toml --port /dev/ttyACM0"
    )]
    Config(config::ConfigArgs),
    /// Calibrate the zero of absolute-encoder joints at a reference pose (the e-stop
    /// latched, the arm held by hand), confirm an assumed pose, or sweep the raw
    /// readings by hand.
    #[command(
        after_help = "Examples:\n  chasles calibrate --pose zero --port /dev/ttyACM0\n  chasles calibrate --sweep --port /dev/ttyACM0"
    )]
    Calibrate(calibrate::CalibrateArgs),
    /// Home the limit-switch joints (seek, back off, re-seek slower) and report each.
    #[command(after_help = "Example:\n  chasles home --joint q2 --port /dev/ttyACM0")]
    Home(home::HomeArgs),
}

/// Writes `text` to stdout. A closed pipe comes back as an `io::Error` of kind
/// `BrokenPipe`, which `main` treats as a quiet end.
fn emit(text: &str) -> Result<()> {
    let mut out = io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .context("cannot write to standard output")
}

/// `value` as one line of JSON. serde_json prints every `f64` in its shortest form that
/// reads back to the same value, so no precision is lost.
fn emit_json(value: &impl serde::Serialize) -> Result<()> {
    let mut s = serde_json::to_string(value)?;
    s.push('\n');
    emit(&s)
}

/// Arguments of `chasles completions`.
#[derive(Debug, Args)]
struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

fn completions(shell: clap_complete::Shell) -> Result<()> {
    let mut cmd = <Cli as clap::CommandFactory>::command();
    let mut out = Vec::new();
    clap_complete::generate(shell, &mut cmd, "chasles", &mut out);
    emit(&String::from_utf8_lossy(&out))
}

/// Arguments of `chasles man`.
#[derive(Debug, Args)]
struct ManArgs {
    /// Write `chasles.1` and one page per command (`chasles-fk.1`, `chasles-model-upload.1`,
    /// ...: the pages `chasles.1` links) to this directory instead of printing `chasles.1`.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// The command tree the man pages describe: no `help` subcommand (it has no page).
fn man_command() -> clap::Command {
    <Cli as clap::CommandFactory>::command().disable_help_subcommand(true)
}

fn man_page(args: &ManArgs) -> Result<()> {
    let Some(dir) = &args.out else {
        let mut out = Vec::new();
        clap_mangen::Man::new(man_command()).render(&mut out)?;
        return emit(&String::from_utf8_lossy(&out));
    };
    if !dir.is_dir() {
        return Err(UsageError::new(
            format!("--out {} is not a directory", dir.display()),
            "create it first, or give an existing directory",
        )
        .into());
    }
    clap_mangen::generate_to(man_command(), dir)
        .with_context(|| format!("writing the man pages to {}", dir.display()))?;
    let pages = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().starts_with("chasles"))
                .count()
        })
        .unwrap_or(0);
    emit(&format!("wrote {pages} man pages to {}\n", dir.display()))
}

/// Device options that take a value, accepted before the subcommand too.
const DEVICE_VALUE_OPTIONS: &[&str] = &[
    "--port",
    "--reply-timeout",
    "--retries",
    "--connect-timeout",
    "--reconnect-timeout",
];
/// Output flags accepted before the subcommand too.
const DEVICE_FLAGS: &[&str] = &["--json"];

/// `chasles --port P info` → `chasles info --port P`: device options given before the
/// subcommand (as in `git -C`, `cargo --locked`) are moved after the (sub)subcommand's
/// name, where its arguments are defined; the subcommand then checks them as usual.
fn hoist_device_options(args: Vec<OsString>) -> Vec<OsString> {
    let mut hoisted = Vec::new();
    let mut i = 1;
    while let Some(a) = args.get(i).and_then(|a| a.to_str()) {
        let name = a.split_once('=').map_or(a, |(n, _)| n);
        if DEVICE_VALUE_OPTIONS.contains(&name) {
            hoisted.push(args[i].clone());
            if !a.contains('=') {
                if let Some(v) = args.get(i + 1) {
                    hoisted.push(v.clone());
                    i += 1;
                }
            }
            i += 1;
        } else if DEVICE_FLAGS.contains(&a) {
            hoisted.push(args[i].clone());
            i += 1;
        } else {
            break;
        }
    }
    if hoisted.is_empty() {
        return args;
    }
    let mut out: Vec<OsString> = args.iter().take(1).cloned().collect();
    let mut cmd = <Cli as clap::CommandFactory>::command();
    let mut rest = args.iter().skip(i).peekable();
    while let Some(sub) = rest
        .peek()
        .and_then(|a| a.to_str())
        .and_then(|a| cmd.find_subcommand(a).cloned())
    {
        out.extend(rest.next().cloned());
        cmd = sub;
    }
    out.extend(hoisted);
    out.extend(rest.cloned());
    out
}

/// Runs the command line `args` (program name first).
///
/// # Errors
/// A [`UsageError`] for the user to fix, or a runtime failure.
pub fn run(args: impl IntoIterator<Item = OsString>) -> Result<()> {
    let cli = match Cli::try_parse_from(hoist_device_options(args.into_iter().collect())) {
        Ok(cli) => cli,
        // --help and --version are not errors.
        Err(e) if !e.use_stderr() => {
            let mut text = e.render().to_string();
            if !text.ends_with('\n') {
                text.push('\n');
            }
            return emit(&text);
        }
        Err(e) => return Err(clap_usage(&e).into()),
    };
    let result = match cli.command {
        Command::Fk(args) => fk::run(&args),
        Command::Ik(args) => ik::run(&args),
        Command::Dynamics(args) => dynamics::run(&args),
        Command::Ports(args) => ports::run(&args),
        Command::Info(args) => info::run(&args),
        Command::State(args) => state::run(&args),
        Command::Model(args) => model::run(&args),
        Command::Move(args) => r#move::run(&args),
        Command::Jog(args) => jog::run(&args),
        Command::Stream(args) => stream::run(&args),
        Command::Run(args) => run::run(&args),
        Command::Teleop(args) => teleop::run(&args),
        Command::Stop(args) => stop::run(&args),
        Command::Estop(args) => estop::run(&args),
        Command::Clear(args) => clear::run(&args),
        Command::Gains(args) => gains::run(&args),
        Command::Record(args) => record::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Serve(args) => serve::run(&args),
        Command::Completions(args) => completions(args.shell),
        Command::Man(args) => man_page(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Plan(args) => plan::run(&args),
        Command::Dashboard(args) => dashboard::run(&args),
        Command::Urdf(args) => inspect::run(&args),
        Command::Config(args) => config::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Home(args) => home::run(&args),
    };
    result.map_err(device::with_hint)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        assert_eq!(
            parse_numbers("q", "0.1, -2,3e-1", "0").unwrap(),
            [0.1, -2.0, 0.3]
        );
        let e = parse_numbers("q", "0.1,abc", "0").unwrap_err();
        assert_eq!(e.what, "value 2 of --q is `abc`, not a number");
        assert!(parse_numbers("q", "", "0").is_err());
        assert!(parse_numbers("q", "1,,2", "0").is_err());
        assert!(parse_numbers("q", "1,nan", "0").is_err());
        assert!(parse_numbers("q", "inf", "0").is_err());
    }

    #[test]
    fn clap_errors_are_one_line() {
        let e = Cli::try_parse_from(["chasles", "fk", "--urdf", "x"]).unwrap_err();
        let u = clap_usage(&e).to_string();
        assert!(!u.contains('\n'));
        assert!(u.contains("--base"), "{u}");
        assert!(u.contains("--tip"), "{u}");
    }

    /// Every command's `--help` ends with an example of it, and the man page links
    /// only commands that exist.
    #[test]
    fn every_command_has_an_example_and_the_man_page_names_real_commands() {
        use clap::CommandFactory;
        fn walk(cmd: &clap::Command, path: &str, leaves: &mut Vec<(String, String)>) {
            for sub in cmd.get_subcommands() {
                let p = format!("{path} {}", sub.get_name());
                let help = sub
                    .get_after_help()
                    .map(ToString::to_string)
                    .unwrap_or_default();
                leaves.push((p.clone(), help));
                walk(sub, &p, leaves);
            }
        }
        let mut all = Vec::new();
        walk(&Cli::command(), "chasles", &mut all);
        assert!(all.len() > 25, "{}", all.len());
        for (path, help) in &all {
            assert!(
                help.starts_with("Example") && help.contains(&format!("\n  {path}")),
                "`{path} --help` has no example of `{path}`: {help:?}"
            );
        }
        // Every page `chasles man --out DIR` writes links only pages it writes
        // (clap_mangen lists subcommands as lines `chasles\-NAME(1)`).
        let dir = std::env::temp_dir().join(format!("chasles-man-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        run(["chasles", "man", "--out", dir.to_str().unwrap()].map(OsString::from)).unwrap();
        let pages: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(pages.contains(&"chasles.1".to_owned()), "{pages:?}");
        assert!(
            pages.contains(&"chasles-model-upload.1".to_owned()),
            "{pages:?}"
        );
        let mut links = 0;
        for page in &pages {
            let text = std::fs::read_to_string(dir.join(page)).unwrap();
            for line in text.lines() {
                let Some(name) = line
                    .strip_suffix("(1)")
                    .filter(|l| l.starts_with("chasles\\-"))
                else {
                    continue;
                };
                let file = format!("{}.1", name.replace("\\-", "-"));
                assert!(
                    pages.contains(&file),
                    "{page} links {name}(1), which is not written: {pages:?}"
                );
                links += 1;
            }
        }
        assert!(links > 20, "{links} links");
        assert!(!pages.iter().any(|p| p.contains("help")), "{pages:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn cli_definition_is_valid() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
