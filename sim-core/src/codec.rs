//! The one place that knows the binary encoding (bincode 2, pinned `=2.0.1`).
//!
//! bincode is unmaintained (RUSTSEC-2025-0141: development stopped, 3.0.0 is only a compile
//! error); everything binary goes through these two functions so that the format can move to
//! postcard without touching callers.

use crate::Error;
use serde::Serialize;
use serde::de::DeserializeOwned;

/// Encodes a value (fixed-width little-endian integers, so sizes do not depend on values).
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    bincode::serde::encode_to_vec(value, config()).expect("in-memory encoding of plain data cannot fail")
}

/// Decodes a value that must fill `bytes` exactly.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, Error> {
    let (v, used): (T, usize) = bincode::serde::decode_from_slice(bytes, config())
        .map_err(|e| Error::Undecodable { reason: e.to_string() })?;
    if used != bytes.len() {
        return Err(Error::TrailingBytes { count: bytes.len() - used });
    }
    Ok(v)
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_fixed_int_encoding().with_limit::<{ 1 << 28 }>()
}

/// FNV-1a 64 over bytes: cheap corruption detection for blocks and snapshots.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}
