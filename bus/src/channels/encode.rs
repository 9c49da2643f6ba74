//! The JSON of each wire payload. Pure: the same payload gives the same bytes.

use super::names::*;
use crate::wire::*;
use serde_json::{Value, json};

/// A float as JSON: its exact shortest form, `null` when not finite.
fn f(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// `/scraper/samples`: the six measured channels of one tick.
pub fn sample_json(s: &Sample) -> Value {
    json!({
        "tick": s.tick,
        "sim_time_ns": s.sim_time_ns,
        "wall_time_ns": s.wall_time_ns,
        "m_gn_nm": f(s.m_gn_nm),
        "m_gp_nm": f(s.m_gp_nm),
        "v_n_m_s": f(s.v_n_m_s),
        "i0_a": f(s.i0_a),
        "i1_a": f(s.i1_a),
        "i2_a": f(s.i2_a),
    })
}

fn fault_label_json(l: &FaultLabel) -> Value {
    json!({
        "kind": fault_name(l.kind.into()),
        "kind_code": l.kind,
        "active": l.active,
        "drive_mask": l.drive_mask,
        // The target of a transducer or chain fault (0 when it has none): channel index + 1,
        // tendon code, position from the tail sprocket.
        "channel": l.channel,
        "tendon": l.tendon,
        "position_m": f(l.position_m),
        "onset_tick": l.onset_tick,
        "onset_ns": l.onset_ns,
        "end_ns": l.end_ns,
        "ramp_ns": l.ramp_ns,
        "magnitude": f(l.magnitude),
        "effect": f(l.effect),
    })
}

/// `/scraper/truth`: the noise-free channels, plant quantities and the faults in force (only
/// the slots in use, in slot order).
pub fn truth_json(t: &Truth) -> Value {
    let faults: Vec<Value> = t.faults.iter().filter(|l| l.kind != 0).map(fault_label_json).collect();
    json!({
        "tick": t.tick,
        "sim_time_ns": t.sim_time_ns,
        "m_gn_nm": f(t.m_gn_nm),
        "m_gp_nm": f(t.m_gp_nm),
        "v_n_m_s": f(t.v_n_m_s),
        "i0_a": f(t.i0_a),
        "i1_a": f(t.i1_a),
        "i2_a": f(t.i2_a),
        "k_z": f(t.k_z),
        "f_max_n": f(t.f_max_n),
        "f_min_n": f(t.f_min_n),
        "me0_nm": f(t.me0_nm),
        "me1_nm": f(t.me1_nm),
        "me2_nm": f(t.me2_nm),
        "w0_rad_s": f(t.w0_rad_s),
        "w1_rad_s": f(t.w1_rad_s),
        "w2_rad_s": f(t.w2_rad_s),
        "fault": sim_core::fault::label(t.fault_mask),
        "fault_mask": t.fault_mask,
        "faults": faults,
    })
}

fn drive_json(d: &DriveStatus) -> Value {
    json!({
        "control_voltage": d.control_voltage,
        "contactor": d.contactor,
        "trip": trip_name(d.trip_code),
        "trip_code": d.trip_code,
        "trip_value": f(d.trip_value),
        "trip_tick": d.trip_tick,
        "thermal_fraction": f(d.thermal_fraction),
        "current_a": f(d.current_a),
        "motor_speed_rad_s": f(d.motor_speed_rad_s),
    })
}

fn health_json(h: &LoopHealth) -> Value {
    json!({
        "lateness_ns": h.lateness_ns,
        "compute_ns": h.compute_ns,
        "cycle_ns": h.cycle_ns,
        "ticks": h.ticks,
        "misses": h.misses,
        "longest_miss_run": h.longest_miss_run,
        "overruns": h.overruns,
        "dropped_records": h.dropped_records,
        "fifo_granted": h.fifo_granted,
        "mlock_granted": h.mlock_granted,
        "affinity_granted": h.affinity_granted,
    })
}

/// `/scraper/status`: run state, modes, switchgear per drive and the loop's health (all zero
/// in an export from a recording, which has no loop).
pub fn status_json(s: &Status) -> Value {
    let drives: Vec<Value> = s.drives.iter().map(drive_json).collect();
    json!({
        "tick": s.tick,
        "sim_time_ns": s.sim_time_ns,
        "wall_time_ns": s.wall_time_ns,
        "tick_ns": s.tick_ns,
        "seed": s.seed,
        "run_state": run_state_name(s.run_state),
        "run_state_code": s.run_state,
        "control_mode": if s.control_mode == CONTROL_REMOTE { "remote" } else { "local" },
        "time_mode": time_mode_name(s.time_mode),
        "estop": s.estop,
        "breaker_closed": s.breaker_closed,
        "numerical_fault": s.numerical_fault,
        "controller_alive": s.controller_alive,
        "fault": sim_core::fault::label(s.fault_mask),
        "fault_mask": s.fault_mask,
        "operator_command": s.operator_command,
        "controller_request": s.controller_request,
        "last_reject_reason": s.last_reject_reason,
        "speed": f(s.speed),
        "k_z": f(s.k_z),
        "controller_heartbeat": s.controller_heartbeat,
        "rejected_commands": s.rejected_commands,
        "drives": drives,
        "health": health_json(&s.health),
    })
}

/// `/scraper/events`: one event with its kind and source by name (`fault` names the fault of
/// an injection or a clearing, `trip` the protection of a trip; `none` otherwise).
pub fn event_json(e: &Event) -> Value {
    let fault = match e.kind {
        EVENT_INJECT_FAULT | EVENT_CLEAR_FAULT => fault_name(e.arg0),
        _ => "none",
    };
    let trip = if e.kind == EVENT_TRIP { trip_name(u8::try_from(e.arg1).unwrap_or(u8::MAX)) } else { "none" };
    json!({
        "tick": e.tick,
        "seq": e.seq,
        "kind": event_kind_name(e.kind),
        "kind_code": e.kind,
        "source": source_name(e.source),
        "source_code": e.source,
        "accepted": e.accepted,
        "reason": e.reason,
        "arg0": e.arg0,
        "arg1": e.arg1,
        "value": f(e.value),
        "fault": fault,
        "trip": trip,
    })
}

/// `/scraper/alarms`: one detector verdict (`score` is `null` when the detector has none).
pub fn alarm_json(a: &Alarm) -> Value {
    json!({
        "tick": a.tick,
        "wall_time_ns": a.wall_time_ns,
        "alarm": a.alarm,
        "fault": fault_name(a.fault_code.into()),
        "fault_code": a.fault_code,
        "score": f(a.score),
    })
}
