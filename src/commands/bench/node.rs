//! The node's loop and sample path against their yardsticks, in one run: the node's lateness
//! beside a bare `clock_nanosleep` loop, and publish → subscriber latency of the node's samples
//! beside a bare iceoryx2 pair.

use crate::commands::soak::baseline;
use anyhow::{Context, Result, bail};
use bus::client::Bus;
use bus::rt::monotonic_ns;
use hdrhistogram::Histogram;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

pub fn quantiles_us(h: &Histogram<u64>) -> serde_json::Value {
    let q = |p: f64| h.value_at_quantile(p) as f64 / 1e3;
    serde_json::json!({"p50": q(0.5), "p99": q(0.99), "p99_9": q(0.999), "max": h.max() as f64 / 1e3, "samples": h.len()})
}

/// Starts `scraper-sim run --json` on `instance` for `seconds` (plus `extra` arguments) and
/// waits until its bus answers; the node's JSON report comes on its stdout when it ends.
pub fn spawn_node(config: &std::path::Path, instance: &str, seconds: u64, extra: &[&str]) -> Result<Child> {
    let mut child = Command::new(std::env::current_exe()?)
        .args(["run", "--instance", instance, "--json", "--duration", &format!("{seconds}s"), "--config"])
        .arg(config)
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("cannot start the node")?;
    let t0 = Instant::now();
    while Bus::open(instance).and_then(|b| b.ticks().map(|_| ())).is_err() {
        if t0.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            bail!("the node did not come up");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(child)
}

/// Runs the whole comparison; `seconds` per measurement.
pub fn compare(config: &std::path::Path, seconds: u64) -> Result<serde_json::Value> {
    let ticks = seconds * 1000;
    let bare_loop = baseline::measure(ticks, 1_000_000);
    let bare_pair = super::bare_pair::measure(ticks, 1_000_000)?;

    let instance = format!("bench-{}", std::process::id());
    let child = spawn_node(config, &instance, seconds + 3, &[])?;
    let t0 = Instant::now();
    let bus = Bus::open(&instance)?;
    let samples = bus.samples(1024)?;
    let ticks_l = bus.ticks()?;
    while samples.try_recv()?.is_some() {}
    let mut node_path = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("bounds");
    while node_path.len() < ticks && t0.elapsed() < Duration::from_secs(seconds + 30) {
        let _ = ticks_l.wait(Duration::from_millis(100))?;
        while let Some(s) = samples.try_recv()? {
            node_path.record(monotonic_ns().saturating_sub(s.wall_time_ns).max(1)).expect("in bounds");
        }
    }
    drop((samples, ticks_l, bus));
    let out = child.wait_with_output()?;
    let node: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_default();
    let node_p99 = node["lateness"]["p99_ns"].as_f64().unwrap_or(f64::NAN) / 1e3;
    let pair_p99 = bare_pair.value_at_quantile(0.99) as f64 / 1e3;
    let path_p99 = node_path.value_at_quantile(0.99) as f64 / 1e3;
    Ok(serde_json::json!({
        "loop_lateness_us": {
            "node": {"p50": node["lateness"]["p50_ns"].as_f64().unwrap_or(f64::NAN) / 1e3, "p99": node_p99,
                "p99_9": node["lateness"]["p999_ns"].as_f64().unwrap_or(f64::NAN) / 1e3,
                "max": node["lateness"]["max_ns"].as_f64().unwrap_or(f64::NAN) / 1e3,
                "misses": node["misses"], "ticks": node["ticks"], "cpu_percent": node["cpu_percent"], "fifo": node["rt"]["fifo"]},
            "bare_clock_nanosleep": {"p50": bare_loop.p50_ns as f64 / 1e3, "p99": bare_loop.p99_ns as f64 / 1e3,
                "p99_9": bare_loop.p99_9_ns as f64 / 1e3, "max": bare_loop.max_ns as f64 / 1e3,
                "misses": bare_loop.misses, "ticks": bare_loop.ticks, "fifo": bare_loop.fifo_granted},
            "p99_ratio_node_to_bare": node_p99 / (bare_loop.p99_ns as f64 / 1e3),
        },
        "sample_latency_us": {
            "node_to_subscriber": quantiles_us(&node_path),
            "bare_iceoryx2_pair": quantiles_us(&bare_pair),
            "p99_ratio_node_to_bare": path_p99 / pair_p99,
            "p50_ratio_node_to_bare": node_path.value_at_quantile(0.5) as f64 / bare_pair.value_at_quantile(0.5) as f64,
        },
    }))
}
