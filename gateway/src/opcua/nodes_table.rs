//! The rows of the OPC UA variable table (see [`super::nodes`] for the types): change names,
//! units and ranges here; the address space, the reads and docs/gateways.md's tree follow.

use super::nodes::*;
use crate::image::Image;
use bus::catalog::{CATALOGUE, RunState};
use bus::wire::{CONTROL_REMOTE, DRIVES, FaultLabel, NO_END};

const V_RANGE: (f64, f64) = (-1.0, 2.0);
const M_G_RANGE: (f64, f64) = (-300_000.0, 300_000.0);
const F_RANGE: (f64, f64) = (-1_000_000.0, 2_000_000.0);
const I_RANGE: (f64, f64) = (0.0, 3_000.0);
const W_RANGE: (f64, f64) = (-20.0, 170.0);
const ME_RANGE: (f64, f64) = (-6_000.0, 6_000.0);

/// A chain channel, read through [`CHAIN_GETTERS`] by its name.
fn analog(folder: &str, name: &str, unit: Unit, range: (f64, f64), d: &str) -> Var {
    Var {
        folder: folder.into(),
        name: name.into(),
        description: d.into(),
        kind: Kind::Analog { unit, range },
        read: Read::Image(CHAIN_GETTERS[chain_index(name)]),
        write: None,
    }
}

/// Chain channels (true, then measured), by browse name.
const CHAIN_NAMES: [&str; 9] = [
    "v_n_m_s",
    "m_gn_nm",
    "m_gp_nm",
    "f_max_n",
    "f_min_n",
    "k_z",
    "v_n_meas_m_s",
    "m_gn_meas_nm",
    "m_gp_meas_nm",
];
const CHAIN_GETTERS: [fn(&Image) -> Value; 9] = [
    |i| Value::Double(i.v_n_m_s),
    |i| Value::Double(i.m_gn_nm),
    |i| Value::Double(i.m_gp_nm),
    |i| Value::Double(i.f_max_n),
    |i| Value::Double(i.f_min_n),
    |i| Value::Double(i.k_z),
    |i| Value::Double(i.v_n_meas_m_s),
    |i| Value::Double(i.m_gn_meas_nm),
    |i| Value::Double(i.m_gp_meas_nm),
];

fn chain_index(name: &str) -> usize {
    CHAIN_NAMES.iter().position(|n| *n == name).expect("a chain channel")
}

fn var(folder: &str, name: &str, kind: Kind, d: &str, read: Read) -> Var {
    Var { folder: folder.into(), name: name.into(), description: d.into(), kind, read, write: None }
}

