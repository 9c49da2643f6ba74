//! Reading named columns of a CSV or Parquet table (a dataset file or an alarms file), with
//! errors that name the file, the row and the column.
//!
//! Rows are counted from 1 over the data rows (a CSV's header is row 0, line 1).

use super::row::Kind;
use ::parquet::file::reader::{FileReader, SerializedFileReader};
use ::parquet::record::Field;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// One column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Text(Vec<String>),
}

impl Values {
    fn new(kind: Kind) -> Self {
        match kind {
            Kind::Int => Values::Int(Vec::new()),
            Kind::Float => Values::Float(Vec::new()),
            Kind::Text => Values::Text(Vec::new()),
        }
    }

    pub fn ints(&self) -> &[i64] {
        if let Values::Int(v) = self { v } else { &[] }
    }

    pub fn texts(&self) -> &[String] {
        if let Values::Text(v) = self { v } else { &[] }
    }
}

/// A wanted column: its name, its kind, and whether the table must have it.
#[derive(Debug, Clone, Copy)]
pub struct Want {
    pub name: &'static str,
    pub kind: Kind,
    pub required: bool,
}

/// The wanted columns, in request order; `None` for an optional column the file lacks.
#[derive(Debug)]
pub struct Table {
    pub rows: usize,
    pub columns: Vec<Option<Values>>,
}

/// Reads `wanted` from the table at `path`: Parquet when the name ends in `.parquet`, else CSV.
/// A file without data rows is an error.
pub fn read_table(path: &Path, wanted: &[Want]) -> Result<Table> {
    let is_parquet = path.extension().is_some_and(|e| e == "parquet");
    let t = if is_parquet { read_parquet(path, wanted)? } else { read_csv(path, wanted)? };
    if t.rows == 0 {
        bail!("{}: empty: no data rows", path.display());
    }
    Ok(t)
}

fn missing(path: &Path, name: &str) -> anyhow::Error {
    anyhow::anyhow!("{}: row 0 (header), column `{name}`: missing", path.display())
}

fn read_csv(path: &Path, wanted: &[Want]) -> Result<Table> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_path(path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let headers = rdr.headers().with_context(|| format!("{}: row 0 (header)", path.display()))?.clone();
    if headers.is_empty() || (headers.len() == 1 && headers[0].trim().is_empty()) {
        bail!("{}: empty: no header row", path.display());
    }
    let (idx, mut columns) = locate(path, wanted, |name| headers.iter().position(|h| h.trim() == name))?;
    let mut rows = 0;
    for rec in rdr.records() {
        let row = rows + 1;
        let rec = rec.map_err(|e| anyhow::anyhow!("{}: row {row}: {e}", path.display()))?;
        for ((w, i), col) in wanted.iter().zip(&idx).zip(&mut columns) {
            let (Some(i), Some(col)) = (i, col) else { continue };
            let field = rec.get(*i).unwrap_or("").trim();
            let bad = |what: &str| {
                anyhow::anyhow!("{}: row {row}, column `{}`: `{field}` is not {what}", path.display(), w.name)
            };
            match col {
                Values::Int(v) => v.push(field.parse().map_err(|_| bad("an integer"))?),
                Values::Float(v) => {
                    let x: f64 = field.parse().map_err(|_| bad("a number"))?;
                    if !x.is_finite() {
                        return Err(bad("a finite number"));
                    }
                    v.push(x)
                }
                Values::Text(v) => v.push(field.to_string()),
            }
        }
        rows += 1;
    }
    Ok(Table { rows, columns })
}

/// Where each wanted column is (`position` finds a name), with an empty column to fill for each
/// one found; a missing required column is an error naming it.
type Located = (Vec<Option<usize>>, Vec<Option<Values>>);
fn locate(path: &Path, wanted: &[Want], position: impl Fn(&str) -> Option<usize>) -> Result<Located> {
    let mut idx = Vec::new();
    let mut columns = Vec::new();
    for w in wanted {
        match position(w.name) {
            Some(i) => {
                idx.push(Some(i));
                columns.push(Some(Values::new(w.kind)));
            }
            None if w.required => return Err(missing(path, w.name)),
            None => {
                idx.push(None);
                columns.push(None);
            }
        }
    }
    Ok((idx, columns))
}

fn read_parquet(path: &Path, wanted: &[Want]) -> Result<Table> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let reader = SerializedFileReader::new(file)
        .map_err(|e| anyhow::anyhow!("{}: not a Parquet file: {e}", path.display()))?;
    let schema = reader.metadata().file_metadata().schema_descr();
    let names: Vec<String> = schema.columns().iter().map(|c| c.name().to_string()).collect();
    let (idx, mut columns) = locate(path, wanted, |name| names.iter().position(|n| n == name))?;
    let iter = reader.get_row_iter(None).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut rows = 0;
    for r in iter {
        let row_no = rows + 1;
        let r = r.map_err(|e| anyhow::anyhow!("{}: row {row_no}: {e}", path.display()))?;
        let fields: Vec<&Field> = r.get_column_iter().map(|(_, f)| f).collect();
        for ((w, i), col) in wanted.iter().zip(&idx).zip(&mut columns) {
            let (Some(i), Some(col)) = (i, col) else { continue };
            let f = fields.get(*i).copied().unwrap_or(&Field::Null);
            let bad = |what: &str| {
                anyhow::anyhow!("{}: row {row_no}, column `{}`: `{f}` is not {what}", path.display(), w.name)
            };
            match col {
                Values::Int(v) => v.push(as_int(f).ok_or_else(|| bad("an integer"))?),
                Values::Float(v) => v.push(as_float(f).ok_or_else(|| bad("a finite number"))?),
                Values::Text(v) => match f {
                    Field::Str(s) => v.push(s.clone()),
                    _ => return Err(bad("a string")),
                },
            }
        }
        rows += 1;
    }
    Ok(Table { rows, columns })
}

fn as_int(f: &Field) -> Option<i64> {
    match f {
        Field::Bool(b) => Some(i64::from(*b)),
        Field::Byte(x) => Some(i64::from(*x)),
        Field::Short(x) => Some(i64::from(*x)),
        Field::Int(x) => Some(i64::from(*x)),
        Field::Long(x) => Some(*x),
        Field::UByte(x) => Some(i64::from(*x)),
        Field::UShort(x) => Some(i64::from(*x)),
        Field::UInt(x) => Some(i64::from(*x)),
        Field::ULong(x) => i64::try_from(*x).ok(),
        Field::Double(x) if x.is_finite() && x.fract() == 0.0 => Some(*x as i64),
        _ => None,
    }
}

fn as_float(f: &Field) -> Option<f64> {
    let x = match f {
        Field::Double(x) => *x,
        Field::Float(x) => f64::from(*x),
        other => as_int(other)? as f64,
    };
    x.is_finite().then_some(x)
}
