//! `chasles dashboard`: serve the live dashboard (3D arm, plots, jog and e-stop) to a
//! browser on this machine; with `--urdf` and no device, a kinematics viewer.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Result;
use chasles_host::dashboard::bridge::DeviceSpec;
use chasles_host::dashboard::{Dashboard, DashboardError, Source};
use chasles_host::urdf;
use clap::Args;

use super::device::{self, DeviceArgs};
use super::{emit, urdf_usage, UsageError};

/// Arguments of `chasles dashboard`.
#[derive(Debug, Args)]
pub struct DashboardArgs {
    /// Address to serve the page on. Anything but a loopback address lets other
    /// machines see and command the arm: asked for, it is allowed, with a warning.
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8080")]
    listen: String,
    /// URDF file: without a device, a viewer with joint sliders; with one, the names of
    /// its joints.
    #[arg(long, value_name = "FILE", requires_all = ["base", "tip"])]
    urdf: Option<PathBuf>,
    /// Base link of the URDF chain.
    #[arg(long, value_name = "LINK", requires = "urdf")]
    base: Option<String>,
    /// Tip link of the URDF chain.
    #[arg(long, value_name = "LINK", requires = "urdf")]
    tip: Option<String>,
    #[command(flatten)]
    device: DeviceArgs,
}

pub fn run(args: &DashboardArgs) -> Result<()> {
    let listen: SocketAddr = args.listen.parse().map_err(|_| {
        UsageError::new(
            format!("--listen {} is not an address and port", args.listen),
            "give e.g. --listen 127.0.0.1:8080",
        )
    })?;
    let arm = match (&args.urdf, &args.base, &args.tip) {
        (Some(f), Some(b), Some(t)) => {
            Some((urdf::load_chain(f, b, t).map_err(|e| urdf_usage(&e))?, f))
        }
        _ => None,
    };
    let source = match (args.device.port.as_deref(), arm) {
        (Some(_), arm) => Source::Device(DeviceSpec {
            port: args.device.port()?.to_owned(),
            config: args.device.config()?,
            joint_names: arm.map(|(a, _)| a.joint_names),
        }),
        (None, Some((arm, f))) => Source::Viewer {
            arm: Box::new(arm),
            urdf: f.display().to_string(),
        },
        (None, None) => {
            return Err(UsageError::new(
                "no device port and no URDF given",
                "pass --port PATH (or set CHASLES_PORT) to watch a controller, or --urdf F --base L --tip L for the kinematics viewer",
            )
            .into())
        }
    };
    if !listen.ip().is_loopback() {
        eprintln!(
            "chasles: warning: serving the dashboard on {listen}, not a loopback address: \
             its access token crosses the network unencrypted, and anyone who sees it can \
             jog and e-stop the arm"
        );
    }
    let what = match &source {
        Source::Device(d) => format!("device {}", d.port),
        Source::Viewer { urdf, .. } => format!("viewer of {urdf}"),
    };
    let stop = device::interrupted();
    let dash = Dashboard::start(listen, source, stop).map_err(|e| match e {
        DashboardError::Listen { .. } => anyhow::Error::new(UsageError::new(
            e.to_string(),
            "choose another --listen address or port",
        )),
        other => anyhow::Error::new(other),
    })?;
    // The address carries the access token: the page (and anything else) is refused
    // without it.
    emit(&format!(
        "dashboard on {} ({what}); Ctrl-C stops it\n",
        dash.url()
    ))?;
    dash.run()?;
    Ok(())
}
