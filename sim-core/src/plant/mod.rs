//! The continuous plant of docs/model.md §2–8: three drives on an elastic chain loop, as one state
//! vector integrated by RK4. This module holds only constants and pure derivative code.

mod chain;
pub mod chain_faults;
mod drive_lanes;
mod drivetrain;
pub mod gear_wear;
pub mod motor;
pub mod sprocket;
pub mod supply;

pub use chain::ChainModel;
pub use drivetrain::DrivetrainModel;
pub use motor::{MotorCurrents, MotorModel};
pub use sprocket::SprocketModel;

use crate::params::Params;

/// Number of drives: 0 and 1 on the head sprocket (main), 2 on the tail sprocket (auxiliary).
pub const DRIVES: usize = 3;
/// The auxiliary (tail) drive.
pub const AUX_DRIVE: usize = 2;
/// States per drive: 6 fluxes, ω_m, ω_t, shaft twist φ, coupling fill f.
pub const STATES_PER_DRIVE: usize = 10;
/// Which state of a drive, k in [`drive_state`].
pub const W_M: usize = 6;
pub const W_T: usize = 7;
pub const TWIST: usize = 8;
pub const FILL: usize = 9;

/// Where state k of drive d sits in the state vector: the drives interleave, state by state
/// (3k + d), so that the three drives' state k are one contiguous run that the derivative loads
/// as one vector of lanes (src/plant/drive_lanes.rs), with no gather or scatter.
pub const fn drive_state(d: usize, k: usize) -> usize {
    k * DRIVES + d
}

/// Everything the derivative needs that is not a state: constant over one RK4 stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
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
    /// Chain breaks and jams (CB, CJ) in force; none when healthy.
    pub chain_faults: chain_faults::ChainFaults,
    /// Per drive, gear wear's (GW) ripple amplitude a: 0 when healthy.
    pub gear_wear: [f64; DRIVES],
}

impl StageInputs {
    /// The bits of the inputs of the chain's class constants: the load, the lower tendon's
    /// friction, the material.
    pub fn loading_bits(&self) -> [u64; 3] {
        [self.k_z, self.friction_lower, self.material_kg_per_m].map(f64::to_bits)
    }

    /// Whether `other` is the same to the bit, field by field (every field: one added to the
    /// struct must be added here) (so a derivative evaluated with it is reusable;
    /// `==` would take 0.0 for −0.0).
    pub fn same_bits(&self, other: &Self) -> bool {
        let f = |a: f64, b: f64| a.to_bits() == b.to_bits();
        f(self.supply_sin_cos.0, other.supply_sin_cos.0)
            && f(self.supply_sin_cos.1, other.supply_sin_cos.1)
            && f(self.line_voltage_v, other.line_voltage_v)
            && (0..DRIVES).all(|d| (0..3).all(|p| f(self.phase_scale[d][p], other.phase_scale[d][p])))
            && self.conducts == other.conducts
            && f(self.k_z, other.k_z)
            && f(self.friction_lower, other.friction_lower)
            && f(self.material_kg_per_m, other.material_kg_per_m)
            // Breaks and jams change by whole steps (onset, ramp): equality suffices here.
            && self.chain_faults == other.chain_faults
            && (0..DRIVES).all(|d| f(self.gear_wear[d], other.gear_wear[d]))
    }
}

/// A stage's inputs with what the derivative derives from them alone (the chain's per-class
/// masses and forces, the drives' stator voltages), computed once per stage time: two RK4
/// stages share the midpoint, and the step's last stage is the next one's first.
#[derive(Debug, Clone, Copy)]
pub struct Stage<'a> {
    pub inputs: &'a StageInputs,
    chain_classes: chain::ClassConstants,
    /// The drives' stator voltages (α, β) and conducting axes, as lanes.
    drive_u: [drive_lanes::V; 2],
    drive_conducts: [[bool; drive_lanes::LANES]; 2],
    drive_conduction: [drive_lanes::Conduction; 2],
    /// Whether gear wear (GW) acts on any drive.
    gear_wear: bool,
}

/// The chain's class constants at the last loading they were computed for, kept from stage to
/// stage: they take three divisions, and the loading changes only while the load ramps or a
/// fault acts.
#[derive(Debug, Clone, Default)]
pub struct ClassCache {
    loading: Option<[u64; 3]>,
    constants: chain::ClassConstants,
}

