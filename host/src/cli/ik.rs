//! `chasles ik`: inverse kinematics of a URDF chain.

use anyhow::Result;
use clap::Args;

use super::ChainArgs;

/// Arguments of `chasles ik`.
#[derive(Debug, Args)]
pub struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Target tool pose: the 16 entries of the 4x4 homogeneous matrix, row-major.
    #[arg(long, value_name = "R00,R01,...", allow_hyphen_values = true)]
    pose: String,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(_args: &IkArgs) -> Result<()> {
    anyhow::bail!("ik is not implemented yet")
}
