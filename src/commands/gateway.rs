//! `scraper-sim gateway modbus`: the Modbus TCP gateway in front of a node (see docs/modbus.md),
//! and `--print-map` to print its register map; `scraper-sim gateway opcua` (see [`opcua`]).

mod foxglove;
mod opcua;

use crate::common::NoSimulator;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use gateway::modbus::{self, print::Format};
use sim_core::grammar;
use std::io::Write as _;
use std::net::SocketAddr;
use std::time::Duration;

#[derive(Debug, Args)]
pub struct GatewayArgs {
    #[command(subcommand)]
    pub protocol: Protocol,
}

#[derive(Debug, Subcommand)]
pub enum Protocol {
    /// A Modbus TCP server that lets a PLC or SCADA system read and drive the node.
    Modbus(ModbusArgs),
    /// An OPC UA server (opc.tcp) for SCADA systems, historians and PLCs: browse, subscribe, call.
    Opcua(opcua::OpcuaArgs),
    /// A WebSocket server (the Foxglove WebSocket protocol) for a live view in Foxglove or Lichtblick.
    Foxglove(foxglove::FoxgloveArgs),
}

#[derive(Debug, Args)]
pub struct ModbusArgs {
    /// Instance name of the node (`scraper/<instance>/…`).
    #[arg(long, default_value = "default")]
    pub instance: String,
    /// Address to listen on; loopback unless given (port 0 picks a free one; the bound address
    /// is printed on the first line).
    #[arg(long, default_value = "127.0.0.1:5020")]
    pub listen: SocketAddr,
    /// Modbus unit id answered (0 and 255 are answered too).
    #[arg(long, default_value_t = 1)]
    pub unit_id: u8,
    /// Allow fault injection through the holding registers.
    #[arg(long)]
    pub allow_faults: bool,
    /// Connections served at once; more are refused and counted.
    #[arg(long, default_value_t = 32)]
    pub max_clients: u32,
    /// The node's `--watchdog` (for the `watchdog_left_ms` register).
    #[arg(long, default_value = "100ms")]
    pub watchdog: String,
    /// A client that sends no whole request for this long is dropped (half-open connections).
    #[arg(long, default_value = "60s")]
    pub idle_timeout: String,
    /// A request left half-sent for this long is dropped (slowloris).
    #[arg(long, default_value = "2s")]
    pub frame_timeout: String,
    /// Print the register map (one entry a line) and exit.
    #[arg(long)]
    pub print_map: bool,
    /// With --print-map: JSON Lines.
    #[arg(long, requires = "print_map", conflicts_with_all = ["csv", "markdown"])]
    pub json: bool,
    /// With --print-map: CSV.
    #[arg(long, requires = "print_map", conflicts_with = "markdown")]
    pub csv: bool,
    /// With --print-map: the whole of docs/modbus.md.
    #[arg(long, requires = "print_map")]
    pub markdown: bool,
}

fn duration(name: &str, s: &str) -> Result<Duration> {
    let ns = grammar::parse_duration_ns(s).map_err(anyhow::Error::msg).with_context(|| name.to_owned())?;
    anyhow::ensure!(ns > 0, "{name}: must be above 0");
    Ok(Duration::from_nanos(ns))
}

pub fn run(args: &GatewayArgs) -> Result<()> {
    let a = match &args.protocol {
        Protocol::Modbus(a) => a,
        Protocol::Opcua(a) => return opcua::run(a),
        Protocol::Foxglove(a) => return foxglove::run(a),
    };
    if a.print_map {
        let format = if a.json {
            Format::Json
        } else if a.csv {
            Format::Csv
        } else if a.markdown {
            Format::Markdown
        } else {
            Format::Text
        };
        print!("{}", modbus::print::render(format));
        return Ok(());
    }
    let mut opts = modbus::Options::new(&a.instance);
    opts.listen = a.listen;
    opts.unit_id = a.unit_id;
    opts.allow_faults = a.allow_faults;
    opts.max_clients = a.max_clients;
    opts.watchdog_ns = duration("--watchdog", &a.watchdog)?.as_nanos() as u64;
    opts.limits.idle_timeout = duration("--idle-timeout", &a.idle_timeout)?;
    opts.limits.frame_timeout = duration("--frame-timeout", &a.frame_timeout)?;
    let r = modbus::run(&opts, |addr| {
        println!(
            "modbus gateway for instance {} listening on {addr} (unit id {})",
            opts.instance, opts.unit_id
        );
        let _ = std::io::stdout().flush();
    });
    match r {
        Err(e) if e.is_no_node() => Err(NoSimulator(e.to_string()).into()),
        r => Ok(r?),
    }
}
