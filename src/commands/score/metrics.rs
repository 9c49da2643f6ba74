//! The benchmark's figures from per-row truth and alarms (definitions in docs/benchmark.md).
//!
//! A run is its data rows in order; each row has its tick, time, true label (`U0` = healthy),
//! raw alarm and, optionally, a diagnosed fault. With `consecutive` = N, the effective alarm of
//! row i is 1 when the raw alarms of rows i−N+1 ..= i of the same run are all 1 (so the first
//! N−1 rows of a run never alarm).

use serde::Serialize;
use std::collections::BTreeMap;

/// One run's rows.
#[derive(Debug, Clone, Default)]
pub struct RunRows {
    /// The run's class: its fault id, or `U0` for a healthy run.
    pub class: String,
    pub t_s: Vec<f64>,
    pub label: Vec<String>,
    pub alarm: Vec<bool>,
    /// The diagnosed fault per row, when the alarms file has a `fault` column.
    pub diagnosed: Option<Vec<String>>,
}

/// Whether a label means healthy.
pub fn healthy(label: &str) -> bool {
    matches!(label, "" | "U0" | "none")
}

/// The figures of one group of runs (one fault, or all).
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct Figures {
    pub runs: u64,
    pub faulty_samples: u64,
    pub healthy_samples: u64,
    /// Alarms on faulty samples ÷ faulty samples; `null` without faulty samples.
    pub detection_rate: Option<f64>,
    /// Alarms on healthy samples (before the onset too) ÷ healthy samples.
    pub false_alarm_rate: Option<f64>,
    /// Onset → first alarm at or after it, over the detected faulty runs.
    pub delay_mean_s: Option<f64>,
    pub delay_median_s: Option<f64>,
    pub delay_max_s: Option<f64>,
    pub faulty_runs: u64,
    /// Faulty runs with no alarm at or after the onset.
    pub undetected_runs: u64,
    /// `undetected_runs` ÷ faulty runs.
    pub missed_detection_rate: Option<f64>,
    /// Alarmed faulty samples whose diagnosis is the true fault ÷ alarmed faulty samples.
    pub isolation_accuracy: Option<f64>,
}

/// The effective alarms of a run after the N-consecutive rule.
pub fn effective(raw: &[bool], consecutive: usize) -> Vec<bool> {
    let mut run = 0usize;
    raw.iter()
        .map(|&a| {
            run = if a { run + 1 } else { 0 };
            run >= consecutive.max(1)
        })
        .collect()
}

#[derive(Default)]
struct Acc {
    runs: u64,
    faulty: u64,
    healthy: u64,
    hits: u64,
    false_alarms: u64,
    delays: Vec<f64>,
    faulty_runs: u64,
    undetected: u64,
    alarmed_faulty: u64,
    isolated: u64,
    has_diag: bool,
}

impl Acc {
    fn add(&mut self, r: &RunRows, eff: &[bool]) {
        self.runs += 1;
        let mut onset = None;
        for (i, (l, &a)) in r.label.iter().zip(eff).enumerate() {
            if healthy(l) {
                self.healthy += 1;
                self.false_alarms += u64::from(a);
            } else {
                onset.get_or_insert(i);
                self.faulty += 1;
                self.hits += u64::from(a);
                if a && let Some(d) = &r.diagnosed {
                    self.has_diag = true;
                    self.alarmed_faulty += 1;
                    self.isolated += u64::from(d[i] == *l);
                }
            }
        }
        if let Some(o) = onset {
            self.faulty_runs += 1;
            match (o..eff.len()).find(|&i| eff[i]) {
                Some(i) => self.delays.push(r.t_s[i] - r.t_s[o]),
                None => self.undetected += 1,
            }
        }
    }

