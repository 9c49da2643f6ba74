//! The native part of the Python package `scraper_sim` (python/scraper_sim/ is the Python part).
//! Everything here is a thin layer over sim-core and scraper-dataset: the numbers and the files
//! come from the same code as the `scraper-sim` CLI's. Errors are `ValueError`s carrying the
//! CLI's one-line message.

mod batch;
mod catalogue;
mod config;
mod inputs;
mod outputs;
mod run;
mod simulation;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The error and its causes on one line, as the CLI prints them after `error: `.
pub(crate) fn one_line(e: &anyhow::Error) -> String {
    let mut s = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !s.contains(&c) {
            s.push_str(": ");
            s.push_str(&c);
        }
    }
    s.replace('\n', " ")
}

/// A `ValueError` with the CLI's message.
pub(crate) fn value_error(e: impl Into<anyhow::Error>) -> PyErr {
    PyValueError::new_err(one_line(&e.into()))
}

#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("COLUMNS", scraper_dataset::row::HEADER.split(',').collect::<Vec<_>>())?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(catalogue::scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(catalogue::faults, m)?)?;
    m.add_function(wrap_pyfunction!(catalogue::inputs, m)?)?;
    m.add_function(wrap_pyfunction!(config::configs, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch_plan, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch_write, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch_manifest, m)?)?;
    m.add_class::<simulation::Simulation>()?;
    Ok(())
}
