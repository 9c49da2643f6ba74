//! `scraper-sim batch --shard I/N`: one deterministic part of the run matrix, for job arrays.
//!
//! Shard I of N holds the runs whose position in the plan (scenario, fault, seed order) is I
//! modulo N, so the shards are about equally long whatever N and the matrix. I counts from 0,
//! as `SLURM_ARRAY_TASK_ID` (`--array=0-7`) and Kubernetes' `JOB_COMPLETION_INDEX` do.
//!
//! A shard writes its run files and `shard.json`: the shard, the matrix's arguments and identity
//! (a hash of them, the params' hash and the tool version), the params, and its runs with their
//! positions. `batch merge` re-plans the matrix from that and rebuilds the manifest that one
//! `batch` would have written.

use super::batch::{BatchArgs, BatchFormat as Format};
use crate::dataset::manifest::{self, FaultEntry, Manifest, RunEntry};
use crate::dataset::run::RunSpec;
use crate::dataset::write::write_atomically;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use sim_core::Params;
use sim_core::snapshot::Snapshot;
use std::fmt;
use std::path::{Path, PathBuf};

/// The shard manifest's file name (a finished shard has it; a dataset has `manifest.json`).
pub const SHARD_FILE: &str = "shard.json";

/// Shard `index` of `count` (0 ≤ index < count).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// Parses `I/N`, e.g. `0/4`.
    pub fn parse(text: &str) -> Result<Self> {
        let expected = || anyhow::anyhow!("--shard {text}: expected I/N with I from 0, e.g. 0/4");
        let (i, n) = text.split_once('/').ok_or_else(expected)?;
        let index: u64 = i.trim().parse().map_err(|_| expected())?;
        let count: u64 = n.trim().parse().map_err(|_| expected())?;
        if count == 0 {
            bail!("--shard {text}: N must be at least 1");
        }
        if index >= count {
            bail!("--shard {text}: I counts from 0 and must be below N (0/{count} … {}/{count})", count - 1);
        }
        Ok(Self { index, count })
    }

    /// This shard's runs, in plan order.
    pub fn pick(self, matrix: &[RunSpec]) -> Vec<RunSpec> {
        self.positions(matrix.len()).map(|k| matrix[k].clone()).collect()
    }

    /// The plan positions of this shard's runs in a matrix of `runs` runs.
    pub fn positions(self, runs: usize) -> impl Iterator<Item = usize> {
        (self.index as usize..runs).step_by(self.count as usize)
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What defines the matrix besides the params: `batch`'s arguments, the seeds resolved, and the
/// snapshot the runs continue from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Matrix {
    pub scenarios: String,
    pub faults: String,
    pub seeds: String,
    pub duration: String,
    pub every: u64,
    pub format: String,
    /// sha256 of the `--from-snapshot` file (`null`: the runs start at tick 0).
    pub from_snapshot_sha256: Option<String>,
    /// Runs in the whole matrix.
    pub runs: usize,
}

impl Matrix {
    /// The matrix identity: a hash of the tool version, the params, the format, the snapshot and
    /// every run of `plan` (this matrix re-planned) as resolved, so `S1,S2` and `S1, S2` are one.
    pub fn sha256(
        &self,
        tool_version: &str,
        params_sha256: &str,
        plan: &[RunSpec],
        format: Format,
    ) -> String {
        let mut h = Sha256::new();
        let head = (tool_version, params_sha256, format.extension(), self.every, &self.from_snapshot_sha256);
        h.update(serde_json::to_vec(&head).expect("serialises"));
        for spec in plan {
            let faults: Vec<FaultEntry> = spec.faults.iter().map(FaultEntry::of).collect();
            let run = (format.file_name(spec), faults, spec.seed, spec.ticks);
            h.update(b"\n");
            h.update(serde_json::to_vec(&run).expect("serialises"));
        }
        manifest::hex(&h.finalize())
    }

    /// `batch`'s arguments for this matrix (everything else at its default), to re-plan it.
    pub fn batch_args(&self, format: Format) -> BatchArgs {
        BatchArgs {
            command: None,
            scenarios: self.scenarios.clone(),
            faults: self.faults.clone(),
            seeds: Some(self.seeds.clone()),
            duration: self.duration.clone(),
            noise: None,
            out: PathBuf::new(),
            format,
            every: self.every,
            jobs: None,
            from_snapshot: None,
            shard: None,
            json: false,
        }
    }
}

