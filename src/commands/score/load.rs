//! Reading a dataset's truth and an alarms file into [`RunRows`], refusing what does not match:
//! an unknown run, a tick that is not a row of its run, a duplicate, an alarm other than 0/1.
//! Every refusal names the file, the row and the column.

use super::metrics::RunRows;
use crate::dataset::read::{Want, read_table};
use crate::dataset::row::Kind;
use anyhow::{Context, Result, bail};
use std::collections::HashMap;
use std::path::Path;

/// The data runs of `dir`'s manifest (of `split` when given), with their truth, and the alarms
/// of `alarms` on them (rows the file does not name alarm 0).
pub fn load(dir: &Path, alarms: &Path, split: Option<&str>) -> Result<Vec<RunRows>> {
    let mpath = dir.join("manifest.json");
    let text = std::fs::read_to_string(&mpath).with_context(|| format!("cannot read {}", mpath.display()))?;
    let m: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", mpath.display()))?;
    let Some(entries) = m["runs"].as_array() else { bail!("{}: no `runs` list", mpath.display()) };
    let mut runs = Vec::new();
    let mut index: HashMap<String, (usize, HashMap<i64, usize>)> = HashMap::new();
    for e in entries {
        if let Some(s) = split
            && e["split"].as_str() != Some(s)
        {
            continue;
        }
        let Some(file) = e["file"].as_str() else { bail!("{}: a run without `file`", mpath.display()) };
        let path = dir.join(file);
        let t = read_table(
            &path,
            &[want("tick", Kind::Int), want("t_s", Kind::Float), want("fault", Kind::Text)],
        )?;
        let mut cols = t.columns.into_iter().map(|c| c.expect("required"));
        let (ticks, t_s, label) =
            (cols.next().expect("tick"), cols.next().expect("t_s"), cols.next().expect("fault"));
        let name = Path::new(file).file_stem().map_or(file.into(), |s| s.to_string_lossy().into_owned());
        let rows: HashMap<i64, usize> = ticks.ints().iter().enumerate().map(|(i, &k)| (k, i)).collect();
        let label = label.texts().to_vec();
        let class = e["fault"]
            .as_str()
            .filter(|f| !f.contains(' '))
            .map(str::to_string)
            .or_else(|| label.iter().find(|l| !super::metrics::healthy(l)).cloned())
            .unwrap_or_else(|| "U0".into());
        let n = label.len();
        index.insert(name, (runs.len(), rows));
        let t_s = match t_s {
            crate::dataset::read::Values::Float(v) => v,
            _ => unreachable!("t_s is read as floats"),
        };
        runs.push(RunRows { class, t_s, label, alarm: vec![false; n], diagnosed: None });
    }
    if runs.is_empty() {
        bail!("{}: no runs{}", mpath.display(), split.map_or(String::new(), |s| format!(" in split `{s}`")));
    }
    let wanted = [
        want("run", Kind::Text),
        want("tick", Kind::Int),
        want("alarm", Kind::Int),
        Want { name: "fault", kind: Kind::Text, required: false },
    ];
    let a = read_table(alarms, &wanted)?;
    let mut cols = a.columns.into_iter();
    let run_col = cols.next().flatten().expect("required");
    let tick_col = cols.next().flatten().expect("required");
    let alarm_col = cols.next().flatten().expect("required");
    let fault_col = cols.next().flatten();
    if fault_col.is_some() {
        for r in &mut runs {
            r.diagnosed = Some(vec!["U0".into(); r.label.len()]);
        }
    }
    let mut seen = vec![Vec::<bool>::new(); runs.len()];
    for (i, r) in runs.iter().enumerate() {
        seen[i] = vec![false; r.label.len()];
    }
    let ap = alarms.display();
    for row in 0..a.rows {
        let no = row + 1;
        let name = &run_col.texts()[row];
        let Some((ri, rows)) = index.get(name) else {
            let within = split.map_or(String::new(), |s| format!(" (split `{s}`)"));
            bail!("{ap}: row {no}, column `run`: `{name}` is not a run of {}{within}", dir.display());
        };
        let tick = tick_col.ints()[row];
        let Some(&i) = rows.get(&tick) else {
            bail!("{ap}: row {no}, column `tick`: tick {tick} is not a row of run `{name}`");
        };
        if std::mem::replace(&mut seen[*ri][i], true) {
            bail!("{ap}: row {no}, column `tick`: tick {tick} of run `{name}` given twice");
        }
        let v = alarm_col.ints()[row];
        if v != 0 && v != 1 {
            bail!("{ap}: row {no}, column `alarm`: `{v}` is not 0 or 1");
        }
        runs[*ri].alarm[i] = v == 1;
        if let (Some(f), Some(d)) = (&fault_col, runs[*ri].diagnosed.as_mut()) {
            d[i] = f.texts()[row].clone();
        }
    }
    Ok(runs)
}

fn want(name: &'static str, kind: Kind) -> Want {
    Want { name, kind, required: true }
}
