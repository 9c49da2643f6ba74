//! The crate's one error type for everything a user types or a file carries: durations, seed
//! lists, scenario and fault names, fault magnitudes and encoded bytes. Each variant's message is
//! one line naming what was given and what is allowed; configuration errors keep their own
//! [`ConfigError`] (file, field, value) and pass through [`Error::Config`] unchanged.

use crate::params::ConfigError;

/// Why an argument, a name or an encoded value cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A parameter set that cannot be used.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Text that is not a duration (`40s`, `250ms`, `30m`, `1h`).
    #[error("`{text}` is not a duration (e.g. 40s, 250ms, 30m, 1h)")]
    NotADuration { text: String },
    /// A duration below zero or beyond 10^18 ns.
    #[error("duration `{text}` out of range: allowed 0 ≤ x ≤ 11 days")]
    DurationOutOfRange { text: String },
    /// Text that is neither `a..b` nor `a,b,c`.
    #[error("`{text}` is not a seed list (e.g. 1..3 or 1,5,9)")]
    NotASeedList { text: String },
    /// A seed range that runs downwards or is too long.
    #[error("seed range `{text}` must run upwards and hold at most 100000 seeds")]
    SeedRange { text: String },
    /// A scenario id outside S1 … S8.
    #[error("unknown scenario `{text}`: expected S1 … S8")]
    UnknownScenario { text: String },
    /// A fault id outside the catalogue.
    #[error("unknown fault `{text}`: expected U0 or one of {}", crate::fault::catalogue_ids())]
    UnknownFault { text: String },
    /// A fault magnitude outside its kind's range (`unit` is the magnitude's unit).
    #[error("{id} magnitude {magnitude} out of range: allowed {lo} ≤ x ≤ {hi} ({unit})")]
    FaultMagnitude { id: &'static str, magnitude: f64, lo: f64, hi: f64, unit: &'static str },
    /// A fault whose end is not after its onset.
    #[error("{id}: end must come after onset")]
    FaultEndBeforeOnset { id: &'static str },
    /// A phase fault's drive mask that names no valid drive.
    #[error("{id}: drive mask {mask:#b} names no valid drive")]
    FaultDriveMask { id: &'static str, mask: u8 },
    /// A fault target that does not parse for its kind (`expected` is the kind's syntax).
    #[error("{id} target `{text}` invalid: expected {expected}")]
    FaultTarget { id: &'static str, text: String, expected: &'static str },
    /// A target given to a fault that acts on the whole plant.
    #[error("{id} takes no target (got `{text}`)")]
    FaultTakesNoTarget { id: &'static str, text: String },
    /// A channel or chain fault without its target.
    #[error("{id} needs a target: {expected}")]
    FaultNeedsTarget { id: &'static str, expected: &'static str },
    /// A chain position beyond the chain's length.
    #[error("{id}: position {position_m} m lies beyond the chain (0 … {length_m} m from the tail)")]
    FaultPosition { id: &'static str, position_m: f64, length_m: f64 },
    /// A magnitude in a fault spec (`U2=0.8`) that is not a number.
    #[error("{id} magnitude `{text}` is not a number")]
    FaultMagnitudeText { id: &'static str, text: String },
    /// Bytes that do not decode as the expected value (the decoder's reason).
    #[error("{reason}")]
    Undecodable { reason: String },
    /// Bytes left over after a decoded value.
    #[error("{count} trailing bytes after the value")]
    TrailingBytes { count: usize },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line_and_name_the_input() {
        let e = Error::UnknownFault { text: "U9".into() };
        assert!(e.to_string().starts_with("unknown fault `U9`: expected U0 or one of U1, "), "{e}");
        let e = Error::FaultDriveMask { id: "PL", mask: 0b1000 };
        assert_eq!(e.to_string(), "PL: drive mask 0b1000 names no valid drive");
        for e in [
            Error::NotADuration { text: "x".into() },
            Error::SeedRange { text: "3..1".into() },
            Error::TrailingBytes { count: 4 },
        ] {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}
