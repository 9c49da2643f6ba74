//! One module per subcommand.

pub mod batch;
pub mod batch_merge;
pub mod batch_shard;
pub mod bench;
pub mod benchmark;
pub mod faults;
pub mod gateway;
pub mod motor;
pub mod plot;
pub mod replay;
mod replay_alarms;
pub mod run;
pub mod score;
pub mod soak;
pub mod tunnel;