impl ClassCache {
    /// The class constants at the loading of `s`.
    #[inline]
    fn at(&mut self, chain: &ChainModel, s: &StageInputs) -> chain::ClassConstants {
        let loading = s.loading_bits();
        if self.loading != Some(loading) {
            self.constants = chain.class_constants(s);
            self.loading = Some(loading);
        }
        self.constants
    }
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

/// [`PlantSignals`] as the derivative leaves them, one vector of lanes per signal: five vector
/// stores per derivative, turned into per-drive values only where a step ends.
#[derive(Debug, Clone, Copy)]
pub struct SignalLanes {
    stator_alpha_a: drive_lanes::V,
    stator_beta_a: drive_lanes::V,
    torque_nm: drive_lanes::V,
    shaft_torque_nm: drive_lanes::V,
    sprocket_torque_nm: drive_lanes::V,
}

impl SignalLanes {
    /// The signals per drive.
    pub fn signals(&self) -> PlantSignals {
        PlantSignals {
            motor: std::array::from_fn(|d| MotorCurrents {
                stator_alpha_a: self.stator_alpha_a[d],
                stator_beta_a: self.stator_beta_a[d],
                torque_nm: self.torque_nm[d],
            }),
            shaft_torque_nm: std::array::from_fn(|d| self.shaft_torque_nm[d]),
            sprocket_torque_nm: std::array::from_fn(|d| self.sprocket_torque_nm[d]),
        }
    }
}

/// Constants of the whole plant.
#[derive(Debug, Clone)]
pub struct Plant {
    pub motor: MotorModel,
    pub drivetrain: DrivetrainModel,
    pub chain: ChainModel,
    pub sprocket: SprocketModel,
    pub gear_mesh: gear_wear::GearMesh,
}

impl Plant {
    pub fn new(p: &Params) -> Self {
        Self {
            motor: MotorModel::new(&p.motor),
            drivetrain: DrivetrainModel::new(p),
            chain: ChainModel::new(p),
            sprocket: SprocketModel::new(p),
            gear_mesh: gear_wear::GearMesh::new(p),
        }
    }

    /// Length of the state vector: 30 + 4N, and the two sprocket angles.
    pub fn state_len(&self) -> usize {
        self.sprocket_offset() + self.sprocket.states()
    }

    /// Offset of the sprocket angles (tail, head), after the chain.
    pub fn sprocket_offset(&self) -> usize {
        Self::chain_offset() + 2 * self.chain.nodes()
    }

    /// Offset of the chain velocities; the spring forces follow them.
    pub const fn chain_offset() -> usize {
        DRIVES * STATES_PER_DRIVE
    }

