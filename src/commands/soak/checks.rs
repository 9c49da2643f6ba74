//! The soak's operator actions and reaction-time checks through the HMI service: recovery after
//! a trip, the e-stop check and the watchdog check (the controller killed).

use super::procs::Proc;
use super::report::Check;
use super::watch;
use anyhow::{Context, Result};
use bus::wire::HmiRequest;
use std::time::{Duration, Instant};

fn request(hmi: &mut bus::client::HmiClient, req: HmiRequest, what: &str) -> Result<u64> {
    let r = hmi.request(req, Duration::from_secs(2)).with_context(|| what.to_string())?;
    anyhow::ensure!(r.accepted == 1, "{what} refused: {}", r.reason_text());
    Ok(r.tick)
}

/// Reset (retried while a cause persists), wait for the chain to stand still (reclosing onto
/// spinning motors trips the short-circuit relay, as on a real face), and start again.
pub async fn recover(hmi: &mut bus::client::HmiClient, w: &watch::Watcher) {
    for _ in 0..40 {
        if request(hmi, HmiRequest::reset(), "reset").is_ok() {
            break;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    let stopped = sim_core::switchgear::RunState::Stopped.code();
    for _ in 0..400 {
        if w.seen.lock().expect("watch lock").status.is_some_and(|s| s.run_state == stopped) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let _ = request(hmi, HmiRequest::start(), "start");
}

/// E-stop: every drive must have opened on the tick of effect (limit: 1 tick).
pub async fn estop_check(
    hmi: &mut bus::client::HmiClient,
    w: &watch::Watcher,
    tick_ns: u64,
) -> Result<Check> {
    let tick = request(hmi, HmiRequest::estop(), "estop")?;
    let t0 = Instant::now();
    loop {
        if let Some(s) = w.seen.lock().expect("watch lock").status
            && s.tick >= tick
        {
            let opened = s.drives.iter().all(|d| d.contactor == 0);
            let trip = s.drives.iter().map(|d| d.trip_tick).max().unwrap_or(u64::MAX);
            let ticks = trip.saturating_sub(tick);
            return Ok(Check::new(
                "e-stop effective",
                ticks as f64,
                1.0,
                "ticks",
                opened && ticks <= 1,
                tick_ns,
            ));
        }
        if t0.elapsed() > Duration::from_secs(5) {
            return Ok(Check::new("e-stop effective", f64::INFINITY, 1.0, "ticks", false, tick_ns));
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Kills the controller; the drives must trip on the watchdog within its time + 1 tick of the
/// last command the node latched.
pub async fn watchdog_check(c: &mut Proc, w: &watch::Watcher, tick_ns: u64, watchdog_ns: u64) -> Check {
    let limit_ms = (watchdog_ns + tick_ns) as f64 / 1e6;
    // Only trips after the kill count (the start-up before the controller spoke may have one).
    let before = w.seen.lock().expect("watch lock").trips.len();
    c.kill().await;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(5) {
        {
            let seen = w.seen.lock().expect("watch lock");
            let trip = seen.trips[before.min(seen.trips.len())..].iter().find(|t| t.kind == "watchdog");
            if let (Some(trip), Some(hb)) = (trip, seen.heartbeat_tick) {
                let ms = trip.tick.saturating_sub(hb) as f64 * tick_ns as f64 / 1e6;
                return Check::new(
                    "watchdog trip after the last command",
                    ms,
                    limit_ms,
                    "ms",
                    ms <= limit_ms,
                    tick_ns,
                );
            }
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    Check::new("watchdog trip after the last command", f64::INFINITY, limit_ms, "ms", false, tick_ns)
}
