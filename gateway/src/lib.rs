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
//! - [`modbus`]: the Modbus TCP server and its register map;
//! - [`opcua`]: the OPC UA server and its address space;
//! - [`foxglove`]: the read-only live view for Foxglove and Lichtblick (WebSocket).
//!
//! Dependency direction: `bus` ← `gateway` ← the `scraper-sim` binary.

pub mod authority;
pub mod error;
pub mod foxglove;
pub mod image;
pub mod link;
pub mod modbus;
pub mod opcua;

pub use error::GatewayError;

/// A non-blocking TCP listener bound to `at` (for tokio to adopt), and the address it got (the
/// port, when `at` asked for port 0): the same for every gateway.
pub(crate) fn listen(
    at: std::net::SocketAddr,
) -> Result<(std::net::TcpListener, std::net::SocketAddr), GatewayError> {
    let io = |what: String| move |source| GatewayError::Io { what, source };
    let listener = std::net::TcpListener::bind(at).map_err(io(format!("cannot listen on {at}")))?;
    listener.set_nonblocking(true).map_err(io("listener".into()))?;
    let addr = listener.local_addr().map_err(io("listener".into()))?;
    Ok((listener, addr))
}
