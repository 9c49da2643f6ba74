//! `scraper-sim batch`: the scenario × fault matrix, offline and in parallel over the cores.
//!
//! `--from-snapshot FILE`: every run continues from the snapshot's state and tick T (its params
//! and seed: `--set`, `--noise` and other seeds are refused), for `--duration` of sim time
//! after T. Scenario timelines stay on absolute ticks, exactly as if the snapshot's run had
//! gone on: the commands before T are skipped (their effect is in the snapshot), the later ones
//! apply at their ticks. Faults are injected at T (an onset `U2@25s` is absolute sim time; one
//! without an onset acts at once); `U0` adds none, so the faults already in the snapshot go on.

use crate::common::CommonArgs;
use crate::dataset::manifest::{self, FaultEntry, Manifest, RunEntry};
use crate::dataset::row::{self, HEADER};
use crate::dataset::run::{self, RunSpec};
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use sha2::{Digest, Sha256};
use sim_core::scenario::SCENARIOS;
use sim_core::snapshot::Snapshot;
use sim_core::transducers::channel_specs;
use sim_core::{Outputs, Params, Scenario, grammar};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Debug, Args)]
pub struct BatchArgs {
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
    #[arg(long, value_enum, default_value = "csv")]
    pub format: Format,
    /// Keep every Nth tick.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Parallel runs (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub jobs: Option<u64>,
    /// Continue every run from this snapshot (`scraper-hmi snapshot save FILE`).
    #[arg(long, value_name = "FILE")]
    pub from_snapshot: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Csv,
    Parquet,
}

pub fn run(common: &CommonArgs, args: &BatchArgs) -> Result<()> {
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
    if args.format == Format::Parquet {
        bail!(
            "--format parquet is not built in (arrow and parquet take minutes to build on 2 cores); use --format csv, which pandas reads directly"
        );
    }
    let specs = plan(&params, args, snapshot.as_ref())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;
    let jobs =
        args.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let started = std::time::Instant::now();
    let entries = execute(&params, snapshot.as_ref(), &specs, &args.out, args.every, jobs)?;
    let m = Manifest {
        tool: "scraper-sim",
        tool_version: env!("CARGO_PKG_VERSION"),
        params_sha256: manifest::params_hash(&params),
        noise: params.transducers.noise_enabled,
        duration_s: specs.first().map_or(0.0, |s| s.ticks as f64 * params.tick_ns() as f64 * 1e-9),
        every: args.every,
        columns: HEADER.split(',').collect(),
        params,
        runs: entries,
    };
    let path = args.out.join("manifest.json");
    std::fs::write(&path, serde_json::to_string_pretty(&m)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    let rows: u64 = m.runs.iter().map(|r| r.rows).sum();
    let secs = started.elapsed().as_secs_f64();
    if args.json {
        let summary = serde_json::json!({
            "out": args.out, "runs": m.runs.len(), "rows": rows, "wall_s": secs, "jobs": jobs,
            "manifest": path,
        });
        println!("{summary}");
    } else {
        println!("{} runs, {rows} rows in {secs:.2} s ({jobs} jobs) → {}", m.runs.len(), path.display());
    }
    Ok(())
}

/// The runs of the matrix, in a fixed order (scenario, fault, seed).
fn plan(params: &Params, args: &BatchArgs, snapshot: Option<&Snapshot>) -> Result<Vec<RunSpec>> {
    let scenarios: Vec<Scenario> = if args.scenarios == "all" {
        SCENARIOS.to_vec()
    } else {
        args.scenarios
            .split(',')
            .map(|s| s.trim().parse())
            .collect::<Result<_, sim_core::Error>>()
            .map_err(anyhow::Error::msg)?
    };
    let fault_items: Vec<&str> = if args.faults == "all" {
        vec!["U0", "U1", "U2", "U3", "U4", "U5", "U6"]
    } else {
        args.faults.split(',').collect()
    };
    let faults: Vec<_> = fault_items
        .iter()
        .map(|f| sim_core::fault::parse_fault_arg(f.trim()))
        .collect::<Result<_, sim_core::Error>>()
        .map_err(|e| anyhow::anyhow!("--faults: {e}"))?;
    let seeds = match (&args.seeds, snapshot) {
        (None, None) => vec![1],
        (None, Some(s)) => vec![s.seed],
        (Some(text), _) => grammar::parse_seeds(text).map_err(|e| anyhow::anyhow!("--seeds: {e}"))?,
    };
    if let Some(s) = snapshot
        && let Some(other) = seeds.iter().find(|&&seed| seed != s.seed)
    {
        bail!("--seeds: seed {other}: the snapshot carries seed {} (its noise streams continue)", s.seed);
    }
    let duration_ns =
        grammar::parse_duration_ns(&args.duration).map_err(|e| anyhow::anyhow!("--duration: {e}"))?;
    let ticks = duration_ns / params.tick_ns();
    if ticks == 0 {
        bail!("--duration {} is shorter than one tick", args.duration);
    }
    let mut specs = Vec::new();
    for s in &scenarios {
        for f in &faults {
            for &seed in &seeds {
                specs.push(RunSpec { scenario: *s, faults: f.clone(), seed, ticks });
            }
        }
    }
    Ok(specs)
}

/// Runs the specs over `jobs` threads; the manifest entries come back in plan order.
fn execute(
    params: &Params,
    snapshot: Option<&Snapshot>,
    specs: &[RunSpec],
    out: &Path,
    every: u64,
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
                    let r = write_run(params, snapshot, spec, out, every);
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

/// A writer that hashes what it writes and counts nothing else.
struct Hashing<W: Write> {
    inner: W,
    hash: Sha256,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

fn write_run(
    params: &Params,
    snapshot: Option<&Snapshot>,
    spec: &RunSpec,
    out: &Path,
    every: u64,
) -> Result<RunEntry> {
    let name = spec.file_name();
    let path = out.join(&name);
    let file = std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = BufWriter::with_capacity(1 << 20, Hashing { inner: file, hash: Sha256::new() });
    writeln!(w, "{HEADER}")?;
    let channel = channel_specs(params);
    let mut rows = 0u64;
    let each = |o: &Outputs| {
        if (o.tick + 1).is_multiple_of(every) {
            rows += 1;
            row::write_row(&mut w, o, &channel)?;
        }
        Ok(())
    };
    match snapshot {
        Some(s) => simulate_from(s, spec, each),
        None => run::simulate(params, spec, each),
    }
    .with_context(|| format!("cannot write {}", path.display()))?;
    let hashing =
        w.into_inner().map_err(|e| anyhow::anyhow!("cannot write {}: {}", path.display(), e.error()))?;
    Ok(RunEntry {
        file: name,
        scenario: spec.scenario.id.to_string(),
        fault: spec.fault_label(),
        faults: spec.faults.iter().map(FaultEntry::of).collect(),
        seed: spec.seed,
        rows,
        sha256: manifest::hex(&hashing.hash.finalize()),
    })
}

/// One run continued from a snapshot at its tick T: the scenario's commands from T on (absolute
/// ticks), the faults injected at T, `spec.ticks` ticks.
fn simulate_from(
    snapshot: &Snapshot,
    spec: &RunSpec,
    each: impl FnMut(&Outputs) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let sim = snapshot.clone().restore().map_err(std::io::Error::other)?;
    run::simulate_from(sim, spec, each)
}
