//! Parameter sets: the configs bundled into the wheel (no repository needed once installed) or
//! a TOML file, with `section.key=value` overrides from a dict.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use sim_core::Params;

/// The bundled configs: name, the path the CLI knows them by (it names them in errors), text.
const BUNDLED: [(&str, &str, &str); 2] = [
    ("joy-bls", "configs/joy-bls.toml", sim_core::params::DEFAULT_TOML),
    ("joy-bls-paper", "configs/joy-bls-paper.toml", include_str!("../../configs/joy-bls-paper.toml")),
];

/// The bundled parameter sets, name → TOML text.
#[pyfunction]
pub fn configs() -> Vec<(&'static str, &'static str)> {
    BUNDLED.iter().map(|(name, _, text)| (*name, *text)).collect()
}

/// The overrides dict as the CLI's `--set` arguments: `{"chain.nodes_per_tendon": 30}` →
/// `chain.nodes_per_tendon=30`. Strings pass as typed (a bare word stands for a string).
pub fn override_args(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let Some(d) = overrides else { return Ok(Vec::new()) };
    let mut out = Vec::with_capacity(d.len());
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            PyValueError::new_err(format!("overrides: key {k}: expected a string section.key"))
        })?;
        let value = if v.is_instance_of::<PyBool>() {
            v.extract::<bool>()?.to_string()
        } else if v.is_instance_of::<PyInt>() {
            v.str()?.to_string()
        } else if v.is_instance_of::<PyFloat>() {
            // Rust's shortest round-trip form is a TOML float (or `NaN`/`inf`, refused below).
            let x: f64 = v.extract()?;
            if x.is_finite() { format!("{x:?}") } else { x.to_string() }
        } else if v.is_instance_of::<PyString>() {
            v.extract::<String>()?
        } else {
            return Err(PyValueError::new_err(format!(
                "--set {key}={}: expected a number, a boolean or a string",
                v.repr()?
            )));
        };
        out.push(format!("{key}={value}"));
    }
    Ok(out)
}

/// The parameter set: `config` None (the default joy-bls), a bundled name, or a TOML file's path.
pub fn load(config: Option<&str>, overrides: &[String]) -> anyhow::Result<Params> {
    let bundled = match config {
        None => Some(&BUNDLED[0]),
        Some(c) if !std::path::Path::new(c).exists() => BUNDLED.iter().find(|(n, p, _)| c == *n || c == *p),
        Some(_) => None,
    };
    Ok(match (bundled, config) {
        (Some((_, path, text)), _) => sim_core::params::load_params_text(text, path, overrides)?,
        (None, Some(path)) => sim_core::params::load_params(std::path::Path::new(path), overrides)?,
        (None, None) => unreachable!("None is the default config"),
    })
}
