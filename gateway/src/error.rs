//! The one error enum of the gateway crate.

/// What can stop a gateway.
#[derive(Debug, thiserror::Error)]
pub enum GatewayError {
    /// The bus refused (no node on the instance: exit 3).
    #[error(transparent)]
    Bus(#[from] bus::BusError),
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
    /// A bad option.
    #[error("{0}")]
    Usage(String),
}

impl GatewayError {
    /// Whether this is "no simulator on that instance" (exit 3).
    pub fn is_no_node(&self) -> bool {
        matches!(self, Self::Bus(e) if e.is_no_node())
    }
}
