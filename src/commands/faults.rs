//! `scraper-sim faults`: the whole fault catalogue, offline: id, name, target kind and its
//! syntax in the fault-spec grammar, magnitude unit, range and default (docs/model.md §13).

use anyhow::Result;
use clap::Args;
use sim_core::fault::{CATALOGUE, FaultInfo, TargetKind};

#[derive(Debug, Args)]
pub struct FaultsArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &FaultsArgs) -> Result<()> {
    if args.json {
        let entries: Vec<_> = CATALOGUE.iter().map(entry).collect();
        println!("{}", serde_json::to_string_pretty(&entries)?);
    } else {
        print!("{}", table());
    }
    Ok(())
}

fn entry(f: &FaultInfo) -> serde_json::Value {
    serde_json::json!({
        "id": f.id,
        "name": f.name,
        "target": f.target.name(),
        "target_syntax": f.target.syntax(),
        "magnitude_unit": f.magnitude_unit,
        "magnitude_range": [f.magnitude_range.0, f.magnitude_range.1],
        "default_magnitude": f.default_magnitude,
    })
}

fn table() -> String {
    let mut out =
        format!("{:<3} {:<50} {:<14} {:>7}  {}\n", "id", "fault", "target", "default", "magnitude (range)");
    for f in &CATALOGUE {
        let (lo, hi) = f.magnitude_range;
        out += &format!(
            "{:<3} {:<50} {:<14} {:>7}  {} ({lo} … {hi})\n",
            f.id,
            f.name,
            f.target.name(),
            f.default_magnitude,
            f.magnitude_unit
        );
    }
    out += "\nA fault spec is ID[:TARGET][=MAGNITUDE][@ONSET], several joined by +:\n";
    for kind in [TargetKind::Drives, TargetKind::Channel, TargetKind::ChainPosition] {
        out += &format!("  {:<14} {}\n", kind.name(), kind.syntax());
    }
    out += "  e.g. U2@12.5s, KW:d1@5s, TS:v_n=0.5, CB:both:120m@10s, U2+TB:m_gn\n";
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_is_listed_with_its_target() {
        let t = table();
        for f in &CATALOGUE {
            assert!(t.lines().any(|l| l.starts_with(f.id) && l.contains(f.target.name())), "{}", f.id);
        }
    }
}
