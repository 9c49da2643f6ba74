//! A run's rows as a Parquet file: one INT64, DOUBLE or UTF-8 column per [`HEADER`] column,
//! uncompressed, in row groups of [`ROW_GROUP_ROWS`]. The bytes depend only on the rows (no
//! timestamps), so the same run gives the same file and sha256. pandas and pyarrow read it.

use super::row::{Cell, HEADER, Kind, kind};
use ::parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use ::parquet::file::properties::WriterProperties;
use ::parquet::file::writer::SerializedFileWriter;
use ::parquet::schema::parser::parse_message_type;
use std::fs::File;
use std::io;
use std::sync::Arc;

/// Rows per row group: 64 Ki rows ≈ 17 MiB of buffered columns.
pub const ROW_GROUP_ROWS: usize = 1 << 16;

/// The Parquet schema of [`HEADER`].
pub fn schema() -> String {
    let mut s = String::from("message scraper_run {\n");
    for name in HEADER.split(',') {
        let t = match kind(name) {
            Kind::Int => "INT64",
            Kind::Float => "DOUBLE",
            Kind::Text => "BYTE_ARRAY",
        };
        let ann = if kind(name) == Kind::Text { " (UTF8)" } else { "" };
        s.push_str(&format!("  REQUIRED {t} {name}{ann};\n"));
    }
    s.push('}');
    s
}

enum Column {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Text(Vec<ByteArray>),
}

/// Writes rows of cells into a Parquet file.
pub struct ParquetWriter {
    inner: SerializedFileWriter<File>,
    columns: Vec<Column>,
    buffered: usize,
}

fn err(e: parquet::errors::ParquetError) -> io::Error {
    io::Error::other(e.to_string())
}

impl ParquetWriter {
    pub fn new(file: File) -> io::Result<Self> {
        let schema = Arc::new(parse_message_type(&schema()).map_err(err)?);
        let props = Arc::new(WriterProperties::builder().set_created_by("scraper-sim".into()).build());
        let inner = SerializedFileWriter::new(file, schema, props).map_err(err)?;
        let columns = HEADER
            .split(',')
            .map(|n| match kind(n) {
                Kind::Int => Column::Int(Vec::new()),
                Kind::Float => Column::Float(Vec::new()),
                Kind::Text => Column::Text(Vec::new()),
            })
            .collect();
        Ok(Self { inner, columns, buffered: 0 })
    }

    /// Buffers one row (cells in [`HEADER`] order); a full row group goes to the file.
    pub fn push(&mut self, row: &[Cell]) -> io::Result<()> {
        for (col, cell) in self.columns.iter_mut().zip(row) {
            match (col, cell) {
                (Column::Int(v), Cell::Int(x)) => v.push(*x),
                (Column::Float(v), Cell::Float(x)) => v.push(*x),
                (Column::Text(v), Cell::Text(x)) => v.push(ByteArray::from(x.as_str())),
                _ => return Err(io::Error::other("a cell of the wrong kind for its column")),
            }
        }
        self.buffered += 1;
        if self.buffered == ROW_GROUP_ROWS { self.flush_group() } else { Ok(()) }
    }

    fn flush_group(&mut self) -> io::Result<()> {
        if self.buffered == 0 {
            return Ok(());
        }
        let mut group = self.inner.next_row_group().map_err(err)?;
        for col in &mut self.columns {
            let mut w =
                group.next_column().map_err(err)?.ok_or_else(|| io::Error::other("schema ends early"))?;
            match col {
                Column::Int(v) => {
                    w.typed::<Int64Type>().write_batch(v, None, None).map_err(err)?;
                    v.clear();
                }
                Column::Float(v) => {
                    w.typed::<DoubleType>().write_batch(v, None, None).map_err(err)?;
                    v.clear();
                }
                Column::Text(v) => {
                    w.typed::<ByteArrayType>().write_batch(v, None, None).map_err(err)?;
                    v.clear();
                }
            }
            w.close().map_err(err)?;
        }
        group.close().map_err(err)?;
        self.buffered = 0;
        Ok(())
    }

    /// Writes the last row group and the footer.
    pub fn finish(mut self) -> io::Result<()> {
        self.flush_group()?;
        self.inner.close().map_err(err)?;
        Ok(())
    }
}
