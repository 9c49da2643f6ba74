//! The protocol's limits: the ranges a request may ask for and the snapshot path check. They
//! live here, below the node and the recorder, so that the node, the HMI and every client share
//! one definition of each.

/// Length of the text argument of an [`HmiRequest`](super::HmiRequest), bytes.
pub const HMI_TEXT_LEN: usize = 256;
/// Length of the reason text of an [`HmiReply`](super::HmiReply), bytes.
pub const REASON_LEN: usize = 96;

/// While idle (paused, or waiting in lockstep) the node republishes `Status` this often, ns;
/// otherwise with every tick. A client on another host judges the node's presence by it.
pub const IDLE_STATUS_PERIOD_NS: u64 = 100_000_000;

/// Highest `realtime` speed factor (sim seconds per wall second).
pub const MAX_SPEED: f64 = 1000.0;
/// Highest load coefficient k_z an operator may ask for.
pub const MAX_LOAD: f64 = sim_core::simulation::MAX_LOAD;
/// Longest load ramp, ns.
pub const MAX_RAMP_NS: u64 = sim_core::simulation::MAX_RAMP_NS;
/// Longest onset delay, fault duration or fault ramp an HMI request may ask for, ns: 1e18 ns,
/// about 31.7 years (in effect "no limit" short of overflow).
pub const MAX_FAULT_TIME_NS: u64 = 1_000_000_000_000_000;
/// Most ticks one [`HMI_STEP`](super::HMI_STEP) may ask for (about 11.6 days of sim time at 1 ms).
pub const MAX_STEP_TICKS: u64 = 1_000_000_000;
/// Longest snapshot path, UTF-8 bytes: the whole text field (a path of exactly this length has
/// no terminating zero, which the decoder allows).
pub const MAX_SNAPSHOT_PATH_LEN: usize = HMI_TEXT_LEN;

/// The one check of a snapshot path, used by the HMI before it sends one and by the node when
/// it receives one: non-blank and at most [`MAX_SNAPSHOT_PATH_LEN`] bytes.
pub fn check_snapshot_path(path: &str) -> Result<&str, &'static str> {
    if path.len() > MAX_SNAPSHOT_PATH_LEN {
        return Err("the snapshot path is longer than 256 bytes");
    }
    if path.trim().is_empty() {
        return Err("the snapshot path is empty");
    }
    Ok(path)
}

/// The snapshot path in a request's text, up to its first zero byte, checked by
/// [`check_snapshot_path`].
pub fn request_path(text: &[u8]) -> Result<&str, &'static str> {
    let end = text.iter().position(|b| *b == 0).unwrap_or(text.len());
    let s = std::str::from_utf8(&text[..end]).map_err(|_| "the snapshot path is not UTF-8")?;
    check_snapshot_path(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::fixed_text;

    #[test]
    fn snapshot_paths_at_255_256_and_257_bytes() {
        let path = |n: usize| format!("/{}", "p".repeat(n - 1));
        for n in [255, 256] {
            assert_eq!(check_snapshot_path(&path(n)).map(str::len), Ok(n));
            let text: [u8; HMI_TEXT_LEN] = fixed_text(&path(n));
            assert_eq!(request_path(&text).map(str::len), Ok(n), "{n} bytes through the wire text");
        }
        assert_eq!(check_snapshot_path(&path(257)), Err("the snapshot path is longer than 256 bytes"));
        assert_eq!(request_path(&[0; 4]), Err("the snapshot path is empty"));
        assert_eq!(check_snapshot_path("  "), Err("the snapshot path is empty"));
        assert_eq!(request_path(&[b'/', 0xff, 0]), Err("the snapshot path is not UTF-8"));
    }
}
