//! `chasles info`: who the device is.

use anyhow::Result;
use chasles_wire::{CostUnit, PROTOCOL_VERSION};
use clap::Args;
use serde_json::json;

use super::device::DeviceArgs;
use super::{emit, emit_json};

/// Arguments of `chasles info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    #[command(flatten)]
    device: DeviceArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let mut client = args.device.connect()?;
    let rtt = client.ping()?;
    let i = client.info().clone();
    let version = i.version.map(|v| v.to_string()).join(".");
    let unit = match i.cost_unit {
        CostUnit::Cycles => "cycles",
        CostUnit::Nanoseconds => "ns",
    };
    if args.json {
        return emit_json(&json!({
            "port": client.port(),
            "protocol_version": i.protocol_version,
            "host_protocol_version": PROTOCOL_VERSION,
            "firmware": i.firmware.as_str(),
            "version": version,
            "board": i.board.as_str(),
            "dof": i.dof,
            "tick_hz": i.tick_hz,
            "max_payload": i.max_payload,
            "telemetry_period": i.telemetry_period,
            "watchdog_ms": i.watchdog_ms,
            "cost_unit": unit,
            "ping_ms": rtt.as_secs_f64() * 1e3,
        }));
    }
    emit(&format!(
        "port              {}\nfirmware          {} {version}\nboard             {}\nprotocol version  {} (host {PROTOCOL_VERSION})\njoints            {}\ncontrol rate      {} Hz\ntelemetry         {}\nwatchdog          {} ms\nmax payload       {} bytes\nstep cost unit    {unit}\nping              {:.3} ms\n",
        client.port(),
        i.firmware,
        i.board,
        i.protocol_version,
        i.dof,
        i.tick_hz,
        if i.telemetry_period == 0 {
            "off".to_owned()
        } else {
            format!(
                "every {} ticks ({:.0} Hz)",
                i.telemetry_period,
                f64::from(i.tick_hz) / f64::from(i.telemetry_period)
            )
        },
        i.watchdog_ms,
        i.max_payload,
        rtt.as_secs_f64() * 1e3
    ))
}
