//! `chasles clear`: clear the active fault or a latched e-stop, by name.

use anyhow::Result;
use chasles_host::text::{self, JointNames};
use clap::Args;

use super::device::DeviceArgs;
use super::emit;

/// Arguments of `chasles clear`.
#[derive(Debug, Args)]
pub struct ClearArgs {
    #[command(flatten)]
    device: DeviceArgs,
}

/// Reads the active fault and clears exactly that one: a fault that latches between
/// the read and the clear is refused by the device (`FaultMismatch`) and reported.
pub fn run(args: &ClearArgs) -> Result<()> {
    let mut client = args.device.connect()?;
    let cleared = client.clear_active_fault()?;
    let t = client.state()?;
    let was = cleared.map_or_else(
        || "no fault was active".to_owned(),
        |f| text::fault(f, &JointNames::numbered()),
    );
    emit(&format!("cleared ({was}); mode: {}\n", text::mode(t.mode)))
}
