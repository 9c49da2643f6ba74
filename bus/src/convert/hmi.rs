//! Operator requests: the [`HmiRequest`] builders the clients use and their decoder
//! [`hmi_action`], which the node runs on every request it receives (after [`check_expiry`]).

use super::{WireError, fault_code, fault_kind, fault_target, finite, in_range, ns_in_range};
use crate::wire::*;
use sim_core::command::{Command, ControlMode};
use sim_core::fault::{ALL_DRIVES, FaultKind, FaultSpec, Target, TargetKind};
use sim_core::params::StartOrder;
use sim_core::profile::Activation;
use sim_core::scenario::SCENARIOS;

/// A time-mode change ([`HMI_SET_TIME_MODE`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeRequest {
    Realtime {
        speed: f64,
    },
    Afap,
    Pause,
    Lockstep,
    /// Back to the mode before the pause.
    Resume,
}

/// What an operator request asks of the node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HmiAction {
    /// A command for the model.
    Command(Command),
    /// Nothing: answered with the current tick.
    Ping,
    /// Play the scenario `SCENARIOS[index]` from the tick of effect.
    PlayScenario(usize),
    SetTime(TimeRequest),
    /// Step this many ticks while paused.
    Step(u64),
    /// Write a snapshot to the path in the request's `text` (validated: non-empty UTF-8).
    Snapshot,
}

/// Whether a request received at CLOCK_REALTIME `now_unix_ns` may still take effect: refused
/// when its expiry has passed ([`REASON_EXPIRED`]) or it has none ([`REASON_INVALID`]).
pub fn check_expiry(r: &HmiRequest, now_unix_ns: u64) -> Result<(), WireError> {
    match r.expires_unix_ns {
        0 => Err(WireError::NoExpiry),
        t if now_unix_ns > t => Err(WireError::Expired { late_ns: now_unix_ns - t }),
        _ => Ok(()),
    }
}

/// What the node does with a request received at CLOCK_REALTIME `now_unix_ns`, taking effect
/// at sim time `now_ns`: [`check_expiry`], then [`hmi_action`].
pub fn received_action(r: &HmiRequest, now_ns: u64, now_unix_ns: u64) -> Result<HmiAction, WireError> {
    check_expiry(r, now_unix_ns)?;
    hmi_action(r, now_ns)
}

/// What an HMI request asks for, taking effect at sim time `now_ns`; validated (the expiry
/// apart: see [`received_action`]).
pub fn hmi_action(r: &HmiRequest, now_ns: u64) -> Result<HmiAction, WireError> {
    let a = &r.u64_args;
    let cmd = match r.kind {
        HMI_START => Command::Start {
            order: match a[0] {
                0 => None,
                1 => Some(StartOrder::AuxiliaryFirst),
                2 => Some(StartOrder::AllAtOnce),
                code => return Err(WireError::UnknownStartOrder { code }),
            },
        },
        HMI_STOP => Command::Stop,
        HMI_ESTOP => Command::EStop,
        HMI_RESET => Command::Reset,
        HMI_SET_LOAD => Command::SetLoad {
            target: in_range("load target", r.f64_args[0], 0.0, MAX_LOAD)?,
            ramp_ns: ns_in_range("load ramp (ns)", a[0], MAX_RAMP_NS)?,
        },
        HMI_INJECT_FAULT => Command::InjectFault(fault_spec(r, now_ns)?),
        HMI_CLEAR_FAULT => Command::ClearFault(fault_kind(a[0])?),
        HMI_SET_CONTROL_MODE => Command::SetControlMode(match a[0] {
            0 => ControlMode::Local,
            1 => ControlMode::Remote,
            code => return Err(WireError::UnknownControlMode { code }),
        }),
        HMI_PING => return Ok(HmiAction::Ping),
        HMI_PLAY_SCENARIO => {
            let n = usize::try_from(a[0]).unwrap_or(usize::MAX);
            if n == 0 || n > SCENARIOS.len() {
                return Err(WireError::UnknownScenario { code: a[0] });
            }
            return Ok(HmiAction::PlayScenario(n - 1));
        }
        HMI_SET_TIME_MODE => return time_request(r).map(HmiAction::SetTime),
        HMI_STEP => {
            if a[0] == 0 || a[0] > MAX_STEP_TICKS {
                return Err(WireError::OutOfRange {
                    field: "ticks to step",
                    value: a[0] as f64,
                    min: 1.0,
                    max: MAX_STEP_TICKS as f64,
                });
            }
            return Ok(HmiAction::Step(a[0]));
        }
        HMI_SNAPSHOT => {
            request_path(&r.text).map_err(|why| WireError::InvalidText { why })?;
            return Ok(HmiAction::Snapshot);
        }
        kind => return Err(WireError::UnknownRequest { kind }),
    };
    Ok(HmiAction::Command(cmd))
}

