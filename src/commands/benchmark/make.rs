//! `benchmark make`: runs the plan over the cores, stops each run at its first trip, and writes
//! `manifest.json` with the content hash `scraper-bench-v<version>:<sha256>` over the manifest's
//! stable fields and every data file's bytes (never timestamps, wall times or job counts).

use super::MakeArgs;
use super::spec::{self, BenchRun, Sizes};
use super::v1_params;
use crate::common::CommonArgs;
use crate::dataset::manifest::hex;
use crate::dataset::row::{self, HEADER};
use crate::dataset::run::{self, RunSpec};
use crate::dataset::sink::{Format, Sink};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use sha2::{Digest, Sha256};
use sim_core::transducers::channel_specs;
use sim_core::{Outputs, Params};
use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Stands in the manifest for the parameters until [`v1_params::json`] is spliced in.
const PARAMS_SLOT: &str = "<params>";

/// The manifest's fields that name the benchmark: all of them are hashed.
#[derive(Debug, Serialize)]
struct Stable<'a> {
    benchmark: &'static str,
    version: u32,
    format: Format,
    sizes: Sizes,
    scenario: &'static str,
    classes: &'static [&'static str],
    every: u64,
    train_seeds: Vec<u64>,
    test_seeds: Vec<u64>,
    params_sha256: String,
    /// [`PARAMS_SLOT`], for which the parameters in v1's form are spliced in.
    params: &'static str,
    columns: Vec<&'static str>,
    runs: &'a [RunEntry],
}

/// One run in the manifest.
#[derive(Debug, Clone, Serialize)]
pub struct RunEntry {
    pub run: String,
    pub file: String,
    pub split: &'static str,
    pub fault: &'static str,
    pub seed: u64,
    /// The planned onset (s), `null` for U0.
    pub onset_s: Option<f64>,
    /// The tick of the first row labelled with the fault, `null` if none.
    pub onset_tick: Option<u64>,
    pub rows: u64,
    /// `completed` or `trip`.
    pub ended: &'static str,
    /// The tick of the last row (the trip's tick when `ended` is `trip`).
    pub end_tick: u64,
    /// For a trip: `<cause> on drive <n>` of the first drive that tripped.
    pub end_reason: Option<String>,
    pub sha256: String,
}

pub fn run(common: &CommonArgs, args: &MakeArgs) -> Result<()> {
    if args.version != 1 {
        bail!("--version {}: only benchmark version 1 exists", args.version);
    }
    let params = common.params()?;
    let sizes = Sizes::of(args.scale)?;
    let tick_ns = params.tick_ns();
    let plan = spec::plan(&sizes, tick_ns);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;
    let jobs =
        args.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    let started = std::time::Instant::now();
    let runs = parallel(&plan, jobs, |r| write_run(&params, &sizes, r, &args.out, args.format))?;
    let seeds = |base: u64| (1..=sizes.seeds_per_split).map(|s| base + s).collect();
    let stable = Stable {
        benchmark: "scraper-bench",
        version: args.version,
        format: args.format,
        sizes,
        scenario: spec::SCENARIO,
        classes: &spec::CLASSES,
        every: spec::EVERY,
        train_seeds: seeds(0),
        test_seeds: seeds(spec::TEST_SEED_BASE),
        params_sha256: v1_params::sha256(&params)?,
        params: PARAMS_SLOT,
        columns: HEADER.split(',').collect(),
        runs: &runs,
    };
    let slot = format!("\"{PARAMS_SLOT}\"");
    let stable_json = serde_json::to_string(&stable)?;
    anyhow::ensure!(stable_json.matches(&slot).count() == 1, "the manifest holds {slot} not exactly once");
    let stable_json = stable_json.replacen(&slot, &v1_params::json(&params)?, 1);
    let mut h = Sha256::new();
    h.update(&stable_json);
    for r in &runs {
        let bytes =
            std::fs::read(args.out.join(&r.file)).with_context(|| format!("cannot read back {}", r.file))?;
        h.update(r.file.as_bytes());
        h.update([0u8]);
        h.update(&bytes);
    }
    let name = format!("scraper-bench-v{}:{}", args.version, hex(&h.finalize()));
    let wall_s = started.elapsed().as_secs_f64();
    let mut doc = serde_json::to_value(&stable)?;
    let obj = doc.as_object_mut().expect("a struct serialises to an object");
    obj.insert("params".into(), v1_params::value(&params)?);
    obj.insert("hash".into(), name.clone().into());
    obj.insert(
        "generated".into(),
        serde_json::json!({
            "note": "not hashed: how this copy was made",
            "tool_version": env!("CARGO_PKG_VERSION"), "jobs": jobs, "wall_s": wall_s,
        }),
    );
    let path = args.out.join("manifest.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    let rows: u64 = runs.iter().map(|r| r.rows).sum();
    let trips = runs.iter().filter(|r| r.ended == "trip").count();
    if args.json {
        println!(
            "{}",
            serde_json::json!({"hash": name, "runs": runs.len(), "rows": rows, "trips": trips,
                "wall_s": wall_s, "jobs": jobs, "manifest": path})
        );
    } else {
        println!(
            "{name}\n{} runs ({trips} ended by a trip), {rows} rows in {wall_s:.1} s ({jobs} jobs) → {}",
            runs.len(),
            path.display()
        );
    }
    Ok(())
}

/// `f` over `items` on `jobs` threads; results in item order, the first error wins.
fn parallel<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> Result<R> + Sync,
) -> Result<Vec<R>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<R>>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..jobs.min(items.len()) {
            scope.spawn(|| {
                loop {
                    let idx = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(idx) else { break };
                    let r = f(item);
                    let failed = r.is_err();
                    results.lock().expect("no poisoned lock")[idx] = Some(r);
                    if failed {
                        next.store(items.len(), Ordering::Relaxed);
                    }
                }
            });
        }
    });
    results.into_inner().expect("no poisoned lock").into_iter().flatten().collect()
}

