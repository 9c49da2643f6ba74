//! The soak's report: the figures, the thresholds it used, a verdict, and PNG plots. report.json
//! keeps every figure machine-precise; report.md and the summary round each to a precision a
//! person reads, with its unit.

use super::baseline::Baseline;
use super::plots;
use super::watch::{Seen, SeenTrip};
use super::{ControllerArg, SoakArgs};
use anyhow::{Context, Result};
use bus::wire::Status;
use serde::Serialize;
use std::path::Path;

/// RSS growth allowed after warm-up (KiB).
pub const RSS_GROWTH_LIMIT_KIB: u64 = 1024;
/// With FIFO at 1 kHz: misses allowed, and the p99 lateness limit.
pub const MISS_LIMIT: f64 = 0.001;
pub const P99_LIMIT_NS: u64 = 50_000;

#[derive(Debug, Clone, Serialize)]
pub struct ResourcePoint {
    pub t_s: f64,
    pub process: &'static str,
    pub rss_kib: u64,
    pub fds: u64,
}

/// Loop health from the status stream (cumulative percentiles since the start).
#[derive(Debug, Clone, Serialize)]
pub struct HealthPoint {
    pub t_s: f64,
    pub tick: u64,
    pub lateness_ns: [u64; 4],
    pub compute_ns: [u64; 4],
    pub cycle_ns: [u64; 4],
    pub misses: u64,
}

impl HealthPoint {
    /// The status's loop health at wall time `t_s`; `None` before the node has measured a cycle
    /// (its percentiles are then zeros that were never measured).
    pub fn of(t_s: f64, s: &Status) -> Option<Self> {
        let h = &s.health;
        if h.cycle_ns.iter().all(|&c| c == 0) {
            return None;
        }
        Some(Self {
            t_s,
            tick: s.tick,
            lateness_ns: h.lateness_ns,
            compute_ns: h.compute_ns,
            cycle_ns: h.cycle_ns,
            misses: h.misses,
        })
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Injection {
    pub t_s: f64,
    pub id: &'static str,
    pub for_s: f64,
    pub accepted: bool,
    pub tick: Option<u64>,
    pub detail: Option<String>,
}

/// One threshold and how the run fared against it.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub name: String,
    pub value: f64,
    pub limit: f64,
    pub unit: &'static str,
    /// `pass`, `FAIL`, or `reported` (a threshold that does not apply on this machine).
    pub verdict: &'static str,
    pub note: Option<String>,
}

impl Check {
    pub fn new(name: &str, value: f64, limit: f64, unit: &'static str, passed: bool, _tick_ns: u64) -> Self {
        Self {
            name: name.into(),
            value,
            limit,
            unit,
            verdict: if passed { "pass" } else { "FAIL" },
            note: None,
        }
    }

    fn reported(name: &str, value: f64, limit: f64, unit: &'static str, note: String) -> Self {
        Self { name: name.into(), value, limit, unit, verdict: "reported", note: Some(note) }
    }
}

#[derive(Debug, Serialize)]
pub struct Report {
    pub instance: String,
    pub controller: ControllerArg,
    pub seed: u64,
    pub fault_rate: String,
    pub duration_s: f64,
    pub watchdog_ms: f64,
    pub tick_ns: u64,
    pub baseline: Option<Baseline>,
    pub samples_received: u64,
    pub samples_expected: u64,
    pub sample_gaps: u64,
    pub statuses_received: u64,
    /// The first and the last tick the subscriber received (none when it received nothing).
    pub first_sample_tick: Option<u64>,
    pub last_sample_tick: u64,
    /// Samples received per second of sim time (index = second); the first and the last second
    /// may be partial.
    pub per_second_received: Vec<u64>,
    pub resources: Vec<ResourcePoint>,
    pub health: Vec<HealthPoint>,
    pub injections: Vec<Injection>,
    pub trips: Vec<SeenTrip>,
    pub checks: Vec<Check>,
    pub node_report: serde_json::Value,
}

impl Report {
    pub fn new(args: &SoakArgs, instance: &str, duration_ns: u64, watchdog_ns: u64, tick_ns: u64) -> Self {
        Self {
            instance: instance.into(),
            controller: args.controller,
            seed: args.seed,
            fault_rate: args.fault_rate.clone(),
            duration_s: duration_ns as f64 / 1e9,
            watchdog_ms: watchdog_ns as f64 / 1e6,
            tick_ns,
            baseline: None,
            samples_received: 0,
            samples_expected: 0,
            sample_gaps: 0,
            statuses_received: 0,
            first_sample_tick: None,
            last_sample_tick: 0,
            per_second_received: vec![],
            resources: vec![],
            health: vec![],
            injections: vec![],
            trips: vec![],
            checks: vec![],
            node_report: serde_json::Value::Null,
        }
    }