fn time_request(r: &HmiRequest) -> Result<TimeRequest, WireError> {
    let code = r.u64_args[0];
    Ok(match u8::try_from(code) {
        Ok(TIME_REALTIME) => {
            let speed = if r.f64_args[0] == 0.0 { 1.0 } else { r.f64_args[0] };
            let speed = finite("speed", speed)?;
            if !(speed > 0.0 && speed <= MAX_SPEED) {
                return Err(WireError::OutOfRange { field: "speed", value: speed, min: 0.0, max: MAX_SPEED });
            }
            TimeRequest::Realtime { speed }
        }
        Ok(TIME_AFAP) => TimeRequest::Afap,
        Ok(TIME_PAUSED) => TimeRequest::Pause,
        Ok(TIME_LOCKSTEP) => TimeRequest::Lockstep,
        Ok(TIME_RESUME) => TimeRequest::Resume,
        _ => return Err(WireError::UnknownTimeMode { code }),
    })
}

fn fault_spec(r: &HmiRequest, now_ns: u64) -> Result<FaultSpec, WireError> {
    let kind = fault_kind(r.u64_args[0])?.ok_or(WireError::UnknownFault { code: 0 })?;
    let info = kind.info();
    let magnitude = if r.flags & HMI_FLAG_DEFAULT_MAGNITUDE != 0 {
        info.default_magnitude
    } else {
        let (lo, hi) = info.magnitude_range;
        in_range("fault magnitude", r.f64_args[0], lo, hi)?
    };
    let onset = ns_in_range("fault onset (ns)", r.u64_args[1], MAX_FAULT_TIME_NS)?;
    let duration = ns_in_range("fault duration (ns)", r.u64_args[2], MAX_FAULT_TIME_NS)?;
    let ramp_ns = ns_in_range("fault ramp (ns)", r.u64_args[3], MAX_FAULT_TIME_NS)?;
    let mask = (r.flags >> HMI_DRIVE_MASK_SHIFT) & 0xff;
    let drive_mask = match mask {
        0 => ALL_DRIVES,
        m if m <= u32::from(ALL_DRIVES) => m as u8,
        m => return Err(WireError::InvalidDriveMask { mask: m }),
    };
    let onset_ns = if r.flags & HMI_FLAG_ABSOLUTE_ONSET != 0 { onset } else { now_ns.saturating_add(onset) };
    let end_ns = if duration == 0 { u64::MAX } else { onset_ns.saturating_add(duration) };
    let target = fault_target::decode(
        (r.flags >> HMI_CHANNEL_SHIFT) & 0xf,
        (r.flags >> HMI_TENDON_SHIFT) & 0x3,
        r.f64_args[1],
    )?;
    let wanted = info.target;
    let fits = matches!(
        (wanted, target),
        (TargetKind::Channel, Target::Channel(_))
            | (TargetKind::ChainPosition, Target::Chain { .. })
            | (TargetKind::None | TargetKind::Drives, Target::None)
    );
    if !fits {
        return Err(WireError::FaultTarget { id: info.id, expected: wanted.syntax() });
    }
    let activation = Activation { onset_ns, end_ns, ramp_ns };
    Ok(FaultSpec { kind, activation, magnitude, drive_mask, target })
}

/// Request builders for clients.
impl HmiRequest {
    fn of(kind: u32) -> Self {
        Self { kind, ..Default::default() }
    }

    /// Start with the configured order.
    pub fn start() -> Self {
        Self::of(HMI_START)
    }

    pub fn stop() -> Self {
        Self::of(HMI_STOP)
    }

    pub fn estop() -> Self {
        Self::of(HMI_ESTOP)
    }

