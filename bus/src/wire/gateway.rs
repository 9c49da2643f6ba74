//! The counters of a protocol gateway (`scraper-sim gateway …` → `scraper-hmi status`), published
//! on `scraper/<instance>/gateway` (history 1) about ten times a second.

use iceoryx2::prelude::ZeroCopySend;

/// Protocol of a [`GatewayStatus`]: Modbus TCP.
pub const GATEWAY_MODBUS: u8 = 1;
/// Protocol of a [`GatewayStatus`]: OPC UA (opc.tcp).
pub const GATEWAY_OPCUA: u8 = 2;

/// What a gateway has seen since it started. Counters only grow.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("scraper.GatewayStatus.v1")]
pub struct GatewayStatus {
    /// CLOCK_MONOTONIC at publication (ns).
    pub wall_time_ns: u64,
    /// The newest node tick the gateway has seen.
    pub tick: u64,
    /// Requests answered (with data or with an exception).
    pub requests: u64,
    /// Exception responses sent.
    pub exceptions: u64,
    /// Connections accepted since start.
    pub connections: u64,
    /// Connections refused or dropped: over the client limit, garbage, bad frame header, idle.
    pub dropped: u64,
    /// Control commands sent to the node.
    pub commands: u64,
    /// Connection number of the client that owns the outputs (0 = none).
    pub owner: u64,
    /// Clients connected now.
    pub clients: u32,
    /// The client limit (`--max-clients`).
    pub max_clients: u32,
    /// TCP port listened on.
    pub port: u16,
    /// One of the `GATEWAY_*` protocol codes.
    pub protocol: u8,
    /// 1 while the owner's heartbeat moves (the node's watchdog is being fed).
    pub feeding: u8,
    pub _pad: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn gateway_status_layout_has_no_implicit_padding() {
        assert_eq!(size_of::<GatewayStatus>(), 80);
        assert_eq!(align_of::<GatewayStatus>(), 8);
        let offsets = [
            (offset_of!(GatewayStatus, wall_time_ns), 0),
            (offset_of!(GatewayStatus, tick), 8),
            (offset_of!(GatewayStatus, requests), 16),
            (offset_of!(GatewayStatus, exceptions), 24),
            (offset_of!(GatewayStatus, connections), 32),
            (offset_of!(GatewayStatus, dropped), 40),
            (offset_of!(GatewayStatus, commands), 48),
            (offset_of!(GatewayStatus, owner), 56),
            (offset_of!(GatewayStatus, clients), 64),
            (offset_of!(GatewayStatus, max_clients), 68),
            (offset_of!(GatewayStatus, port), 72),
            (offset_of!(GatewayStatus, protocol), 74),
            (offset_of!(GatewayStatus, feeding), 75),
            (offset_of!(GatewayStatus, _pad), 76),
        ];
        for (i, (got, want)) in offsets.iter().enumerate() {
            assert_eq!(got, want, "field {i}");
        }
        // SAFETY: `type_name` only returns the `#[type_name]` literal.
        assert_eq!(unsafe { <GatewayStatus as ZeroCopySend>::type_name() }, "scraper.GatewayStatus.v1");
    }
}
