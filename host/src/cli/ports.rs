//! `chasles ports`: the serial ports of this machine.

use anyhow::{Context, Result};
use chasles_host::client::list_ports;
use clap::Args;

use super::{emit, emit_json};

/// Arguments of `chasles ports`.
#[derive(Debug, Args)]
pub struct PortsArgs {
    /// Print JSON: a list of {path, kind, usb_id, description}.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &PortsArgs) -> Result<()> {
    let ports = list_ports().context("listing serial ports")?;
    if args.json {
        return emit_json(&ports);
    }
    if ports.is_empty() {
        return emit(
            "no serial ports found (emulated controllers serve pseudo-terminals: `chasles sim` prints its port)\n",
        );
    }
    let mut s = String::new();
    for p in &ports {
        s.push_str(&format!("{:<24} {:<9}", p.path, p.kind));
        if let Some(id) = &p.usb_id {
            s.push_str(&format!(" {id}"));
        }
        if let Some(d) = &p.description {
            s.push_str(&format!("  {d}"));
        }
        s.push('\n');
    }
    emit(&s)
}
