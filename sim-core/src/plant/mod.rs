//! The continuous plant of docs/model.md §2–8: three drives on an elastic chain loop, as one state
//! vector integrated by RK4. This module holds only constants and pure derivative code.

mod chain;
mod drivetrain;
pub mod motor;
pub mod supply;

pub use chain::ChainModel;
pub use drivetrain::DrivetrainModel;
pub use motor::{MotorCurrents, MotorModel};

use crate::params::Params;

/// Number of drives: 0 and 1 on the head sprocket (main), 2 on the tail sprocket (auxiliary).
pub const DRIVES: usize = 3;
/// The auxiliary (tail) drive.
pub const AUX_DRIVE: usize = 2;
/// States per drive: 6 fluxes, ω_m, ω_t, shaft twist φ, coupling fill f.
pub const STATES_PER_DRIVE: usize = 10;
/// Offsets inside a drive's block.
pub const W_M: usize = 6;
pub const W_T: usize = 7;
pub const TWIST: usize = 8;
pub const FILL: usize = 9;

/// Everything the derivative needs that is not a state: constant over one RK4 stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageInputs {
    /// sin θ and cos θ of the supply angle θ = ωt + φ0 at the stage time, computed once per
    /// stage time (two RK4 stages and the step-end signals share them).
    pub supply_sin_cos: (f64, f64),
    /// Line-to-line RMS voltage of the supply bus (after U1).
    pub line_voltage_v: f64,
    /// Per drive, per phase: 1 − sag depth.
    pub phase_scale: [[f64; 3]; DRIVES],
    /// Per drive, per axis (α, β): whether the stator conducts.
    pub conducts: [[bool; 2]; DRIVES],
    /// Loading coefficient k_z.
    pub k_z: f64,
    /// Friction coefficient of the lower tendon (a + U2's Δa).
    pub friction_lower: f64,
    /// Material per metre at k_z = 1 (m_u + U3's Δm), kg/m.
    pub material_kg_per_m: f64,
}

/// Instantaneous signals of the plant, computed from a state at a step boundary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlantSignals {
    pub motor: [MotorCurrents; DRIVES],
    /// Shaft torque M_sh per drive (N·m).
    pub shaft_torque_nm: [f64; DRIVES],
    /// Sprocket torque i·η·M_sh per drive (N·m).
    pub sprocket_torque_nm: [f64; DRIVES],
}

/// Constants of the whole plant.
#[derive(Debug, Clone)]
pub struct Plant {
    pub motor: MotorModel,
    pub drivetrain: DrivetrainModel,
    pub chain: ChainModel,
}

impl Plant {
    pub fn new(p: &Params) -> Self {
        Self {
            motor: MotorModel::new(&p.motor),
            drivetrain: DrivetrainModel::new(p),
            chain: ChainModel::new(p),
        }
    }

    /// Length of the state vector: 30 + 4N.
    pub fn state_len(&self) -> usize {
        DRIVES * STATES_PER_DRIVE + 2 * self.chain.nodes()
    }

    /// Offset of the chain velocities; the spring forces follow them.
    pub const fn chain_offset() -> usize {
        DRIVES * STATES_PER_DRIVE
    }

    /// dx/dt at one RK4 stage.
    pub fn derivatives(&self, x: &[f64], dx: &mut [f64], s: &StageInputs) {
        let (sin_t, cos_t) = s.supply_sin_cos;
        let u_m = supply::peak_phase_voltage(s.line_voltage_v);
        let nodes = self.chain.nodes();
        let (drives, chain) = x.split_at(Self::chain_offset());
        let (v, _) = chain.split_at(nodes);
        let mut sprocket_force = [0.0; DRIVES];
        for d in 0..DRIVES {
            let o = d * STATES_PER_DRIVE;
            let xs = &drives[o..o + STATES_PER_DRIVE];
            let u = supply::space_vector(sin_t, cos_t, u_m, s.phase_scale[d]);
            let (dpsi, rest) = dx[o..o + STATES_PER_DRIVE].split_at_mut(6);
            let mc = self.motor.derivatives(&xs[..6], xs[W_M], u, s.conducts[d], dpsi);
            let v_b = v[self.chain.sprocket_node(d)];
            let mech = self.drivetrain.derivatives(xs, mc.torque_nm, v_b);
            rest.copy_from_slice(&mech.d_state);
            sprocket_force[d] = mech.chain_force_n;
        }
        self.chain.derivatives(chain, &mut dx[Self::chain_offset()..], sprocket_force, s);
    }

    /// Signals at a step boundary (currents, torques) for outputs and protections.
    pub fn signals(&self, x: &[f64], s: &StageInputs) -> PlantSignals {
        let mut out = PlantSignals::default();
        let mut scratch = [0.0; 6];
        let (sin_t, cos_t) = s.supply_sin_cos;
        let u_m = supply::peak_phase_voltage(s.line_voltage_v);
        for d in 0..DRIVES {
            let o = d * STATES_PER_DRIVE;
            let xs = &x[o..o + STATES_PER_DRIVE];
            let u = supply::space_vector(sin_t, cos_t, u_m, s.phase_scale[d]);
            out.motor[d] = self.motor.derivatives(&xs[..6], xs[W_M], u, s.conducts[d], &mut scratch);
            let v_b = x[Self::chain_offset() + self.chain.sprocket_node(d)];
            let m_sh = self.drivetrain.shaft_torque(xs, v_b);
            out.shaft_torque_nm[d] = m_sh;
            out.sprocket_torque_nm[d] = self.drivetrain.sprocket_torque(m_sh);
        }
        out
    }

    /// Initial state of docs/model.md §1: at rest, springs at pretension, couplings at f0.
    pub fn initial_state(&self, p: &Params, x: &mut [f64]) {
        x.fill(0.0);
        let f0 = if p.coupling.delayed_fill { p.coupling.initial_fill } else { 1.0 };
        for d in 0..DRIVES {
            x[d * STATES_PER_DRIVE + FILL] = f0;
        }
        let n = self.chain.nodes();
        x[Self::chain_offset() + n..].fill(p.chain.pretension_n);
    }
}
