//! Where a run's rows go: a CSV or a Parquet file, named `<stem>.csv` / `<stem>.parquet`.

use super::parquet_file::ParquetWriter;
use super::row::{self, Cell, HEADER};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// A dataset file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Csv,
    Parquet,
}

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Parquet => "parquet",
        }
    }
}

/// An open dataset file.
pub enum Sink {
    Csv(BufWriter<File>),
    Parquet(Box<ParquetWriter>),
}

impl Sink {
    /// Creates the file at `path` (CSV: with its header line).
    pub fn create(path: &Path, format: Format) -> io::Result<Self> {
        let file = File::create(path)?;
        Ok(match format {
            Format::Csv => {
                let mut w = BufWriter::with_capacity(1 << 20, file);
                writeln!(w, "{HEADER}")?;
                Sink::Csv(w)
            }
            Format::Parquet => Sink::Parquet(Box::new(ParquetWriter::new(file)?)),
        })
    }

    /// Appends one row of cells.
    pub fn push(&mut self, row: &[Cell]) -> io::Result<()> {
        match self {
            Sink::Csv(w) => row::write_csv(w, row),
            Sink::Parquet(p) => p.push(row),
        }
    }

    /// Flushes and closes the file.
    pub fn finish(self) -> io::Result<()> {
        match self {
            Sink::Csv(w) => w.into_inner().map(drop).map_err(|e| e.into_error()),
            Sink::Parquet(p) => p.finish(),
        }
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    /// `csv` or `parquet` (what the Python wheel takes; the CLI parses `--format` with clap).
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "csv" => Ok(Format::Csv),
            "parquet" => Ok(Format::Parquet),
            _ => Err(format!("format `{s}`: expected csv or parquet")),
        }
    }
}
