//! The metadata records of an export: `scraper-sim` (tool, seed, scenario, faults, the source
//! and its checksum) and `params` (the parameter set as JSON and its hash).

use crate::dataset::manifest::{self, FaultEntry};
use sim_core::{FaultSpec, Params};
use std::collections::BTreeMap;

/// Where an export came from.
pub struct Provenance<'a> {
    pub params: &'a Params,
    pub seed: u64,
    /// A scenario id (`S4`), or words saying why none is known.
    pub scenario: String,
    pub faults: Vec<FaultSpec>,
    /// `recording`, `batch` or `run`.
    pub source: &'static str,
    /// The source recording's file name and sha256, when there is one.
    pub recording: Option<(String, String)>,
    /// Anything else worth keeping (tick period, modes, damage).
    pub extra: BTreeMap<String, String>,
}

impl Provenance<'_> {
    /// The two records, by name.
    pub fn records(&self) -> Vec<(&'static str, BTreeMap<String, String>)> {
        let hash = manifest::params_hash(self.params);
        let faults: Vec<FaultEntry> = self.faults.iter().map(FaultEntry::of).collect();
        let mut tool = BTreeMap::from([
            ("tool".to_owned(), "scraper-sim".to_owned()),
            ("tool_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
            ("source".to_owned(), self.source.to_owned()),
            ("seed".to_owned(), self.seed.to_string()),
            ("scenario".to_owned(), self.scenario.clone()),
            ("faults".to_owned(), serde_json::to_string(&faults).unwrap_or_default()),
            ("params_sha256".to_owned(), hash.clone()),
            ("tick_ns".to_owned(), self.params.tick_ns().to_string()),
        ]);
        if let Some((file, sha)) = &self.recording {
            tool.insert("recording".into(), file.clone());
            tool.insert("recording_sha256".into(), sha.clone());
        }
        tool.extend(self.extra.clone());
        let params = BTreeMap::from([
            ("params_json".to_owned(), serde_json::to_string(self.params).unwrap_or_default()),
            ("params_sha256".to_owned(), hash),
        ]);
        vec![("scraper-sim", tool), ("params", params)]
    }
}
