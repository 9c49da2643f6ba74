//! `scraper-sim tunnel`: carries the publish-subscribe and event services of one instance
//! (`scraper/<instance>/…`) to the same instance on other hosts, over iceoryx2's link tunnel
//! and its Zenoh carrier (see docs/hosts.md). Run one on every host.

mod config;
mod driver;
mod health;
mod version;

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;

/// The Zenoh port used when an endpoint names none.
pub const DEFAULT_PORT: u16 = 7447;

#[derive(Debug, Args)]
pub struct TunnelArgs {
    /// Instance whose services are carried (`scraper/<instance>/…`, nothing else).
    #[arg(long, default_value = "default")]
    pub instance: String,
    /// Zenoh endpoint to accept peers on, e.g. `tcp/192.0.2.1:7447` (repeatable). Default:
    /// `tcp/127.0.0.1:7447`, loopback only.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint of a peer to connect to, e.g. `tcp/192.0.2.2:7447` (repeatable); retried
    /// until it answers, and again whenever the link is lost.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) to start from, e.g. for TLS; `--listen`, `--connect`
    /// and scouting off are applied on top.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Longest sleep between two looks at the local services, e.g. commands of a local
    /// controller (samples of a local node and arrivals from the peers wake the tunnel at once).
    #[arg(long, default_value = "1ms")]
    pub poll: String,
    /// Testing only: announce this wire version to the peers instead of this build's.
    #[arg(long, hide = true)]
    pub announce_wire_version: Option<u32>,
}

pub fn run(args: &TunnelArgs) -> Result<()> {
    bus::services::validate_instance(&args.instance)?;
    let poll_ns = sim_core::grammar::parse_duration_ns(&args.poll).context("--poll")?;
    anyhow::ensure!(poll_ns > 0, "--poll must be above 0");
    let zenoh = config::zenoh_config(args)?;
    let announced = args.announce_wire_version.unwrap_or(bus::wire::WIRE_VERSION);
    driver::run(&args.instance, zenoh, announced, Duration::from_nanos(poll_ns))
}
