//! Stalls: wake-up gaps of more than [`STALL_NS`] beyond one period, of the node's loop (from
//! the publication times of its samples) or of the same-window bare loop ([`super::bare`]), each
//! set against what the other loop did at the same moment.

use super::bare::{GAP_NOTE_NS, Gap};
use super::markdown::figure;
use super::report::HealthPoint;
use serde::Serialize;

/// A gap longer than this beyond one period is a named stall, ns.
pub const STALL_NS: u64 = 10_000_000;
/// Slack when matching the two loops' gaps in time, ns (their clocks are the same
/// CLOCK_MONOTONIC; the slack covers a period of either).
const MATCH_SLACK_NS: u64 = 2_000_000;

/// One named stall.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stall {
    /// Start, seconds into the soak.
    pub t_s: f64,
    /// The node's longest gap beyond its period in that window (0 when it kept time), ms.
    pub node_ms: f64,
    /// The bare loop's likewise, ms; `None` when there was no bare loop.
    pub bare_ms: Option<f64>,
    /// Both loops stalled for more than [`STALL_NS`] at the same moment.
    pub both: bool,
    /// Steal time on [the node's cpu, the bare loop's cpu] in the health-snapshot interval the
    /// stall began in, ms (a vCPU the host descheduled).
    pub steal_ms: Option<[f64; 2]>,
}

fn end(g: &Gap, period_ns: u64) -> u64 {
    g.from_ns + period_ns + g.beyond_ns
}

/// The longest gap of `gaps` overlapping `g` (with slack), ns beyond a period; 0 if none.
fn overlapping(g: &Gap, gaps: &[Gap], period_ns: u64) -> u64 {
    let (a, b) = (g.from_ns.saturating_sub(MATCH_SLACK_NS), end(g, period_ns) + MATCH_SLACK_NS);
    gaps.iter().filter(|x| x.from_ns < b && end(x, period_ns) > a).map(|x| x.beyond_ns).max().unwrap_or(0)
}

/// Every stall of either loop, in time order; `t0_ns` is the soak's start (CLOCK_MONOTONIC);
/// `bare` is `None` without a bare loop.
pub fn named(node: &[Gap], bare: Option<&[Gap]>, period_ns: u64, t0_ns: u64) -> Vec<Stall> {
    let ms = |ns: u64| ns as f64 / 1e6;
    let t_s = |g: &Gap| g.from_ns.saturating_sub(t0_ns) as f64 / 1e9;
    let mut out = Vec::new();
    for g in node.iter().filter(|g| g.beyond_ns > STALL_NS) {
        let b = bare.map(|b| overlapping(g, b, period_ns));
        out.push(Stall {
            t_s: t_s(g),
            node_ms: ms(g.beyond_ns),
            bare_ms: b.map(ms),
            both: b.is_some_and(|b| b > STALL_NS),
            steal_ms: None,
        });
    }
    for g in bare.unwrap_or(&[]).iter().filter(|g| g.beyond_ns > STALL_NS) {
        let n = overlapping(g, node, period_ns);
        // Matched already from the node's side.
        if n <= STALL_NS {
            out.push(Stall {
                t_s: t_s(g),
                node_ms: ms(n),
                bare_ms: Some(ms(g.beyond_ns)),
                both: false,
                steal_ms: None,
            });
        }
    }
    out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    out
}

/// Each stall's steal time, from the health snapshots either side of its start.
pub fn add_steal(stalls: &mut [Stall], health: &[HealthPoint]) {
    for s in stalls {
        let i = health.partition_point(|h| h.t_s <= s.t_s);
        if i == 0 || i >= health.len() {
            continue;
        }
        if let (Some(a), Some(b)) = (health[i - 1].steal_ms, health[i].steal_ms) {
            s.steal_ms = Some([b[0] - a[0], b[1] - a[1]]);
        }
    }
}