    /// The stage of `inputs`, for [`Self::stage_derivatives`].
    pub fn stage<'a>(&self, s: &'a StageInputs) -> Stage<'a> {
        self.stage_with(s, &mut ClassCache::default())
    }

    /// [`Self::stage`], with the chain's class constants from `classes` when its loading is the
    /// same to the bit (the load changes only while it ramps).
    #[inline(always)]
    pub fn stage_with<'a>(&self, s: &'a StageInputs, classes: &mut ClassCache) -> Stage<'a> {
        let (sin_t, cos_t) = s.supply_sin_cos;
        let u_m = supply::peak_phase_voltage(s.line_voltage_v);
        let u = |d: usize| supply::space_vector(sin_t, cos_t, u_m, s.phase_scale[d]);
        // Drives with the same phase scales (all of them, without a sag) share one space vector.
        let u0 = u(0);
        let same_scale =
            |d: usize| (0..3).all(|p| s.phase_scale[d][p].to_bits() == s.phase_scale[0][p].to_bits());
        let u = [u0, if same_scale(1) { u0 } else { u(1) }, if same_scale(2) { u0 } else { u(2) }];
        let drive_conducts = [0, 1].map(|axis| drive_lanes::per_drive_flag(|d| s.conducts[d][axis]));
        let chain_classes = classes.at(&self.chain, s);
        Stage {
            inputs: s,
            chain_classes,
            drive_u: [drive_lanes::per_drive(|d| u[d][0]), drive_lanes::per_drive(|d| u[d][1])],
            drive_conducts,
            drive_conduction: drive_conducts.map(|on| drive_lanes::Conduction::of(&on)),
            gear_wear: s.gear_wear.iter().any(|&a| a != 0.0),
        }
    }

    /// dx/dt at one RK4 stage, and the plant's signals at `x` (which the step end needs: the
    /// derivative at a step's end is the next step's first stage, so they come for free).
    pub fn derivatives(&self, x: &[f64], dx: &mut [f64], s: &StageInputs) -> PlantSignals {
        self.stage_derivatives(x, dx, &self.stage(s)).signals()
    }

    /// [`Self::derivatives`] at a prepared stage.
    #[inline(always)]
    pub fn stage_derivatives(&self, x: &[f64], dx: &mut [f64], stage: &Stage<'_>) -> SignalLanes {
        let s = stage.inputs;
        let nodes = self.chain.nodes();
        let rest = &x[Self::chain_offset()..];
        let (chain, angles) = rest.split_at(2 * nodes);
        let v = &chain[..nodes];
        let radius = self.sprocket_radii(angles);
        // The three drives as one vector of lanes (src/plant/drive_lanes.rs), the same bits as
        // one drive at a time.
        let drive_stage = drive_lanes::DriveStage {
            u: stage.drive_u,
            conducts: stage.drive_conducts,
            conduction: stage.drive_conduction,
            v_sprocket: drive_lanes::per_drive(|d| v[self.chain.sprocket_node(d)]),
            radius_m: drive_lanes::per_drive(|d| radius[Self::sprocket_of(d)]),
        };
        let rates =
            drive_lanes::derivatives(&self.motor, &self.drivetrain, &drive_lanes::load(x), &drive_stage);
        let mut out = SignalLanes {
            stator_alpha_a: rates.stator_alpha_a,
            stator_beta_a: rates.stator_beta_a,
            torque_nm: rates.motor_torque_nm,
            shaft_torque_nm: rates.shaft_torque_nm,
            sprocket_torque_nm: rates.sprocket_torque_nm,
        };
        let mut chain_force = rates.chain_force_n;
        drive_lanes::scatter(&rates.d_state, dx);
        // Gear wear (GW): the output mesh's ripple on the torque into the sprocket.
        if stage.gear_wear {
            for d in (0..DRIVES).filter(|&d| s.gear_wear[d] != 0.0) {
                let k = self.gear_mesh.torque_scale(s.gear_wear[d], angles[Self::sprocket_of(d)]);
                out.sprocket_torque_nm[d] *= k;
                chain_force[d] *= k;
            }
        }
        let sprocket_force = [chain_force[0], chain_force[1], chain_force[2]];
        let (d_chain, d_angles) = dx[Self::chain_offset()..].split_at_mut(2 * nodes);
        self.chain.derivatives(chain, d_chain, sprocket_force, s, &stage.chain_classes);
        // Each sprocket turns as the chain leaves it: dα/dt = v_b/r_eff (r without the polygon).
        for (k, node) in [(sprocket::TAIL, 0), (sprocket::HEAD, self.chain.head_node())] {
            d_angles[k] = v[node] / radius[k];
        }
        out
    }

    /// Which sprocket a drive turns: the auxiliary the tail, the main drives the head.
    fn sprocket_of(drive: usize) -> usize {
        if drive == AUX_DRIVE { sprocket::TAIL } else { sprocket::HEAD }
    }

    /// The effective radius of the tail and head sprockets: r, or r·cos θ with the polygon effect.
    fn sprocket_radii(&self, angles: &[f64]) -> [f64; sprocket::SPROCKET_ANGLES] {
        if self.sprocket.enabled() {
            [self.sprocket.effective_radius_m(angles[0]), self.sprocket.effective_radius_m(angles[1])]
        } else {
            [self.drivetrain.sprocket_radius_m(); sprocket::SPROCKET_ANGLES]
        }
    }

    /// Initial state of docs/model.md §1: at rest, springs at pretension, couplings at f0.
    pub fn initial_state(&self, p: &Params, x: &mut [f64]) {
        x.fill(0.0);
        let f0 = if p.coupling.delayed_fill { p.coupling.initial_fill } else { 1.0 };
        for d in 0..DRIVES {
            x[drive_state(d, FILL)] = f0;
        }
        let n = self.chain.nodes();
        x[Self::chain_offset() + n..self.sprocket_offset()].fill(p.chain.pretension_n);
    }
}
