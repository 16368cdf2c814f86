//! `chasles stop`: decelerate to a stop and hold.

use anyhow::Result;
use chasles_host::text;
use clap::Args;

use super::device::DeviceArgs;
use super::emit;

/// Arguments of `chasles stop`.
#[derive(Debug, Args)]
pub struct StopArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

pub fn run(args: &StopArgs) -> Result<()> {
    let mut client = args.device.connect()?;
    client.stop()?;
    let t = client.state()?;
    emit(&format!(
        "stopping: mode: {}, last move: #{} {}\n",
        text::mode(t.mode),
        t.last_move.id,
        text::move_status(t.last_move.status)
    ))
}
