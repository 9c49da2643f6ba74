//! Names of the wire codes, as the channels spell them.

use crate::wire::*;
use sim_core::fault::FaultKind;
use sim_core::switchgear::{RunState, TripKind};

/// The name of an `EVENT_*` kind (`unknown` for a code this build does not know).
pub fn event_kind_name(kind: u16) -> &'static str {
    match kind {
        EVENT_START => "start",
        EVENT_STOP => "stop",
        EVENT_ESTOP => "estop",
        EVENT_RESET => "reset",
        EVENT_SET_LOAD => "set_load",
        EVENT_INJECT_FAULT => "inject_fault",
        EVENT_CLEAR_FAULT => "clear_fault",
        EVENT_SET_CONTROL_MODE => "set_control_mode",
        EVENT_CONTROL => "control",
        EVENT_WATCHDOG_EXPIRED => "watchdog_expired",
        EVENT_CONTROLLER_ALIVE => "controller_alive",
        EVENT_TRIP => "trip",
        EVENT_CONTROL_REJECTED => "control_rejected",
        EVENT_RECORDING_DROPPED => "recording_dropped",
        EVENT_SNAPSHOT => "snapshot",
        EVENT_TIME_MODE => "time_mode",
        _ => "unknown",
    }
}

/// The name of a `SOURCE_*` code; `recording` is what an export from a recording says where
/// the file does not keep who sent a command.
pub fn source_name(source: u8) -> &'static str {
    match source {
        SOURCE_NODE => "node",
        SOURCE_TIMELINE => "timeline",
        SOURCE_HMI => "hmi",
        SOURCE_CONTROLLER => "controller",
        SOURCE_PLANT => "plant",
        SOURCE_RECORDING => "recording",
        _ => "unknown",
    }
}

/// `Event::source` of a command an export read from a recording, which does not keep its
/// sender (not a code the node publishes).
pub const SOURCE_RECORDING: u8 = 255;

/// The id of a fault code (1 = `U1` …), `none` for 0.
pub fn fault_name(code: u64) -> &'static str {
    usize::try_from(code)
        .ok()
        .and_then(|c| c.checked_sub(1))
        .and_then(FaultKind::from_index)
        .map_or(if code == 0 { "none" } else { "unknown" }, FaultKind::id)
}

/// The CSV name of a trip code (`none` for 0).
pub fn trip_name(code: u8) -> &'static str {
    if code == 0 {
        return "none";
    }
    TripKind::from_code(code).map_or("unknown", TripKind::name)
}

/// The name of a `TIME_*` code.
pub fn time_mode_name(code: u8) -> &'static str {
    match code {
        TIME_REALTIME => "realtime",
        TIME_AFAP => "afap",
        TIME_PAUSED => "paused",
        TIME_LOCKSTEP => "lockstep",
        _ => "unknown",
    }
}

/// The name of a `RunState` code, as in the CSV's `run_state` column.
pub fn run_state_name(code: u8) -> &'static str {
    RunState::from_code(code).map_or("unknown", |s| s.name())
}
