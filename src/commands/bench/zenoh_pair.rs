//! The yardstick of `bench --tunnel`: a bare Zenoh publisher in one namespace and subscriber in
//! the other, over the same veth and with the tunnel's settings (peer mode, explicit endpoint,
//! no scouting, reliable by zenoh's default), sending a CLOCK_MONOTONIC stamp and a sequence number at 1 kHz.
//! Each side is this binary with hidden flags, started in its namespace.

use anyhow::{Result, anyhow};
use bus::rt::monotonic_ns;
use hdrhistogram::Histogram;
use std::time::Duration;
use zenoh::Wait;

const KEY: &str = "scraper-bench/bare-pair";

fn config(listen: Option<&str>, connect: Option<&str>) -> Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let mut set = |k: &str, v: String| c.insert_json5(k, &v).map_err(|e| anyhow!("{k}: {e}"));
    set("mode", "\"peer\"".into())?;
    set("scouting/multicast/enabled", "false".into())?;
    set("scouting/gossip/enabled", "false".into())?;
    set("listen/endpoints", serde_json::to_string(&listen.into_iter().collect::<Vec<_>>())?)?;
    if let Some(e) = connect {
        set("connect/endpoints", serde_json::to_string(&[e])?)?;
    }
    Ok(c)
}

/// The publisher: listens on `endpoint`, waits for a subscriber, then sends `count` stamps
/// at `period_ns` on absolute deadlines.
pub fn publish(endpoint: &str, count: u64, period_ns: u64) -> Result<()> {
    let session = zenoh::open(config(Some(endpoint), None)?).wait().map_err(|e| anyhow!("{e}"))?;
    let publisher = session.declare_publisher(KEY).wait().map_err(|e| anyhow!("{e}"))?;
    while !publisher.matching_status().wait().map_err(|e| anyhow!("{e}"))?.matching() {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(200));
    let mut deadline = monotonic_ns() + period_ns;
    for seq in 0..count {
        bus::rt::sleep_until(deadline);
        let mut bytes = [0u8; 16];
        bytes[..8].copy_from_slice(&seq.to_le_bytes());
        bytes[8..].copy_from_slice(&monotonic_ns().to_le_bytes());
        publisher.put(bytes.to_vec()).wait().map_err(|e| anyhow!("{e}"))?;
        deadline += period_ns;
    }
    // Let the last ones drain before the session closes.
    std::thread::sleep(Duration::from_millis(500));
    Ok(())
}

/// The subscriber: connects to `endpoint` and prints, as JSON, the latency quantiles and
/// how many of `count` stamps never came (waiting up to `count` periods + 5 s).
pub fn subscribe(endpoint: &str, count: u64, period_ns: u64) -> Result<()> {
    let session = zenoh::open(config(None, Some(endpoint))?).wait().map_err(|e| anyhow!("{e}"))?;
    let subscriber = session
        .declare_subscriber(KEY)
        .with(zenoh::handlers::FifoChannel::new(65_536))
        .wait()
        .map_err(|e| anyhow!("{e}"))?;
    let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).expect("bounds");
    let mut seen = 0u64;
    let give_up = monotonic_ns() + count * period_ns + 30_000_000_000;
    while seen < count && monotonic_ns() < give_up {
        if let Ok(Some(s)) = subscriber.recv_timeout(Duration::from_millis(100)) {
            let b = s.payload().to_bytes();
            if b.len() == 16 {
                let sent = u64::from_le_bytes(b[8..16].try_into().expect("8 bytes"));
                h.record(monotonic_ns().saturating_sub(sent).max(1)).expect("in bounds");
                seen += 1;
            }
        }
    }
    let q = |p: f64| h.value_at_quantile(p) as f64 / 1e3;
    println!(
        "{}",
        serde_json::json!({"p50": q(0.5), "p99": q(0.99), "max": h.max() as f64 / 1e3, "samples": seen, "lost": count - seen})
    );
    Ok(())
}
