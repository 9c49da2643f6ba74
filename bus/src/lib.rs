//! # bus: the iceoryx2 side of scraper-sim
//!
//! - [`wire`]: the `#[repr(C)]` payloads with versioned type names, and their codes;
//! - [`convert`]: wire ↔ `sim_core` conversions with validation;
//! - [`services`]: service names under `scraper/<instance>/`, capacities, the iceoryx2 config;
//! - [`stale`]: half-made services of creators killed mid-creation, removed once proven dead;
//! - [`node`]: the real-time node that owns the simulation (`scraper-sim run`);
//! - [`client`]: the typed client API for controllers, the HMI, recorders and tests;
//! - [`rt`] and [`health`]: the real-time edge and the loop's helper thread;
//! - [`recorder`]: the writer thread of recordings and snapshots;
//! - [`controller`]: the reference controller behind `scraper-ctl`, a template to copy.
//!
//! Dependency direction: `sim_core` ← `bus`; nothing here knows of terminals or plots.

pub mod client;
pub mod controller;
pub mod convert;
pub mod error;
pub mod health;
pub mod node;
pub mod recorder;
pub mod rt;
pub mod services;
pub mod stale;
pub mod wire;

pub use error::BusError;
