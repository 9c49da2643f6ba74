//! Pure conversions between the wire types and `sim_core`: validation of what arrives (invalid
//! values give an error with the reason, never a panic; non-finite floats are rejected) and
//! encoding of what the node publishes. Each encoder has its decoder beside it:
//!
//! - here: [`ControlCommand`] ↔ [`ControlFrame`] ([`ControlCommand::from_frame`],
//!   [`control_frame`]) and the fault codes;
//! - [`hmi`]: the [`HmiRequest`] builders ↔ [`hmi_action`], and the request expiry;
//! - [`event`]: a latched [`Command`] ↔ its [`Event`] ([`command_event`], [`event_command`]);
//! - [`publish`]: samples, truth, status and replies (node → all; decoded by field access).
//!
//! The round trips are property-tested in `roundtrip_tests`. Nothing here allocates.

use crate::wire::*;
use core::fmt;
use sim_core::command::{ControlFrame, DriveRequest};
use sim_core::fault::FaultKind;

pub mod event;
pub mod fault_target;
pub mod hmi;
pub mod publish;

pub use event::*;
pub use hmi::*;
pub use publish::*;

/// Why a wire value was not turned into a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WireError {
    /// A per-drive byte other than 0 or 1.
    InvalidSwitch {
        field: &'static str,
        drive: usize,
        value: u8,
    },
    NonFinite {
        field: &'static str,
    },
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    UnknownRequest {
        kind: u32,
    },
    UnknownFault {
        code: u64,
    },
    UnknownStartOrder {
        code: u64,
    },
    UnknownControlMode {
        code: u64,
    },
    UnknownScenario {
        code: u64,
    },
    InvalidDriveMask {
        mask: u32,
    },
    UnknownChannel {
        code: u32,
    },
    UnknownTendon {
        code: u32,
    },
    /// A channel or chain fault without its target, or a target on a fault that takes none.
    FaultTarget {
        id: &'static str,
        expected: &'static str,
    },
    UnknownTimeMode {
        code: u64,
    },
    /// A text argument that is empty or not UTF-8.
    InvalidText {
        why: &'static str,
    },
    /// An operator request without an expiry (`expires_unix_ns` 0).
    NoExpiry,
    /// An operator request received after its expiry: the client had given up on it.
    Expired {
        late_ns: u64,
    },
    /// An event that stands for no model command (or an invalid one).
    NotACommand {
        kind: u16,
    },
}

impl WireError {
    /// The reason code on the wire.
    pub fn code(&self) -> u32 {
        match self {
            Self::Expired { .. } => REASON_EXPIRED,
            _ => REASON_INVALID,
        }
    }
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::InvalidSwitch { field, drive, value } => {
                write!(f, "{field}[{drive}] = {value}: allowed 0 or 1")
            }
            Self::NonFinite { field } => write!(f, "{field} is not a finite number"),
            Self::OutOfRange { field, value, min, max } => {
                // Huge values in exponent form, so that the allowed range fits the reply.
                if value.abs() >= 1.0e9 {
                    write!(f, "{field} = {value:e} out of range: allowed {min} ≤ x ≤ {max}")
                } else {
                    write!(f, "{field} = {value} out of range: allowed {min} ≤ x ≤ {max}")
                }
            }
            Self::UnknownRequest { kind } => write!(f, "unknown request kind {kind}"),
            Self::UnknownFault { code } => {
                let cat = &sim_core::fault::CATALOGUE;
                let (first, last) = (cat[0].id, cat[cat.len() - 1].id);
                write!(f, "unknown fault code {code}: allowed 1 ({first}) … {} ({last})", cat.len())
            }
            Self::UnknownStartOrder { code } => write!(f, "unknown start order {code}: allowed 0, 1, 2"),
            Self::UnknownControlMode { code } => {
                write!(f, "unknown control mode {code}: allowed 0 local, 1 remote")
            }
            Self::UnknownScenario { code } => write!(f, "unknown scenario {code}: allowed 1 (S1) … 8 (S8)"),
            Self::InvalidDriveMask { mask } => write!(f, "drive mask {mask:#b} names no valid drive"),
            Self::UnknownChannel { code } => {
                write!(f, "unknown channel code {code}: allowed 0 (none) or 1 … {CHANNELS} (m_gn … i2)")
            }
            Self::UnknownTendon { code } => {
                write!(f, "unknown tendon code {code}: allowed 0 none, 1 upper, 2 lower, 3 both")
            }
            Self::FaultTarget { id, expected: "" } => write!(f, "{id} takes no target"),
            Self::FaultTarget { id, expected } => write!(f, "{id} needs a target: {expected}"),
            Self::UnknownTimeMode { code } => write!(
                f,
                "unknown time mode {code}: allowed 0 realtime, 1 afap, 2 paused, 3 lockstep, 4 resume"
            ),
            Self::InvalidText { why } => f.write_str(why),
            Self::NoExpiry => f.write_str("the request has no expiry (expires_unix_ns 0)"),
            Self::Expired { late_ns } => {
                write!(f, "the request expired {} ms ago: the client has given up on it", late_ns / 1_000_000)
            }
            Self::NotACommand { kind } => write!(f, "event kind {kind} stands for no model command"),
        }
    }
}

