//! The model's tables and codes that clients of the bus need, re-exported from `sim_core` so
//! that a client (the HMI, a recorder) depends on `bus` alone: the fault catalogue, the
//! scenario table, the duration grammar, the channel names, the run-state and trip codes, and
//! the command types that events and recordings carry.

pub use sim_core::command::{Command, ControlFrame, ControlMode, DriveRequest};
pub use sim_core::fault::target::{
    MAX_POSITION_M, ParsedTarget, Suffix as TargetSuffix, parse as parse_fault_target,
};
pub use sim_core::fault::{
    ALL_DRIVES, CATALOGUE, FAULT_KINDS, FaultInfo, FaultKind, FaultSpec, Target, TargetKind, Tendon,
};
pub use sim_core::grammar::parse_duration_ns;
pub use sim_core::params::StartOrder;
pub use sim_core::scenario::{SCENARIOS, Scenario};
pub use sim_core::switchgear::{RunState, TripKind};
pub use sim_core::transducers::CHANNEL_NAMES;

/// The recording format and snapshots, for recorders outside the node (`scraper-hmi record`).
pub use sim_core::{recording, snapshot};
