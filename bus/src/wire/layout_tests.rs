//! Layout guard of every wire type: size, alignment and each field's offset, with no implicit
//! padding. Also writes the layouts to `target/wire-layout.json` for the Python ctypes mirror.

use super::*;
use core::mem::{align_of, offset_of, size_of, size_of_val};
use iceoryx2::prelude::ZeroCopySend;
use std::fmt::Write as _;

struct FieldLayout {
    name: &'static str,
    ty: &'static str,
    offset: usize,
    size: usize,
}

struct TypeLayout {
    name: &'static str,
    type_name: &'static str,
    size: usize,
    align: usize,
    fields: Vec<FieldLayout>,
}

/// `layout!(Type, size, align, { field: "type" @ offset, … })` checks the type and describes it.
macro_rules! layout {
    ($t:ident, $size:expr, $align:expr, { $($f:ident : $ty:literal @ $off:expr),* $(,)? }) => {{
        let v = <$t>::default();
        let fields = vec![$(FieldLayout { name: stringify!($f), ty: $ty, offset: offset_of!($t, $f), size: size_of_val(&v.$f) }),*];
        let expected: Vec<usize> = vec![$($off),*];
        let l = TypeLayout {
            name: stringify!($t),
            // SAFETY: `type_name` only returns the `#[type_name]` literal.
            type_name: unsafe { <$t as ZeroCopySend>::type_name() },
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields,
        };
        assert_eq!(l.size, $size, "size of {}", l.name);
        assert_eq!(l.align, $align, "alignment of {}", l.name);
        for (f, e) in l.fields.iter().zip(&expected) {
            assert_eq!(f.offset, *e, "offset of {}.{}", l.name, f.name);
        }
        let mut end = 0;
        for f in &l.fields {
            assert_eq!(f.offset, end, "implicit padding before {}.{}", l.name, f.name);
            end = f.offset + f.size;
        }
        assert_eq!(end, l.size, "implicit padding at the end of {}", l.name);
        // `.v2` for the types of wire version 2, `.v3` for those version 3 changed; a service
        // added later starts at `.v1`.
        let versioned = l.type_name.rsplit_once(".v").is_some_and(|(_, n)| n.parse::<u32>().is_ok_and(|n| n >= 1));
        assert!(l.type_name.starts_with("scraper.") && versioned, "{}", l.type_name);
        l
    }};
}

fn sample() -> TypeLayout {
    layout!(Sample, 72, 8, {
        tick: "u64" @ 0, sim_time_ns: "u64" @ 8, wall_time_ns: "u64" @ 16,
        m_gn_nm: "f64" @ 24, m_gp_nm: "f64" @ 32, v_n_m_s: "f64" @ 40,
        i0_a: "f64" @ 48, i1_a: "f64" @ 56, i2_a: "f64" @ 64,
    })
}

fn fault_label() -> TypeLayout {
    layout!(FaultLabel, 64, 8, {
        kind: "u8" @ 0, active: "u8" @ 1, drive_mask: "u8" @ 2, channel: "u8" @ 3, tendon: "u8" @ 4,
        _pad: "u8[3]" @ 5, onset_tick: "u64" @ 8, onset_ns: "u64" @ 16, end_ns: "u64" @ 24,
        ramp_ns: "u64" @ 32, magnitude: "f64" @ 40, effect: "f64" @ 48, position_m: "f64" @ 56,
    })
}

fn truth() -> TypeLayout {
    layout!(Truth, 2192, 8, {
        tick: "u64" @ 0, sim_time_ns: "u64" @ 8,
        m_gn_nm: "f64" @ 16, m_gp_nm: "f64" @ 24, v_n_m_s: "f64" @ 32,
        i0_a: "f64" @ 40, i1_a: "f64" @ 48, i2_a: "f64" @ 56,
        k_z: "f64" @ 64, f_max_n: "f64" @ 72, f_min_n: "f64" @ 80,
        me0_nm: "f64" @ 88, me1_nm: "f64" @ 96, me2_nm: "f64" @ 104,
        w0_rad_s: "f64" @ 112, w1_rad_s: "f64" @ 120, w2_rad_s: "f64" @ 128,
        fault_mask: "u32" @ 136, fault_count: "u32" @ 140, faults: "FaultLabel[32]" @ 144,
    })
}

