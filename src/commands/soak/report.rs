//! The soak's report: the figures, the thresholds it used, a verdict, and PNG plots. report.json
//! keeps every figure machine-precise; report.md (see [`super::markdown`]) and the summary round
//! each to a precision a person reads, with its unit.

use super::bare::{BareEnd, BareHealth};
use super::baseline::Baseline;
use super::markdown::figure;
use super::plots;
use super::stalls::{self, Stall};
use super::watch::{Seen, SeenTrip};
use super::{ControllerArg, SoakArgs};
use anyhow::{Context, Result};
use bus::wire::Status;
use serde::Serialize;
use std::path::Path;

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
    /// The same-window bare loop's cumulative figures at the same moment.
    pub bare: Option<BareHealth>,
    /// Steal time since the soak's start on [the node's cpu, the bare loop's cpu], ms.
    pub steal_ms: Option<[f64; 2]>,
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
            bare: None,
            steal_ms: None,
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
    /// Attached to a rig the soak did not start (`--attach`).
    pub attached: bool,
    /// Seconds into the soak at which Ctrl-C (or SIGTERM) ended it; the verdict is then for
    /// the part that ran.
    pub cut_short_at_s: Option<f64>,
    /// What cut it short: `Ctrl-C (SIGINT)` or `SIGTERM`.
    pub cut_short_by: Option<&'static str>,
    /// Checks not made, and why.
    pub skipped: Vec<String>,
    /// Health snapshot interval, s.
    pub health_every_s: f64,
    /// The bare loop's whole-window figures (run beside the node for the whole soak).
    pub baseline: Option<Baseline>,
    /// Where the bare loop ran: its CPU and SCHED_FIFO priority (none = SCHED_OTHER).
    pub baseline_cpu: Option<usize>,
    pub baseline_fifo_priority: Option<i32>,
    pub baseline_longest_miss_run: u64,
    /// Wake-up gaps of more than 10 ms beyond a tick, of either loop.
    pub stalls: Vec<Stall>,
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
    /// With `--detector`: the detector's live figures ([`super::detector`]).
    pub detector: Option<super::detector::LiveFigures>,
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
            attached: args.attach.is_some(),
            cut_short_at_s: None,
            cut_short_by: None,
            skipped: vec![],
            health_every_s: super::health_every(duration_ns).as_secs_f64(),
            baseline: None,
            baseline_cpu: None,
            baseline_fifo_priority: None,
            baseline_longest_miss_run: 0,
            stalls: vec![],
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
            detector: None,
            checks: vec![],
            node_report: serde_json::Value::Null,
        }
    }

    /// Closes the books: sample counts, resource growth and loop timing become checks.
    pub fn finish(&mut self, seen: &Seen, node_stdout: String, bare: Option<BareEnd>, t0_ns: u64) {
        self.stalls = stalls::named(&seen.node_gaps, bare.as_ref().map(|b| &b.gaps[..]), self.tick_ns, t0_ns);
        if let Some(b) = bare {
            self.baseline = Some(b.summary);
            self.baseline_cpu = b.cpu;
            self.baseline_fifo_priority = b.fifo_priority;
            self.baseline_longest_miss_run = b.longest_miss_run;
        }
        self.samples_received = seen.samples;
        self.samples_expected = seen.first_tick.map_or(0, |f| seen.last_tick - f + 1);
        self.sample_gaps = seen.gaps;
        self.statuses_received = seen.statuses;
        self.first_sample_tick = seen.first_tick;
        self.last_sample_tick = seen.last_tick;
        self.per_second_received = seen.per_second.clone();
        self.trips = seen.trips.clone();
        self.health = seen.health.clone();
        stalls::add_steal(&mut self.stalls, &self.health);
        self.node_report = match (&seen.status, self.attached) {
            (Some(s), true) => super::attach::status_report(s),
            _ => serde_json::from_str(node_stdout.trim()).unwrap_or(serde_json::Value::Null),
        };
        let lost = self.samples_expected.saturating_sub(self.samples_received);
        let lost_ok = lost == 0 && self.sample_gaps == 0 && self.samples_received > 0 && seen.error.is_none();
        let mut c =
            Check::new("samples lost by a subscriber that keeps up", lost as f64, 0.0, "samples", lost_ok, 0);
        if let Some(e) = &seen.error {
            c.note = Some(e.clone());
        }
        self.checks.push(c);
        self.resource_checks();
        self.timing_checks();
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

    /// Ctrl-C or SIGTERM ended the soak `elapsed` into it.
    pub(super) fn cut_short(&mut self, elapsed: std::time::Duration, by: &'static str) {
        self.cut_short_at_s = Some(elapsed.as_secs_f64());
        self.cut_short_by = Some(by);
    }

    /// `PASS` or `FAIL`, with `(cut short …)` after a Ctrl-C.
    pub fn verdict(&self) -> String {
        let v = if self.passed() { "PASS" } else { "FAIL" };
        match self.cut_short_at_s {
            Some(t) => {
                format!("{v} (cut short at {} of {})", figure(t.floor(), "s"), figure(self.duration_s, "s"))
            }
            None => v.into(),
        }
    }

    pub fn json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        v["verdict"] = self.verdict().into();
        v
    }

    pub fn summary(&self) -> String {
        format!(
            "soak {}: {}, controller {}, faults injected {}, trips {}, samples {}/{}, verdict {}",
            self.instance,
            figure(self.duration_s, "s"),
            if self.attached { "attached".to_string() } else { format!("{:?}", self.controller) },
            self.injections.len(),
            self.trips.len(),
            self.samples_received,
            self.samples_expected,
            self.verdict()
        )
    }

    /// report.json, report.md and the plots.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::write(dir.join("report.json"), serde_json::to_string_pretty(&self.json())? + "\n")
            .with_context(|| format!("cannot write {}", dir.display()))?;
        plots::samples(self, &dir.join("samples.png"))?;
        plots::health(self, &dir.join("loop-health.png"))?;
        plots::misses(self, &dir.join("misses.png"))?;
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
            attach: None,
            progress_every: "60s".into(),
            detector: None,
        };
        Report::new(&args, "t", 20_000_000_000, 100_000_000, tick_ns)
    }
}
