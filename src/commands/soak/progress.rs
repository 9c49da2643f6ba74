//! Live progress of a soak on stderr: on a terminal a progress bar (indicatif); off a terminal
//! one line of the same figures every `--progress-every` (a minute by default), JSON lines with
//! `--json`, and a last one when the soak ends.

use super::markdown::figure;
use super::report::Report;
use super::watch::Watcher;
use bus::wire::P99;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::time::Duration;

/// The figures of one progress report.
#[derive(Debug, Clone, Serialize)]
pub struct Figures {
    /// `running`, `done` or `cut short`.
    pub state: &'static str,
    pub elapsed_s: f64,
    /// The soak's planned length (the wall time can run past it while the soak winds down).
    pub total_s: f64,
    pub left_s: f64,
    pub samples_received: u64,
    /// Ticks the soak's subscriber did not receive so far.
    pub samples_lost: u64,
    pub faults_injected: usize,
    pub trips: usize,
    /// The node's lateness p99 (cumulative, from its latest status), µs.
    pub lateness_p99_us: Option<f64>,
    /// The same-window bare loop's, µs.
    pub bare_p99_us: Option<f64>,
}

impl Figures {
    /// The figures `elapsed` into a soak of `total`, from what the watcher has seen and the
    /// report's snapshots so far.
    pub fn of(state: &'static str, elapsed: Duration, total: Duration, w: &Watcher, r: &Report) -> Self {
        let seen = w.seen.lock().expect("watch lock");
        let expected = seen.first_tick.map_or(0, |f| seen.last_tick - f + 1);
        let last = seen.health.last();
        Self {
            state,
            elapsed_s: elapsed.as_secs_f64(),
            total_s: total.as_secs_f64(),
            left_s: total.saturating_sub(elapsed).as_secs_f64(),
            samples_received: seen.samples,
            samples_lost: expected.saturating_sub(seen.samples),
            faults_injected: r.injections.len(),
            trips: seen.trips.len(),
            lateness_p99_us: last.map(|h| h.lateness_ns[P99] as f64 / 1e3),
            bare_p99_us: last.and_then(|h| h.bare).map(|b| b.lateness_ns[P99] as f64 / 1e3),
        }
    }

    /// One line for a person.
    pub fn line(&self) -> String {
        let us = |v: Option<f64>| v.map_or("n/a".into(), |v| figure(v, "µs"));
        format!(
            "soak {}: {} of {} ({} left); samples {} received, {} lost; faults injected {}, trips {}; lateness p99 {}, bare loop {}",
            self.state,
            clock(self.elapsed_s),
            clock(self.total_s),
            clock(self.left_s),
            self.samples_received,
            self.samples_lost,
            self.faults_injected,
            self.trips,
            us(self.lateness_p99_us),
            us(self.bare_p99_us)
        )
    }
}

/// `h:mm:ss`.
fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

enum Mode {
    Bar(ProgressBar),
    Lines { every: Duration, next: Duration, json: bool },
}

pub struct Progress {
    mode: Mode,
}

impl Progress {
    /// A bar when stderr is a terminal, else lines every `every`.
    pub fn new(total: Duration, every: Duration, json: bool) -> Self {
        let mode = if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total.as_secs().max(1));
            bar.set_style(ProgressStyle::with_template("{bar:30} {msg}").expect("template"));
            Mode::Bar(bar)
        } else {
            Mode::Lines { every, next: every, json }
        };
        Self { mode }
    }

    /// Called about every second with the figures so far.
    pub fn update(&mut self, f: &Figures) {
        match &mut self.mode {
            Mode::Bar(bar) => {
                bar.set_position(f.elapsed_s as u64);
                bar.set_message(f.line().trim_start_matches("soak running: ").to_string());
            }
            Mode::Lines { every, next, json } => {
                if f.elapsed_s >= next.as_secs_f64() {
                    emit(f, *json);
                    while next.as_secs_f64() <= f.elapsed_s {
                        *next += *every;
                    }
                }
            }
        }
    }

    /// The last report, `done` or `cut short`.
    pub fn finish(self, f: &Figures) {
        match self.mode {
            Mode::Bar(bar) => {
                bar.finish_and_clear();
                eprintln!("{}", f.line());
            }
            Mode::Lines { json, .. } => emit(f, json),
        }
    }
}

fn emit(f: &Figures, json: bool) {
    if json {
        eprintln!("{}", serde_json::to_string(f).unwrap_or_default());
    } else {
        eprintln!("{}", f.line());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_has_every_figure() {
        let f = Figures {
            state: "running",
            elapsed_s: 125.0,
            total_s: 3600.0,
            left_s: 3475.0,
            samples_received: 125_000,
            samples_lost: 0,
            faults_injected: 2,
            trips: 1,
            lateness_p99_us: Some(252.14),
            bare_p99_us: None,
        };
        assert_eq!(
            f.line(),
            "soak running: 0:02:05 of 1:00:00 (0:57:55 left); samples 125000 received, 0 lost; faults injected 2, trips 1; lateness p99 252.1 µs, bare loop n/a"
        );
        let j: serde_json::Value = serde_json::from_str(&serde_json::to_string(&f).unwrap()).unwrap();
        assert_eq!(j["samples_received"], 125_000);
        assert_eq!(j["bare_p99_us"], serde_json::Value::Null);
    }
}
