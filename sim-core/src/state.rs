//! The complete mutable state of a simulation: everything a bit-identical continuation needs
//! (docs/architecture.md "Recording and replay": RMS windows, thermal images, timers, RNG positions, held
//! samples, sequencer and fault state). Serialisable for snapshots.

use crate::command::{ControlFrame, ControlMode};
use crate::fault::FaultTable;
use crate::outputs::OperatorCommand;
use crate::plant::DRIVES;
use crate::profile::Ramp;
use crate::rms::SlidingRms;
use crate::switchgear::{ProtectionRelay, RunState, Sequencer, Trip};
use crate::transducers::{CHANNELS, StreamPosition};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Ticks stepped so far; sim time is `tick · dt`.
    pub tick: u64,
    /// The continuous plant state (30 + 4N).
    pub x: Vec<f64>,
    pub load: Ramp,
    pub faults: FaultTable,
    pub control_mode: ControlMode,
    /// The remote controller's latched request.
    pub control: ControlFrame,
    pub operator_command: OperatorCommand,
    pub sequencer: Sequencer,
    pub relays: [ProtectionRelay; DRIVES],
    pub trips: [Option<Trip>; DRIVES],
    pub estop: bool,
    pub breaker_closed: bool,
    /// How long the bus has been under voltage (s).
    pub undervoltage_s: f64,
    pub controller_missing: bool,
    /// One-cycle RMS windows, drive-major: `rms[3·d + phase]`.
    pub rms: Vec<SlidingRms>,
    /// Per drive and axis: conducted during the last substep (to project ψ_s on opening).
    pub conducted: [[bool; 2]; DRIVES],
    /// Per drive: sim time at which it last conducted (ns), for the sequencer's restart lockout.
    pub last_conducted_ns: [Option<u64>; DRIVES],
    /// Per drive: the main contactor's contacts closed after the last substep (a welded one,
    /// KW, stays so whatever the supply upstream does).
    pub contacts_closed: [bool; DRIVES],
    pub run_state: RunState,
    pub streams: [StreamPosition; CHANNELS],
    pub held: [f64; CHANNELS],
    pub numerical_fault: bool,
}

impl SimState {
    /// FNV-1a over the bits of the continuous state and the tick: equal checksums at tick k
    /// are the cheap proof that two runs have not diverged.
    pub fn checksum(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: u64| {
            for b in v.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        };
        eat(self.tick);
        for v in &self.x {
            eat(v.to_bits());
        }
        for v in &self.held {
            eat(v.to_bits());
        }
        h
    }
}
