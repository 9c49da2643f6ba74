//! The soak's report: the figures, the thresholds it used, a verdict, and PNG plots.

use super::baseline::Baseline;
use super::watch::{Seen, SeenTrip};
use super::{ControllerArg, SoakArgs};
use anyhow::{Context, Result};
use bus::wire::{P50, P99, Status};
use plotters::prelude::*;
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
    pub fn of(t_s: f64, s: &Status) -> Self {
        let h = &s.health;
        Self {
            t_s,
            tick: s.tick,
            lateness_ns: h.lateness_ns,
            compute_ns: h.compute_ns,
            cycle_ns: h.cycle_ns,
            misses: h.misses,
        }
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
            .map(|c| format!("{} = {} {} (limit {})", c.name, c.value, c.unit, c.limit))
            .collect()
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }

    pub fn summary(&self) -> String {
        format!(
            "soak {}: {} s, controller {:?}, {} faults injected, {} trips, {}/{} samples, verdict {}",
            self.instance,
            self.duration_s,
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
        self.plot_samples(&dir.join("samples.png"))?;
        self.plot_health(&dir.join("loop-health.png"))?;
        self.plot_resources(&dir.join("resources.png"))?;
        std::fs::write(dir.join("report.md"), self.markdown())?;
        Ok(())
    }

    fn markdown(&self) -> String {
        let mut s = format!(
            "# Soak report: {}\n\n{} s with controller `{:?}`, faults at `{}`, seed {}, watchdog {} ms.\n\n**Verdict: {}**\n\n",
            self.instance,
            self.duration_s,
            self.controller,
            self.fault_rate,
            self.seed,
            self.watchdog_ms,
            if self.passed() { "PASS" } else { "FAIL" }
        );
        s += "| check | value | limit | verdict |\n|---|---|---|---|\n";
        for c in &self.checks {
            s += &format!(
                "| {} | {:.3} {} | {} {} | {}{} |\n",
                c.name,
                c.value,
                c.unit,
                c.limit,
                c.unit,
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
        s += &format!(
            "\nNode: {} ticks, lateness p50 {} ns, p99 {} ns, max {} ns; compute p99 {} ns; misses {}, longest run {}; CPU {} %.\n",
            n["ticks"],
            n["lateness"]["p50_ns"],
            n["lateness"]["p99_ns"],
            n["lateness"]["max_ns"],
            n["compute"]["p99_ns"],
            n["misses"],
            n["longest_miss_run"],
            n["cpu_percent"]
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

    fn plot_samples(&self, path: &Path) -> Result<()> {
        let per_s = (1_000_000_000 / self.tick_ns) as f64;
        let pts: Vec<(f64, f64)> =
            self.per_second_received.iter().enumerate().map(|(i, n)| (i as f64, *n as f64)).collect();
        line_chart(
            path,
            "samples per second of sim time: received vs expected",
            "sim time [s]",
            "samples",
            &[
                ("received", pts.clone(), BLUE),
                ("expected", pts.iter().map(|(t, _)| (*t, per_s)).collect(), RED),
            ],
        )
    }

    fn plot_health(&self, path: &Path) -> Result<()> {
        let us = |f: &dyn Fn(&HealthPoint) -> u64| -> Vec<(f64, f64)> {
            self.health.iter().map(|h| (h.t_s, f(h) as f64 / 1e3)).collect()
        };
        // The maximum (VM spikes of milliseconds) is in the report; it would flatten the rest here.
        line_chart(
            path,
            "loop health (cumulative percentiles), snapshots every 10 s",
            "wall time [s]",
            "µs",
            &[
                ("lateness p50", us(&|h| h.lateness_ns[P50]), BLUE),
                ("lateness p99", us(&|h| h.lateness_ns[P99]), RED),
                ("compute p99", us(&|h| h.compute_ns[P99]), GREEN),
                ("cycle p99 − tick", us(&|h| h.cycle_ns[P99].saturating_sub(self.tick_ns)), MAGENTA),
            ],
        )
    }

    fn plot_resources(&self, path: &Path) -> Result<()> {
        let mut series = Vec::new();
        for (p, colour) in [("node", BLUE), ("controller", RED), ("soak", GREEN)] {
            series.push((
                format!("{p} RSS [MiB]"),
                self.resources
                    .iter()
                    .filter(|r| r.process == p)
                    .map(|r| (r.t_s, r.rss_kib as f64 / 1024.0))
                    .collect::<Vec<_>>(),
                colour,
            ));
            let light = RGBColor(colour.0 / 2 + 127, colour.1 / 2 + 127, colour.2 / 2 + 127);
            series.push((
                format!("{p} open files"),
                self.resources.iter().filter(|r| r.process == p).map(|r| (r.t_s, r.fds as f64)).collect(),
                light,
            ));
        }
        let named: Vec<Series<'_>> = series.iter().map(|(n, p, c)| (n.as_str(), p.clone(), *c)).collect();
        line_chart(path, "RSS and open files per process", "wall time [s]", "MiB / count", &named)
    }
}

/// One named, coloured line of points.
type Series<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// A simple line chart; an empty series list still draws the axes.
fn line_chart(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series<'_>]) -> Result<()> {
    crate::commands::plot::ensure_font()?;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let all = series.iter().flat_map(|s| s.1.iter());
    let (mut x1, mut y0, mut y1) = (1.0f64, 0.0f64, 1.0f64);
    for (x, y) in all {
        if x.is_finite() && y.is_finite() {
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x1, y0..(y1 * 1.1 + 1e-9))?;
    chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
    for (name, pts, colour) in series {
        let c = *colour;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw()?;
    root.present()?;
    Ok(())
}
