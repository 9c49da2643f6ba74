//! Baseline 3 (docs/benchmark.md): a model-based residual with the simulator as the observer.
//!
//! sim-core, healthy and without transducer noise, is fed the benchmark's own commands (its
//! scenario's timeline) and predicts every channel at every row; the residual is measured −
//! predicted. Its moving mean over `--window` rows is compared with k·σ, σ being the standard
//! deviation of that smoothed residual over the healthy training runs. A row alarms when any
//! channel is out. The prediction runs open loop: it needs no warm-up, the run-up included.

use super::spec::BenchRun;
use super::thresholds::{CHANNELS, table};
use crate::dataset::run::{self, RunSpec};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ResidualArgs {
    /// A benchmark directory (`benchmark make`).
    #[arg(long)]
    pub data: PathBuf,
    /// Band half-width in standard deviations of the smoothed healthy residual.
    #[arg(long, default_value_t = 5.0)]
    pub k: f64,
    /// Moving-mean window in rows (10 ms each).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub window: u64,
    /// The split to write alarms for.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// The alarms file to write (CSV).
    #[arg(long)]
    pub out: PathBuf,
}

/// The predicted true value of each channel of [`CHANNELS`] (same order) at each tick.
fn predict(params: &sim_core::Params, ticks: u64) -> Result<HashMap<i64, [f64; 6]>> {
    let mut p = params.clone();
    p.transducers.noise_enabled = false;
    let r = BenchRun { split: "model", class: "U0", seed: 1, onset_tick: None };
    let spec = RunSpec { scenario: r.scenario(), faults: vec![], seed: 1, ticks };
    let mut out = HashMap::new();
    run::simulate(&p, &spec, |o| {
        // Every tick: a run that trips ends off the row grid.
        let c = &o.current_a;
        out.insert(o.tick as i64, [o.v_n_m_s, o.m_gn_nm, o.m_gp_nm, c[0], c[1], c[2]]);
        Ok(())
    })?;
    Ok(out)
}

/// Smoothed residuals of one file: per row, per channel.
fn residuals(
    path: &std::path::Path,
    model: &HashMap<i64, [f64; 6]>,
    window: usize,
) -> Result<(Vec<i64>, Vec<[f64; 6]>)> {
    let (ticks, _, ch) = table(path)?;
    let mut sums = [0.0f64; 6];
    let mut raw: Vec<[f64; 6]> = Vec::with_capacity(ticks.len());
    let mut out = Vec::with_capacity(ticks.len());
    for (i, k) in ticks.iter().enumerate() {
        let Some(pred) = model.get(k) else { bail!("{}: tick {k} is past the model's run", path.display()) };
        let r: [f64; 6] = std::array::from_fn(|c| ch[c][i] - pred[c]);
        for c in 0..6 {
            sums[c] += r[c];
            if i >= window {
                sums[c] -= raw[i - window][c];
            }
        }
        raw.push(r);
        let n = (i + 1).min(window) as f64;
        out.push(sums.map(|s| s / n));
    }
    Ok((ticks, out))
}

pub fn run(common: &crate::common::CommonArgs, args: &ResidualArgs) -> Result<()> {
    if !(args.k.is_finite() && args.k > 0.0) {
        bail!("--k {}: must be a positive number", args.k);
    }
    let params = common.params()?;
    let mpath = args.data.join("manifest.json");
    let text = std::fs::read_to_string(&mpath).with_context(|| format!("cannot read {}", mpath.display()))?;
    let m: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", mpath.display()))?;
    let Some(runs) = m["runs"].as_array() else { bail!("{}: no `runs`", mpath.display()) };
    if m["params_sha256"].as_str() != Some(&super::v1_params::sha256(&params)?) {
        bail!(
            "{}: made with other params than --config/--set give: the model would not match",
            mpath.display()
        );
    }
    let Some(duration_s) = m["sizes"]["duration_s"].as_f64() else {
        bail!("{}: not a benchmark manifest", mpath.display())
    };
    let model = predict(&params, (duration_s * 1e9 / params.tick_ns() as f64).round() as u64)?;
    let window = args.window as usize;
    let file = |r: &serde_json::Value| args.data.join(r["file"].as_str().unwrap_or(""));
    let (mut n, mut m2) = (0u64, [0.0f64; 6]);
    for r in runs.iter().filter(|r| r["split"] == "train" && r["fault"] == "U0") {
        for res in residuals(&file(r), &model, window)?.1 {
            n += 1;
            for c in 0..6 {
                m2[c] += res[c] * res[c];
            }
        }
    }
    if n < 2 {
        bail!("{}: no healthy training rows", mpath.display());
    }
    // σ about zero: a healthy residual has no offset to learn.
    let sd = m2.map(|v| (v / n as f64).sqrt());
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?,
    );
    writeln!(w, "run,tick,alarm")?;
    for r in runs.iter().filter(|r| r["split"] == args.split.as_str()) {
        let (ticks, res) = residuals(&file(r), &model, window)?;
        let name = r["run"].as_str().unwrap_or("");
        for (k, x) in ticks.iter().zip(&res) {
            let out = (0..6).any(|c| x[c].abs() > args.k * sd[c]);
            writeln!(w, "{name},{k},{}", u8::from(out))?;
        }
    }
    w.flush()?;
    for c in 0..CHANNELS.len() {
        println!("{:<14} residual sd {:>10.5} band ±{:.5}", CHANNELS[c], sd[c], args.k * sd[c]);
    }
    Ok(())
}
