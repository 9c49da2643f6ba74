//! The inputs dict of `Simulation.step` as sim-core commands, checked the way `scraper-hmi`
//! checks the same inputs (the same one-line messages).

use anyhow::{Result, anyhow, bail};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sim_core::command::{Command, ControlFrame, ControlMode};
use sim_core::plant::DRIVES;
use sim_core::simulation::{MAX_LOAD, MAX_RAMP_NS};
use sim_core::{FaultKind, fault};

/// The commands of one inputs dict, in the order the PLC takes them: control authority first,
/// then reset, e-stop, stop, start, load, faults, and the controller's frame last. `latched` is
/// the frame in force, for drives the dict leaves out.
pub fn commands(inputs: &Bound<'_, PyDict>, latched: ControlFrame) -> Result<Vec<Command>> {
    let known = crate::catalogue::input_keys();
    for k in inputs.keys() {
        let k: String = k.extract().map_err(|_| anyhow!("inputs: key {k}: expected a string"))?;
        if !known.split(", ").any(|n| n == k) {
            bail!("inputs: unknown key `{k}`: expected one of {known}");
        }
    }
    let get = |key: &str| inputs.get_item(key).ok().flatten();
    let mut out = Vec::new();
    if let Some(v) = get("control") {
        let mode: String = v.extract().map_err(|_| anyhow!("control {v}: expected local or remote"))?;
        out.push(Command::SetControlMode(match mode.as_str() {
            "local" => ControlMode::Local,
            "remote" => ControlMode::Remote,
            _ => bail!("control {mode}: expected local or remote"),
        }));
    }
    for (key, cmd) in [
        ("reset", Command::Reset),
        ("estop", Command::EStop),
        ("stop", Command::Stop),
        ("start", Command::Start { order: None }),
    ] {
        if let Some(v) = get(key)
            && flag(key, &v)?
        {
            out.push(cmd);
        }
    }
    if let Some(v) = get("load") {
        let target: f64 = v.extract().map_err(|_| anyhow!("load {v}: expected a number (k_z)"))?;
        if !target.is_finite() || !(0.0..=MAX_LOAD).contains(&target) {
            bail!("load {target}: k_z must be finite and 0 ≤ k_z ≤ {MAX_LOAD}");
        }
        let ramp_s: f64 = match get("load_ramp_s") {
            Some(r) => r.extract().map_err(|_| anyhow!("load_ramp_s {r}: expected a number of seconds"))?,
            None => 0.0,
        };
        let max_s = MAX_RAMP_NS as f64 * 1e-9;
        if !ramp_s.is_finite() || !(0.0..=max_s).contains(&ramp_s) {
            bail!("load_ramp_s {ramp_s}: expected 0 ≤ x ≤ {max_s} s");
        }
        out.push(Command::SetLoad { target, ramp_ns: (ramp_s * 1e9).round() as u64 });
    } else if get("load_ramp_s").is_some() {
        bail!("load_ramp_s: only with load");
    }
    if let Some(v) = get("fault") {
        let text: String = v.extract().map_err(|_| anyhow!("fault {v}: expected text such as U2@12.5s"))?;
        for spec in fault::parse_fault_arg(&text).map_err(|e| anyhow!("--fault: {e}"))? {
            spec.validate().map_err(|e| anyhow!("--fault: {e}"))?;
            out.push(Command::InjectFault(spec));
        }
    }
    if let Some(v) = get("clear_fault") {
        let text: String = v.extract().map_err(|_| anyhow!("clear_fault {v}: expected a fault id or all"))?;
        let kind = if text.eq_ignore_ascii_case("all") {
            None
        } else {
            Some(text.parse::<FaultKind>().map_err(anyhow::Error::msg)?)
        };
        out.push(Command::ClearFault(kind));
    }
    let (voltage, contactors, request) = (get("control_voltage"), get("contactors"), get("operator_request"));
    if voltage.is_some() || contactors.is_some() || request.is_some() {
        let mut frame = latched;
        if let Some(v) = voltage {
            for (d, on) in drives("control_voltage", &v)?.into_iter().enumerate() {
                frame.drives[d].control_voltage_on = on;
            }
        }
        if let Some(v) = contactors {
            for (d, on) in drives("contactors", &v)?.into_iter().enumerate() {
                frame.drives[d].contactor_closed = on;
            }
        }
        if let Some(v) = request {
            frame.operator_request =
                v.extract().map_err(|_| anyhow!("operator_request {v}: expected an integer 0 ≤ x < 2^32"))?;
        }
        out.push(Command::Control(frame));
    }
    Ok(out)
}

fn flag(key: &str, v: &Bound<'_, PyAny>) -> Result<bool> {
    v.extract::<bool>().map_err(|_| anyhow!("{key} {v}: expected True or False"))
}

/// Three booleans, one per drive (0, 1 main; 2 auxiliary).
fn drives(key: &str, v: &Bound<'_, PyAny>) -> Result<[bool; DRIVES]> {
    let bad = || anyhow!("{key} {v}: expected {DRIVES} booleans, drives 0, 1 (main) and 2 (auxiliary)");
    let list: Vec<bool> = v.extract().map_err(|_| bad())?;
    list.try_into().map_err(|_| bad())
}
