//! The recording format: a header (tool version, params, seed, start tick, modes) and then
//! checksummed blocks of records (every input event stamped with its tick of effect, and
//! optionally the published samples). Pure bytes in, bytes out: the node's writer thread and
//! `scraper-sim replay` do the file I/O.
//!
//! File: magic `SCRREC\0\0` (8), format version (u32 LE), then frames. A frame is: length of the
//! body (u32 LE), FNV-1a 64 of the body (u64 LE), body (bincode). Frame 0's body is the
//! [`Header`]; every later body is a `Vec<Record>`. A crash or a full disk loses at most the
//! frame being written; the reader keeps the intact prefix and says exactly what it lost.

use crate::codec;
use crate::command::{Command, ControlMode};
use crate::params::Params;
use crate::transducers::CHANNELS;
use serde::{Deserialize, Serialize};

pub const MAGIC: [u8; 8] = *b"SCRREC\0\0";
/// Bumped when the header's [`Params`] or the records change shape (3: `gearbox.mesh_teeth`).
pub const FORMAT_VERSION: u32 = 3;
const FRAME_HEAD: usize = 4 + 8;
/// The largest frame body a reader accepts (a corrupted length must not allocate gigabytes).
pub const MAX_FRAME: usize = 64 << 20;

/// What the recording was made with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub tool_version: String,
    pub params: Params,
    pub seed: u64,
    /// The tick the recording starts at (0, or the snapshot's tick).
    pub start_tick: u64,
    pub tick_ns: u64,
    /// `realtime`, `afap`, `lockstep` or `paused` at the start.
    pub time_mode: String,
    pub control_mode: ControlMode,
    /// A snapshot (see [`crate::snapshot`]) the run started from, if any.
    pub snapshot: Option<Vec<u8>>,
    /// Whether the published samples are recorded (otherwise only the inputs).
    pub with_samples: bool,
}

/// One recorded item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Record {
    /// An input that took effect at `tick`, in the order the node applied it.
    Input { tick: u64, command: Command },
    /// The six measured channels published for `tick` (bit-exact).
    Sample { tick: u64, measured: [f64; CHANNELS] },
    /// The writer fell behind and dropped this many records before `tick` (the file says so).
    Dropped { tick: u64, records: u64 },
    /// The run ended cleanly after `last_tick` with this state checksum.
    End { last_tick: u64, state_checksum: u64 },
    /// A fault detector's verdict on `tick`, as published on `scraper/<instance>/alarms`:
    /// `alarm` 1 or 0, the diagnosed `fault_code` (1 = U1 …, 0 = none) and its own `score`.
    /// Added after the first recordings, as the last variant: files without it read as before.
    Alarm { tick: u64, alarm: u8, fault_code: u8, score: f64 },
}

/// Why a recording cannot be read (beyond its intact prefix).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error("not a scraper-sim recording (bad magic at offset 0)")]
    BadMagic,
    #[error("recording format version {found} at offset 8, this build reads version {expected}")]
    WrongVersion { found: u32, expected: u32 },
    #[error("header frame at offset {offset} is damaged: {reason}")]
    BadHeader { offset: usize, reason: String },
}

/// What was lost at the end of a recording.
#[derive(Debug, Clone, PartialEq)]
pub enum Damage {
    /// The last frame stops short (a crash mid-write): `missing` bytes of it are absent.
    Truncated { offset: usize, frame: usize, missing: usize },
    /// A frame's checksum does not match (a flipped byte); nothing from it on is trusted.
    Corrupted { offset: usize, frame: usize },
    /// A frame's length field is absurd.
    BadLength { offset: usize, frame: usize, length: u64 },
    /// A frame's checksum matches but its body does not decode.
    Undecodable { offset: usize, frame: usize, reason: crate::Error },
}

impl std::fmt::Display for Damage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Truncated { offset, frame, missing } => {
                write!(f, "truncated: frame {frame} at offset {offset} lacks its last {missing} bytes")
            }
            Self::Corrupted { offset, frame } => {
                write!(f, "corrupted: frame {frame} at offset {offset} fails its checksum")
            }
            Self::BadLength { offset, frame, length } => {
                write!(f, "corrupted: frame {frame} at offset {offset} claims {length} bytes")
            }
            Self::Undecodable { offset, frame, reason } => {
                write!(f, "corrupted: frame {frame} at offset {offset} does not decode: {reason}")
            }
        }
    }
}

/// A recording read back: its header, the records of every intact frame, and what was lost.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub header: Header,
    pub records: Vec<Record>,
    /// `None` when every byte was read.
    pub damage: Option<Damage>,
    /// Intact frames after the header.
    pub frames: usize,
}

impl Recording {
    /// The latest tick any intact record of the node names (a detector's `Alarm` names the
    /// tick it judged, which the node had already stepped, and is not counted).
    pub fn last_tick(&self) -> Option<u64> {
        self.records
            .iter()
            .filter_map(|r| match r {
                Record::Input { tick, .. } | Record::Sample { tick, .. } | Record::Dropped { tick, .. } => {
                    Some(*tick)
                }
                Record::End { last_tick, .. } => Some(*last_tick),
                Record::Alarm { .. } => None,
            })
            .max()
    }

    /// Whether the run ended cleanly (an `End` record was written).
    pub fn is_complete(&self) -> bool {
        matches!(self.records.last(), Some(Record::End { .. })) && self.damage.is_none()
    }
}

/// The file's first bytes: magic, version and the header frame.
pub fn encode_start(header: &Header) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&frame(&codec::encode(header)));
    out
}

/// One frame of records.
pub fn encode_block(records: &[Record]) -> Vec<u8> {
    frame(&codec::encode(&records))
}