fn drive_status() -> TypeLayout {
    layout!(DriveStatus, 48, 8, {
        control_voltage: "u8" @ 0, contactor: "u8" @ 1, trip_code: "u8" @ 2, _pad: "u8[5]" @ 3,
        trip_value: "f64" @ 8, trip_tick: "u64" @ 16, thermal_fraction: "f64" @ 24,
        current_a: "f64" @ 32, motor_speed_rad_s: "f64" @ 40,
    })
}

fn loop_health() -> TypeLayout {
    layout!(LoopHealth, 144, 8, {
        lateness_ns: "u64[4]" @ 0, compute_ns: "u64[4]" @ 32, cycle_ns: "u64[4]" @ 64,
        ticks: "u64" @ 96, misses: "u64" @ 104, longest_miss_run: "u64" @ 112, overruns: "u64" @ 120,
        dropped_records: "u64" @ 128, fifo_granted: "u8" @ 136, mlock_granted: "u8" @ 137,
        affinity_granted: "u8" @ 138, _pad: "u8[5]" @ 139,
    })
}

fn status() -> TypeLayout {
    layout!(Status, 384, 8, {
        tick: "u64" @ 0, sim_time_ns: "u64" @ 8, wall_time_ns: "u64" @ 16, tick_ns: "u64" @ 24, seed: "u64" @ 32,
        run_state: "u8" @ 40, control_mode: "u8" @ 41, time_mode: "u8" @ 42, estop: "u8" @ 43,
        breaker_closed: "u8" @ 44, numerical_fault: "u8" @ 45, controller_alive: "u8" @ 46, _pad: "u8" @ 47,
        fault_mask: "u32" @ 48, operator_command: "u32" @ 52, controller_request: "u32" @ 56,
        last_reject_reason: "u32" @ 60, speed: "f64" @ 64, k_z: "f64" @ 72,
        controller_heartbeat: "u64" @ 80, rejected_commands: "u64" @ 88,
        drives: "DriveStatus[3]" @ 96, health: "LoopHealth" @ 240,
    })
}

fn event() -> TypeLayout {
    layout!(Event, 48, 8, {
        tick: "u64" @ 0, seq: "u64" @ 8, kind: "u16" @ 16, source: "u8" @ 18, accepted: "u8" @ 19,
        reason: "u32" @ 20, arg0: "u64" @ 24, arg1: "u64" @ 32, value: "f64" @ 40,
    })
}

fn control_command() -> TypeLayout {
    layout!(ControlCommand, 32, 8, {
        for_tick: "u64" @ 0, heartbeat: "u64" @ 8, control_voltage: "u8[3]" @ 16, contactor: "u8[3]" @ 19,
        _pad: "u8[2]" @ 22, operator_request: "u32" @ 24, _pad2: "u32" @ 28,
    })
}

fn hmi_request() -> TypeLayout {
    layout!(HmiRequest, 344, 8, {
        request_id: "u64" @ 0, expires_unix_ns: "u64" @ 8, kind: "u32" @ 16, flags: "u32" @ 20,
        f64_args: "f64[4]" @ 24, u64_args: "u64[4]" @ 56, text: "u8[256]" @ 88,
    })
}

fn alarm() -> TypeLayout {
    layout!(Alarm, 32, 8, {
        tick: "u64" @ 0, score: "f64" @ 8, wall_time_ns: "u64" @ 16, alarm: "u8" @ 24,
        fault_code: "u8" @ 25, _pad: "u8[6]" @ 26,
    })
}

fn hmi_reply() -> TypeLayout {
    layout!(HmiReply, 128, 8, {
        request_id: "u64" @ 0, tick: "u64" @ 8, accepted: "u8" @ 16, _pad: "u8[3]" @ 17,
        reason_code: "u32" @ 20, value: "f64" @ 24, reason: "u8[96]" @ 32,
    })
}

fn routed_hmi_request() -> TypeLayout {
    layout!(RoutedHmiRequest, 352, 8, { client_id: "u64" @ 0, request: "HmiRequest" @ 8 })
}

fn routed_hmi_reply() -> TypeLayout {
    layout!(RoutedHmiReply, 136, 8, { client_id: "u64" @ 0, reply: "HmiReply" @ 8 })
}

