//! One module per subcommand.

pub mod batch;
pub mod bench;
pub mod gateway;
pub mod motor;
pub mod plot;
pub mod replay;
pub mod run;
pub mod soak;
