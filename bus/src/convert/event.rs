//! Events: the encoder of a latched model command ([`command_event`]) and its inverse
//! ([`event_command`]), which recorders outside the node use to rebuild the inputs.

use super::{WireError, fault_code, fault_kind};
use crate::wire::*;
use sim_core::command::{Command, ControlFrame, ControlMode, DriveRequest, Verdict};
use sim_core::fault::FaultSpec;
use sim_core::params::StartOrder;

/// The event kind of a model command.
pub fn command_event_kind(c: &Command) -> u16 {
    match c {
        Command::Start { .. } => EVENT_START,
        Command::Stop => EVENT_STOP,
        Command::EStop => EVENT_ESTOP,
        Command::Reset => EVENT_RESET,
        Command::SetLoad { .. } => EVENT_SET_LOAD,
        Command::InjectFault(_) => EVENT_INJECT_FAULT,
        Command::ClearFault(_) => EVENT_CLEAR_FAULT,
        Command::SetControlMode(_) => EVENT_SET_CONTROL_MODE,
        Command::Control(_) => EVENT_CONTROL,
        Command::WatchdogExpired => EVENT_WATCHDOG_EXPIRED,
        Command::ControllerAlive => EVENT_CONTROLLER_ALIVE,
    }
}

/// Drive bits of a frame: bit d control voltage of drive d, bit 3 + d its contactor.
pub fn frame_bits(f: &ControlFrame) -> u64 {
    let mut bits = 0;
    for (d, r) in f.drives.iter().enumerate() {
        bits |= u64::from(r.control_voltage_on) << d;
        bits |= u64::from(r.contactor_closed) << (DRIVES + d);
    }
    bits
}

/// The event of drive `drive`'s protection trip (`seq` left 0 for the node to number): one
/// encoder for the node's events and the MCAP export's.
pub fn trip_event(drive: usize, t: &sim_core::switchgear::Trip) -> Event {
    Event {
        tick: t.tick,
        kind: EVENT_TRIP,
        source: SOURCE_PLANT,
        accepted: 1,
        arg0: drive as u64,
        arg1: t.kind.code().into(),
        value: t.value,
        ..Default::default()
    }
}

/// The event of one latched command and its verdict (`seq` left 0 for the node to number).
pub fn command_event(c: &Command, verdict: &Verdict, tick: u64, source: u8, heartbeat: u64) -> Event {
    let (accepted, reason) = match verdict {
        Verdict::Accepted => (1, 0),
        Verdict::Rejected(r) => (0, r.code()),
    };
    let mut e = Event { tick, kind: command_event_kind(c), source, accepted, reason, ..Default::default() };
    match *c {
        Command::Start { order } => {
            e.arg0 = match order {
                None => 0,
                Some(StartOrder::AuxiliaryFirst) => 1,
                Some(StartOrder::AllAtOnce) => 2,
            }
        }
        Command::SetLoad { target, ramp_ns } => {
            e.value = target;
            e.arg0 = ramp_ns;
        }
        Command::InjectFault(s) => {
            e.arg0 = fault_code(s.kind).into();
            e.arg1 = s.activation.onset_ns;
            e.value = s.magnitude;
        }
        Command::ClearFault(k) => e.arg0 = k.map_or(0, |k| fault_code(k).into()),
        Command::SetControlMode(m) => e.arg0 = u64::from(m == ControlMode::Remote),
        Command::Control(f) => {
            e.arg0 = frame_bits(&f);
            e.arg1 = heartbeat;
            e.value = f64::from(f.operator_request);
        }
        _ => {}
    }
    e
}

/// The model command an event stands for (the inverse of [`command_event`]);
/// [`WireError::NotACommand`] for the node's own events. An injected fault comes back with the
/// kind, onset and magnitude the event carries; its end, ramp and drives are on its
/// [`FaultLabel`] (the `truth` of the same tick).
pub fn event_command(e: &Event) -> Result<Command, WireError> {
    Ok(match e.kind {
        EVENT_START => Command::Start {
            order: match e.arg0 {
                0 => None,
                1 => Some(StartOrder::AuxiliaryFirst),
                2 => Some(StartOrder::AllAtOnce),
                code => return Err(WireError::UnknownStartOrder { code }),
            },
        },
        EVENT_STOP => Command::Stop,
        EVENT_ESTOP => Command::EStop,
        EVENT_RESET => Command::Reset,
        EVENT_SET_LOAD => Command::SetLoad { target: e.value, ramp_ns: e.arg0 },
        EVENT_INJECT_FAULT => {
            let kind = fault_kind(e.arg0)?.ok_or(WireError::UnknownFault { code: 0 })?;
            let mut f = FaultSpec::new(kind, e.arg1);
            f.magnitude = e.value;
            Command::InjectFault(f)
        }
        EVENT_CLEAR_FAULT => Command::ClearFault(fault_kind(e.arg0)?),
        EVENT_SET_CONTROL_MODE => Command::SetControlMode(match e.arg0 {
            0 => ControlMode::Local,
            1 => ControlMode::Remote,
            code => return Err(WireError::UnknownControlMode { code }),
        }),
        EVENT_CONTROL => {
            let mut frame = ControlFrame { operator_request: e.value as u32, ..Default::default() };
            for (d, r) in frame.drives.iter_mut().enumerate() {
                *r = DriveRequest {
                    control_voltage_on: e.arg0 & (1 << d) != 0,
                    contactor_closed: e.arg0 & (1 << (DRIVES + d)) != 0,
                };
            }
            Command::Control(frame)
        }
        EVENT_WATCHDOG_EXPIRED => Command::WatchdogExpired,
        EVENT_CONTROLLER_ALIVE => Command::ControllerAlive,
        kind => return Err(WireError::NotACommand { kind }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_events_stand_for_no_command() {
        for kind in [EVENT_TRIP, EVENT_CONTROL_REJECTED, EVENT_SNAPSHOT, EVENT_TIME_MODE, 0] {
            let e = Event { kind, ..Default::default() };
            assert_eq!(event_command(&e), Err(WireError::NotACommand { kind }));
        }
        let e = Event { kind: EVENT_START, arg0: 3, ..Default::default() };
        assert_eq!(event_command(&e), Err(WireError::UnknownStartOrder { code: 3 }));
    }
}
