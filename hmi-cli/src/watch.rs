//! `scraper-hmi watch`: samples as JSON lines (`--json`) or a table, for scripts.

use crate::cli::{Cli, WatchArgs};
use anyhow::{Result, bail};
use bus::catalog::CHANNEL_NAMES;
use bus::client::Bus;
use std::io::Write;
use std::time::Duration;

pub fn run(cli: &Cli, args: &WatchArgs, timeout: Duration) -> Result<()> {
    let mut channels = Vec::new();
    for c in &args.channels {
        match CHANNEL_NAMES.iter().position(|n| n.eq_ignore_ascii_case(c.trim())) {
            Some(i) => channels.push(i),
            None => bail!("--channels: unknown channel `{c}`; expected {}", CHANNEL_NAMES.join(", ")),
        }
    }
    if channels.is_empty() {
        channels = (0..CHANNEL_NAMES.len()).collect();
    }
    let bus = Bus::open_within(&cli.instance, timeout)?;
    let samples = bus.samples(1024)?;
    let out = std::io::stdout();
    let mut out = out.lock();
    if !cli.json {
        write!(out, "{:>10} {:>10}", "tick", "t_s")?;
        for &c in &channels {
            write!(out, " {:>12}", CHANNEL_NAMES[c])?;
        }
        writeln!(out)?;
    }
    let mut printed = 0u64;
    loop {
        let Some(s) = samples.recv_timeout(timeout)? else {
            if !bus.node_alive() {
                return Err(bus::BusError::NoNode { instance: cli.instance.clone() }.into());
            }
            continue;
        };
        if s.tick % args.every != 0 {
            continue;
        }
        let values = s.channels();
        if cli.json {
            let mut m = serde_json::Map::new();
            m.insert("tick".into(), s.tick.into());
            m.insert("t_s".into(), (s.sim_time_ns as f64 / 1e9).into());
            for &c in &channels {
                m.insert(CHANNEL_NAMES[c].into(), values[c].into());
            }
            writeln!(out, "{}", serde_json::Value::Object(m))?;
        } else {
            write!(out, "{:>10} {:>10.3}", s.tick, s.sim_time_ns as f64 / 1e9)?;
            for &c in &channels {
                write!(out, " {:>12.4}", values[c])?;
            }
            writeln!(out)?;
        }
        // A closed pipe (`| head`) ends the watch quietly.
        if out.flush().is_err() {
            return Ok(());
        }
        printed += 1;
        if args.count.is_some_and(|n| printed >= n) {
            return Ok(());
        }
    }
}