/// report.md's section on stalls.
pub fn markdown(stalls: &[Stall], bare: bool) -> String {
    let mut s = format!(
        "\n## Stalls (a wake-up more than {} late beyond one tick)\n\n",
        figure(STALL_NS as f64 / 1e6, "ms")
    );
    if stalls.is_empty() {
        s += "None, of the node's loop or the bare loop.\n";
        return s;
    }
    s += "| t [s] | node's loop | bare loop | both stalled | steal in that snapshot interval (node's cpu / bare loop's) |\n|---|---|---|---|---|\n";
    for x in stalls {
        s += &format!(
            "| {:.1} | {} | {} | {} | {} |\n",
            x.t_s,
            gap(x.node_ms),
            x.bare_ms.map_or("not run".into(), gap),
            if !bare {
                "n/a"
            } else if x.both {
                "yes: the machine"
            } else {
                "no"
            },
            x.steal_ms.map_or("n/a".into(), |s| format!("{} / {}", figure(s[0], "ms"), figure(s[1], "ms")))
        );
    }
    s
}

/// A gap for report.md; gaps under [`GAP_NOTE_NS`] are not noted: "kept time".
fn gap(ms: f64) -> String {
    if ms == 0.0 {
        format!("kept time (< {})", figure(GAP_NOTE_NS as f64 / 1e6, "ms"))
    } else {
        figure(ms, "ms")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000;

    #[test]
    fn stalls_are_matched_across_the_two_loops() {
        let t0 = 1_000 * P;
        // The node stalls 30 ms at 2 s and 12 ms at 5 s; the bare loop 25 ms at 2 s (a little
        // earlier) and 40 ms at 8 s; a 3 ms node gap at 8 s is no stall of its own.
        let node = [
            Gap { from_ns: t0 + 2_000 * P, beyond_ns: 30 * P },
            Gap { from_ns: t0 + 5_000 * P, beyond_ns: 12 * P },
            Gap { from_ns: t0 + 8_010 * P, beyond_ns: 3 * P },
        ];
        let bare = [
            Gap { from_ns: t0 + 1_999 * P, beyond_ns: 25 * P },
            Gap { from_ns: t0 + 8_000 * P, beyond_ns: 40 * P },
        ];
        let s = named(&node, Some(&bare), P, t0);
        assert_eq!(s.len(), 3, "{s:?}");
        assert_eq!((s[0].t_s, s[0].node_ms, s[0].bare_ms, s[0].both), (2.0, 30.0, Some(25.0), true));
        assert_eq!((s[1].t_s, s[1].node_ms, s[1].bare_ms, s[1].both), (5.0, 12.0, Some(0.0), false));
        assert_eq!((s[2].t_s, s[2].node_ms, s[2].bare_ms, s[2].both), (8.0, 3.0, Some(40.0), false));
        let md = markdown(&s, true);
        assert!(md.contains("| 2.0 | 30.0 ms | 25.0 ms | yes: the machine | n/a |"), "{md}");
        assert!(md.contains("| 5.0 | 12.0 ms | kept time (< 1.0 ms) | no | n/a |"), "{md}");
    }

    #[test]
    fn a_stall_gets_the_steal_time_of_its_snapshot_interval() {
        let point = |t_s: f64, steal: [f64; 2]| HealthPoint {
            t_s,
            tick: 0,
            lateness_ns: [0; 4],
            compute_ns: [0; 4],
            cycle_ns: [0; 4],
            misses: 0,
            bare: None,
            steal_ms: Some(steal),
        };
        let health = [point(1.0, [10.0, 0.0]), point(2.0, [110.0, 10.0]), point(3.0, [110.0, 10.0])];
        let mut s = named(&[Gap { from_ns: 1_500 * P, beyond_ns: 100 * P }], None, P, 0);
        add_steal(&mut s, &health);
        assert_eq!(s[0].steal_ms, Some([100.0, 10.0]));
        // Before the first snapshot or after the last: not known.
        let mut late = named(&[Gap { from_ns: 3_500 * P, beyond_ns: 100 * P }], None, P, 0);
        add_steal(&mut late, &health);
        assert_eq!(late[0].steal_ms, None);
        assert!(markdown(&s, false).contains("| 1.5 | 100.0 ms | not run | n/a | 100.0 ms / 10.0 ms |"));
    }

    #[test]
    fn without_a_bare_loop_only_the_node_is_named() {
        let node = [Gap { from_ns: 0, beyond_ns: 11 * P }];
        let s = named(&node, None, P, 0);
        assert_eq!(s, vec![Stall { t_s: 0.0, node_ms: 11.0, bare_ms: None, both: false, steal_ms: None }]);
        assert!(markdown(&[], true).contains("None"));
    }
}
