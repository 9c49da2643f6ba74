//! `bench --tunnel`: the bus between two hosts (network namespaces joined by a veth pair, made
//! here) through `scraper-sim tunnel`, beside a bare Zenoh pair over the same veth in the same
//! run: sample latency A → B, a controller command B → A to its effect in ticks (beside the
//! same command sent on A), and the samples lost at 1 kHz.

use super::netns::{Host, NetPair};
use super::node::quantiles_us;
use anyhow::{Context, Result, anyhow, bail};
use bus::client::Bus;
use bus::rt::monotonic_ns;
use bus::wire::{ControlCommand, FOR_NEXT_TICK, Sample, Status};
use hdrhistogram::Histogram;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

const PERIOD_NS: u64 = 1_000_000;
/// A controller command every this long (probing, and keeping the watchdog fed).
const PROBE_EVERY: Duration = Duration::from_millis(20);

/// Kills and reaps a child on drop (the namespaces go only once their processes have).
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(host: &Host, args: &[&str], stdout: Stdio) -> Result<Reaped> {
    let child = host.this_binary(args)?.stdin(Stdio::null()).stdout(stdout).stderr(Stdio::null()).spawn()?;
    Ok(Reaped(child))
}

/// The bare Zenoh pair over the veth for `seconds`.
fn bare_pair(pair: &NetPair, seconds: u64) -> Result<serde_json::Value> {
    let endpoint = format!("tcp/{}:7448", pair.a.addr);
    let count = (seconds * 1000).to_string();
    let _publisher = spawn(
        &pair.a,
        &[
            "bench",
            "--zenoh-bare",
            "publish",
            "--zenoh-bare-endpoint",
            &endpoint,
            "--zenoh-bare-count",
            &count,
        ],
        Stdio::null(),
    )?;
    let out = pair
        .b
        .this_binary(&[
            "bench",
            "--zenoh-bare",
            "subscribe",
            "--zenoh-bare-endpoint",
            &endpoint,
            "--zenoh-bare-count",
            &count,
        ])?
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()?;
    serde_json::from_slice(&out.stdout).context("the bare Zenoh subscriber gave no report")
}

/// Waits until `f` holds, up to `limit`.
fn wait_until(what: &str, limit: Duration, mut f: impl FnMut() -> Result<bool>) -> Result<()> {
    let t0 = Instant::now();
    while !f()? {
        if t0.elapsed() > limit {
            bail!("{what} did not happen within {} s", limit.as_secs());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// One command probe: sent when the sender's side last saw sample `seen_tick`.
struct Probe {
    heartbeat: u64,
    seen_tick: u64,
    remote: bool,
}

pub fn compare(config: &std::path::Path, seconds: u64) -> Result<serde_json::Value> {
    let pair = NetPair::create()?;
    let bare = bare_pair(&pair, seconds)?;

    let instance = format!("bench-tunnel-{}", std::process::id());
    let listen = format!("tcp/{}:7447", pair.a.addr);
    let _ta = spawn(&pair.a, &["tunnel", "--instance", &instance, "--listen", &listen], Stdio::null())?;
    let _tb = spawn(&pair.b, &["tunnel", "--instance", &instance, "--connect", &listen], Stdio::null())?;
    let (config_a, config_b) = (pair.a.config()?, pair.b.config()?);
    // The tunnels hold the services: wait until both have made them.
    let (mut bus_a, mut bus_b) = (None, None);
    wait_until("the tunnels' services", Duration::from_secs(30), || {
        bus_a = Bus::open_unchecked_in(&instance, config_a.clone()).ok().filter(|b| b.ticks().is_ok());
        bus_b = Bus::open_unchecked_in(&instance, config_b.clone()).ok().filter(|b| b.ticks().is_ok());
        Ok(bus_a.is_some() && bus_b.is_some())
    })?;
    let (bus_a, bus_b) = (bus_a.expect("opened"), bus_b.expect("opened"));
    let (samples_a, samples_b) = (bus_a.samples(8192)?, bus_b.samples(8192)?);
    let status_a = bus_a.status(2048)?;
    let (control_a, control_b) = (bus_a.controller()?, bus_b.controller()?);
    let config_arg = config.display().to_string();
    let duration = format!("{}s", seconds + 2);
    let _node = spawn(
        &pair.a,
        &[
            "run",
            "--instance",
            &instance,
            "--config",
            &config_arg,
            "--control",
            "remote",
            "--watchdog",
            "1s",
            "--duration",
            &duration,
        ],
        Stdio::null(),
    )?;

    let (mut got_a, mut got_b, mut statuses): (Vec<Sample>, Vec<Sample>, Vec<Status>) = Default::default();
    wait_until("the first sample on B", Duration::from_secs(30), || {
        samples_b.drain_into(&mut got_b)?;
        Ok(!got_b.is_empty())
    })?;
    let mut latency = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("bounds");
    let mut probes: Vec<Probe> = Vec::new();
    let mut heartbeat = 0;
    let mut next_probe = Instant::now();
    let t0 = Instant::now();
    let mut seen = 0;
    while t0.elapsed() < Duration::from_secs(seconds) {
        let now = monotonic_ns();
        samples_b.drain_into(&mut got_b)?;
        for s in &got_b[seen..] {
            latency.record(now.saturating_sub(s.wall_time_ns).max(1)).expect("in bounds");
        }
        seen = got_b.len();
        samples_a.drain_into(&mut got_a)?;
        status_a.drain_into(&mut statuses)?;
        if Instant::now() >= next_probe {
            heartbeat += 1;
            let remote = heartbeat % 2 == 1;
            let (control, got) = if remote { (&control_b, &got_b) } else { (&control_a, &got_a) };
            let seen_tick = got.last().map_or(0, |s| s.tick);
            control.send(ControlCommand { for_tick: FOR_NEXT_TICK, heartbeat, ..Default::default() })?;
            probes.push(Probe { heartbeat, seen_tick, remote });
            next_probe += PROBE_EVERY;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    std::thread::sleep(Duration::from_millis(200));
    samples_b.drain_into(&mut got_b)?;
    status_a.drain_into(&mut statuses)?;

    let effect = |remote: bool| -> Result<serde_json::Value> {
        let mut h = Histogram::<u64>::new_with_bounds(1, 1_000_000, 3).expect("bounds");
        for p in probes.iter().filter(|p| p.remote == remote && p.seen_tick > 0) {
            if let Some(s) = statuses.iter().find(|s| s.controller_heartbeat == p.heartbeat) {
                h.record(s.tick.saturating_sub(p.seen_tick).max(1)).expect("in bounds");
            }
        }
        if h.is_empty() {
            return Err(anyhow!("no command probe reached the node"));
        }
        Ok(
            serde_json::json!({"p50": h.value_at_quantile(0.5), "p99": h.value_at_quantile(0.99), "max": h.max(), "probes": h.len()}),
        )
    };
    let (first, last) = (got_b[0].tick, got_b[got_b.len() - 1].tick);
    let lost = (last - first + 1).saturating_sub(got_b.len() as u64);
    Ok(serde_json::json!({
        "seconds": seconds,
        "sample_latency_us": {"tunnel_a_to_b": quantiles_us(&latency), "bare_zenoh_pair": bare},
        "command_to_effect_ticks": {"from_b_over_the_tunnel": effect(true)?, "on_a_locally": effect(false)?},
        "samples_lost": {"tunnel": lost, "tunnel_received": got_b.len(), "bare_zenoh_pair": bare["lost"]},
        "period_ns": PERIOD_NS,
    }))
}
