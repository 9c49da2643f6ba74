//! Baseline 1 (docs/benchmark.md): per-channel thresholds learned on the healthy training runs.
//!
//! For each measured channel, mean ± k·σ over the healthy training rows from the earliest
//! possible onset on (the run-up and loading before it are not the operating point the
//! thresholds describe, and no fault starts there). A row alarms when any channel is outside
//! its band; rows before that time never alarm. Writes an alarms CSV for `score`.

use crate::dataset::read::{Values, Want, read_table};
use crate::dataset::row::Kind;
use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

/// The measured channels the thresholds watch.
pub const CHANNELS: [&str; 6] =
    ["v_n_meas_m_s", "m_gn_meas_nm", "m_gp_meas_nm", "i0_meas_a", "i1_meas_a", "i2_meas_a"];

#[derive(Debug, Args)]
pub struct ThresholdArgs {
    /// A benchmark directory (`benchmark make`).
    #[arg(long)]
    pub data: PathBuf,
    /// Band half-width in standard deviations.
    #[arg(long, default_value_t = 5.0)]
    pub k: f64,
    /// The split to write alarms for.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// The alarms file to write (CSV).
    #[arg(long)]
    pub out: PathBuf,
}

/// One data file's `tick`, `t_s` and [`CHANNELS`] (one vector per channel).
pub(super) type Columns = (Vec<i64>, Vec<f64>, Vec<Vec<f64>>);

/// `tick`, `t_s` and the [`CHANNELS`] of one data file.
pub(super) fn table(path: &std::path::Path) -> Result<Columns> {
    let mut want = vec![Want { name: "tick", kind: Kind::Int, required: true }];
    want.push(Want { name: "t_s", kind: Kind::Float, required: true });
    want.extend(CHANNELS.iter().map(|&name| Want { name, kind: Kind::Float, required: true }));
    let t = read_table(path, &want)?;
    let mut cols = t.columns.into_iter().map(|c| c.expect("required"));
    let ticks = cols.next().expect("tick").ints().to_vec();
    let floats = |v: Values| if let Values::Float(v) = v { v } else { Vec::new() };
    let t_s = floats(cols.next().expect("t_s"));
    Ok((ticks, t_s, cols.map(floats).collect()))
}

pub fn run(args: &ThresholdArgs) -> Result<()> {
    if !(args.k.is_finite() && args.k > 0.0) {
        bail!("--k {}: must be a positive number", args.k);
    }
    let mpath = args.data.join("manifest.json");
    let text = std::fs::read_to_string(&mpath).with_context(|| format!("cannot read {}", mpath.display()))?;
    let m: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", mpath.display()))?;
    let Some(runs) = m["runs"].as_array() else { bail!("{}: no `runs`", mpath.display()) };
    let Some(warm_s) = m["sizes"]["onset_window_s"][0].as_f64() else {
        bail!("{}: not a benchmark manifest (no sizes.onset_window_s)", mpath.display())
    };
    let file = |r: &serde_json::Value| args.data.join(r["file"].as_str().unwrap_or(""));
    // Welford over the healthy training rows after the warm-up.
    let (mut n, mut mean, mut m2) = (0u64, [0.0f64; 6], [0.0f64; 6]);
    for r in runs.iter().filter(|r| r["split"] == "train" && r["fault"] == "U0") {
        let (_, t_s, ch) = table(&file(r))?;
        for i in (0..t_s.len()).filter(|&i| t_s[i] >= warm_s) {
            n += 1;
            for c in 0..CHANNELS.len() {
                let d = ch[c][i] - mean[c];
                mean[c] += d / n as f64;
                m2[c] += d * (ch[c][i] - mean[c]);
            }
        }
    }
    if n < 2 {
        bail!("{}: no healthy training rows after {warm_s} s to learn from", mpath.display());
    }
    let sd: Vec<f64> = m2.iter().map(|v| (v / (n - 1) as f64).sqrt()).collect();
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?,
    );
    writeln!(w, "run,tick,alarm")?;
    for r in runs.iter().filter(|r| r["split"] == args.split.as_str()) {
        let (ticks, t_s, ch) = table(&file(r))?;
        let name = r["run"].as_str().unwrap_or("");
        for i in 0..ticks.len() {
            let out =
                t_s[i] >= warm_s && (0..CHANNELS.len()).any(|c| (ch[c][i] - mean[c]).abs() > args.k * sd[c]);
            writeln!(w, "{name},{},{}", ticks[i], u8::from(out))?;
        }
    }
    w.flush()?;
    for c in 0..CHANNELS.len() {
        println!("{:<14} mean {:>12.5} sd {:>10.5} band ±{:.5}", CHANNELS[c], mean[c], sd[c], args.k * sd[c]);
    }
    Ok(())
}