fn frame(body: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(FRAME_HEAD + body.len());
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(&codec::fnv1a64(body).to_le_bytes());
    out.extend_from_slice(body);
    out
}

/// Splits the next frame off `bytes` at `offset`: Ok(Some(body, next)), Ok(None) at the end.
fn next_frame(bytes: &[u8], offset: usize, index: usize) -> Result<Option<(&[u8], usize)>, Damage> {
    if offset == bytes.len() {
        return Ok(None);
    }
    if bytes.len() - offset < FRAME_HEAD {
        return Err(Damage::Truncated { offset, frame: index, missing: FRAME_HEAD - (bytes.len() - offset) });
    }
    let len = u32::from_le_bytes(bytes[offset..offset + 4].try_into().expect("4 bytes")) as usize;
    if len > MAX_FRAME {
        return Err(Damage::BadLength { offset, frame: index, length: len as u64 });
    }
    let sum = u64::from_le_bytes(bytes[offset + 4..offset + 12].try_into().expect("8 bytes"));
    let start = offset + FRAME_HEAD;
    let have = bytes.len() - start;
    if have < len {
        return Err(Damage::Truncated { offset, frame: index, missing: len - have });
    }
    let body = &bytes[start..start + len];
    if codec::fnv1a64(body) != sum {
        return Err(Damage::Corrupted { offset, frame: index });
    }
    Ok(Some((body, start + len)))
}

/// Reads a recording; damage after the header leaves the intact prefix readable.
pub fn decode(bytes: &[u8]) -> Result<Recording, RecordingError> {
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        return Err(RecordingError::BadMagic);
    }
    if bytes.len() < 12 {
        return Err(RecordingError::BadHeader {
            offset: 8,
            reason: "file ends inside the version field".into(),
        });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(RecordingError::WrongVersion { found: version, expected: FORMAT_VERSION });
    }
    let (body, mut offset) = match next_frame(bytes, 12, 0) {
        Ok(Some(x)) => x,
        Ok(None) => return Err(RecordingError::BadHeader { offset: 12, reason: "missing".into() }),
        Err(d) => return Err(RecordingError::BadHeader { offset: 12, reason: d.to_string() }),
    };
    let header: Header =
        codec::decode(body).map_err(|e| RecordingError::BadHeader { offset: 12, reason: e.to_string() })?;
    let mut records = Vec::new();
    let mut frames = 0;
    let mut damage = None;
    loop {
        match next_frame(bytes, offset, frames + 1) {
            Ok(None) => break,
            Ok(Some((body, next))) => match codec::decode::<Vec<Record>>(body) {
                Ok(mut r) => {
                    records.append(&mut r);
                    frames += 1;
                    offset = next;
                }
                Err(reason) => {
                    damage = Some(Damage::Undecodable { offset, frame: frames + 1, reason });
                    break;
                }
            },
            Err(d) => {
                damage = Some(d);
                break;
            }
        }
    }
    Ok(Recording { header, records, damage, frames })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_file() -> Vec<u8> {
        let header = Header {
            tool_version: "t".into(),
            params: Params::joy_bls(),
            seed: 3,
            start_tick: 0,
            tick_ns: 1_000_000,
            time_mode: "afap".into(),
            control_mode: ControlMode::Local,
            snapshot: None,
            with_samples: true,
        };
        let mut f = encode_start(&header);
        for b in 0..3u64 {
            let recs: Vec<Record> = (0..10)
                .map(|i| Record::Sample { tick: b * 10 + i, measured: [i as f64; CHANNELS] })
                .chain([Record::Input { tick: b * 10, command: Command::Stop }])
                .collect();
            f.extend_from_slice(&encode_block(&recs));
        }
        f
    }

    #[test]
    fn round_trip() {
        let r = decode(&sample_file()).unwrap();
        assert_eq!(r.frames, 3);
        assert_eq!(r.records.len(), 33);
        assert_eq!(r.damage, None);
        assert_eq!(r.header.seed, 3);
    }

    #[test]
    fn truncation_keeps_the_prefix_and_names_the_offset() {
        let f = sample_file();
        let r = decode(&f[..f.len() - 5]).unwrap();
        assert_eq!(r.frames, 2);
        assert_eq!(r.last_tick(), Some(19));
        let d = r.damage.unwrap();
        assert!(matches!(d, Damage::Truncated { frame: 3, missing: 5, .. }), "{d}");
        assert!(d.to_string().contains("offset"));
    }

    #[test]
    fn a_flipped_byte_is_found() {
        let mut f = sample_file();
        let n = f.len();
        f[n - 20] ^= 1;
        let r = decode(&f).unwrap();
        assert_eq!(r.frames, 2);
        assert!(matches!(r.damage, Some(Damage::Corrupted { frame: 3, .. })));
    }

    #[test]
    fn alarms_round_trip_and_do_not_move_the_last_tick() {
        let mut f = sample_file();
        let a = Record::Alarm { tick: 29, alarm: 1, fault_code: 2, score: 3.5 };
        f.extend_from_slice(&encode_block(&[
            a.clone(),
            Record::Alarm { tick: 900, alarm: 0, fault_code: 0, score: 0.0 },
        ]));
        let r = decode(&f).unwrap();
        assert_eq!(r.damage, None);
        assert_eq!(r.records[33], a);
        assert_eq!(r.last_tick(), Some(29));
    }

    #[test]
    fn wrong_version_and_magic() {
        let mut f = sample_file();
        f[8] = 7;
        assert_eq!(
            decode(&f).unwrap_err().to_string(),
            "recording format version 7 at offset 8, this build reads version 3"
        );
        assert_eq!(decode(b"nonsense").unwrap_err(), RecordingError::BadMagic);
        let f = sample_file();
        assert!(matches!(decode(&f[..20]), Err(RecordingError::BadHeader { .. })));
    }
}
