//! `manifest.json`: tool version, the parameter set and its hash, and one entry per file.

use serde::Serialize;
use sha2::{Digest, Sha256};
use sim_core::Params;

#[derive(Debug, Serialize)]
pub struct Manifest {
    pub tool: &'static str,
    pub tool_version: &'static str,
    /// sha256 of the parameter set's canonical JSON.
    pub params_sha256: String,
    pub params: Params,
    pub noise: bool,
    pub duration_s: f64,
    /// Every Nth 1 ms tick was kept.
    pub every: u64,
    pub columns: Vec<&'static str>,
    pub runs: Vec<RunEntry>,
}

#[derive(Debug, Serialize)]
pub struct RunEntry {
    pub file: String,
    pub scenario: String,
    pub fault: String,
    pub faults: Vec<FaultEntry>,
    pub seed: u64,
    pub rows: u64,
    pub sha256: String,
}

#[derive(Debug, Serialize)]
pub struct FaultEntry {
    pub id: &'static str,
    pub onset_s: f64,
    /// `null` = lasts to the end.
    pub end_s: Option<f64>,
    pub ramp_s: f64,
    pub magnitude: f64,
    pub unit: &'static str,
}

impl RunEntry {
    /// The entry of `spec`'s file in `format`, holding `rows` rows with that `sha256`.
    pub fn of(spec: &crate::run::RunSpec, format: crate::sink::Format, rows: u64, sha256: String) -> Self {
        Self {
            file: spec.file_name(format),
            scenario: spec.scenario.id.to_string(),
            fault: spec.fault_label(),
            faults: spec.faults.iter().map(FaultEntry::of).collect(),
            seed: spec.seed,
            rows,
            sha256,
        }
    }
}

impl FaultEntry {
    pub fn of(f: &sim_core::FaultSpec) -> Self {
        let a = f.activation;
        Self {
            id: f.kind.id(),
            onset_s: a.onset_ns as f64 * 1.0e-9,
            end_s: (a.end_ns != u64::MAX).then_some(a.end_ns as f64 * 1.0e-9),
            ramp_s: a.ramp_ns as f64 * 1.0e-9,
            magnitude: f.magnitude,
            unit: f.kind.info().magnitude_unit,
        }
    }
}

/// sha256 of the params as canonical JSON (struct field order is fixed).
pub fn params_hash(p: &Params) -> String {
    let json = serde_json::to_vec(p).expect("params serialise");
    hex(&Sha256::digest(&json))
}

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

impl Manifest {
    /// The manifest of `runs` (in plan order) made from `specs` with `params`, keeping every
    /// `every`th tick.
    pub fn new(params: Params, specs: &[crate::run::RunSpec], every: u64, runs: Vec<RunEntry>) -> Self {
        Self {
            tool: "scraper-sim",
            // The workspace's version: the CLI and the wheel carry the same one.
            tool_version: env!("CARGO_PKG_VERSION"),
            params_sha256: params_hash(&params),
            noise: params.transducers.noise_enabled,
            duration_s: specs.first().map_or(0.0, |s| s.ticks as f64 * params.tick_ns() as f64 * 1e-9),
            every,
            columns: crate::row::HEADER.split(',').collect(),
            params,
            runs,
        }
    }

    /// The manifest's text: pretty JSON and a newline.
    pub fn to_text(&self) -> String {
        serde_json::to_string_pretty(self).expect("a manifest serialises") + "\n"
    }
}
