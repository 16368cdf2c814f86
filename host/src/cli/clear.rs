//! `chasles clear`: clear a fault or a latched e-stop.

use anyhow::Result;
use clap::Args;

use super::device::DeviceArgs;
use super::emit;

/// Arguments of `chasles clear`.
#[derive(Debug, Args)]
pub struct ClearArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

pub fn run(args: &ClearArgs) -> Result<()> {
    let mut client = args.device.connect()?;
    let before = client.state()?;
    client.clear_fault()?;
    let t = client.state()?;
    let was = before
        .fault
        .map_or_else(|| "no fault".to_owned(), |f| format!("fault {f:?}"));
    emit(&format!("cleared ({was}): mode {:?}\n", t.mode))
}
