//! The soak's report: the figures, the thresholds it used, a verdict, and PNG plots. report.json
//! keeps every figure machine-precise; report.md (see [`super::markdown`]) and the summary round
//! each to a precision a person reads, with its unit.

use super::baseline::Baseline;
use super::markdown::figure;
use super::plots;
use super::watch::{Seen, SeenTrip};
use super::{ControllerArg, SoakArgs};
use anyhow::{Context, Result};
use bus::wire::Status;
use serde::Serialize;
use std::path::Path;

/// How long a restarted controller is given to start up before its resources are judged (s).
const CONTROLLER_SETTLE_S: f64 = 5.0;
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

    pub(super) fn reported(name: &str, value: f64, limit: f64, unit: &'static str, note: String) -> Self {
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
        for process in ["node", "controller", "gateway"] {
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
