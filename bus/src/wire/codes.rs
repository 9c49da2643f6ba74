//! The codes on the wire: control and time modes, operator request kinds and flags, reason
//! codes of refusals, event kinds and sources. The payloads that carry them are in the parent
//! module.

// Control modes.
pub const CONTROL_LOCAL: u8 = 0;
pub const CONTROL_REMOTE: u8 = 1;

// Status::operator_command: the operator's start/stop waiting for a remote controller.
pub const OPERATOR_NONE: u32 = 0;
pub const OPERATOR_START: u32 = 1;
pub const OPERATOR_STOP: u32 = 2;

// Time modes.
pub const TIME_REALTIME: u8 = 0;
pub const TIME_AFAP: u8 = 1;
pub const TIME_PAUSED: u8 = 2;
pub const TIME_LOCKSTEP: u8 = 3;
/// [`HMI_SET_TIME_MODE`] argument only: leave `paused` for the mode before it.
pub const TIME_RESUME: u8 = 4;

// HMI request kinds.
/// Start; `u64_args[0]`: start order 0 = configured, 1 = auxiliary first, 2 = all at once.
pub const HMI_START: u32 = 1;
pub const HMI_STOP: u32 = 2;
pub const HMI_ESTOP: u32 = 3;
pub const HMI_RESET: u32 = 4;
/// Ramp k_z: `f64_args[0]` target (0 ≤ k_z ≤ 2), `u64_args[0]` ramp time, ns.
pub const HMI_SET_LOAD: u32 = 5;
/// Inject a fault: `u64_args[0]` kind code (1 = U1 … 8 = PL), `f64_args[0]` magnitude (unless
/// flag [`HMI_FLAG_DEFAULT_MAGNITUDE`]), `u64_args[1]` onset delay after the tick of effect (ns;
/// absolute sim time with flag [`HMI_FLAG_ABSOLUTE_ONSET`]),
/// `u64_args[2]` duration (ns, 0 = until cleared), `u64_args[3]` ramp (ns, 0 = abrupt),
/// flags bits 8–10 ([`HMI_DRIVE_MASK_SHIFT`]) drive mask of a drive fault (0 = every drive),
/// bits 16–19 ([`HMI_CHANNEL_SHIFT`]) channel of a transducer fault (index + 1), bits 20–21
/// ([`HMI_TENDON_SHIFT`]) tendon of a chain fault ([`TENDON_UPPER`] …) with `f64_args[1]` its
/// position (m from the tail sprocket).
pub const HMI_INJECT_FAULT: u32 = 6;
/// Clear a fault: `u64_args[0]` kind code, 0 = all.
pub const HMI_CLEAR_FAULT: u32 = 7;
/// `u64_args[0]`: 0 local, 1 remote.
pub const HMI_SET_CONTROL_MODE: u32 = 8;
/// No command: answered with the current tick (a liveness check).
pub const HMI_PING: u32 = 9;
/// Change the time mode: `u64_args[0]` one of [`TIME_REALTIME`] (speed factor in `f64_args[0]`,
/// 0 < k ≤ 1000; 0 means 1), [`TIME_AFAP`], [`TIME_PAUSED`], [`TIME_LOCKSTEP`] or
/// [`TIME_RESUME`] (back to the mode before the pause; a no-op when not paused). Answered at
/// once with the tick the new mode governs first (the next tick to step). `afap` with remote
/// control is refused ([`REASON_CONFLICT`]).
pub const HMI_SET_TIME_MODE: u32 = 10;
/// While paused: step exactly `u64_args[0]` (≥ 1) more ticks as fast as possible, then pause
/// again. Answered at once with the first of those ticks; refused with [`REASON_NOT_PAUSED`]
/// unless paused.
pub const HMI_STEP: u32 = 11;
/// Write a snapshot to the path in `text` (UTF-8, zero-padded; relative paths are relative to
/// the node's working directory, so send an absolute one). Taken at the next tick boundary T,
/// written off the loop thread; answered once the file is written, with `tick` = T (the
/// snapshot holds every input of the ticks before T, none of T), or refused with [`REASON_IO`]
/// and the error, or [`REASON_BUSY`] while another one is being written.
pub const HMI_SNAPSHOT: u32 = 12;
/// Play a scenario's timeline (Table 4) from the tick of effect: `u64_args[0]` its number,
/// 1 = S1 … 8 = S8. A new one replaces the one playing.
pub const HMI_PLAY_SCENARIO: u32 = 13;

