//! The one error enum of the bus crate.

/// What can go wrong on the bus.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// No live node serves this instance (CLIs exit 3).
    #[error("no simulator on instance `{instance}` (start one with `scraper-sim run --instance {instance}`)")]
    NoNode { instance: String },
    /// A live node already serves this instance.
    #[error(
        "instance `{instance}` already has a running node{}: stop it first or choose another --instance",
        pid_text(.pid)
    )]
    AlreadyRunning { instance: String, pid: Option<u32> },
    #[error("invalid instance name `{instance}`: {reason}")]
    InvalidInstance { instance: String, reason: &'static str },
    /// The node speaks another wire version than this client.
    #[error("{service} speaks wire version {theirs}, this program version {ours}: rebuild one of them")]
    VersionMismatch { service: String, theirs: String, ours: u32 },
    /// No reply within the timeout although the node is alive.
    #[error("no reply from the node on instance `{instance}` within {timeout_ms} ms")]
    Timeout { instance: String, timeout_ms: u64 },
    #[error("invalid node setting: {0}")]
    InvalidSetting(String),
    /// An iceoryx2 call failed.
    #[error("{what}: {detail}")]
    Iceoryx { what: String, detail: String },
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
}

impl BusError {
    pub(crate) fn iceoryx(what: impl Into<String>, e: impl core::fmt::Debug) -> Self {
        Self::Iceoryx { what: what.into(), detail: format!("{e:?}") }
    }

    /// Whether this is "no simulator on that instance" (exit 3).
    pub fn is_no_node(&self) -> bool {
        matches!(self, Self::NoNode { .. })
    }
}

fn pid_text(pid: &Option<u32>) -> String {
    pid.map_or_else(String::new, |p| format!(" (pid {p})"))
}