    fn figures(mut self) -> Figures {
        let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
        self.delays.sort_by(f64::total_cmp);
        let n = self.delays.len();
        let median = match n {
            0 => None,
            _ if n % 2 == 1 => Some(self.delays[n / 2]),
            _ => Some((self.delays[n / 2 - 1] + self.delays[n / 2]) / 2.0),
        };
        Figures {
            runs: self.runs,
            faulty_samples: self.faulty,
            healthy_samples: self.healthy,
            detection_rate: ratio(self.hits, self.faulty),
            false_alarm_rate: ratio(self.false_alarms, self.healthy),
            delay_mean_s: (n > 0).then(|| self.delays.iter().sum::<f64>() / n as f64),
            delay_median_s: median,
            delay_max_s: self.delays.last().copied(),
            faulty_runs: self.faulty_runs,
            undetected_runs: self.undetected,
            missed_detection_rate: ratio(self.undetected, self.faulty_runs),
            isolation_accuracy: if self.has_diag { ratio(self.isolated, self.alarmed_faulty) } else { None },
        }
    }
}

/// Everything `score` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Score {
    pub consecutive: usize,
    pub overall: Figures,
    /// Per run class (`U0` = the healthy runs), in id order.
    pub faults: BTreeMap<String, Figures>,
    /// `confusion[true][diagnosed]` = alarmed samples, when diagnoses are given.
    pub confusion: Option<BTreeMap<String, BTreeMap<String, u64>>>,
}

pub fn score(runs: &[RunRows], consecutive: usize) -> Score {
    let mut overall = Acc::default();
    let mut per: BTreeMap<String, Acc> = BTreeMap::new();
    let mut confusion: Option<BTreeMap<String, BTreeMap<String, u64>>> = None;
    for r in runs {
        let eff = effective(&r.alarm, consecutive);
        overall.add(r, &eff);
        per.entry(r.class.clone()).or_default().add(r, &eff);
        if let Some(d) = &r.diagnosed {
            let m = confusion.get_or_insert_with(BTreeMap::new);
            for ((l, a), d) in r.label.iter().zip(&eff).zip(d) {
                if *a {
                    let t = if healthy(l) { "U0" } else { l.as_str() };
                    let g = if healthy(d) { "U0" } else { d.as_str() };
                    *m.entry(t.into()).or_default().entry(g.into()).or_default() += 1;
                }
            }
        }
    }
    Score {
        consecutive,
        overall: overall.figures(),
        faults: per.into_iter().map(|(k, a)| (k, a.figures())).collect(),
        confusion,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(labels: &[&str], alarms: &[u8]) -> RunRows {
        RunRows {
            class: labels.iter().find(|l| !healthy(l)).unwrap_or(&"U0").to_string(),
            t_s: (0..labels.len()).map(|i| (i + 1) as f64 * 0.01).collect(),
            label: labels.iter().map(|s| s.to_string()).collect(),
            alarm: alarms.iter().map(|&a| a == 1).collect(),
            diagnosed: None,
        }
    }

    #[test]
    fn consecutive_needs_n_in_a_row() {
        let raw = [true, true, false, true, true, true];
        assert_eq!(effective(&raw, 1), raw);
        assert_eq!(effective(&raw, 2), [false, true, false, false, true, true]);
        assert_eq!(effective(&raw, 3), [false, false, false, false, false, true]);
    }

    #[test]
    fn delay_counts_from_the_first_faulty_row_and_undetected_runs_apart() {
        let a = run(&["U0", "U0", "U2", "U2", "U2"], &[1, 0, 0, 0, 1]);
        let b = run(&["U0", "U2", "U2"], &[0, 0, 0]);
        let s = score(&[a, b], 1);
        let o = &s.overall;
        assert_eq!((o.faulty_samples, o.healthy_samples), (5, 3));
        assert_eq!(o.detection_rate, Some(1.0 / 5.0));
        assert_eq!(o.false_alarm_rate, Some(1.0 / 3.0));
        assert!((o.delay_max_s.unwrap() - 0.02).abs() < 1e-12);
        assert_eq!((o.faulty_runs, o.undetected_runs), (2, 1));
        assert_eq!(o.missed_detection_rate, Some(0.5));
        assert_eq!(o.isolation_accuracy, None);
    }
}
