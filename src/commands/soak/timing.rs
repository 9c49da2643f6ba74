//! The soak's loop-timing checks: deadline misses and lateness p99 of the node, failed only with
//! SCHED_FIFO at 1 kHz on a machine whose bare loop, run beside the node in the same window,
//! meets them with half of each budget to spare; reported otherwise, with the reason.

use super::report::{Check, Report};

/// With FIFO at 1 kHz: misses allowed, and the p99 lateness limit.
pub const MISS_LIMIT: f64 = 0.001;
pub const P99_LIMIT_NS: u64 = 50_000;
/// Fewest wake-ups of the bare loop whose figures can judge the node's (10 s at 1 kHz): a
/// soak cut short after a second or two has too few for its p99 and miss ratio to mean much.
pub const MIN_BARE_WAKEUPS: u64 = 10_000;
/// The share of each limit the bare loop may use for the node to be judged against it. The
/// node's loop wakes on a core it shares with the controller, the fault injector and the soak
/// itself, which the bare loop does not: a machine whose empty loop already sits at the limit
/// (a CI run saw 48.5 µs against 50) leaves the node no room, and failing it there would
/// measure the VM, not the node.
pub const MACHINE_SHARE: f64 = 0.5;

impl Report {
    /// Misses and p99 lateness, failed only with FIFO granted at 1 kHz on a machine whose bare
    /// loop can meet them (the baseline measured in this run).
    pub(super) fn timing_checks(&mut self) {
        let n = &self.node_report;
        let ticks = n["ticks"].as_f64().unwrap_or(0.0);
        let misses = n["misses"].as_f64().unwrap_or(f64::NAN);
        let p99 = n["lateness"]["p99_ns"].as_f64().unwrap_or(f64::NAN);
        let fifo = n["rt"]["fifo"] == "granted";
        let miss_ratio = if ticks > 0.0 { misses / (ticks + misses) } else { f64::NAN };
        let base = self.baseline;
        let long_enough = base.is_some_and(|b| b.ticks >= MIN_BARE_WAKEUPS);
        let machine_ok = base.is_some_and(|b| {
            b.p99_ns as f64 <= MACHINE_SHARE * P99_LIMIT_NS as f64
                && (b.misses as f64 / b.ticks as f64) <= MACHINE_SHARE * MISS_LIMIT
        });
        let applies = fifo && self.tick_ns == 1_000_000 && long_enough && machine_ok;
        let why = if !fifo {
            "SCHED_FIFO was refused".to_string()
        } else if self.tick_ns != 1_000_000 {
            "the tick is not 1 ms".to_string()
        } else if !long_enough {
            format!(
                "the bare loop beside the node ran {} wake-ups only, fewer than the {MIN_BARE_WAKEUPS} that can judge it",
                base.map_or(0, |b| b.ticks)
            )
        } else if let Some(b) = base.filter(|_| !machine_ok) {
            format!(
                "the bare clock_nanosleep loop beside the node, in the same window, already has p99 {:.1} µs and {} misses in {}, more than half of each limit",
                b.p99_ns as f64 / 1e3,
                b.misses,
                b.ticks
            )
        } else {
            String::new()
        };
        for (name, value, limit, unit) in [
            ("deadline misses", miss_ratio * 100.0, MISS_LIMIT * 100.0, "%"),
            ("lateness p99", p99 / 1e3, P99_LIMIT_NS as f64 / 1e3, "µs"),
        ] {
            self.checks.push(if applies {
                Check::new(name, value, limit, unit, value <= limit, 0)
            } else {
                Check::reported(name, value, limit, unit, why.clone())
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::soak::baseline::Baseline;
    use crate::commands::soak::report::tests_support;

    fn judged(bare_ticks: u64) -> Vec<&'static str> {
        judged_beside(bare_ticks, 20_000, 0)
    }

    fn judged_beside(bare_ticks: u64, bare_p99_ns: u64, bare_misses: u64) -> Vec<&'static str> {
        let mut r = tests_support::report(1_000_000);
        r.node_report = serde_json::json!({"ticks": 20_000, "misses": 0, "lateness": {"p99_ns": 100_000},
            "rt": {"fifo": "granted"}});
        r.baseline = Some(Baseline {
            ticks: bare_ticks,
            fifo_granted: true,
            p50_ns: 10_000,
            p99_ns: bare_p99_ns,
            p99_9_ns: 40_000,
            max_ns: 50_000,
            misses: bare_misses,
        });
        r.timing_checks();
        r.checks.iter().map(|c| c.verdict).collect()
    }

    #[test]
    fn a_bare_loop_that_meets_the_limits_judges_the_node_once_it_has_run_long_enough() {
        assert_eq!(judged(MIN_BARE_WAKEUPS), ["pass", "FAIL"]);
        assert_eq!(judged(2_000), ["reported", "reported"]);
    }

    #[test]
    fn a_bare_loop_near_the_limits_leaves_the_node_reported_not_failed() {
        // The CI run that failed: the bare loop at 48.5 µs, the node at 86.8 µs.
        assert_eq!(judged_beside(MIN_BARE_WAKEUPS, 48_500, 0), ["reported", "reported"]);
        // Misses: 0.1 % allows 10 in 10 000; half of it, 5.
        assert_eq!(judged_beside(MIN_BARE_WAKEUPS, 20_000, 6), ["reported", "reported"]);
        assert_eq!(judged_beside(MIN_BARE_WAKEUPS, 25_000, 5), ["pass", "FAIL"]);
    }
}
