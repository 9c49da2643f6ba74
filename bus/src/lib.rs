//! # bus: the iceoryx2 side of scraper-sim
//!
//! - [`catalog`]: the model's tables and codes re-exported for clients (the HMI needs no
//!   `sim_core`);
//! - [`wire`]: the `#[repr(C)]` payloads with versioned type names, and their codes;
//! - [`convert`]: wire ↔ `sim_core` conversions with validation;
//! - [`services`]: service names under `scraper/<instance>/`, capacities, the iceoryx2 config;
//! - [`stale`]: half-made services of creators killed mid-creation, removed once proven dead;
//! - [`stale_shm`]: empty shared-memory segments of processes killed while creating them;
//! - [`node`]: the real-time node that owns the simulation (`scraper-sim run`);
//! - [`client`]: the typed client API for controllers, the HMI, recorders and tests;
//! - [`rt`] and [`health`]: the real-time edge and the loop's helper thread;
//! - [`recorder`]: the writer thread of recordings and snapshots;
//! - [`controller`]: the reference controller behind `scraper-ctl`, a template to copy;
//! - [`channels`]: the topics, JSON Schemas and JSON of the MCAP export and the Foxglove view.
//!
//! Dependency direction: `sim_core` ← `bus`; nothing here knows of terminals or plots. Inside,
//! `wire` ← `convert` ← `services` ← `client`, and the node and the recorder on top: nothing
//! below the node imports the node or the recorder.

pub mod catalog;
pub mod channels;
pub mod client;
pub mod controller;
pub mod convert;
pub mod error;
pub mod health;
pub mod node;
pub mod recorder;
pub mod rt;
pub mod service_set;
pub mod services;
pub mod stale;
pub mod stale_shm;
pub mod wire;

pub use error::BusError;
