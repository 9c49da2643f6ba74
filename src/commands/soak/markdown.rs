//! report.md: the soak's report for a person, every figure rounded to a sensible precision with
//! its unit (report.json keeps them machine-precise).

use super::report::Report;

impl Report {
    pub(super) fn markdown(&self) -> String {
        let mut s = format!(
            "# Soak report: {}\n\n{} with controller {}, faults at `{}`, seed {}, watchdog {}.\n\n**Verdict: {}**\n\n",
            self.instance,
            figure(self.duration_s, "s"),
            if self.attached {
                "and node already running (attached: the soak started neither)".to_string()
            } else {
                format!("`{:?}`", self.controller)
            },
            self.fault_rate,
            self.seed,
            if self.attached { "the node's own".to_string() } else { figure(self.watchdog_ms, "ms") },
            self.verdict()
        );
        if let Some(t) = self.cut_short_at_s {
            s += &format!(
                "Cut short by {} at {t:.1} s of {}: the verdict is for the part that ran.\n\n",
                self.cut_short_by.unwrap_or("a signal"),
                figure(self.duration_s, "s")
            );
        }
        s += "| check | value | limit | verdict |\n|---|---|---|---|\n";
        for c in &self.checks {
            s += &format!(
                "| {} | {} | {} | {}{} |\n",
                c.name,
                figure(c.value, c.unit),
                figure(c.limit, c.unit),
                c.verdict,
                c.note.as_ref().map_or(String::new(), |n| format!(" ({n})"))
            );
        }
        for why in &self.skipped {
            s += &format!("\nNot checked: {why}.\n");
        }
        s += &self.baseline_markdown();
        let n = &self.node_report;
        let num = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
        let us = |v: &serde_json::Value| figure(num(v) / 1e3, "µs");
        s += &format!(
            "\nNode: {} ticks, lateness p50 {}, p99 {}, max {}; compute p99 {}; misses {}, longest run {}; CPU {}.\n",
            figure(num(&n["ticks"]), ""),
            us(&n["lateness"]["p50_ns"]),
            us(&n["lateness"]["p99_ns"]),
            us(&n["lateness"]["max_ns"]),
            us(&n["compute"]["p99_ns"]),
            figure(num(&n["misses"]), ""),
            figure(num(&n["longest_miss_run"]), ""),
            figure(num(&n["cpu_percent"]), "%")
        );
        s += &format!(
            "\nSamples: {} received of {} expected, {} lost in gaps.\n",
            self.samples_received, self.samples_expected, self.sample_gaps
        );
        s += &self.window_markdown();
        s += "\n## Faults injected\n\n| t [s] | fault | for [s] | verdict |\n|---|---|---|---|\n";
        for i in &self.injections {
            s += &format!(
                "| {:.1} | {} | {:.1} | {} |\n",
                i.t_s,
                i.id,
                i.for_s,
                if i.accepted {
                    format!("accepted at tick {}", i.tick.unwrap_or(0))
                } else {
                    format!("refused: {}", i.detail.clone().unwrap_or_default())
                }
            );
        }
        s += "\n## Trips (the plant's response)\n\n| tick | drive | cause | value |\n|---|---|---|---|\n";
        for t in &self.trips {
            s += &format!("| {} | {} | {} | {:.4} |\n", t.tick, t.drive, t.kind, t.value);
        }
        s += "\n![samples](samples.png)\n\n![loop health](loop-health.png)\n\n![misses](misses.png)\n\n![resources](resources.png)\n";
        s
    }
}

/// A figure for a person: counts (ticks, samples, fds, KiB, none) as integers, ms and µs to 0.1,
/// % to 0.001 below 1 % (the miss limit is 0.1 %) and to 0.1 above, seconds to 0.1 unless
/// whole; never a NaN (`n/a`) or an `inf` (`never`).
pub fn figure(v: f64, unit: &str) -> String {
    if v.is_nan() {
        return "n/a".into();
    }
    if v.is_infinite() {
        return "never".into();
    }
    let n = match unit {
        "ms" | "µs" => format!("{v:.1}"),
        "%" if v.abs() < 1.0 => format!("{v:.3}"),
        "%" => format!("{v:.1}"),
        "s" if v.fract() != 0.0 => format!("{v:.1}"),
        _ => format!("{v:.0}"),
    };
    match unit {
        "" => n,
        "%" => format!("{n} %"),
        u => format!("{n} {u}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::soak::report::{Check, tests_support};

    #[test]
    fn figures_have_a_precision_and_a_unit() {
        assert_eq!(figure(7.475618776519972, "%"), "7.5 %");
        assert_eq!(figure(0.0699, "%"), "0.070 %");
        assert_eq!(figure(0.0, "ticks"), "0 ticks");
        assert_eq!(figure(98.0, "ms"), "98.0 ms");
        assert_eq!(figure(137.343, "µs"), "137.3 µs");
        assert_eq!(figure(1024.0, "KiB"), "1024 KiB");
        assert_eq!(figure(20.0, "s"), "20 s");
        assert_eq!(figure(f64::INFINITY, "ticks"), "never");
        assert_eq!(figure(f64::NAN, "µs"), "n/a");
    }

    #[test]
    fn the_markdown_has_no_raw_floats_and_the_json_keeps_them() {
        let mut r = tests_support::report(1_000_000);
        r.node_report = serde_json::json!({"ticks": 20039, "misses": 14, "longest_miss_run": 2,
            "cpu_percent": 7.475618776519972, "lateness": {"p50_ns": 35391, "p99_ns": 137343, "max_ns": 2559999},
            "compute": {"p99_ns": 53151}});
        r.checks.push(Check::new("e-stop effective", 0.0, 1.0, "ticks", true, 0));
        r.checks.push(Check::reported("deadline misses", 0.06986, 0.1, "%", "no FIFO".into()));
        let md = r.markdown();
        assert!(md.contains("| e-stop effective | 0 ticks | 1 ticks | pass |"), "{md}");
        assert!(md.contains("| deadline misses | 0.070 % | 0.100 % | reported (no FIFO) |"), "{md}");
        assert!(
            md.contains("lateness p50 35.4 µs, p99 137.3 µs, max 2560.0 µs; compute p99 53.2 µs"),
            "{md}"
        );
        assert!(md.contains("misses 14, longest run 2; CPU 7.5 %."), "{md}");
        assert!(md.contains("20 s with controller `Rust`") && md.contains("watchdog 100.0 ms"), "{md}");
        assert!(!md.contains("7.4756") && !md.contains("0.000 ticks"), "{md}");
        assert_eq!(r.json()["node_report"]["cpu_percent"], 7.475618776519972);
    }
}
