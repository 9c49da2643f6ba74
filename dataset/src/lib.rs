//! Datasets of scraper-sim runs: one file per run (the columns of [`row::HEADER`], CSV or
//! Parquet) and `manifest.json`. The `scraper-sim` CLI and the Python wheel both write through
//! this crate, so the same arguments give the same bytes from either.

pub mod manifest;
pub mod parquet_file;
pub mod plan;
pub mod read;
pub mod row;
pub mod run;
pub mod sink;
pub mod write;
