//! Operator and controller commands: the discrete inputs of [`crate::Simulation::step`], each
//! stamped with the tick it takes effect, and the verdict the PLC gives each one.

use crate::fault::{FaultKind, FaultSpec};
use crate::params::StartOrder;
use crate::plant::DRIVES;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Who drives the contactors (docs/architecture.md "Control authority").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControlMode {
    /// The built-in sequencer obeys the operator's start/stop.
    Local,
    /// An external controller drives control voltage and contactors; start/stop become requests.
    Remote,
}

/// One drive's request from a controller: control voltage U_s (eq. 33) and main contactor.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DriveRequest {
    pub control_voltage_on: bool,
    pub contactor_closed: bool,
}

/// What a remote controller asks for, latched until its next command.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ControlFrame {
    pub drives: [DriveRequest; DRIVES],
    /// The controller's request to the operator (0 = none), shown in the status.
    pub operator_request: u32,
}

/// A discrete input of the PLC scan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// Start the conveyor (local mode); `order` overrides the configured start order.
    Start {
        order: Option<StartOrder>,
    },
    /// Stop: open the drives for a run-down.
    Stop,
    /// Emergency stop: every contactor and the breaker open on this tick, latched.
    EStop,
    /// Clear latched trips and e-stop, if no cause persists. Never starts.
    Reset,
    /// Ramp the loading coefficient k_z to `target` over `ramp_ns`.
    SetLoad {
        target: f64,
        ramp_ns: u64,
    },
    /// Inject (or replace) a fault.
    InjectFault(FaultSpec),
    /// Clear one fault kind, or all when `None`.
    ClearFault(Option<FaultKind>),
    SetControlMode(ControlMode),
    /// A remote controller's latched request.
    Control(ControlFrame),
    /// The node's watchdog saw no controller heartbeat in time: trip every drive.
    WatchdogExpired,
    /// The controller's heartbeat is back (a reset of a watchdog trip is allowed again).
    ControllerAlive,
}

/// Why a command was refused; `Display` gives the operator's one-line reason.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Refusal {
    EStopLatched,
    TripLatched {
        drive: u8,
    },
    ThermalStillHot {
        drive: u8,
        percent_of_trip: f64,
    },
    PhaseFaultStillOn {
        drive: u8,
    },
    UndervoltageStillPresent {
        volts: f64,
    },
    ControllerStillMissing,
    RemoteControl,
    NotRemoteControl,
    InvalidValue,
    AlreadyRunning,
    TooManyCommands,
    /// A local start during the restart lockout after the drives last conducted.
    RestartLockout {
        remaining_s: f64,
    },
}

impl Refusal {
    /// A stable numeric code for the wire.
    pub fn code(&self) -> u32 {
        match self {
            Self::EStopLatched => 1,
            Self::TripLatched { .. } => 2,
            Self::ThermalStillHot { .. } => 3,
            Self::PhaseFaultStillOn { .. } => 4,
            Self::UndervoltageStillPresent { .. } => 5,
            Self::ControllerStillMissing => 6,
            Self::RemoteControl => 7,
            Self::NotRemoteControl => 8,
            Self::InvalidValue => 9,
            Self::AlreadyRunning => 10,
            Self::TooManyCommands => 11,
            Self::RestartLockout { .. } => 12,
        }
    }
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EStopLatched => write!(f, "e-stop latched, send reset first"),
            Self::TripLatched { drive } => write!(f, "drive {drive} trip latched, send reset first"),
            Self::ThermalStillHot { drive, percent_of_trip } => write!(
                f,
                "drive {drive} thermal image still hot ({percent_of_trip:.0} % of trip), wait for it to cool"
            ),
            Self::PhaseFaultStillOn { drive } => {
                write!(f, "the phase fault on drive {drive} is still on, clear it first")
            }
            Self::UndervoltageStillPresent { volts } => {
                write!(f, "supply still under voltage ({volts:.0} V line-to-line)")
            }
            Self::ControllerStillMissing => write!(f, "controller heartbeat still missing"),
            Self::RemoteControl => {
                write!(
                    f,
                    "remote control: the request is passed to the controller, which switches the drives"
                )
            }
            Self::NotRemoteControl => write!(f, "controller commands are ignored in local control"),
            Self::InvalidValue => write!(f, "invalid value"),
            Self::AlreadyRunning => write!(f, "already started"),
            Self::TooManyCommands => write!(f, "too many commands in one tick"),
            // Short enough for the wire's 96-byte reason.
            Self::RestartLockout { remaining_s } => {
                write!(f, "restart lockout (sequencer.restart_lockout_s): start again in {remaining_s:.2} s")
            }
        }
    }
}

/// The PLC's answer to one command.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Verdict {
    Accepted,
    Rejected(Refusal),
}

impl Verdict {
    pub fn is_accepted(&self) -> bool {
        matches!(self, Self::Accepted)
    }
}
