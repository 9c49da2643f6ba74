//! One tick's outputs as a dict: the CSV's columns (same names, same values as a dataset row)
//! and the switchgear status a controller reads.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use scraper_dataset::row::{self, Cell, HEADER};
use sim_core::command::{ControlMode, Verdict};
use sim_core::outputs::OperatorCommand;
use sim_core::transducers::{CHANNELS, ChannelSpec};
use sim_core::{Outputs, fault};

pub fn to_dict<'py>(
    py: Python<'py>,
    o: &Outputs,
    specs: &[ChannelSpec; CHANNELS],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let mut cells = Vec::with_capacity(HEADER.split(',').count());
    row::cells(o, specs, &mut cells);
    for (name, cell) in HEADER.split(',').zip(cells) {
        match cell {
            Cell::Int(v) => d.set_item(name, v)?,
            Cell::Float(v) => d.set_item(name, v)?,
            Cell::Text(v) => d.set_item(name, v)?,
        }
    }
    d.set_item("control", if o.control_mode == ControlMode::Remote { "remote" } else { "local" })?;
    for (i, on) in o.control_voltage_on.iter().enumerate() {
        d.set_item(format!("control_voltage{i}"), i64::from(*on))?;
    }
    for (i, x) in o.thermal_fraction.iter().enumerate() {
        d.set_item(format!("thermal{i}_fraction"), *x)?;
    }
    d.set_item("estop_latched", o.estop_latched)?;
    d.set_item("breaker_closed", o.breaker_closed)?;
    d.set_item(
        "operator_command",
        match o.operator_command {
            OperatorCommand::None => "none",
            OperatorCommand::Start => "start",
            OperatorCommand::Stop => "stop",
        },
    )?;
    d.set_item("controller_request", o.controller_request)?;
    d.set_item("faults_active", fault::label(o.fault_mask))?;
    d.set_item("numerical_fault", o.numerical_fault)?;
    Ok(d)
}

/// A command's verdict: `accepted`, or `refused: ` and the PLC's reason.
pub fn verdict_text(v: &Verdict) -> String {
    match v {
        Verdict::Accepted => "accepted".to_string(),
        Verdict::Rejected(r) => format!("refused: {r}"),
    }
}