/// Builds the table, in browse order.
pub(super) fn build() -> Vec<Var> {
    use Kind::*;
    let c = "Chain";
    let mut v = vec![
        analog(c, "v_n_m_s", M_S, V_RANGE, "chain speed at the head sprocket, true"),
        analog(c, "m_gn_nm", N_M, M_G_RANGE, "head sprocket torque, true"),
        analog(c, "m_gp_nm", N_M, M_G_RANGE, "tail sprocket torque, true"),
        analog(c, "f_max_n", NEWTON, F_RANGE, "largest chain segment force"),
        analog(c, "f_min_n", NEWTON, F_RANGE, "smallest chain segment force (negative: pushes)"),
        analog(c, "k_z", ONE, (0.0, 2.0), "loading coefficient k_z in force (0 empty, 1 rated)"),
        analog(c, "v_n_meas_m_s", M_S, V_RANGE, "chain speed at the head sprocket, measured"),
        analog(c, "m_gn_meas_nm", N_M, M_G_RANGE, "head sprocket torque, measured"),
        analog(c, "m_gp_meas_nm", N_M, M_G_RANGE, "tail sprocket torque, measured"),
    ];
    for d in 0..DRIVES {
        let f = format!("Drives/Drive{d}");
        let f = f.as_str();
        let a = |unit, range| Analog { unit, range };
        let drive = |g: fn(&Image, usize) -> Value| Read::Drive(d, g);
        v.extend([
            var(
                f,
                "current_a",
                a(AMPERE, I_RANGE),
                &format!("RMS current, true (CSV i{d}_a)"),
                drive(|i, d| Value::Double(i.i_a[d])),
            ),
            var(
                f,
                "current_meas_a",
                a(AMPERE, I_RANGE),
                &format!("RMS current, measured (CSV i{d}_meas_a)"),
                drive(|i, d| Value::Double(i.i_meas_a[d])),
            ),
            var(
                f,
                "speed_rad_s",
                a(RAD_S, W_RANGE),
                &format!("motor speed (CSV w{d}_rad_s)"),
                drive(|i, d| Value::Double(i.w_rad_s[d])),
            ),
            var(
                f,
                "me_nm",
                a(N_M, ME_RANGE),
                &format!("electromagnetic torque of the motor (CSV me{d}_nm)"),
                drive(|i, d| Value::Double(i.me_nm[d])),
            ),
            Var {
                write: Some(Write::Contactor(d)),
                ..var(
                    f,
                    "contactor",
                    Boolean,
                    "main contactor conducts; writable in remote control (true close)",
                    drive(|i, d| Value::Boolean(i.contactor[d])),
                )
            },
            Var {
                write: Some(Write::ControlVoltage(d)),
                ..var(
                    f,
                    "control_voltage",
                    Boolean,
                    "control voltage U_s on; writable in remote control (true on)",
                    drive(|i, d| Value::Boolean(i.control_voltage[d])),
                )
            },
            var(
                f,
                "trip",
                String,
                "trip cause (none, short_circuit, overload, …)",
                drive(|i, d| Value::String(trip_name(i.trip_code[d]).into())),
            ),
            var(
                f,
                "thermal_fraction",
                a(ONE, (0.0, 1.5)),
                "thermal image as a fraction of its trip level",
                drive(|i, d| Value::Double(i.thermal_fraction[d])),
            ),
        ]);
    }
    let p = "Plc";
    let im = Read::Image;
    v.extend([
        var(
            p,
            "run_state",
            String,
            "Stopped, Starting, Running, Stopping, Tripped or EStop",
            im(|i| Value::String(RunState::from_code(i.run_state).map_or("unknown", |r| r.name()).into())),
        ),
        var(
            p,
            "control_mode",
            String,
            "local or remote",
            im(|i| Value::String(if i.control_mode == CONTROL_REMOTE { "remote" } else { "local" }.into())),
        ),
        var(
            p,
            "estop_latched",
            Boolean,
            "the e-stop is latched (Reset clears it)",
            im(|i| Value::Boolean(i.estop_latched)),
        ),
        var(
            p,
            "breaker_closed",
            Boolean,
            "the supply breaker is closed",
            im(|i| Value::Boolean(i.breaker_closed)),
        ),
        var(
            p,
            "controller_alive",
            Boolean,
            "a remote controller's heartbeat is fresh",
            im(|i| Value::Boolean(i.controller_alive)),
        ),
        var(p, "tick", UInt64, "tick of the newest sample", im(|i| Value::UInt64(i.tick))),
        var(
            p,
            "sample_wall_time_ns",
            UInt64,
            "CLOCK_MONOTONIC (ns) at the node's publication of the newest sample",
            im(|i| Value::UInt64(i.sample_wall_time_ns)),
        ),
        Var {
            write: Some(Write::Heartbeat),
            ..var(
                p,
                "Heartbeat",
                UInt32,
                "remote control: change it at least every watchdog period to feed the node's watchdog",
                Read::Heartbeat,
            )
        },
    ]);
    let f = "Faults";
    v.extend([
        var(
            f,
            "active",
            String,
            "catalogue ids of the faults in force, comma-separated",
            im(|i| Value::String(fault_ids(i.fault_mask))),
        ),
        var(
            f,
            "fault_mask",
            UInt32,
            "faults in force, bit = catalogue index",
            im(|i| Value::UInt32(i.fault_mask)),
        ),
    ]);
    for (k, info) in CATALOGUE.iter().enumerate() {
        let folder = format!("Faults/Truth/{}", info.id);
        let folder = folder.as_str();
        let label = |g: fn(&FaultLabel) -> Value| Read::Label(k, g);
        let d = |what: &str| format!("truth label of {} ({}): {what}", info.id, info.name);
        v.extend([
            var(
                folder,
                "active",
                Boolean,
                &d("acts at this sample's time"),
                label(|l| Value::Boolean(l.active == 1)),
            ),
            var(folder, "magnitude", Double, &d(info.magnitude_unit), label(|l| Value::Double(l.magnitude))),
            var(
                folder,
                "effect",
                Double,
                &d("effect at this sample's time"),
                label(|l| Value::Double(l.effect)),
            ),
            var(
                folder,
                "target",
                String,
                &d("its target (drives d…, channel, tendon:position), empty for the default"),
                label(|l| Value::String(bus::convert::fault_target::text_of_label(l))),
            ),
            var(
                folder,
                "onset_tick",
                UInt64,
                &d("first tick at or after the onset"),
                label(|l| Value::UInt64(l.onset_tick)),
            ),
            var(
                folder,
                "lasts",
                Boolean,
                &d("lasts until cleared"),
                label(|l| Value::Boolean(l.end_ns == NO_END)),
            ),
        ]);
    }
    let h = "Health";
    v.extend([
        var(
            h,
            "lateness_p99_us",
            Analog { unit: MICROSECOND, range: (0.0, 100_000.0) },
            "wake-up lateness of the real-time loop, p99 over the run",
            im(|i| Value::Double(i.lateness_p99_ns as f64 / 1000.0)),
        ),
        var(h, "misses", UInt64, "deadlines skipped", im(|i| Value::UInt64(i.misses))),
        var(
            h,
            "overruns",
            UInt64,
            "ticks whose work took longer than one period",
            im(|i| Value::UInt64(i.overruns)),
        ),
    ]);
    v
}
