//! Writing a run's file and the manifest into a dataset directory. Each file is written under a
//! temporary name and renamed into place, so a reader (or a retried task on another machine)
//! never sees a partial file, and two writers of the same run leave one complete file.

use crate::manifest::{self, Manifest, RunEntry};
use crate::row::{self, HEADER};
use crate::run::{self, RunSpec};
use crate::sink::{Format, Sink};
use anyhow::{Context, Result};
use sha2::{Digest, Sha256};
use sim_core::snapshot::Snapshot;
use sim_core::transducers::channel_specs;
use sim_core::{Outputs, Params};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A name beside `path` that no other writer uses (process id and a per-process counter).
fn temp_path(path: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path);
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .inspect_err(|_| drop(std::fs::remove_file(&tmp)))
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Runs `spec` (from tick 0 with `params`, or on from `snapshot`) into `out/<stem>.<ext>`,
/// keeping every `every`th tick; returns the run's manifest entry.
pub fn write_run(
    params: &Params,
    snapshot: Option<&Snapshot>,
    spec: &RunSpec,
    out: &Path,
    every: u64,
    format: Format,
) -> Result<RunEntry> {
    let name = spec.file_name(format);
    let path = out.join(&name);
    let tmp = temp_path(&path);
    let mut sink = Sink::create(&tmp, format).with_context(|| format!("cannot create {}", path.display()))?;
    let channel = channel_specs(params);
    let mut rows = 0u64;
    let mut cells = Vec::with_capacity(HEADER.split(',').count());
    let each = |o: &Outputs| {
        if (o.tick + 1).is_multiple_of(every) {
            rows += 1;
            row::cells(o, &channel, &mut cells);
            sink.push(&cells)?;
        }
        Ok(())
    };
    let written = match snapshot {
        Some(s) => simulate_from(s, spec, each),
        None => run::simulate(params, spec, each),
    }
    .and_then(|()| sink.finish())
    .and_then(|()| std::fs::read(&tmp))
    .and_then(|bytes| std::fs::rename(&tmp, &path).map(|()| bytes));
    let bytes = written
        .inspect_err(|_| drop(std::fs::remove_file(&tmp)))
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(RunEntry::of(spec, format, rows, manifest::hex(&Sha256::digest(&bytes))))
}

/// Writes `out/manifest.json`; returns its path.
pub fn write_manifest(out: &Path, m: &Manifest) -> Result<PathBuf> {
    let path = out.join("manifest.json");
    write_atomically(&path, m.to_text().as_bytes())?;
    Ok(path)
}

/// One run continued from a snapshot at its tick T: the scenario's commands from T on (absolute
/// ticks), the faults injected at T, `spec.ticks` ticks.
fn simulate_from(
    snapshot: &Snapshot,
    spec: &RunSpec,
    each: impl FnMut(&Outputs) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let sim = snapshot.clone().restore().map_err(std::io::Error::other)?;
    run::simulate_from(sim, spec, each)
}
