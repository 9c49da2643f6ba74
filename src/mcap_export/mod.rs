//! MCAP export: a session as the five channels of `bus::channels` (samples, truth, status,
//! events, alarms), JSON messages with JSON Schemas, zstd chunks, and metadata records that
//! say where it came from. Three ways in, one writer ([`export::McapExport`]):
//!
//! - [`from_recording`]: `scraper-sim replay REC --mcap OUT.mcap` re-runs a recording (of the
//!   node or of the HMI) and exports every tick;
//! - `scraper-sim batch --format mcap`: one file a run (src/commands/batch.rs);
//! - [`live`]: `scraper-sim run --record-mcap OUT.mcap`, written by the node's writer thread.

pub mod batch_run;
pub mod export;
pub mod from_recording;
pub mod live;
pub mod metadata;
