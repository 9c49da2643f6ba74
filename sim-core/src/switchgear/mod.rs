//! Switchgear and PLC logic (docs/model.md §10, docs/architecture.md "Control authority"): per-drive control
//! voltage, main contactor and protection relay, the mine breaker, the local start/stop
//! sequencer and the run-state machine. Pure and deterministic like the plant.

pub mod contactor_faults;
mod protection;
pub mod run_state;
mod sequencer;

pub use protection::{ProtectionRelay, Trip, TripKind};
pub use run_state::RunState;
pub use sequencer::Sequencer;
