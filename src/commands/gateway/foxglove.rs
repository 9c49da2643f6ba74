//! `scraper-sim gateway foxglove`: the live view for Foxglove and Lichtblick (see
//! docs/gateways.md and the layout docs/foxglove-layout.json).

use crate::common::NoSimulator;
use anyhow::{Context, Result};
use clap::Args;
use gateway::foxglove;
use sim_core::grammar;
use std::io::Write as _;
use std::time::Duration;

#[derive(Debug, Args)]
pub struct FoxgloveArgs {
    /// Instance name of the node (`scraper/<instance>/…`).
    #[arg(long, default_value = "default")]
    pub instance: String,
    /// Address of the WebSocket server (ws://HOST:PORT); loopback unless --allow-remote (port 0
    /// picks a free one; the bound address is printed on the first line).
    #[arg(long, default_value = foxglove::DEFAULT_LISTEN)]
    pub listen: String,
    /// Let --listen be an address other hosts reach: anyone who can connect may watch.
    #[arg(long)]
    pub allow_remote: bool,
    /// Forward one tick in N of samples, truth and status (1 = every tick, 1 kHz at the node's
    /// default 1 ms; 10 = 100 Hz); events and alarms are always forwarded.
    #[arg(long, default_value_t = 1)]
    pub decimate: u64,
    /// Messages queued for each client; a client further behind loses its oldest.
    #[arg(long, default_value_t = 1024)]
    pub backlog: usize,
    /// A client that reads nothing for this long while data waits for it is disconnected.
    #[arg(long, default_value = "5s")]
    pub stall_timeout: String,
}

pub fn run(a: &FoxgloveArgs) -> Result<()> {
    let mut opts = foxglove::Options::new(&a.instance);
    opts.listen = foxglove::parse_listen(&a.listen)?;
    opts.allow_remote = a.allow_remote;
    opts.decimate = a.decimate;
    opts.backlog = a.backlog;
    let ns = grammar::parse_duration_ns(&a.stall_timeout)
        .map_err(anyhow::Error::msg)
        .context("--stall-timeout")?;
    opts.stall_timeout = Duration::from_nanos(ns);
    let r = foxglove::run(&opts, |addr| {
        println!(
            "foxglove gateway for instance {} listening on ws://{addr} (one tick in {})",
            opts.instance, opts.decimate
        );
        let _ = std::io::stdout().flush();
    });
    match r {
        Err(e) if e.is_no_node() => Err(NoSimulator(e.to_string()).into()),
        r => Ok(r?),
    }
}
