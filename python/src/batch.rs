//! The three steps of `scraper_sim.dask.batch`, each a call into scraper-dataset: plan the
//! matrix (on the client), write one run (in a task, on any worker), write the manifest (on the
//! client, from the tasks' row counts and hashes). A task gets the batch's arguments, not a
//! plan: every worker plans the same matrix from the same text, so index i is the same run
//! everywhere.

use crate::run::{check_every, duration_text};
use crate::value_error;
use anyhow::{Context, Result, bail};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use scraper_dataset::manifest::{Manifest, RunEntry};
use scraper_dataset::plan::{MatrixText, plan};
use scraper_dataset::run::RunSpec;
use scraper_dataset::sink::Format;
use scraper_dataset::write::{write_manifest, write_run};
use sim_core::Params;
use std::path::Path;

/// A batch's arguments, as `scraper-sim batch` takes them.
struct Job {
    params: Params,
    specs: Vec<RunSpec>,
    every: u64,
    format: Format,
}

#[allow(clippy::too_many_arguments)]
fn job(
    scenarios: &str,
    faults: &str,
    seeds: &str,
    duration_s: f64,
    noise: bool,
    every: i64,
    format: &str,
    config: Option<&str>,
    sets: &[String],
) -> Result<Job> {
    let every = check_every(every)?;
    let format: Format = format.parse().map_err(anyhow::Error::msg)?;
    let mut params = crate::config::load(config, sets)?;
    params.transducers.noise_enabled = noise;
    let text = MatrixText { scenarios, faults, seeds: Some(seeds), duration: &duration_text(duration_s) };
    let specs = plan(&params, &text, None)?;
    Ok(Job { params, specs, every, format })
}

/// Plans the batch and makes the output directory; returns the runs' file names in plan order.
#[pyfunction]
#[pyo3(signature = (scenarios, faults, seeds, duration_s, noise, every, format, config, overrides, out))]
#[allow(clippy::too_many_arguments)]
pub fn batch_plan(
    scenarios: &str,
    faults: &str,
    seeds: &str,
    duration_s: f64,
    noise: bool,
    every: i64,
    format: &str,
    config: Option<String>,
    overrides: Option<&Bound<'_, PyDict>>,
    out: std::path::PathBuf,
) -> PyResult<Vec<String>> {
    let sets = crate::config::override_args(overrides)?;
    let j = job(scenarios, faults, seeds, duration_s, noise, every, format, config.as_deref(), &sets)
        .map_err(value_error)?;
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create output directory {}", out.display()))
        .map_err(value_error)?;
    Ok(j.specs.iter().map(|s| s.file_name(j.format)).collect())
}

/// Writes run `index` of the batch into `out` (atomically); returns (file, rows, sha256).
#[pyfunction]
#[pyo3(signature = (scenarios, faults, seeds, duration_s, noise, every, format, config, overrides, out, index))]
#[allow(clippy::too_many_arguments)]
pub fn batch_write(
    py: Python<'_>,
    scenarios: &str,
    faults: &str,
    seeds: &str,
    duration_s: f64,
    noise: bool,
    every: i64,
    format: &str,
    config: Option<String>,
    overrides: Option<&Bound<'_, PyDict>>,
    out: std::path::PathBuf,
    index: usize,
) -> PyResult<(String, u64, String)> {
    let sets = crate::config::override_args(overrides)?;
    let (scenarios, faults, seeds, format) =
        (scenarios.to_string(), faults.to_string(), seeds.to_string(), format.to_string());
    py.detach(move || -> Result<(String, u64, String)> {
        let j =
            job(&scenarios, &faults, &seeds, duration_s, noise, every, &format, config.as_deref(), &sets)?;
        let Some(spec) = j.specs.get(index) else {
            bail!("run {index}: the batch has {} runs", j.specs.len());
        };
        let e = write_run(&j.params, None, spec, &out, j.every, j.format)?;
        Ok((e.file, e.rows, e.sha256))
    })
    .map_err(value_error)
}

/// Writes `out/manifest.json` from every run's (rows, sha256), in plan order; returns its path.
#[pyfunction]
#[pyo3(signature = (scenarios, faults, seeds, duration_s, noise, every, format, config, overrides, out, results))]
#[allow(clippy::too_many_arguments)]
pub fn batch_manifest(
    scenarios: &str,
    faults: &str,
    seeds: &str,
    duration_s: f64,
    noise: bool,
    every: i64,
    format: &str,
    config: Option<String>,
    overrides: Option<&Bound<'_, PyDict>>,
    out: std::path::PathBuf,
    results: Vec<(u64, String)>,
) -> PyResult<String> {
    let sets = crate::config::override_args(overrides)?;
    let make = || -> Result<String> {
        let j = job(scenarios, faults, seeds, duration_s, noise, every, format, config.as_deref(), &sets)?;
        if results.len() != j.specs.len() {
            bail!("{} results for a batch of {} runs", results.len(), j.specs.len());
        }
        let runs: Vec<RunEntry> = j
            .specs
            .iter()
            .zip(results)
            .map(|(s, (rows, sha256))| RunEntry::of(s, j.format, rows, sha256))
            .collect();
        let m = Manifest::new(j.params, &j.specs, j.every, runs);
        Ok(write_manifest(Path::new(&out), &m)?.display().to_string())
    };
    make().map_err(value_error)
}
