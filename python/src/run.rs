//! `scraper_sim.run(...)`: one offline run, as `scraper-sim batch` would write it for the same
//! arguments, handed over as columns (the Python side makes the DataFrame).

use crate::value_error;
use anyhow::bail;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList, PyString};
use scraper_dataset::plan::{MatrixText, plan};
use scraper_dataset::read::Values;
use scraper_dataset::row::{self, Cell, HEADER, Kind, kind};
use scraper_dataset::run::{self as dataset_run, RunSpec};
use sim_core::Params;
use sim_core::transducers::channel_specs;
use std::collections::HashMap;

/// The duration in seconds as the CLI's `--duration` text (`40s`, `0.5s`).
pub fn duration_text(duration_s: f64) -> String {
    format!("{duration_s}s")
}

/// `every` as the CLI takes it: at least 1.
pub fn check_every(every: i64) -> anyhow::Result<u64> {
    if every < 1 {
        bail!("--every {every}: expected an integer ≥ 1 (keep every Nth tick)");
    }
    Ok(every as u64)
}

/// The one run that `scenario`, the faults combined and `seed` name.
fn one_run(
    params: &Params,
    scenario: &str,
    faults: &[String],
    seed: &str,
    duration: &str,
) -> anyhow::Result<RunSpec> {
    if scenario.contains(',') || scenario == "all" {
        bail!("scenario `{scenario}`: one scenario a run (scraper_sim.dask.batch runs a matrix)");
    }
    if let Some(f) = faults.iter().find(|f| f.contains(',')) {
        bail!("--faults: `{f}`: one fault set a run (list its faults to combine them)");
    }
    let faults = if faults.is_empty() { "U0".to_string() } else { faults.join("+") };
    let text = MatrixText { scenarios: scenario, faults: &faults, seeds: Some(seed), duration };
    let mut specs = plan(params, &text, None)?;
    if specs.len() != 1 {
        bail!("--seeds {seed}: one seed a run");
    }
    Ok(specs.remove(0))
}

/// The kept rows of a run, column by column.
fn simulate(params: &Params, spec: &RunSpec, every: u64) -> Vec<Values> {
    let channel = channel_specs(params);
    let mut columns: Vec<Values> = HEADER
        .split(',')
        .map(|n| match kind(n) {
            Kind::Int => Values::Int(Vec::new()),
            Kind::Float => Values::Float(Vec::new()),
            Kind::Text => Values::Text(Vec::new()),
        })
        .collect();
    let mut cells = Vec::with_capacity(columns.len());
    let kept = dataset_run::simulate(params, spec, |o| {
        if (o.tick + 1).is_multiple_of(every) {
            row::cells(o, &channel, &mut cells);
            for (col, cell) in columns.iter_mut().zip(cells.drain(..)) {
                match (col, cell) {
                    (Values::Int(v), Cell::Int(x)) => v.push(x),
                    (Values::Float(v), Cell::Float(x)) => v.push(x),
                    (Values::Text(v), Cell::Text(x)) => v.push(x),
                    _ => unreachable!("cells come in HEADER's kinds"),
                }
            }
        }
        Ok(())
    });
    kept.expect("collecting into memory cannot fail");
    columns
}

/// Numbers as little-endian bytes (numpy reads them without a copy); text as `str`s, each
/// distinct value made once.
fn to_python<'py>(py: Python<'py>, columns: Vec<Values>) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for (name, col) in HEADER.split(',').zip(columns) {
        match col {
            Values::Int(v) => {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                out.set_item(name, ("<i8", PyBytes::new(py, &bytes)))?;
            }
            Values::Float(v) => {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                out.set_item(name, ("<f8", PyBytes::new(py, &bytes)))?;
            }
            Values::Text(v) => {
                let mut made: HashMap<String, Bound<'py, PyString>> = HashMap::new();
                let list = PyList::empty(py);
                for s in v {
                    let item = made.entry(s).or_insert_with_key(|s| PyString::new(py, s));
                    list.append(item.clone())?;
                }
                out.set_item(name, ("str", list))?;
            }
        }
    }
    Ok(out)
}

/// One run's columns: `{name: (dtype, data)}`, data as bytes for numbers and a list for text.
#[pyfunction]
#[pyo3(signature = (scenario, faults, seed, duration_s, every, noise, config, overrides))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &str,
    faults: Vec<String>,
    seed: &Bound<'py, PyAny>,
    duration_s: f64,
    every: i64,
    noise: bool,
    config: Option<String>,
    overrides: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let sets = crate::config::override_args(overrides)?;
    let seed = seed.str()?.to_string();
    let scenario = scenario.to_string();
    let columns = py
        .detach(move || -> anyhow::Result<Vec<Values>> {
            let mut params = crate::config::load(config.as_deref(), &sets)?;
            params.transducers.noise_enabled = noise;
            let spec = one_run(&params, &scenario, &faults, &seed, &duration_text(duration_s))?;
            let every = check_every(every)?;
            Ok(simulate(&params, &spec, every))
        })
        .map_err(value_error)?;
    to_python(py, columns)
}
