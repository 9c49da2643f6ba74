//! `scraper-sim bench --hmi`: an operator request's round trip (send → the node's reply taken)
//! over the `hmi` request-response service beside the `hmi_request` / `hmi_reply`
//! publish-subscribe path (the form that crosses hosts), on one node on this host, the two
//! interleaved request by request in the same run: in `realtime` (the node takes requests at
//! its tick, so about half a tick of waiting is in both) and in `afap` (it looks every few
//! microseconds: the transports' own cost). Each request starts at a spread phase of the tick.

use super::node::{quantiles_us, spawn_node};
use anyhow::{Context, Result, bail};
use bus::client::{Bus, HmiClient, HmiTransport};
use bus::wire::HmiRequest;
use hdrhistogram::Histogram;
use std::time::{Duration, Instant};

/// Reply timeout of one measured request.
const TIMEOUT: Duration = Duration::from_secs(2);

/// Both paths in `realtime` and in `afap`, `seconds` each.
pub fn compare(config: &std::path::Path, seconds: u64) -> Result<serde_json::Value> {
    let mut out = serde_json::Map::new();
    for time in ["realtime", "afap"] {
        out.insert(time.into(), one_mode(config, seconds, time)?);
    }
    Ok(serde_json::Value::Object(out))
}

fn one_mode(config: &std::path::Path, seconds: u64, time: &str) -> Result<serde_json::Value> {
    let instance = format!("bench-hmi-{time}-{}", std::process::id());
    // afap steps far faster than wall time: a sim duration it cannot reach before it is killed.
    let sim_seconds = if time == "afap" { 1_000_000 } else { seconds + 30 };
    let mut child = spawn_node(config, &instance, sim_seconds, &["--time", time, "--rt", "off"])?;
    let result = measure(&instance, seconds);
    let _ = child.kill();
    let _ = child.wait();
    let (rr, ps) = result?;
    let ratio = |q: f64| ps.value_at_quantile(q) as f64 / rr.value_at_quantile(q) as f64;
    Ok(serde_json::json!({
        "request_response": quantiles_us(&rr),
        "pubsub": quantiles_us(&ps),
        "p50_ratio_pubsub_to_rr": ratio(0.5),
        "p99_ratio_pubsub_to_rr": ratio(0.99),
    }))
}

/// Pings over both transports in turn for `seconds`: the round trips in ns.
fn measure(instance: &str, seconds: u64) -> Result<(Histogram<u64>, Histogram<u64>)> {
    let rr_bus = Bus::open(instance)?.with_hmi_transport(HmiTransport::RequestResponse);
    let ps_bus = Bus::open(instance)?.with_hmi_transport(HmiTransport::PubSub);
    let mut rr = rr_bus.hmi()?;
    let mut ps = ps_bus.hmi()?;
    if rr.is_pubsub() || !ps.is_pubsub() {
        bail!("the transports were not the ones asked for");
    }
    let hist = || Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("bounds");
    let (mut h_rr, mut h_ps) = (hist(), hist());
    // A few unmeasured first: ports connect on first use.
    for _ in 0..20 {
        ping(&mut rr)?;
        ping(&mut ps)?;
    }
    let end = Instant::now() + Duration::from_secs(seconds);
    let mut i = 0u64;
    while Instant::now() < end {
        // Each request at a spread phase of the node's 1 ms tick (a golden-ratio sequence), so
        // that neither path is phase-locked to the tick by the other's reply.
        for (hmi, h) in [(&mut rr, &mut h_rr), (&mut ps, &mut h_ps)] {
            i += 1;
            std::thread::sleep(Duration::from_micros(((i as f64 * 0.618_034).fract() * 1000.0) as u64));
            h.record(ping(hmi)?.max(1)).context("in bounds")?;
        }
    }
    Ok((h_rr, h_ps))
}

/// One `HMI_PING` round trip, ns.
fn ping(hmi: &mut HmiClient) -> Result<u64> {
    let t = Instant::now();
    let r = hmi.request(HmiRequest::ping(), TIMEOUT)?;
    if r.accepted != 1 {
        bail!("the node refused a ping: {}", r.reason_text());
    }
    Ok(t.elapsed().as_nanos() as u64)
}
