//! `scraper-sim batch`: the scenario × fault matrix, offline and in parallel over the cores.
//!
//! `--from-snapshot FILE`: every run continues from the snapshot's state and tick T (its params
//! and seed: `--set`, `--noise` and other seeds are refused), for `--duration` of sim time
//! after T. Scenario timelines stay on absolute ticks, exactly as if the snapshot's run had
//! gone on: the commands before T are skipped (their effect is in the snapshot), the later ones
//! apply at their ticks. Faults are injected at T (an onset `U2@25s` is absolute sim time; one
//! without an onset acts at once); `U0` adds none, so the faults already in the snapshot go on.

use super::batch_merge::BatchCmd;
use super::batch_shard::{self, Shard};
use crate::common::CommonArgs;
use crate::dataset::manifest::{Manifest, RunEntry};
use crate::dataset::plan::MatrixText;
use crate::dataset::run::RunSpec;
pub use crate::dataset::sink::Format;
use crate::dataset::write::{write_manifest, write_run};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use sim_core::Params;
use sim_core::snapshot::Snapshot;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BatchArgs {
    #[command(subcommand)]
    pub command: Option<BatchCmd>,
    /// `all` or a list, e.g. `S1,S4`.
    #[arg(long, default_value = "all")]
    pub scenarios: String,
    /// `all` (U0–U6) or a list, e.g. `U0,U3`; `U2@12.5s` sets an onset, `U2+U6` combines faults.
    #[arg(long, default_value = "all")]
    pub faults: String,
    /// Seeds: `1..3` (inclusive) or `1,5,9` (default 1; with `--from-snapshot` only the
    /// snapshot's own).
    #[arg(long)]
    pub seeds: Option<String>,
    /// Sim time per run (`40`, `40s`, `2m`).
    #[arg(long, default_value = "40s")]
    pub duration: String,
    /// Transducer noise and quantisation (default: the config's `transducers.noise_enabled`).
    #[arg(long, value_enum)]
    pub noise: Option<OnOff>,
    /// Output directory (created if missing).
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// `mcap`: one MCAP file a run (samples, truth, status, events; docs/mcap.md).
    #[arg(long, value_enum, default_value = "csv")]
    pub format: BatchFormat,
    /// Keep every Nth tick.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Parallel runs (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: Option<u64>,
    /// Continue every run from this snapshot (`scraper-hmi snapshot save FILE`).
    #[arg(long, value_name = "FILE")]
    pub from_snapshot: Option<PathBuf>,
    /// Run only shard I of N (I from 0, e.g. `$SLURM_ARRAY_TASK_ID/8`): the runs of the matrix
    /// whose position modulo N is I, and `shard.json` instead of `manifest.json`. `batch merge`
    /// joins the shards.
    #[arg(long, value_name = "I/N", allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// What a run is written as: a dataset file, or an MCAP session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BatchFormat {
    Csv,
    Parquet,
    Mcap,
}

impl BatchFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            BatchFormat::Csv => "csv",
            BatchFormat::Parquet => "parquet",
            BatchFormat::Mcap => "mcap",
        }
    }

    /// The file a run of `spec` is written to.
    pub fn file_name(self, spec: &RunSpec) -> String {
        format!("{}.{}", spec.stem(), self.extension())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

pub fn run(common: &CommonArgs, args: &BatchArgs) -> Result<()> {
    if let Some(BatchCmd::Merge(m)) = &args.command {
        return super::batch_merge::run(common, m);
    }
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let snapshot = match &args.from_snapshot {
        Some(path) => {
            if !common.overrides.is_empty() || args.noise.is_some() {
                bail!(
                    "--from-snapshot continues with the snapshot's params: --set and --noise cannot change them"
                );
            }
            let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
            Some(Snapshot::from_bytes(&bytes).with_context(|| path.display().to_string())?)
        }
        None => None,
    };
    let mut params = match &snapshot {
        Some(s) => s.params.clone(),
        None => common.params()?,
    };
    if let Some(n) = args.noise {
        params.transducers.noise_enabled = n == OnOff::On;
    }
    let matrix = plan(&params, args, snapshot.as_ref())?;
    let specs = shard.map_or_else(|| matrix.clone(), |s| s.pick(&matrix));
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;
    if let Some(s) = shard {
        batch_shard::prepare(&args.out, s)?;
    }
    let jobs =
        args.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let started = std::time::Instant::now();
    let entries = execute(&params, snapshot.as_ref(), &specs, &args.out, args.every, args.format, jobs)?;
    let m = Manifest::new(params, &specs, args.every, entries);
    let path = match shard {
        Some(s) => batch_shard::write(&args.out, s, args, snapshot.as_ref(), &matrix, &m)?,
        None => write_manifest(&args.out, &m)?,
    };
    let rows: u64 = m.runs.iter().map(|r| r.rows).sum();
    let secs = started.elapsed().as_secs_f64();
    if args.json {
        let mut summary = serde_json::json!({
            "out": args.out, "runs": m.runs.len(), "rows": rows, "wall_s": secs, "jobs": jobs,
            "manifest": path,
        });
        if let Some(s) = shard {
            summary["shard"] = s.to_string().into();
        }
        println!("{summary}");
    } else {
        println!("{} runs, {rows} rows in {secs:.2} s ({jobs} jobs) → {}", m.runs.len(), path.display());
    }
    Ok(())
}

/// The runs of the matrix, in a fixed order (scenario, fault, seed).
pub(crate) fn plan(params: &Params, args: &BatchArgs, snapshot: Option<&Snapshot>) -> Result<Vec<RunSpec>> {
    let text = MatrixText {
        scenarios: &args.scenarios,
        faults: &args.faults,
        seeds: args.seeds.as_deref(),
        duration: &args.duration,
    };
    crate::dataset::plan::plan(params, &text, snapshot.map(|s| s.seed))
}

/// Runs the specs over `jobs` threads; the manifest entries come back in plan order.
pub fn execute(
    params: &Params,
    snapshot: Option<&Snapshot>,
    specs: &[RunSpec],
    out: &Path,
    every: u64,
    format: BatchFormat,
    jobs: usize,
) -> Result<Vec<RunEntry>> {
    let bar = ProgressBar::new(specs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs {elapsed} eta {eta} {msg}")
            .expect("template"),
    );
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunEntry>>>> = Mutex::new((0..specs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(specs.len()) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(spec) = specs.get(i) else { break };
                    let r = write_run_as(params, snapshot, spec, out, every, format);
                    let failed = r.is_err();
                    results.lock().expect("no poisoned lock")[i] = Some(r);
                    bar.inc(1);
                    if failed {
                        // Let the other workers finish quickly: the error is reported below.
                        next.store(specs.len(), Ordering::Relaxed);
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    results.into_inner().expect("no poisoned lock").into_iter().flatten().collect()
}

/// One run in the chosen format: the dataset crate writes CSV and Parquet (as the Python wheel
/// does); MCAP is the CLI's own.
fn write_run_as(
    params: &Params,
    snapshot: Option<&Snapshot>,
    spec: &RunSpec,
    out: &Path,
    every: u64,
    format: BatchFormat,
) -> Result<RunEntry> {
    match format {
        BatchFormat::Csv => write_run(params, snapshot, spec, out, every, Format::Csv),
        BatchFormat::Parquet => write_run(params, snapshot, spec, out, every, Format::Parquet),
        BatchFormat::Mcap => crate::mcap_export::batch_run::write_run(params, snapshot, spec, out, every),
    }
}
