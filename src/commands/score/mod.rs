//! `scraper-sim score --data DIR --alarms FILE`: a detector's alarms against a dataset's per-row
//! truth (docs/benchmark.md): detection and false-alarm rates, delays, missed detections,
//! isolation; a markdown table, JSON (`--json`) and a plot (`--plot FILE`).

pub mod load;
pub mod metrics;
mod report;

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct ScoreArgs {
    /// A dataset directory with `manifest.json` (`benchmark make` or `batch`).
    #[arg(long)]
    pub data: PathBuf,
    /// The alarms: CSV or Parquet with columns `run`, `tick`, `alarm` (0/1) and optionally `fault`.
    #[arg(long)]
    pub alarms: PathBuf,
    /// An alarm counts once N consecutive rows of a run alarm (the Nth and later ones).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub consecutive: u64,
    /// Score only the runs of this split of a benchmark (`train`, `test`); default all.
    #[arg(long)]
    pub split: Option<String>,
    /// Print JSON instead of the markdown table.
    #[arg(long)]
    pub json: bool,
    /// Also draw detection and false-alarm rates per fault (`.png` or `.svg`).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

pub fn run(args: &ScoreArgs) -> Result<()> {
    let runs = load::load(&args.data, &args.alarms, args.split.as_deref())?;
    let s = metrics::score(&runs, args.consecutive as usize);
    if let Some(p) = &args.plot {
        report::plot(&s, p)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
    } else {
        print!("{}", report::markdown(&s));
    }
    Ok(())
}
