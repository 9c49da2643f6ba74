//! `scraper-sim benchmark`: the fixed, versioned fault-detection benchmark (docs/benchmark.md).
//!
//! `benchmark make --version 1 --out DIR` writes the runs of [`spec::plan`] and a manifest whose
//! content hash names the benchmark (`scraper-bench-v1:<sha256>`).

mod make;
pub mod residual;
mod spec;
pub mod thresholds;
pub mod v1_params;

use crate::common::CommonArgs;
use crate::dataset::sink::Format;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct BenchmarkArgs {
    #[command(subcommand)]
    pub command: BenchmarkCmd,
}

#[derive(Debug, Subcommand)]
pub enum BenchmarkCmd {
    /// Write the benchmark's runs and manifest (with its content hash) into a directory.
    Make(MakeArgs),
    /// Baseline 1: per-channel thresholds learned on the healthy training runs, as an alarms file.
    Thresholds(thresholds::ThresholdArgs),
    /// Baseline 3: the simulator as observer (healthy, noise-free, same commands); residual alarms.
    Residual(residual::ResidualArgs),
}

#[derive(Debug, Args)]
pub struct MakeArgs {
    /// The benchmark's version (only 1 exists).
    #[arg(long, default_value_t = 1)]
    pub version: u32,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Size factor: seeds per fault and split = max(1, round(4·scale)), run length = 40 s·scale
    /// (at least 2 s). 1 is benchmark v1 itself; other scales are other, named variants.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Parallel runs (default: the number of cores); the files and the hash do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: Option<u64>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(common: &CommonArgs, args: &BenchmarkArgs) -> Result<()> {
    match &args.command {
        BenchmarkCmd::Make(a) => make::run(common, a),
        BenchmarkCmd::Thresholds(a) => thresholds::run(a),
        BenchmarkCmd::Residual(a) => residual::run(common, a),
    }
}
