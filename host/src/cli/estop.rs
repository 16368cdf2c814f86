//! `chasles estop`: emergency stop, latched until `chasles clear`.

use anyhow::Result;
use clap::Args;

use super::device::DeviceArgs;
use super::emit;

/// Arguments of `chasles estop`.
#[derive(Debug, Args)]
pub struct EstopArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

pub fn run(args: &EstopArgs) -> Result<()> {
    let mut client = args.device.connect()?;
    client.estop()?;
    let t = client.state()?;
    emit(&format!(
        "e-stop latched: mode {:?}, fault {:?} (run `chasles clear` to release)\n",
        t.mode, t.fault
    ))
}
