//! The soak's resource checks: RSS and open-file growth after warm-up of the processes it
//! started (an attached soak started none, and says so).

use super::report::{Check, Report, ResourcePoint};

/// How long a restarted controller is given to start up before its resources are judged (s).
const CONTROLLER_SETTLE_S: f64 = 5.0;
/// RSS growth allowed after warm-up (KiB).
pub const RSS_GROWTH_LIMIT_KIB: u64 = 1024;

impl Report {
    pub(super) fn resource_checks(&mut self) {
        if self.attached {
            self.skipped.push(super::attach::RESOURCES_SKIPPED.into());
            self.skipped.push(super::attach::WATCHDOG_SKIPPED.into());
        }
        let warm_up = (0.2 * self.duration_s).max(10.0);
        let own = if self.attached { &[][..] } else { &["node", "controller", "gateway"][..] };
        for &process in own {
            let pts: Vec<&ResourcePoint> = self.resources.iter().filter(|r| r.process == process).collect();
            // The controller is restarted by the watchdog check: judge its last life only, once
            // it has started up (a Python controller is still importing and connecting for a
            // second or more after its start; its first descriptors are not growth).
            let pts: Vec<&ResourcePoint> = match process {
                "controller" => {
                    let restart = self.checks.iter().any(|c| c.name.starts_with("watchdog"));
                    let from = if restart { 0.7 * self.duration_s + CONTROLLER_SETTLE_S } else { 0.0 };
                    pts.into_iter().filter(|p| p.t_s >= from).collect()
                }
                _ => pts,
            };
            let base = pts.iter().find(|p| p.t_s >= warm_up).or(pts.first()).copied();
            if let (Some(b), Some(e)) = (base, pts.last()) {
                let growth = e.rss_kib.saturating_sub(b.rss_kib);
                self.checks.push(Check::new(
                    &format!("{process} RSS growth after warm-up"),
                    growth as f64,
                    RSS_GROWTH_LIMIT_KIB as f64,
                    "KiB",
                    growth < RSS_GROWTH_LIMIT_KIB,
                    0,
                ));
                let fd = e.fds as f64 - b.fds as f64;
                self.checks.push(Check::new(
                    &format!("{process} open-file growth"),
                    fd,
                    0.0,
                    "fds",
                    fd <= 0.0,
                    0,
                ));
            }
        }
    }
}
