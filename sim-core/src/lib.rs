//! # sim-core: the scraper conveyor plant and its PLC logic
//!
//! A pure library: no I/O, no clocks, no threads. [`Simulation::step`] advances one control tick
//! (1 ms by default) with fixed RK4 substeps (0.5 ms) of the plant of docs/model.md: three drives
//! (supply, double-cage induction motor, fluid coupling, shaft, gearbox) on an elastic chain
//! loop, with the switchgear and protections of §10 and the transducers of §9.
//!
//! Determinism: the same [`Params`], seed and commands give bit-identical [`Outputs`]; all
//! transcendental functions come from the pure-Rust `libm`, or, in the hot loops, from the
//! branch-free [`vecmath`].

// Per-drive and per-phase arrays are indexed in parallel: `for d in 0..DRIVES` reads clearer
// than zipped iterators in the physics.
#![allow(clippy::needless_range_loop)]

mod box_muller;
pub mod codec;
pub mod command;
pub mod equivalent_circuit;
pub mod error;
pub mod fault;
pub mod grammar;
pub mod integrator;
pub mod outputs;
pub mod params;
pub mod plant;
pub mod profile;
pub mod recording;
pub mod rms;
pub mod scenario;
pub mod simulation;
pub mod snapshot;
pub mod state;
pub mod switchgear;
pub mod transducer_faults;
pub mod transducers;
pub mod vecmath;

pub use command::{Command, ControlFrame, ControlMode, DriveRequest, Refusal, Verdict};
pub use error::Error;
pub use fault::{FaultKind, FaultSpec};
pub use outputs::Outputs;
pub use params::{ConfigError, Params};
pub use scenario::Scenario;
pub use simulation::{Inputs, Simulation};
pub use state::SimState;
