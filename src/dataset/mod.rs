//! Batch datasets: one CSV per run (the columns of [`row::HEADER`]) and `manifest.json`.

pub mod manifest;
pub mod row;
pub mod run;