#[test]
fn sample_layout() {
    sample();
}

#[test]
fn truth_layout() {
    fault_label();
    truth();
}

#[test]
fn status_layout() {
    drive_status();
    loop_health();
    status();
}

#[test]
fn event_layout() {
    event();
}

#[test]
fn control_command_layout() {
    control_command();
}

#[test]
fn hmi_layouts() {
    hmi_request();
    hmi_reply();
    routed_hmi_request();
    routed_hmi_reply();
}

/// The constants the Python side needs beside the layouts.
fn constants() -> Vec<(&'static str, u64)> {
    vec![
        ("WIRE_VERSION", u64::from(WIRE_VERSION)),
        ("FOR_NEXT_TICK", FOR_NEXT_TICK),
        ("NO_END", NO_END),
        ("FAULT_SLOTS", FAULT_SLOTS as u64),
        ("HMI_TEXT_LEN", HMI_TEXT_LEN as u64),
        ("REASON_LEN", REASON_LEN as u64),
        ("MAX_SNAPSHOT_PATH_LEN", MAX_SNAPSHOT_PATH_LEN as u64),
        ("MAX_FAULT_TIME_NS", MAX_FAULT_TIME_NS),
        ("MAX_STEP_TICKS", MAX_STEP_TICKS),
        ("IDLE_STATUS_PERIOD_NS", IDLE_STATUS_PERIOD_NS),
        ("OPERATOR_NONE", OPERATOR_NONE.into()),
        ("OPERATOR_START", OPERATOR_START.into()),
        ("OPERATOR_STOP", OPERATOR_STOP.into()),
        ("CONTROL_LOCAL", CONTROL_LOCAL.into()),
        ("CONTROL_REMOTE", CONTROL_REMOTE.into()),
        ("TIME_REALTIME", TIME_REALTIME.into()),
        ("TIME_AFAP", TIME_AFAP.into()),
        ("TIME_PAUSED", TIME_PAUSED.into()),
        ("TIME_LOCKSTEP", TIME_LOCKSTEP.into()),
        ("TIME_RESUME", TIME_RESUME.into()),
        ("HMI_START", HMI_START.into()),
        ("HMI_STOP", HMI_STOP.into()),
        ("HMI_ESTOP", HMI_ESTOP.into()),
        ("HMI_RESET", HMI_RESET.into()),
        ("HMI_SET_LOAD", HMI_SET_LOAD.into()),
        ("HMI_INJECT_FAULT", HMI_INJECT_FAULT.into()),
        ("HMI_CLEAR_FAULT", HMI_CLEAR_FAULT.into()),
        ("HMI_SET_CONTROL_MODE", HMI_SET_CONTROL_MODE.into()),
        ("HMI_PING", HMI_PING.into()),
        ("HMI_SET_TIME_MODE", HMI_SET_TIME_MODE.into()),
        ("HMI_STEP", HMI_STEP.into()),
        ("HMI_SNAPSHOT", HMI_SNAPSHOT.into()),
        ("HMI_PLAY_SCENARIO", HMI_PLAY_SCENARIO.into()),
        ("HMI_FLAG_DEFAULT_MAGNITUDE", HMI_FLAG_DEFAULT_MAGNITUDE.into()),
        ("HMI_FLAG_ABSOLUTE_ONSET", HMI_FLAG_ABSOLUTE_ONSET.into()),
        ("HMI_DRIVE_MASK_SHIFT", HMI_DRIVE_MASK_SHIFT.into()),
        ("HMI_CHANNEL_SHIFT", HMI_CHANNEL_SHIFT.into()),
        ("HMI_TENDON_SHIFT", HMI_TENDON_SHIFT.into()),
        ("TENDON_UPPER", TENDON_UPPER.into()),
        ("TENDON_LOWER", TENDON_LOWER.into()),
        ("TENDON_BOTH", TENDON_BOTH.into()),
        ("REASON_INVALID", REASON_INVALID.into()),
        ("REASON_NOT_SUPPORTED", REASON_NOT_SUPPORTED.into()),
        ("REASON_PAST_TICK", REASON_PAST_TICK.into()),
        ("REASON_TOO_FAR_AHEAD", REASON_TOO_FAR_AHEAD.into()),
        ("REASON_TOO_MANY", REASON_TOO_MANY.into()),
        ("REASON_NOT_PAUSED", REASON_NOT_PAUSED.into()),
        ("REASON_BUSY", REASON_BUSY.into()),
        ("REASON_IO", REASON_IO.into()),
        ("REASON_CONFLICT", REASON_CONFLICT.into()),
        ("REASON_STALE_HEARTBEAT", REASON_STALE_HEARTBEAT.into()),
        ("REASON_EXPIRED", REASON_EXPIRED.into()),
        ("EVENT_START", EVENT_START.into()),
        ("EVENT_STOP", EVENT_STOP.into()),
        ("EVENT_ESTOP", EVENT_ESTOP.into()),
        ("EVENT_RESET", EVENT_RESET.into()),
        ("EVENT_SET_LOAD", EVENT_SET_LOAD.into()),
        ("EVENT_INJECT_FAULT", EVENT_INJECT_FAULT.into()),
        ("EVENT_CLEAR_FAULT", EVENT_CLEAR_FAULT.into()),
        ("EVENT_SET_CONTROL_MODE", EVENT_SET_CONTROL_MODE.into()),
        ("EVENT_CONTROL", EVENT_CONTROL.into()),
        ("EVENT_WATCHDOG_EXPIRED", EVENT_WATCHDOG_EXPIRED.into()),
        ("EVENT_CONTROLLER_ALIVE", EVENT_CONTROLLER_ALIVE.into()),
        ("EVENT_TRIP", EVENT_TRIP.into()),
        ("EVENT_CONTROL_REJECTED", EVENT_CONTROL_REJECTED.into()),
        ("EVENT_RECORDING_DROPPED", EVENT_RECORDING_DROPPED.into()),
        ("EVENT_SNAPSHOT", EVENT_SNAPSHOT.into()),
        ("EVENT_TIME_MODE", EVENT_TIME_MODE.into()),
        ("SOURCE_NODE", SOURCE_NODE.into()),
        ("SOURCE_TIMELINE", SOURCE_TIMELINE.into()),
        ("SOURCE_HMI", SOURCE_HMI.into()),
        ("SOURCE_CONTROLLER", SOURCE_CONTROLLER.into()),
        ("SOURCE_PLANT", SOURCE_PLANT.into()),
    ]
}

