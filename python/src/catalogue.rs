//! The catalogues, from sim-core's own tables: scenarios (paper Table 4), faults (Table 5 and
//! the phase faults) with their magnitudes' units and ranges, and the inputs `Simulation.step`
//! takes.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use sim_core::fault::CATALOGUE;
use sim_core::scenario::{SCENARIO_DURATION_S, SCENARIOS};
use sim_core::simulation::{MAX_LOAD, MAX_RAMP_NS};

/// The scenarios S1–S8: times in seconds (None = does not happen), loads as k_z.
#[pyfunction]
pub fn scenarios(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    SCENARIOS
        .iter()
        .map(|s| {
            let d = PyDict::new(py);
            d.set_item("id", s.id)?;
            d.set_item("name", s.name)?;
            d.set_item("initial_load_k_z", s.initial_load)?;
            d.set_item("on_s", s.on_s)?;
            d.set_item("load_ramp_s", s.load_ramp_s)?;
            d.set_item("unload_ramp_s", s.unload_ramp_s)?;
            d.set_item("off_s", s.off_s)?;
            d.set_item("duration_s", SCENARIO_DURATION_S)?;
            Ok(d)
        })
        .collect()
}

/// The faults: id, name, the magnitude's unit, default and allowed range (inclusive).
#[pyfunction]
pub fn faults(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    CATALOGUE
        .iter()
        .map(|f| {
            let d = PyDict::new(py);
            d.set_item("id", f.id)?;
            d.set_item("name", f.name)?;
            d.set_item("magnitude_unit", f.magnitude_unit)?;
            d.set_item("default_magnitude", f.default_magnitude)?;
            d.set_item("magnitude_range", f.magnitude_range)?;
            Ok(d)
        })
        .collect()
}

/// What one input of `Simulation.step` is: its key, type, unit, allowed values and meaning.
struct InputInfo {
    key: &'static str,
    kind: &'static str,
    unit: &'static str,
    range: &'static str,
    what: &'static str,
}

const INPUTS: [InputInfo; 11] = [
    InputInfo {
        key: "control",
        kind: "str",
        unit: "",
        range: "local | remote",
        what: "control authority: the built-in sequencer or this controller",
    },
    InputInfo {
        key: "control_voltage",
        kind: "3 × bool",
        unit: "",
        range: "per drive 0, 1, 2",
        what: "control voltage U_s of each drive (remote control)",
    },
    InputInfo {
        key: "contactors",
        kind: "3 × bool",
        unit: "",
        range: "per drive 0, 1, 2",
        what: "main contactor of each drive closed (remote control)",
    },
    InputInfo {
        key: "operator_request",
        kind: "int",
        unit: "",
        range: "0 ≤ x < 2^32",
        what: "the controller's request to the operator (0 = none)",
    },
    InputInfo {
        key: "start",
        kind: "bool",
        unit: "",
        range: "True",
        what: "the operator's start (local: the sequencer starts; remote: a request)",
    },
    InputInfo { key: "stop", kind: "bool", unit: "", range: "True", what: "the operator's stop" },
    InputInfo {
        key: "estop",
        kind: "bool",
        unit: "",
        range: "True",
        what: "emergency stop: every contactor and the breaker open, latched",
    },
    InputInfo {
        key: "reset",
        kind: "bool",
        unit: "",
        range: "True",
        what: "clear latched trips and e-stop if no cause persists",
    },
    InputInfo {
        key: "load",
        kind: "float",
        unit: "k_z",
        range: "0 ≤ x ≤ 2",
        what: "loading coefficient target, reached over load_ramp_s",
    },
    InputInfo {
        key: "fault",
        kind: "str",
        unit: "",
        range: "U1 … U6, PS, PL; @onset; + combines",
        what: "inject faults (CLI grammar, U2@12.5s), default magnitudes",
    },
    InputInfo {
        key: "clear_fault",
        kind: "str",
        unit: "",
        range: "a fault id | all",
        what: "clear one fault kind or all",
    },
];

/// The inputs `Simulation.step` takes (plus `load_ramp_s`, seconds, with `load`).
#[pyfunction]
pub fn inputs(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let ramp = format!("0 ≤ x ≤ {} (with load)", MAX_RAMP_NS / 1_000_000_000);
    let mut out: Vec<Bound<'_, PyDict>> = INPUTS
        .iter()
        .map(|i| {
            let d = PyDict::new(py);
            d.set_item("key", i.key)?;
            d.set_item("type", i.kind)?;
            d.set_item("unit", i.unit)?;
            d.set_item(
                "range",
                if i.key == "load" { format!("0 ≤ x ≤ {MAX_LOAD}") } else { i.range.into() },
            )?;
            d.set_item("what", i.what)?;
            Ok(d)
        })
        .collect::<PyResult<_>>()?;
    let d = PyDict::new(py);
    d.set_item("key", "load_ramp_s")?;
    d.set_item("type", "float")?;
    d.set_item("unit", "s")?;
    d.set_item("range", ramp)?;
    d.set_item("what", "how long the load takes to reach its target (0 = at once)")?;
    out.push(d);
    Ok(out)
}

/// The keys `Simulation.step` takes, for its error message.
pub fn input_keys() -> String {
    let mut keys: Vec<&str> = INPUTS.iter().map(|i| i.key).collect();
    keys.push("load_ramp_s");
    keys.join(", ")
}