/// [`HMI_INJECT_FAULT`]: use the catalogue's default magnitude.
pub const HMI_FLAG_DEFAULT_MAGNITUDE: u32 = 1;
/// [`HMI_INJECT_FAULT`]: `u64_args[1]` is the onset as absolute sim time (ns), not a delay.
pub const HMI_FLAG_ABSOLUTE_ONSET: u32 = 2;
/// [`HMI_INJECT_FAULT`]: the drive mask sits in `flags` from this bit on (bit 8 + d = drive d).
pub const HMI_DRIVE_MASK_SHIFT: u32 = 8;
/// [`HMI_INJECT_FAULT`]: the channel code (0 none, channel index + 1) from this bit on, 4 bits.
pub const HMI_CHANNEL_SHIFT: u32 = 16;
/// [`HMI_INJECT_FAULT`]: the tendon code (0 none, 1 upper, 2 lower, 3 both) from this bit on, 2 bits.
pub const HMI_TENDON_SHIFT: u32 = 20;

// Tendon codes of a chain fault's target (`FaultLabel::tendon`, [`HMI_TENDON_SHIFT`]).
pub const TENDON_UPPER: u8 = 1;
pub const TENDON_LOWER: u8 = 2;
pub const TENDON_BOTH: u8 = 3;

// Reason codes of the bus (the model's refusals use `Refusal::code`, 1–11).
/// A value out of range, non-finite or unknown.
pub const REASON_INVALID: u32 = 100;
/// A request kind this node does not support (yet).
pub const REASON_NOT_SUPPORTED: u32 = 101;
/// A controller command for a tick already stepped.
pub const REASON_PAST_TICK: u32 = 102;
/// A controller command for a tick too far ahead.
pub const REASON_TOO_FAR_AHEAD: u32 = 103;
/// More commands for one tick than the node latches.
pub const REASON_TOO_MANY: u32 = 104;
/// A controller command whose heartbeat did not change since the last one taken (a stale or
/// stuck controller).
pub const REASON_STALE_HEARTBEAT: u32 = 109;
/// [`HMI_STEP`] while not paused.
pub const REASON_NOT_PAUSED: u32 = 105;
/// A snapshot is still being written.
pub const REASON_BUSY: u32 = 106;
/// The node could not write a file (the reason text has the error).
pub const REASON_IO: u32 = 107;
/// The request contradicts the node's modes (remote control with `afap`).
pub const REASON_CONFLICT: u32 = 108;
/// An [`HmiRequest`](super::HmiRequest) that arrived after its `expires_unix_ns` (the client had given up on it).
pub const REASON_EXPIRED: u32 = 110;

// Event kinds. The first eleven are the model's commands.
pub const EVENT_START: u16 = 1;
pub const EVENT_STOP: u16 = 2;
pub const EVENT_ESTOP: u16 = 3;
pub const EVENT_RESET: u16 = 4;
/// `value` target k_z, `arg0` ramp (ns).
pub const EVENT_SET_LOAD: u16 = 5;
/// `arg0` kind code, `arg1` onset (ns of sim time), `value` magnitude.
pub const EVENT_INJECT_FAULT: u16 = 6;
/// `arg0` kind code, 0 = all.
pub const EVENT_CLEAR_FAULT: u16 = 7;
/// `arg0` 0 local, 1 remote.
pub const EVENT_SET_CONTROL_MODE: u16 = 8;
/// A changed controller frame: `arg0` bit d control voltage of drive d, bit 3 + d contactor;
/// `arg1` heartbeat; `value` operator request.
pub const EVENT_CONTROL: u16 = 9;
pub const EVENT_WATCHDOG_EXPIRED: u16 = 10;
pub const EVENT_CONTROLLER_ALIVE: u16 = 11;
/// A protection trip latched: `arg0` drive, `arg1` `TripKind::code`, `value` the tripping value.
pub const EVENT_TRIP: u16 = 20;
/// A controller command rejected before it reached the model: `reason`, `arg0` its for_tick,
/// `arg1` its heartbeat.
pub const EVENT_CONTROL_REJECTED: u16 = 21;
/// The recording's writer fell behind and records were dropped (the file holds a
/// `Record::Dropped` at `tick`): `arg0` dropped in this burst, `arg1` dropped in all.
pub const EVENT_RECORDING_DROPPED: u16 = 22;
/// A snapshot written (`accepted` 1) or not (0, `reason` [`REASON_IO`]): `tick` its tick
/// boundary, `arg0` its size in bytes.
pub const EVENT_SNAPSHOT: u16 = 23;
/// The time mode changed: `tick` the first tick it governs, `arg0` the `TIME_*` code, `value`
/// the speed factor of `realtime`.
pub const EVENT_TIME_MODE: u16 = 24;

// Event sources.
pub const SOURCE_NODE: u8 = 0;
/// The command line: `--scenario`, `--fault`, `--control`.
pub const SOURCE_TIMELINE: u8 = 1;
pub const SOURCE_HMI: u8 = 2;
pub const SOURCE_CONTROLLER: u8 = 3;
pub const SOURCE_PLANT: u8 = 4;
