//! What one tick of the simulation produces: true signals, transducer samples, switchgear status.

use crate::command::{ControlMode, Verdict};
use crate::plant::DRIVES;
use crate::switchgear::{RunState, Trip};
use crate::transducers::CHANNELS;

/// Most commands one tick takes; more are refused with `TooManyCommands`.
pub const MAX_COMMANDS_PER_TICK: usize = 16;

/// An operator's start/stop, passed on to a remote controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum OperatorCommand {
    #[default]
    None,
    Start,
    Stop,
}

/// The outputs of the tick just stepped: the state at t = (tick + 1)·dt.
#[derive(Debug, Clone, PartialEq)]
pub struct Outputs {
    /// Index k of the tick just stepped.
    pub tick: u64,
    /// Sim time at the end of the tick, (k + 1)·dt (ns).
    pub t_ns: u64,
    pub k_z: f64,
    /// Chain speed at the head sprocket (m/s).
    pub v_n_m_s: f64,
    /// Head sprocket torque (both main drives), N·m.
    pub m_gn_nm: f64,
    /// Tail sprocket torque, N·m.
    pub m_gp_nm: f64,
    pub motor_torque_nm: [f64; DRIVES],
    /// One-cycle RMS current of each drive (largest phase), A.
    pub current_a: [f64; DRIVES],
    pub motor_speed_rad_s: [f64; DRIVES],
    /// Largest and smallest spring force over the loop, N.
    pub spring_force_max_n: f64,
    pub spring_force_min_n: f64,
    /// Transducer outputs in channel order (M_gn, M_gp, v_n, I0, I1, I2).
    pub measured: [f64; CHANNELS],
    /// The same without noise (the truth the transducers saw).
    pub truth: [f64; CHANNELS],
    /// Active faults at t (bit = fault kind index).
    pub fault_mask: u32,
    /// The faults in force (with their targets, for the labels).
    pub faults: crate::fault::FaultTable,
    pub run_state: RunState,
    pub control_mode: ControlMode,
    /// Whether each drive's main contactor conducts.
    pub contactor_closed: [bool; DRIVES],
    pub control_voltage_on: [bool; DRIVES],
    pub trips: [Option<Trip>; DRIVES],
    pub estop_latched: bool,
    pub breaker_closed: bool,
    /// Thermal image of each drive as a fraction of its trip level.
    pub thermal_fraction: [f64; DRIVES],
    /// The operator's start/stop waiting for a remote controller.
    pub operator_command: OperatorCommand,
    /// The remote controller's request to the operator (0 = none).
    pub controller_request: u32,
    /// A non-finite plant state was caught; the state was frozen at its last finite value.
    pub numerical_fault: bool,
    /// Verdicts of this tick's commands, in order: `verdicts[..verdict_count]`.
    pub verdicts: [Verdict; MAX_COMMANDS_PER_TICK],
    pub verdict_count: usize,
}

impl Default for Outputs {
    fn default() -> Self {
        Self {
            tick: 0,
            t_ns: 0,
            k_z: 0.0,
            v_n_m_s: 0.0,
            m_gn_nm: 0.0,
            m_gp_nm: 0.0,
            motor_torque_nm: [0.0; DRIVES],
            current_a: [0.0; DRIVES],
            motor_speed_rad_s: [0.0; DRIVES],
            spring_force_max_n: 0.0,
            spring_force_min_n: 0.0,
            measured: [0.0; CHANNELS],
            truth: [0.0; CHANNELS],
            fault_mask: 0,
            faults: Default::default(),
            run_state: RunState::Stopped,
            control_mode: ControlMode::Local,
            contactor_closed: [false; DRIVES],
            control_voltage_on: [false; DRIVES],
            trips: [None; DRIVES],
            estop_latched: false,
            breaker_closed: true,
            thermal_fraction: [0.0; DRIVES],
            operator_command: OperatorCommand::None,
            controller_request: 0,
            numerical_fault: false,
            verdicts: [Verdict::Accepted; MAX_COMMANDS_PER_TICK],
            verdict_count: 0,
        }
    }
}

impl Outputs {
    pub fn verdicts(&self) -> &[Verdict] {
        &self.verdicts[..self.verdict_count]
    }
}
