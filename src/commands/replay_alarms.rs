//! `replay --out DIR` of a recording with a detector's verdicts: writes `DIR/alarms.csv`
//! (`run,tick,alarm,fault`, one row per judged tick that is a row of the replayed dataset) so
//! that `scraper-sim score --data DIR --alarms DIR/alarms.csv` scores the session offline.

use anyhow::{Context, Result};
use sim_core::FaultKind;
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::ops::RangeInclusive;
use std::path::Path;

/// The fault id of a wire fault code (`U0` for 0 or an unknown code).
pub fn fault_id(code: u8) -> &'static str {
    usize::from(code).checked_sub(1).and_then(FaultKind::from_index).map_or("U0", FaultKind::id)
}

/// Writes `dir/alarms.csv` for the dataset file `data_file` (its stem names the run): the
/// verdicts (`tick → (alarm, fault_code)`, the last one per tick) on ticks in `ticks` kept by
/// `every`.
pub fn write(
    dir: &Path,
    data_file: &str,
    verdicts: &BTreeMap<u64, (u8, u8)>,
    ticks: RangeInclusive<u64>,
    every: u64,
) -> Result<()> {
    let run = Path::new(data_file).file_stem().map_or(data_file.into(), |s| s.to_string_lossy());
    let path = dir.join("alarms.csv");
    let file = std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut out = BufWriter::new(file);
    writeln!(out, "run,tick,alarm,fault")?;
    for (&k, &(alarm, code)) in verdicts.range(ticks) {
        if (k + 1) % every == 0 {
            writeln!(out, "{run},{k},{},{}", u8::from(alarm != 0), fault_id(code))?;
        }
    }
    out.flush().with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fault_ids_follow_the_wire_codes() {
        assert_eq!(fault_id(0), "U0");
        assert_eq!(fault_id(1), FaultKind::from_index(0).unwrap().id());
        assert_eq!(fault_id(250), "U0");
    }

    #[test]
    fn only_ticks_of_the_dataset_are_written() {
        let dir = std::env::temp_dir().join(format!("replay-alarms-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let v: BTreeMap<u64, (u8, u8)> = [(0, (0, 0)), (1, (1, 2)), (3, (1, 0)), (9, (1, 1))].into();
        write(&dir, "run_seed1.csv", &v, 0..=5, 2).unwrap();
        let text = std::fs::read_to_string(dir.join("alarms.csv")).unwrap();
        let want = format!("run,tick,alarm,fault\nrun_seed1,1,1,{}\nrun_seed1,3,1,U0\n", fault_id(2));
        assert_eq!(text, want);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