    pub fn reset() -> Self {
        Self::of(HMI_RESET)
    }

    pub fn ping() -> Self {
        Self::of(HMI_PING)
    }

    /// Ramp k_z to `target` over `ramp_ns`.
    pub fn set_load(target: f64, ramp_ns: u64) -> Self {
        let mut r = Self::of(HMI_SET_LOAD);
        r.f64_args[0] = target;
        r.u64_args[0] = ramp_ns;
        r
    }

    /// Inject a fault `delay_ns` after the tick of effect, every drive, abrupt; `magnitude`
    /// `None` = the default.
    pub fn inject_fault(kind: FaultKind, magnitude: Option<f64>, delay_ns: u64, duration_ns: u64) -> Self {
        let mut r = Self::of(HMI_INJECT_FAULT);
        r.u64_args = [fault_code(kind).into(), delay_ns, duration_ns, 0];
        match magnitude {
            Some(m) => r.f64_args[0] = m,
            None => r.flags |= HMI_FLAG_DEFAULT_MAGNITUDE,
        }
        r
    }

    /// The same injection aimed at a channel or chain target (the drive mask of a drive fault
    /// is [`Self::on_drives`]).
    pub fn at_target(mut self, target: &Target) -> Self {
        let (channel, tendon, position_m) = fault_target::encode(target);
        self.flags |= u32::from(channel) << HMI_CHANNEL_SHIFT | u32::from(tendon) << HMI_TENDON_SHIFT;
        self.f64_args[1] = position_m;
        self
    }

    /// The same injection on the drives of `mask` only.
    pub fn on_drives(mut self, mask: u8) -> Self {
        self.flags |= u32::from(mask) << HMI_DRIVE_MASK_SHIFT;
        self
    }

    /// Clear one fault kind, or all.
    pub fn clear_fault(kind: Option<FaultKind>) -> Self {
        let mut r = Self::of(HMI_CLEAR_FAULT);
        r.u64_args[0] = kind.map_or(0, |k| fault_code(k).into());
        r
    }

    /// Start with an explicit order.
    pub fn start_with(order: StartOrder) -> Self {
        let mut r = Self::of(HMI_START);
        r.u64_args[0] = match order {
            StartOrder::AuxiliaryFirst => 1,
            StartOrder::AllAtOnce => 2,
        };
        r
    }

    /// Play scenario `SCENARIOS[index]`.
    pub fn play_scenario(index: usize) -> Self {
        let mut r = Self::of(HMI_PLAY_SCENARIO);
        r.u64_args[0] = index as u64 + 1;
        r
    }

    /// Change the time mode (`TIME_*`); `speed` matters for [`TIME_REALTIME`] only.
    pub fn set_time_mode(mode: u8, speed: f64) -> Self {
        let mut r = Self::of(HMI_SET_TIME_MODE);
        r.u64_args[0] = mode.into();
        r.f64_args[0] = speed;
        r
    }

    /// Step `ticks` while paused.
    pub fn step(ticks: u64) -> Self {
        let mut r = Self::of(HMI_STEP);
        r.u64_args[0] = ticks;
        r
    }

    /// Write a snapshot to `path` (send an absolute one: the node resolves relative paths
    /// against its own working directory). A path longer than [`HMI_TEXT_LEN`] bytes is cut:
    /// [`HmiRequest::try_snapshot`] refuses it instead.
    pub fn snapshot(path: &str) -> Self {
        let mut r = Self::of(HMI_SNAPSHOT);
        r.text = fixed_text(path);
        r
    }

    /// [`HmiRequest::snapshot`], refused by [`check_snapshot_path`] (empty, or longer than
    /// [`MAX_SNAPSHOT_PATH_LEN`] bytes).
    pub fn try_snapshot(path: &str) -> Result<Self, WireError> {
        check_snapshot_path(path).map_err(|why| WireError::InvalidText { why })?;
        Ok(Self::snapshot(path))
    }

    pub fn set_control_mode(mode: ControlMode) -> Self {
        let mut r = Self::of(HMI_SET_CONTROL_MODE);
        r.u64_args[0] = u64::from(mode == ControlMode::Remote);
        r
    }
}

#[cfg(test)]
#[path = "hmi_tests.rs"]
mod tests;
