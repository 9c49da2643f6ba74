//! report.md's same-window comparison: the bare loop's figures over the whole soak, the node's
//! and the bare loop's side by side at the health snapshots, and the named stalls.

use super::markdown::figure;
use super::report::{HealthPoint, Report};
use super::stalls;
use bus::wire::{P50, P99};

/// Most snapshot rows in report.md (report.json has every snapshot).
const ROWS: usize = 20;

impl Report {
    /// The bare loop's figures over the whole window.
    pub(super) fn baseline_markdown(&self) -> String {
        let Some(b) = &self.baseline else {
            return "\nNo bare loop ran beside the node.\n".into();
        };
        format!(
            "\nBaseline, a bare clock_nanosleep loop beside the node for the whole soak ({}, {}): lateness p50 {}, p99 {}, p99.9 {}, max {}; {} wake-ups, {} deadlines missed, longest run {}.\n",
            self.baseline_cpu
                .map_or("on the node's core (there is no other)".into(), |c| format!("on cpu {c}")),
            match (self.baseline_fifo_priority, b.fifo_granted) {
                (Some(p), true) => format!("SCHED_FIFO {p} as the node"),
                (Some(p), false) => format!("SCHED_FIFO {p} refused"),
                (None, _) => "SCHED_OTHER as the node".into(),
            },
            figure(b.p50_ns as f64 / 1e3, "µs"),
            figure(b.p99_ns as f64 / 1e3, "µs"),
            figure(b.p99_9_ns as f64 / 1e3, "µs"),
            figure(b.max_ns as f64 / 1e3, "µs"),
            b.ticks,
            b.misses,
            self.baseline_longest_miss_run
        )
    }

    /// Node and bare loop at the snapshots (at most [`ROWS`], evenly spread), and the stalls.
    pub(super) fn window_markdown(&self) -> String {
        let mut s = format!(
            "\n## Node and bare loop in the same window\n\nCumulative lateness percentiles at the health snapshots (every {}), and the deadlines each loop missed since the row before.\n\n| t [s] | node p50 | bare p50 | node p99 | bare p99 | node misses | bare misses |\n|---|---|---|---|---|---|---|\n",
            figure(self.health_every_s, "s")
        );
        let us = |ns: u64| figure(ns as f64 / 1e3, "µs");
        let step = self.health.len().div_ceil(ROWS).max(1);
        // Misses since the first snapshot (an attached node counts its whole life).
        let mut prev: Option<&HealthPoint> = self.health.first();
        for (i, h) in self.health.iter().enumerate() {
            let last = i + 1 == self.health.len();
            if i % step != 0 && !last {
                continue;
            }
            let b = h.bare.unwrap_or_default();
            let (pn, pb) = prev.map_or((0, 0), |p| (p.misses, p.bare.map_or(0, |b| b.misses)));
            s += &format!(
                "| {:.0} | {} | {} | {} | {} | {} | {} |\n",
                h.t_s,
                us(h.lateness_ns[P50]),
                h.bare.map_or("n/a".into(), |_| us(b.lateness_ns[P50])),
                us(h.lateness_ns[P99]),
                h.bare.map_or("n/a".into(), |_| us(b.lateness_ns[P99])),
                h.misses.saturating_sub(pn),
                h.bare.map_or("n/a".into(), |_| b.misses.saturating_sub(pb).to_string()),
            );
            prev = Some(h);
        }
        s + &stalls::markdown(&self.stalls, self.baseline.is_some())
    }
}

#[cfg(test)]
mod tests {
    use crate::commands::soak::bare::BareHealth;
    use crate::commands::soak::report::{HealthPoint, tests_support};

    #[test]
    fn the_window_table_sets_node_and_bare_loop_side_by_side() {
        let mut r = tests_support::report(1_000_000);
        for t in 0..3u64 {
            r.health.push(HealthPoint {
                t_s: t as f64,
                tick: t * 1000,
                lateness_ns: [50_000, 250_000, 0, 0],
                compute_ns: [0; 4],
                cycle_ns: [0; 4],
                misses: 10 * t,
                bare: Some(BareHealth { ticks: t * 1000, lateness_ns: [40_000, 160_000, 0, 0], misses: t }),
                steal_ms: Some([10.0 * t as f64, 0.0]),
            });
        }
        let md = r.window_markdown();
        assert!(md.contains("| 2 | 50.0 µs | 40.0 µs | 250.0 µs | 160.0 µs | 10 | 1 |"), "{md}");
        assert!(md.contains("every 1 s"), "{md}");
        assert!(r.baseline_markdown().contains("No bare loop"));
    }
}
