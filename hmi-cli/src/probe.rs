//! `scraper-hmi probe`: sample latency from the node's publication (its CLOCK_MONOTONIC stamp)
//! to this process taking the sample after a WaitSet-style wake-up on the `tick` event.

use crate::cli::Cli;
use anyhow::{Result, bail};
use bus::client::Bus;
use bus::rt::monotonic_ns;
use hdrhistogram::Histogram;
use std::time::Duration;

pub fn run(cli: &Cli, samples: u64, timeout: Duration) -> Result<()> {
    if samples == 0 {
        bail!("--samples must be at least 1");
    }
    let bus = Bus::open_within(&cli.instance, timeout)?;
    let subs = bus.samples(1024)?;
    let ticks = bus.ticks()?;
    let mut hist = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds");
    // Drop what the history holds: it was published before we listened.
    while subs.try_recv()?.is_some() {}
    let mut got = 0;
    while got < samples {
        if ticks.wait(timeout)? == 0 && !bus.node_alive() {
            return Err(bus::BusError::NoNode { instance: cli.instance.clone() }.into());
        }
        while let Some(s) = subs.try_recv()? {
            let now = monotonic_ns();
            hist.record(now.saturating_sub(s.wall_time_ns).max(1)).expect("in bounds");
            got += 1;
        }
    }
    let q = |p: f64| hist.value_at_quantile(p) as f64 / 1e3;
    if cli.json {
        println!(
            "{}",
            serde_json::json!({"samples": hist.len(), "p50_us": q(0.5), "p99_us": q(0.99), "p99_9_us": q(0.999),
                "max_us": hist.max() as f64 / 1e3})
        );
    } else {
        println!(
            "sample latency over {} samples: p50 {:.1} µs  p99 {:.1} µs  p99.9 {:.1} µs  max {:.1} µs",
            hist.len(),
            q(0.5),
            q(0.99),
            q(0.999),
            hist.max() as f64 / 1e3
        );
    }
    Ok(())
}