    /// Closes the books: sample counts, resource growth and loop timing become checks.
    pub fn finish(&mut self, seen: &Seen, node_stdout: String) {
        self.samples_received = seen.samples;
        self.samples_expected = seen.first_tick.map_or(0, |f| seen.last_tick - f + 1);
        self.sample_gaps = seen.gaps;
        self.statuses_received = seen.statuses;
        self.first_sample_tick = seen.first_tick;
        self.last_sample_tick = seen.last_tick;
        self.per_second_received = seen.per_second.clone();
        self.trips = seen.trips.clone();
        self.node_report = serde_json::from_str(node_stdout.trim()).unwrap_or(serde_json::Value::Null);
        let lost = self.samples_expected.saturating_sub(self.samples_received);
        let lost_ok = lost == 0 && self.sample_gaps == 0 && self.samples_received > 0 && seen.error.is_none();
        let mut c =
            Check::new("samples lost by a subscriber that keeps up", lost as f64, 0.0, "samples", lost_ok, 0);
        if let Some(e) = &seen.error {
            c.note = Some(e.clone());
        }
        self.checks.push(c);
        let warm_up = (0.2 * self.duration_s).max(10.0);
        for process in ["node", "controller"] {
            let pts: Vec<&ResourcePoint> = self.resources.iter().filter(|r| r.process == process).collect();
            // The controller is restarted by the watchdog check: judge its last life only.
            let pts: Vec<&ResourcePoint> = match process {
                "controller" => {
                    let restart = self.checks.iter().any(|c| c.name.starts_with("watchdog"));
                    let from = if restart { 0.7 * self.duration_s + 1.0 } else { 0.0 };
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
        self.timing_checks();
    }

    /// Misses and p99 lateness, failed only with FIFO granted at 1 kHz on a machine whose bare
    /// loop can meet them (the baseline measured in this run).
    fn timing_checks(&mut self) {
        let n = &self.node_report;
        let ticks = n["ticks"].as_f64().unwrap_or(0.0);
        let misses = n["misses"].as_f64().unwrap_or(f64::NAN);
        let p99 = n["lateness"]["p99_ns"].as_f64().unwrap_or(f64::NAN);
        let fifo = n["rt"]["fifo"] == "granted";
        let miss_ratio = if ticks > 0.0 { misses / (ticks + misses) } else { f64::NAN };
        let base = self.baseline;
        let machine_ok = base
            .is_some_and(|b| b.p99_ns <= P99_LIMIT_NS && (b.misses as f64 / b.ticks as f64) <= MISS_LIMIT);
        let applies = fifo && self.tick_ns == 1_000_000 && machine_ok;
        let why = if !fifo {
            "SCHED_FIFO was refused".to_string()
        } else if self.tick_ns != 1_000_000 {
            "the tick is not 1 ms".to_string()
        } else if let Some(b) = base.filter(|_| !machine_ok) {
            format!(
                "the bare clock_nanosleep loop of this machine already has p99 {:.0} µs and {} misses in {}",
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

    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.verdict != "FAIL")
    }

    pub fn failures(&self) -> Vec<String> {
        self.checks
            .iter()
            .filter(|c| c.verdict == "FAIL")
            .map(|c| format!("{} = {} (limit {})", c.name, figure(c.value, c.unit), figure(c.limit, c.unit)))
            .collect()
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }

    pub fn summary(&self) -> String {
        format!(
            "soak {}: {}, controller {:?}, {} faults injected, {} trips, {}/{} samples, verdict {}",
            self.instance,
            figure(self.duration_s, "s"),
            self.controller,
            self.injections.len(),
            self.trips.len(),
            self.samples_received,
            self.samples_expected,
            if self.passed() { "PASS" } else { "FAIL" }
        )
    }

    /// report.json, report.md and the plots.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&self.json())? + "\n")
            .with_context(|| format!("cannot write {}", dir.display()))?;
        plots::samples(self, &dir.join("samples.png"))?;
        plots::health(self, &dir.join("loop-health.png"))?;
        plots::resources(self, &dir.join("resources.png"))?;
        std::fs::write(dir.join("report.md"), self.markdown())?;
        Ok(())
    }

    fn markdown(&self) -> String {
        let mut s = format!(
            "# Soak report: {}\n\n{} with controller `{:?}`, faults at `{}`, seed {}, watchdog {}.\n\n**Verdict: {}**\n\n",
            self.instance,
            figure(self.duration_s, "s"),
            self.controller,
            self.fault_rate,
            self.seed,
            figure(self.watchdog_ms, "ms"),
            if self.passed() { "PASS" } else { "FAIL" }
        );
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
        if let Some(b) = &self.baseline {
            s += &format!(
                "\nBaseline, a bare clock_nanosleep loop in this run (FIFO {}): lateness p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs, {} of {} wake-ups later than a tick.\n",
                if b.fifo_granted { "granted" } else { "refused" },
                b.p50_ns as f64 / 1e3,
                b.p99_ns as f64 / 1e3,
                b.p99_9_ns as f64 / 1e3,
                b.max_ns as f64 / 1e3,
                b.misses,
                b.ticks
            );
        }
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
        s += "\n![samples](samples.png)\n\n![loop health](loop-health.png)\n\n![resources](resources.png)\n";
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
pub(super) mod tests_support {
    use super::Report;
    use crate::commands::soak::{ControllerArg, SoakArgs};

    /// An empty report of a 20 s soak at `tick_ns`.
    pub fn report(tick_ns: u64) -> Report {
        let args = SoakArgs {
            duration: "20s".into(),
            controller: ControllerArg::Rust,
            fault_rate: "4/min".into(),
            seed: 1,
            report: "/nonexistent".into(),
            instance: None,
            watchdog: "100ms".into(),
            json: false,
        };
        Report::new(&args, "t", 20_000_000_000, 100_000_000, tick_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
