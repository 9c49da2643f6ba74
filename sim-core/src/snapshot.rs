//! Snapshots: the whole simulation (params, seed, state) as bytes, versioned and checksummed,
//! restorable to continue bit-identically.
//!
//! Layout: magic `SCRSNAP\0` (8 bytes), format version (u32 LE), body length (u64 LE), FNV-1a 64
//! of the body (u64 LE), body (bincode of [`Snapshot`]).

use crate::codec;
use crate::params::Params;
use crate::simulation::Simulation;
use crate::state::SimState;
use serde::{Deserialize, Serialize};

pub const MAGIC: [u8; 8] = *b"SCRSNAP\0";
/// Bumped whenever [`SimState`] or [`Params`] change shape (4: `chain.slack`, `[sprocket]`,
/// the contactor faults' `contacts_closed`; 5: `gearbox.mesh_teeth`, the sprocket angles always
/// in the state, the fault GW; 6: the drives' states interleaved, `plant::drive_state`).
pub const FORMAT_VERSION: u32 = 6;
const HEADER_LEN: usize = 8 + 4 + 8 + 8;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub tool_version: String,
    pub params: Params,
    pub seed: u64,
    pub state: SimState,
}

/// Why a snapshot cannot be read; each names what is wrong and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SnapshotError {
    #[error("not a scraper-sim snapshot (bad magic at offset 0)")]
    BadMagic,
    #[error("snapshot format version {found}, this build reads version {expected}")]
    WrongVersion { found: u32, expected: u32 },
    #[error("snapshot truncated: {len} bytes, header says {want}")]
    Truncated { len: usize, want: usize },
    #[error("snapshot corrupted: checksum mismatch over bytes {HEADER_LEN}..{end}")]
    Corrupted { end: usize },
    #[error("snapshot body undecodable at offset {HEADER_LEN}: {0}")]
    Undecodable(crate::Error),
    #[error("snapshot state does not fit its params: {0}")]
    Inconsistent(String),
}

impl Snapshot {
    /// Takes a snapshot of a running simulation.
    pub fn of(sim: &mut Simulation) -> Self {
        Self {
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            params: sim.params().clone(),
            seed: sim.seed(),
            state: sim.state().clone(),
        }
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let body = codec::encode(self);
        let mut out = Vec::with_capacity(HEADER_LEN + body.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(body.len() as u64).to_le_bytes());
        out.extend_from_slice(&codec::fnv1a64(&body).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }

    pub fn from_bytes(bytes: &[u8]) -> Result<Self, SnapshotError> {
        if bytes.len() < 8 || bytes[..8] != MAGIC {
            return Err(SnapshotError::BadMagic);
        }
        if bytes.len() < HEADER_LEN {
            return Err(SnapshotError::Truncated { len: bytes.len(), want: HEADER_LEN });
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(SnapshotError::WrongVersion { found: version, expected: FORMAT_VERSION });
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let want = usize::try_from(len).ok().and_then(|l| l.checked_add(HEADER_LEN)).unwrap_or(usize::MAX);
        if bytes.len() != want {
            return Err(SnapshotError::Truncated { len: bytes.len(), want });
        }
        let sum = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
        let body = &bytes[HEADER_LEN..];
        if codec::fnv1a64(body) != sum {
            return Err(SnapshotError::Corrupted { end: bytes.len() });
        }
        let snap: Snapshot = codec::decode(body).map_err(SnapshotError::Undecodable)?;
        snap.params.validate("snapshot").map_err(|e| SnapshotError::Inconsistent(e.to_string()))?;
        Ok(snap)
    }

    /// A simulation that continues exactly where the snapshot was taken.
    pub fn restore(self) -> Result<Simulation, SnapshotError> {
        let plant = crate::plant::Plant::new(&self.params);
        if self.state.x.len() != plant.state_len() {
            return Err(SnapshotError::Inconsistent(format!(
                "{} plant states, the params need {}",
                self.state.x.len(),
                plant.state_len()
            )));
        }
        Ok(Simulation::from_state(self.params, self.seed, self.state))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Command, FaultKind, FaultSpec, Inputs};

    fn run(sim: &mut Simulation, from: u64, to: u64, out: &mut Vec<[u64; 8]>) {
        for k in from..to {
            let cmds: Vec<Command> = match k {
                0 => vec![
                    Command::Start { order: None },
                    Command::SetLoad { target: 1.0, ramp_ns: 1_500_000_000 },
                ],
                900 => vec![Command::InjectFault(FaultSpec::new(FaultKind::VnTransducer, 1_000_000_000))],
                _ => vec![],
            };
            let o = sim.step(&Inputs { commands: &cmds });
            let mut row = [0u64; 8];
            for (c, v) in o.measured.iter().enumerate() {
                row[c] = v.to_bits();
            }
            row[6] = o.v_n_m_s.to_bits();
            row[7] = o.spring_force_max_n.to_bits();
            out.push(row);
        }
    }

    #[test]
    fn continuing_from_a_snapshot_is_bit_identical() {
        let p = Params::joy_bls();
        let mut whole = Simulation::new(p.clone(), 11);
        let mut expected = Vec::new();
        run(&mut whole, 0, 2000, &mut expected);

        let mut first = Simulation::new(p, 11);
        let mut got = Vec::new();
        run(&mut first, 0, 1200, &mut got);
        let bytes = Snapshot::of(&mut first).to_bytes();
        let mut resumed = Snapshot::from_bytes(&bytes).unwrap().restore().unwrap();
        assert_eq!(resumed.tick(), 1200);
        run(&mut resumed, 1200, 2000, &mut got);
        assert_eq!(got, expected);
        assert_eq!(resumed.state().checksum(), whole.state().checksum());
    }

    #[test]
    fn damaged_snapshots_are_named() {
        let mut sim = Simulation::new(Params::joy_bls(), 1);
        sim.step(&Inputs::default());
        let bytes = Snapshot::of(&mut sim).to_bytes();
        let mut flipped = bytes.clone();
        let mid = flipped.len() / 2;
        flipped[mid] ^= 0x10;
        assert!(matches!(Snapshot::from_bytes(&flipped), Err(SnapshotError::Corrupted { .. })));
        assert!(matches!(
            Snapshot::from_bytes(&bytes[..bytes.len() - 3]),
            Err(SnapshotError::Truncated { .. })
        ));
        let mut v2 = bytes.clone();
        v2[8] = 9;
        let e = Snapshot::from_bytes(&v2).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("snapshot format version 9, this build reads version {FORMAT_VERSION}")
        );
        assert_eq!(Snapshot::from_bytes(b"hello"), Err(SnapshotError::BadMagic));
    }
}