impl std::error::Error for WireError {}

fn switch(field: &'static str, drive: usize, value: u8) -> Result<bool, WireError> {
    match value {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(WireError::InvalidSwitch { field, drive, value }),
    }
}

/// A controller command's frame, validated.
pub fn control_frame(c: &ControlCommand) -> Result<ControlFrame, WireError> {
    let mut frame = ControlFrame { operator_request: c.operator_request, ..Default::default() };
    for d in 0..DRIVES {
        frame.drives[d] = DriveRequest {
            control_voltage_on: switch("control_voltage", d, c.control_voltage[d])?,
            contactor_closed: switch("contactor", d, c.contactor[d])?,
        };
    }
    Ok(frame)
}

/// The wire code of a fault kind: `index + 1`.
pub fn fault_code(kind: FaultKind) -> u8 {
    kind.index() as u8 + 1
}

/// A fault kind from its wire code (1 …); 0 is `None` where "all" is allowed.
pub fn fault_kind(code: u64) -> Result<Option<FaultKind>, WireError> {
    if code == 0 {
        return Ok(None);
    }
    usize::try_from(code - 1)
        .ok()
        .and_then(FaultKind::from_index)
        .map(Some)
        .ok_or(WireError::UnknownFault { code })
}

pub(crate) fn finite(field: &'static str, v: f64) -> Result<f64, WireError> {
    if v.is_finite() { Ok(v) } else { Err(WireError::NonFinite { field }) }
}

pub(crate) fn in_range(field: &'static str, v: f64, min: f64, max: f64) -> Result<f64, WireError> {
    let v = finite(field, v)?;
    if (min..=max).contains(&v) { Ok(v) } else { Err(WireError::OutOfRange { field, value: v, min, max }) }
}

pub(crate) fn ns_in_range(field: &'static str, v: u64, max: u64) -> Result<u64, WireError> {
    if v <= max {
        Ok(v)
    } else {
        Err(WireError::OutOfRange { field, value: v as f64, min: 0.0, max: max as f64 })
    }
}

impl ControlCommand {
    /// The command carrying `frame` for `for_tick` (the encoder of [`control_frame`]).
    pub fn from_frame(frame: &ControlFrame, for_tick: u64, heartbeat: u64) -> Self {
        let mut c =
            Self { for_tick, heartbeat, operator_request: frame.operator_request, ..Default::default() };
        for (d, r) in frame.drives.iter().enumerate() {
            c.control_voltage[d] = u8::from(r.control_voltage_on);
            c.contactor[d] = u8::from(r.contactor_closed);
        }
        c
    }

    /// Every drive with the same control voltage and contactor request.
    pub fn all(for_tick: u64, heartbeat: u64, on: bool) -> Self {
        let v = u8::from(on);
        Self {
            for_tick,
            heartbeat,
            control_voltage: [v; DRIVES],
            contactor: [v; DRIVES],
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_frames_are_validated() {
        let ok = ControlCommand::all(5, 1, true);
        let f = control_frame(&ok).unwrap();
        assert!(f.drives.iter().all(|d| d.contactor_closed && d.control_voltage_on));
        assert_eq!(ControlCommand::from_frame(&f, 5, 1), ok);
        let mut bad = ok;
        bad.contactor[2] = 2;
        let e = control_frame(&bad).unwrap_err();
        assert_eq!(e, WireError::InvalidSwitch { field: "contactor", drive: 2, value: 2 });
        assert!(e.to_string().contains("contactor[2] = 2"));
    }
}

#[cfg(test)]
mod roundtrip_tests;