/// Every layout as JSON: `{"wire_version", "types": [{name, type_name, size, align, fields:
/// [{name, type, offset, size}]}], "constants": {…}}`.
fn layout_json(types: &[TypeLayout]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{{\n  \"wire_version\": {WIRE_VERSION},\n  \"types\": [");
    for (i, t) in types.iter().enumerate() {
        let _ = writeln!(
            s,
            "    {{\"name\": \"{}\", \"type_name\": \"{}\", \"size\": {}, \"align\": {}, \"fields\": [",
            t.name, t.type_name, t.size, t.align
        );
        for (j, f) in t.fields.iter().enumerate() {
            let comma = if j + 1 < t.fields.len() { "," } else { "" };
            let _ = writeln!(
                s,
                "      {{\"name\": \"{}\", \"type\": \"{}\", \"offset\": {}, \"size\": {}}}{comma}",
                f.name, f.ty, f.offset, f.size
            );
        }
        let comma = if i + 1 < types.len() { "," } else { "" };
        let _ = writeln!(s, "    ]}}{comma}");
    }
    s.push_str("  ],\n  \"constants\": {\n");
    let c = constants();
    for (i, (k, v)) in c.iter().enumerate() {
        let comma = if i + 1 < c.len() { "," } else { "" };
        let _ = writeln!(s, "    \"{k}\": {v}{comma}");
    }
    s.push_str("  }\n}\n");
    s
}

#[test]
fn writes_wire_layout_json() {
    // Nested types first, so that a reader can build them in order.
    let types = [
        sample(),
        fault_label(),
        truth(),
        drive_status(),
        loop_health(),
        status(),
        event(),
        control_command(),
        hmi_request(),
        hmi_reply(),
        routed_hmi_request(),
        routed_hmi_reply(),
        alarm(),
    ];
    let json = layout_json(&types);
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target"));
    std::fs::create_dir_all(&target).unwrap();
    let path = target.join("wire-layout.json");
    std::fs::write(&path, &json).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    assert!(json.contains("\"scraper.Sample.v2\""));
}
