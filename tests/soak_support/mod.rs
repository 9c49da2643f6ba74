//! Shared by the `soak_*` tests: `scraper-sim soak` as a real child process under an iceoryx2
//! prefix of its own (with the test's PID: other worktrees run the same tests at the same time),
//! its report directory, and the cleanup of the prefix's stale files afterwards.

#![allow(dead_code)]

use crate::node_support::{ChildProc, bin, cleanup_test_prefix};
use bus::services;
use std::path::PathBuf;

/// The iceoryx2 prefix of one test of this process.
pub fn prefix(tag: &str) -> String {
    format!("soak_{tag}_{}_", std::process::id())
}

/// A fresh report directory under the temporary directory, removed on drop; cleans up the
/// prefix's dead nodes on drop too.
pub struct Scratch {
    pub prefix: String,
    pub report: PathBuf,
}

impl Scratch {
    pub fn new(tag: &str) -> Self {
        let prefix = prefix(tag);
        let report = std::env::temp_dir().join(format!("{prefix}report"));
        let _ = std::fs::remove_dir_all(&report);
        Self { prefix, report }
    }

    /// `scraper-sim soak --report <dir> <args>` under the prefix, output into temporary files.
    pub fn soak(&self, args: &[&str]) -> ChildProc {
        let mut c = bin();
        c.env(services::PREFIX_ENV, &self.prefix).args(["soak", "--report"]).arg(&self.report).args(args);
        ChildProc::spawn(&mut c, &format!("{}soak", self.prefix))
    }

    /// report.json of the soak.
    pub fn report_json(&self) -> serde_json::Value {
        let text = std::fs::read_to_string(self.report.join("report.json")).expect("report.json");
        serde_json::from_str(&text).expect("report.json is JSON")
    }

    pub fn report_md(&self) -> String {
        std::fs::read_to_string(self.report.join("report.md")).expect("report.md")
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.report);
        cleanup_test_prefix(&self.prefix);
    }
}
