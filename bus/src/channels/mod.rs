//! The channel vocabulary shared by the MCAP export (`scraper-sim replay --mcap`, `batch
//! --format mcap`, `run --record-mcap`) and the live Foxglove view: one topic per kind of
//! message, a JSON Schema for each, and the JSON encoding of the wire payloads.
//!
//! - Field names are the unit-suffixed names of the batch CSV (`v_n_m_s`, `m_gn_nm`, …), as
//!   on the wire; codes are spelled out as names where the CSV does (`run_state`, trips,
//!   faults) and kept as numbers beside them.
//! - Floats are written in their shortest round-trip form: a reader that parses them to f64
//!   (serde_json with `float_roundtrip`, Python's `json`) gets the exact bits. A non-finite
//!   float (an `Alarm` without a score) is `null`.
//! - Every message of tick k is logged at that tick's sample time, (k + 1)·dt
//!   ([`log_time_ns`]): a command latched before tick k sits beside the sample it first shapes.
//! - Schemas are derived from the encoders themselves ([`schema`]), so a message can never
//!   carry a field its schema lacks.

mod encode;
mod names;
mod schema;

pub use encode::*;
pub use names::*;
pub use schema::schema;

/// The measured channels of every tick ([`crate::wire::Sample`]).
pub const SAMPLES: &str = "/scraper/samples";
/// The noise-free channels and the fault labels ([`crate::wire::Truth`]).
pub const TRUTH: &str = "/scraper/truth";
/// Run state, switchgear and loop health ([`crate::wire::Status`]).
pub const STATUS: &str = "/scraper/status";
/// HMI commands, controller commands, trips and faults ([`crate::wire::Event`]).
pub const EVENTS: &str = "/scraper/events";
/// A fault detector's verdicts ([`crate::wire::Alarm`]), when one ran.
pub const ALARMS: &str = "/scraper/alarms";

/// The message encoding of every channel (MCAP's and Foxglove's well-known name).
pub const MESSAGE_ENCODING: &str = "json";
/// The schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// One channel: its topic and the name of its schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelInfo {
    pub topic: &'static str,
    /// The schema's name (the wire payload's type name without its version).
    pub schema_name: &'static str,
}

/// Every channel, in the order exporters register them.
pub const ALL: [ChannelInfo; 5] = [
    ChannelInfo { topic: SAMPLES, schema_name: "scraper.Sample" },
    ChannelInfo { topic: TRUTH, schema_name: "scraper.Truth" },
    ChannelInfo { topic: STATUS, schema_name: "scraper.Status" },
    ChannelInfo { topic: EVENTS, schema_name: "scraper.Event" },
    ChannelInfo { topic: ALARMS, schema_name: "scraper.Alarm" },
];

/// The channel of `topic`, if it is one of [`ALL`].
pub fn channel(topic: &str) -> Option<&'static ChannelInfo> {
    ALL.iter().find(|c| c.topic == topic)
}

/// The log time of every message about tick `tick`: its sample's sim time, (tick + 1)·dt, ns.
pub fn log_time_ns(tick: u64, tick_ns: u64) -> u64 {
    tick.saturating_add(1).saturating_mul(tick_ns)
}

/// A message encoded as compact JSON bytes.
pub fn to_bytes(v: &serde_json::Value) -> Vec<u8> {
    // Serialising a Value cannot fail: its keys are strings and its floats finite.
    serde_json::to_vec(v).unwrap_or_default()
}

#[cfg(test)]
mod tests;
