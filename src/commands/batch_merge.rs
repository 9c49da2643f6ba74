//! `scraper-sim batch merge DIR… --out DIR`: joins the shards of one matrix (`batch --shard`)
//! into one dataset whose files and `manifest.json` are byte for byte those of one `batch`.
//!
//! Everything is checked before the first byte is copied: each `shard.json` against itself
//! (params against their hash, the matrix re-planned against its identity, the runs against the
//! shard's positions), the shards against each other (one matrix, no run twice, none missing).
//! The files are then copied and hashed on the way; one that differs from its shard's record
//! stops the merge, and what was copied is removed.

use super::batch::{self, BatchFormat as Format};
use super::batch_shard::{SHARD_FILE, ShardManifest};
use crate::common::CommonArgs;
use crate::dataset::manifest::{self, Manifest, RunEntry};
use crate::dataset::run::RunSpec;
use crate::dataset::write::write_manifest;
use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

#[derive(Debug, Subcommand)]
pub enum BatchCmd {
    /// Join the shards of one matrix (`batch --shard I/N`) into one dataset with one manifest.
    Merge(MergeArgs),
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' directories (each `batch --shard I/N --out DIR`), in any order.
    #[arg(required = true, value_name = "DIR")]
    pub shards: Vec<PathBuf>,
    /// The dataset's directory: new, or empty.
    #[arg(long)]
    pub out: PathBuf,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// One shard, read and checked on its own.
struct Checked {
    dir: PathBuf,
    manifest: ShardManifest,
    format: Format,
    plan: Vec<RunSpec>,
}

pub fn run(common: &CommonArgs, args: &MergeArgs) -> Result<()> {
    if !common.overrides.is_empty() {
        bail!("batch merge takes the params from the shards: --set changes nothing here");
    }
    let started = std::time::Instant::now();
    refuse_non_empty(&args.out)?;
    refuse_repeats(&args.shards)?;
    let shards: Vec<Checked> = args.shards.iter().map(|d| check(d)).collect::<Result<_>>()?;
    let first = &shards[0];
    for other in &shards[1..] {
        same_matrix(first, other)?;
    }
    let owner = cover(&shards)?;
    let bar = ProgressBar::new(total_bytes(&shards, &owner));
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {bytes}/{total_bytes} {binary_bytes_per_sec} eta {eta}")
            .expect("template"),
    );
    let mut out = OutDir::create(&args.out)?;
    let mut entries = Vec::with_capacity(first.plan.len());
    for (position, spec) in first.plan.iter().enumerate() {
        let (s, i) = owner[position];
        let (shard, record) = (&shards[s], &shards[s].manifest.runs[i]);
        out.copy_checked(&shard.dir, &record.file, &record.sha256, &bar)?;
        // The entry `batch` writes for this run, naming the file in the shards' format.
        let entry = RunEntry::of(spec, crate::dataset::sink::Format::Csv, record.rows, record.sha256.clone());
        entries.push(RunEntry { file: shard.format.file_name(spec), ..entry });
    }
    bar.finish_and_clear();
    let m = Manifest::new(first.manifest.params.clone(), &first.plan, first.manifest.matrix.every, entries);
    let path = write_manifest(&args.out, &m)?;
    out.keep();
    let rows: u64 = m.runs.iter().map(|r| r.rows).sum();
    let secs = started.elapsed().as_secs_f64();
    if args.json {
        let summary = serde_json::json!({
            "out": args.out, "shards": shards.len(), "runs": m.runs.len(), "rows": rows,
            "bytes": bar.length(), "wall_s": secs, "manifest": path,
        });
        println!("{summary}");
    } else {
        println!(
            "{} shards, {} runs, {rows} rows in {secs:.2} s → {}",
            shards.len(),
            m.runs.len(),
            path.display()
        );
    }
    Ok(())
}

/// The merge writes into a new or empty directory only: nothing of another dataset can mix in.
fn refuse_non_empty(out: &Path) -> Result<()> {
    match std::fs::read_dir(out) {
        Ok(mut entries) => match entries.next() {
            Some(_) => bail!(
                "--out {} is not empty: batch merge writes into a new or empty directory",
                out.display()
            ),
            None => Ok(()),
        },
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e).with_context(|| format!("--out {}", out.display())),
    }
}

