//! # gateway: bus clients that speak other protocols
//!
//! Each gateway is a separate process beside the node (the real-time loop never waits on a
//! socket), listens on loopback unless told otherwise, and shares the rules of
//! [`authority`]: one writer owns the outputs, the node's watchdog is fed only while that
//! writer's heartbeat moves, and e-stop is taken from anyone.
//!
//! - [`image`]: the process image read from the node's `Sample`, `Truth` and `Status`;
//! - [`link`]: the bus thread (subscriptions, control commands, operator requests, counters);
//! - [`authority`]: ownership and the heartbeat-gated watchdog feed;
//! - [`modbus`]: the Modbus TCP server and its register map.
//!
//! Dependency direction: `bus` ← `gateway` ← the `scraper-sim` binary.

pub mod authority;
pub mod error;
pub mod image;
pub mod link;
pub mod modbus;

pub use error::GatewayError;