/// `shard.json` as written.
#[derive(Serialize)]
struct ShardManifestOut<'a> {
    tool: &'static str,
    tool_version: &'static str,
    shard: Shard,
    matrix_sha256: String,
    matrix: Matrix,
    params_sha256: &'a str,
    params: &'a Params,
    runs: Vec<ShardRunOut<'a>>,
}

#[derive(Serialize)]
struct ShardRunOut<'a> {
    /// The run's position in the whole matrix's plan.
    position: usize,
    #[serde(flatten)]
    entry: &'a RunEntry,
}

/// `shard.json` as read back (what `batch merge` needs of it).
#[derive(Debug, Deserialize)]
pub struct ShardManifest {
    pub tool: String,
    pub tool_version: String,
    pub shard: Shard,
    pub matrix_sha256: String,
    pub matrix: Matrix,
    pub params_sha256: String,
    pub params: Params,
    pub runs: Vec<ShardRun>,
}

#[derive(Debug, Deserialize)]
pub struct ShardRun {
    pub position: usize,
    pub file: String,
    pub rows: u64,
    pub sha256: String,
}

/// Before a shard runs in `out`: refuses a directory that holds another shard (each shard needs
/// its own `--out`), and removes this shard's old `shard.json`, so a run that ends early never
/// looks finished.
pub fn prepare(out: &Path, shard: Shard) -> Result<()> {
    let path = out.join(SHARD_FILE);
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Ok(old) = serde_json::from_str::<ShardManifest>(&text)
        && old.shard != shard
    {
        bail!(
            "--out {} already holds shard {} (its {SHARD_FILE}): give each shard its own directory, e.g. data/shard-{}",
            out.display(),
            old.shard,
            shard.index
        );
    }
    match std::fs::remove_file(&path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            Err(e).with_context(|| format!("cannot remove the old {}", path.display()))
        }
        _ => Ok(()),
    }
}

/// Writes `out/shard.json` for the finished shard whose runs `m` holds; its path.
pub fn write(
    out: &Path,
    shard: Shard,
    args: &BatchArgs,
    snapshot: Option<&Snapshot>,
    matrix: &[RunSpec],
    m: &Manifest,
) -> Result<PathBuf> {
    let seeds = match (&args.seeds, snapshot) {
        (Some(s), _) => s.clone(),
        (None, Some(s)) => s.seed.to_string(),
        (None, None) => "1".to_string(),
    };
    let from_snapshot_sha256 = match &args.from_snapshot {
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?;
            Some(manifest::hex(&Sha256::digest(&bytes)))
        }
        None => None,
    };
    let described = Matrix {
        scenarios: args.scenarios.clone(),
        faults: args.faults.clone(),
        seeds,
        duration: args.duration.clone(),
        every: args.every,
        format: args.format.extension().to_string(),
        from_snapshot_sha256,
        runs: matrix.len(),
    };
    let runs =
        shard.positions(matrix.len()).zip(&m.runs).map(|(position, entry)| ShardRunOut { position, entry });
    let doc = ShardManifestOut {
        tool: m.tool,
        tool_version: m.tool_version,
        shard,
        matrix_sha256: described.sha256(m.tool_version, &m.params_sha256, matrix, args.format),
        matrix: described,
        params_sha256: &m.params_sha256,
        params: &m.params,
        runs: runs.collect(),
    };
    let path = out.join(SHARD_FILE);
    write_atomically(&path, (serde_json::to_string_pretty(&doc)? + "\n").as_bytes())?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_zero_based_shards_and_refuses_the_rest() {
        assert_eq!(Shard::parse("0/1").unwrap(), Shard { index: 0, count: 1 });
        assert_eq!(Shard::parse("6/7").unwrap(), Shard { index: 6, count: 7 });
        for bad in ["7/7", "1/0", "0/0", "-1/3", "a/3", "1/b", "3", "", "1/3/4", "/3", "1/"] {
            let e = Shard::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--shard {bad}:")) && !e.contains('\n'), "{bad}: {e}");
        }
    }

    #[test]
    fn the_shards_of_any_n_cover_every_position_once() {
        for runs in [0, 1, 5, 56] {
            for count in [1, 2, 3, 7, 60] {
                let mut seen = vec![0; runs];
                for index in 0..count {
                    let s = Shard { index, count };
                    for k in s.positions(runs) {
                        assert_eq!(k as u64 % count, index);
                        seen[k] += 1;
                    }
                }
                assert!(seen.iter().all(|&n| n == 1), "runs {runs}, N {count}: {seen:?}");
            }
        }
    }
}
