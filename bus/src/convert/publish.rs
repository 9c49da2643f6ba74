//! What the node publishes: samples, truth with the fault labels, the switchgear part of the
//! status, and replies to operator requests. Clients decode them by field access.

use super::fault_code;
use crate::wire::*;
use core::fmt;
use sim_core::command::{ControlMode, Refusal};
use sim_core::fault::FaultTable;
use sim_core::outputs::{OperatorCommand, Outputs};

/// The value that goes with a refusal in an [`HmiReply`].
pub fn refusal_value(r: &Refusal) -> f64 {
    match *r {
        Refusal::ThermalStillHot { percent_of_trip, .. } => percent_of_trip,
        Refusal::UndervoltageStillPresent { volts } => volts,
        Refusal::RestartLockout { remaining_s } => remaining_s,
        Refusal::TripLatched { drive } | Refusal::PhaseFaultStillOn { drive } => f64::from(drive),
        _ => 0.0,
    }
}

/// A reply: accepted at `tick`, or rejected with a code, a value and a reason in words.
pub fn reply(request_id: u64, tick: u64, outcome: Result<(), (u32, f64, &dyn fmt::Display)>) -> HmiReply {
    let mut r = HmiReply { request_id, tick, ..Default::default() };
    match outcome {
        Ok(()) => r.accepted = 1,
        Err((code, value, why)) => {
            r.reason_code = code;
            r.value = value;
            let mut w = FixedWriter::new(&mut r.reason);
            let _ = fmt::Write::write_fmt(&mut w, format_args!("{why}"));
        }
    }
    r
}

/// The sample of the tick just stepped.
pub fn sample(o: &Outputs, wall_time_ns: u64) -> Sample {
    let m = &o.measured;
    Sample {
        tick: o.tick,
        sim_time_ns: o.t_ns,
        wall_time_ns,
        m_gn_nm: m[0],
        m_gp_nm: m[1],
        v_n_m_s: m[2],
        i0_a: m[3],
        i1_a: m[4],
        i2_a: m[5],
    }
}

/// The truth of the tick just stepped, with the fault table's labels.
pub fn truth(o: &Outputs, faults: &FaultTable, tick_ns: u64) -> Truth {
    let t = &o.truth;
    let mut out = Truth {
        tick: o.tick,
        sim_time_ns: o.t_ns,
        m_gn_nm: t[0],
        m_gp_nm: t[1],
        v_n_m_s: t[2],
        i0_a: t[3],
        i1_a: t[4],
        i2_a: t[5],
        k_z: o.k_z,
        f_max_n: o.spring_force_max_n,
        f_min_n: o.spring_force_min_n,
        me0_nm: o.motor_torque_nm[0],
        me1_nm: o.motor_torque_nm[1],
        me2_nm: o.motor_torque_nm[2],
        w0_rad_s: o.motor_speed_rad_s[0],
        w1_rad_s: o.motor_speed_rad_s[1],
        w2_rad_s: o.motor_speed_rad_s[2],
        fault_mask: o.fault_mask,
        ..Default::default()
    };
    for f in faults.iter() {
        let a = f.activation;
        let (channel, tendon, position_m) = super::fault_target::encode(&f.target);
        out.faults[f.kind.index()] = FaultLabel {
            kind: fault_code(f.kind),
            active: u8::from(a.is_active(o.t_ns)),
            drive_mask: f.drive_mask,
            channel,
            tendon,
            _pad: [0; 3],
            // The sample of tick k describes t = (k + 1)·dt.
            onset_tick: a.onset_ns.div_ceil(tick_ns).saturating_sub(1),
            onset_ns: a.onset_ns,
            end_ns: a.end_ns,
            ramp_ns: a.ramp_ns,
            magnitude: f.magnitude,
            effect: f.effect(o.t_ns),
            position_m,
        };
        out.fault_count += 1;
    }
    out
}

/// The switchgear part of a status (loop health and node fields are the node's).
pub fn fill_status(s: &mut Status, o: &Outputs) {
    s.tick = o.tick;
    s.sim_time_ns = o.t_ns;
    s.run_state = o.run_state.code();
    s.control_mode = match o.control_mode {
        ControlMode::Local => CONTROL_LOCAL,
        ControlMode::Remote => CONTROL_REMOTE,
    };
    s.estop = o.estop_latched.into();
    s.breaker_closed = o.breaker_closed.into();
    s.numerical_fault = o.numerical_fault.into();
    s.fault_mask = o.fault_mask;
    s.operator_command = match o.operator_command {
        OperatorCommand::None => OPERATOR_NONE,
        OperatorCommand::Start => OPERATOR_START,
        OperatorCommand::Stop => OPERATOR_STOP,
    };
    s.controller_request = o.controller_request;
    s.k_z = o.k_z;
    for d in 0..DRIVES {
        let ds = &mut s.drives[d];
        ds.control_voltage = o.control_voltage_on[d].into();
        ds.contactor = o.contactor_closed[d].into();
        match o.trips[d] {
            Some(t) => {
                ds.trip_code = t.kind.code();
                ds.trip_value = t.value;
                ds.trip_tick = t.tick;
            }
            None => {
                ds.trip_code = 0;
                ds.trip_value = 0.0;
                ds.trip_tick = 0;
            }
        }
        ds.thermal_fraction = o.thermal_fraction[d];
        ds.current_a = o.current_a[d];
        ds.motor_speed_rad_s = o.motor_speed_rad_s[d];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replies_carry_the_reason() {
        let r = reply(7, 42, Err((Refusal::EStopLatched.code(), 0.0, &Refusal::EStopLatched)));
        assert_eq!((r.request_id, r.tick, r.accepted, r.reason_code), (7, 42, 0, 1));
        assert_eq!(r.reason_text(), "e-stop latched, send reset first");
        let long = "é".repeat(200);
        let r = reply(1, 1, Err((1, 0.0, &long)));
        assert_eq!(r.reason_text().chars().count(), REASON_LEN / 2);
    }
}