/// The same directory twice (under any spelling) would count its runs twice.
fn refuse_repeats(dirs: &[PathBuf]) -> Result<()> {
    let mut seen: Vec<(PathBuf, &Path)> = Vec::new();
    for d in dirs {
        let Ok(real) = d.canonicalize() else { continue };
        if let Some((_, earlier)) = seen.iter().find(|(r, _)| *r == real) {
            bail!("{} and {} are the same shard directory, given twice", earlier.display(), d.display());
        }
        seen.push((real, d.as_path()));
    }
    Ok(())
}

/// Reads `dir/shard.json` and checks it against itself.
fn check(dir: &Path) -> Result<Checked> {
    let path = dir.join(SHARD_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(_) if !dir.is_dir() => bail!("{}: no such shard directory", dir.display()),
        Err(_) if dir.join("manifest.json").exists() => {
            bail!("{}: a whole dataset (manifest.json), not a shard of one", dir.display())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            bail!("{}: no {SHARD_FILE}: not a shard, or its `batch --shard` did not finish", dir.display())
        }
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let corrupt = |what: String| anyhow::anyhow!("{}: corrupt shard manifest: {what}", path.display());
    let m: ShardManifest = serde_json::from_str(&text).map_err(|e| corrupt(e.to_string()))?;
    if m.tool != "scraper-sim" {
        return Err(corrupt(format!("written by `{}`, not scraper-sim", m.tool)));
    }
    let ours = env!("CARGO_PKG_VERSION");
    if m.tool_version != ours {
        bail!(
            "{}: written by scraper-sim {}, this is {ours}: run every shard and the merge with one version",
            dir.display(),
            m.tool_version
        );
    }
    if manifest::params_hash(&m.params) != m.params_sha256 {
        return Err(corrupt("the params do not match their params_sha256".into()));
    }
    let format = Format::from_str(&m.matrix.format, true)
        .map_err(|_| corrupt(format!("format `{}`", m.matrix.format)))?;
    let plan = batch::plan(&m.params, &m.matrix.batch_args(format), None)
        .map_err(|e| corrupt(format!("its matrix does not re-plan: {e}")))?;
    if plan.len() != m.matrix.runs
        || m.matrix.sha256(ours, &m.params_sha256, &plan, format) != m.matrix_sha256
    {
        return Err(corrupt("the matrix does not match its matrix_sha256".into()));
    }
    let shard = m.shard;
    if shard.count == 0 || shard.index >= shard.count {
        return Err(corrupt(format!("shard {shard}")));
    }
    let expected: Vec<usize> = shard.positions(plan.len()).collect();
    let listed: Vec<usize> = m.runs.iter().map(|r| r.position).collect();
    if listed != expected {
        return Err(corrupt(format!(
            "shard {shard} of {} runs lists {} runs, not its {}",
            plan.len(),
            listed.len(),
            expected.len()
        )));
    }
    for r in &m.runs {
        let file = format.file_name(&plan[r.position]);
        if r.file != file || r.sha256.len() != 64 {
            return Err(corrupt(format!("run {} is `{}`, the matrix says `{file}`", r.position, r.file)));
        }
    }
    Ok(Checked { dir: dir.to_path_buf(), manifest: m, format, plan })
}

/// Refuses two shards of different matrices, naming the first difference.
fn same_matrix(a: &Checked, b: &Checked) -> Result<()> {
    let (ma, mb) = (&a.manifest, &b.manifest);
    if ma.matrix_sha256 == mb.matrix_sha256 {
        return Ok(());
    }
    let (da, db) = (a.dir.display(), b.dir.display());
    let short = |h: &str| h.get(..12).unwrap_or(h).to_string();
    let (x, y) = (&ma.matrix, &mb.matrix);
    let what = if ma.params_sha256 != mb.params_sha256 {
        format!("params {} and {}", short(&ma.params_sha256), short(&mb.params_sha256))
    } else if x.format != y.format {
        format!("formats {} and {}", x.format, y.format)
    } else if x.every != y.every {
        format!("--every {} and {}", x.every, y.every)
    } else if x.from_snapshot_sha256 != y.from_snapshot_sha256 {
        "snapshots".to_string()
    } else {
        let args = |m: &super::batch_shard::Matrix| {
            format!(
                "--scenarios {} --faults {} --seeds {} --duration {}",
                m.scenarios, m.faults, m.seeds, m.duration
            )
        };
        format!("matrices `{}` and `{}`", args(x), args(y))
    };
    bail!("shards of different matrices: {da} and {db} have {what}")
}

/// For every run of the matrix, the (shard, run) that holds it: refuses a run held twice or by
/// none.
fn cover(shards: &[Checked]) -> Result<Vec<(usize, usize)>> {
    let plan = &shards[0].plan;
    let mut owner: Vec<Option<(usize, usize)>> = vec![None; plan.len()];
    for (s, shard) in shards.iter().enumerate() {
        for (i, r) in shard.manifest.runs.iter().enumerate() {
            if let Some((earlier, _)) = owner[r.position] {
                let e = &shards[earlier];
                bail!(
                    "overlapping shards: {} (shard {}) and {} (shard {}) both hold {}",
                    e.dir.display(),
                    e.manifest.shard,
                    shard.dir.display(),
                    shard.manifest.shard,
                    r.file
                );
            }
            owner[r.position] = Some((s, i));
        }
    }
    let missing: Vec<usize> = (0..plan.len()).filter(|&k| owner[k].is_none()).collect();
    if let Some(&k) = missing.first() {
        let count = shards[0].manifest.shard.count;
        let hint = if shards.iter().all(|s| s.manifest.shard.count == count) {
            let absent: Vec<String> = (0..count)
                .filter(|i| shards.iter().all(|s| s.manifest.shard.index != *i))
                .take(8)
                .map(|i| format!("{i}/{count}"))
                .collect();
            format!(" (shards {} not given)", absent.join(", "))
        } else {
            String::new()
        };
        bail!(
            "missing runs: {} of the matrix's {} runs are in no shard given, first {}{hint}",
            missing.len(),
            plan.len(),
            shards[0].format.file_name(&plan[k])
        );
    }
    Ok(owner.into_iter().map(|o| o.expect("covered")).collect())
}

fn total_bytes(shards: &[Checked], owner: &[(usize, usize)]) -> u64 {
    let size = |&(s, i): &(usize, usize)| {
        let path = shards[s].dir.join(&shards[s].manifest.runs[i].file);
        std::fs::metadata(path).map_or(0, |m| m.len())
    };
    owner.iter().map(size).sum()
}

/// The merge's output directory: the files copied so far are removed on drop unless kept.
struct OutDir {
    dir: PathBuf,
    created_dir: bool,
    files: Vec<PathBuf>,
    kept: bool,
}

impl OutDir {
    fn create(dir: &Path) -> Result<Self> {
        let created_dir = !dir.exists();
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output directory {}", dir.display()))?;
        Ok(Self { dir: dir.to_path_buf(), created_dir, files: Vec::new(), kept: false })
    }

    /// Copies `from/name` in, hashing it on the way; refuses it unless its sha256 is `sha256`.
    fn copy_checked(&mut self, from: &Path, name: &str, sha256: &str, bar: &ProgressBar) -> Result<()> {
        let src = from.join(name);
        let dst = self.dir.join(name);
        let mut input =
            std::fs::File::open(&src).with_context(|| format!("cannot read {}", src.display()))?;
        self.files.push(dst.clone());
        let mut output =
            std::fs::File::create(&dst).with_context(|| format!("cannot create {}", dst.display()))?;
        let mut hasher = Sha256::new();
        let mut buf = vec![0u8; 1 << 20];
        loop {
            let n = input.read(&mut buf).with_context(|| format!("cannot read {}", src.display()))?;
            if n == 0 {
                break;
            }
            hasher.update(&buf[..n]);
            output.write_all(&buf[..n]).with_context(|| format!("cannot write {}", dst.display()))?;
            bar.inc(n as u64);
        }
        if manifest::hex(&hasher.finalize()) != sha256 {
            bail!(
                "{}: its sha256 differs from its shard's {SHARD_FILE} (changed after the shard finished)",
                src.display()
            );
        }
        Ok(())
    }

    fn keep(&mut self) {
        self.kept = true;
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if self.kept {
            return;
        }
        for f in &self.files {
            let _ = std::fs::remove_file(f);
        }
        if self.created_dir {
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}
