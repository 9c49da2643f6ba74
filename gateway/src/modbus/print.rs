//! `--print-map` in text, JSON Lines or CSV, and the tables of `docs/modbus.md`, all from
//! [`super::map::map`].

use super::map::{Entry, Table, map};
use std::fmt::Write as _;

/// Output format of `--print-map`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Text,
    Json,
    Csv,
    /// The whole of `docs/modbus.md`.
    Markdown,
}

/// Columns, in order.
pub const COLUMNS: [&str; 9] =
    ["name", "table", "address", "reference", "type", "scale", "unit", "access", "description"];

fn fields(e: &Entry) -> [String; 9] {
    [
        e.name.clone(),
        e.table.name().to_owned(),
        e.address.to_string(),
        e.reference(),
        e.ty.name().to_owned(),
        e.scale.to_string(),
        e.unit.to_owned(),
        e.access.name().to_owned(),
        e.description.clone(),
    ]
}

/// The map in `format`, one entry a line (text and CSV start with a header line).
pub fn render(format: Format) -> String {
    let mut out = String::new();
    match format {
        Format::Text => {
            let _ = writeln!(
                out,
                "{:<22} {:<16} {:>4} {:>5} {:<7} {:>6} {:<5} {:<2} description",
                "name", "table", "addr", "ref", "type", "scale", "unit", "rw"
            );
            for e in map() {
                let f = fields(e);
                let _ = writeln!(
                    out,
                    "{:<22} {:<16} {:>4} {:>5} {:<7} {:>6} {:<5} {:<2} {}",
                    f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]
                );
            }
        }
        Format::Json => {
            for e in map() {
                let v = serde_json::json!({
                    "name": e.name, "table": e.table.name(), "address": e.address, "reference": e.reference(),
                    "type": e.ty.name(), "scale": e.scale, "unit": e.unit, "access": e.access.name(),
                    "description": e.description,
                });
                let _ = writeln!(out, "{v}");
            }
        }
        Format::Csv => {
            let _ = writeln!(out, "{}", COLUMNS.join(","));
            for e in map() {
                let row: Vec<String> = fields(e).iter().map(|f| csv_field(f)).collect();
                let _ = writeln!(out, "{}", row.join(","));
            }
        }
        Format::Markdown => out = markdown(),
    }
    out
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_owned() }
}

fn markdown() -> String {
    let mut out = include_str!("docs_head.md").replace("{EXAMPLE}", &super::fault_target::example_md());
    for t in Table::ALL {
        let title = match t {
            Table::Coil => "Coils (function codes 01, 05, 15)",
            Table::DiscreteInput => "Discrete inputs (function code 02)",
            Table::InputRegister => "Input registers (function code 04)",
            Table::HoldingRegister => "Holding registers (function codes 03, 06, 16)",
        };
        let _ = writeln!(out, "\n## {title}\n");
        let _ = writeln!(out, "| name | address | reference | type | scale | unit | access | description |");
        let _ = writeln!(out, "|---|---:|---:|---|---:|---|---|---|");
        for e in map().iter().filter(|e| e.table == t) {
            let f = fields(e);
            let _ = writeln!(
                out,
                "| `{}` | {} | {} | {} | {} | {} | {} | {} |",
                f[0],
                f[2],
                f[3],
                f[4],
                f[5],
                f[6],
                f[7],
                f[8].replace('|', "\\|")
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn docs_modbus_md_is_generated_from_the_map() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/modbus.md");
        let on_disk = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            on_disk == render(Format::Markdown),
            "docs/modbus.md is stale: run `scraper-sim gateway modbus --print-map --markdown > docs/modbus.md`"
        );
    }

    #[test]
    fn every_format_has_one_line_per_entry() {
        let n = map().len();
        assert_eq!(render(Format::Json).lines().count(), n);
        assert_eq!(render(Format::Csv).lines().count(), n + 1);
        assert_eq!(render(Format::Text).lines().count(), n + 1);
        for line in render(Format::Json).lines() {
            let v: serde_json::Value = serde_json::from_str(line).unwrap();
            assert!(v["name"].is_string() && v["address"].is_u64(), "{line}");
        }
    }
}
