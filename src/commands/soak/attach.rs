//! `soak --attach INSTANCE`: a soak of a node and a controller that run already (a PLC through
//! the Modbus gateway, say). The soak samples what it sees on the bus and injects faults and the
//! e-stop through the HMI as with its own rig; it starts, restarts and kills nothing, so the
//! watchdog check (which kills the controller) and the RSS and open-file checks of processes it
//! did not start are skipped, and the report says so.

use super::ControllerArg;
use super::procs;
use super::rig::{Plan, Rig};
use crate::common::NoSimulator;
use anyhow::Result;
use bus::client::Bus;
use bus::wire::{MAX, P50, P99, P999, Status};
use std::path::Path;

/// Why the resource checks are missing from an attached soak's report.
pub const RESOURCES_SKIPPED: &str = "RSS and open-file checks skipped for the node, the controller and any gateway: \
     the soak attached to them and did not start them";
/// Why the watchdog check is missing from an attached soak's report.
pub const WATCHDOG_SKIPPED: &str =
    "watchdog check skipped: it kills the controller, and an attached soak's controller is not its own";

/// Opens the running rig on `instance` (exit 3 when no node serves it), and its tick (ns) from
/// its first status.
pub async fn attach(instance: &str, dir: &Path) -> Result<(Rig, u64)> {
    let bus = match Bus::open(instance) {
        Ok(b) => b,
        Err(e) if matches!(e, bus::BusError::NoNode { .. }) => {
            return Err(NoSimulator(format!("--attach {instance}: {e}")).into());
        }
        Err(e) => return Err(anyhow::anyhow!("--attach {instance}: {e}")),
    };
    bus.ticks().map_err(|e| anyhow::anyhow!("--attach {instance}: {e}"))?;
    bus.hmi().map_err(|e| anyhow::anyhow!("--attach {instance}: {e}"))?;
    let status = bus.status(16).map_err(|e| anyhow::anyhow!("--attach {instance}: {e}"))?;
    let t0 = std::time::Instant::now();
    let tick_ns = loop {
        if let Some(s) = status.try_recv()? {
            break s.tick_ns;
        }
        anyhow::ensure!(
            t0.elapsed() < std::time::Duration::from_secs(10),
            "--attach {instance}: the node published no status in 10 s"
        );
        tokio::time::sleep(std::time::Duration::from_millis(20)).await;
    };
    anyhow::ensure!(tick_ns > 0, "--attach {instance}: the node's status has no tick");
    drop(status);
    let plan = Plan {
        instance: instance.to_string(),
        dir: dir.to_path_buf(),
        controller: ControllerArg::None,
        hmi: procs::sibling("scraper-hmi")?,
        modbus_port: None,
        attached: true,
    };
    Ok((Rig { plan, node: None, controller: None, gateway: None, bus }, tick_ns))
}

/// The node's figures as its JSON exit report has them, from its last status instead (an
/// attached soak has no exit report): over the node's whole life, not only the soak's window.
pub fn status_report(s: &Status) -> serde_json::Value {
    let h = &s.health;
    let stats = |a: &[u64; 4]| serde_json::json!({"p50_ns": a[P50], "p99_ns": a[P99], "p999_ns": a[P999], "max_ns": a[MAX]});
    serde_json::json!({
        "source": "the node's last status (its whole life, not only the soak's window)",
        "ticks": h.ticks,
        "misses": h.misses,
        "longest_miss_run": h.longest_miss_run,
        "overruns": h.overruns,
        "lateness": stats(&h.lateness_ns),
        "compute": stats(&h.compute_ns),
        "cycle": stats(&h.cycle_ns),
        "rt": {"fifo": if h.fifo_granted == 1 { "granted" } else { "refused" }},
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_report_has_the_exit_reports_shape() {
        let mut s = Status::default();
        s.health.ticks = 20_000;
        s.health.misses = 3;
        s.health.lateness_ns = [10_000, 90_000, 200_000, 2_000_000];
        s.health.fifo_granted = 1;
        let r = status_report(&s);
        assert_eq!(r["ticks"], 20_000);
        assert_eq!(r["misses"], 3);
        assert_eq!(r["lateness"]["p99_ns"], 90_000);
        assert_eq!(r["rt"]["fifo"], "granted");
    }
}