fn write_run(params: &Params, sizes: &Sizes, r: &BenchRun, out: &Path, format: Format) -> Result<RunEntry> {
    let tick_ns = params.tick_ns();
    let stem = r.stem();
    let file = format!("{stem}.{}", format.extension());
    let path = out.join(&file);
    let spec = RunSpec {
        scenario: r.scenario(),
        faults: r.faults(tick_ns)?,
        seed: r.seed,
        ticks: (sizes.duration_s * 1.0e9 / tick_ns as f64).round() as u64,
    };
    let mut sink =
        Sink::create(&path, format).with_context(|| format!("cannot create {}", path.display()))?;
    let channel = channel_specs(params);
    let mut cells = Vec::with_capacity(HEADER.split(',').count());
    let (mut rows, mut end_tick, mut onset_tick) = (0u64, 0u64, None);
    let mut trip: Option<String> = None;
    let each = |o: &Outputs| {
        if trip.is_some() {
            return Ok(());
        }
        let tripped = o.trips.iter().enumerate().find_map(|(d, t)| t.map(|t| (d, t.kind.name())));
        // A trip ends the run at its tick, whether or not that tick is on the row grid.
        if (o.tick + 1).is_multiple_of(spec::EVERY) || tripped.is_some() {
            row::cells(o, &channel, &mut cells);
            sink.push(&cells)?;
            rows += 1;
            end_tick = o.tick;
            if onset_tick.is_none() && o.fault_mask != 0 {
                onset_tick = Some(o.tick);
            }
        }
        if let Some((d, cause)) = tripped {
            trip = Some(format!("{cause} on drive {d}"));
        }
        Ok(())
    };
    run::simulate(params, &spec, each)
        .and_then(|()| sink.finish())
        .with_context(|| format!("cannot write {}", path.display()))?;
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read back {}", path.display()))?;
    Ok(RunEntry {
        run: stem,
        file,
        split: r.split,
        fault: r.class,
        seed: r.seed,
        onset_s: r.onset_tick.map(|k| (k as f64 * tick_ns as f64) / 1.0e9),
        onset_tick,
        rows,
        ended: if trip.is_some() { "trip" } else { "completed" },
        end_tick,
        end_reason: trip,
        sha256: hex(&Sha256::digest(&bytes)),
    })
}
