//! Plant parameters: every field carries its unit in its name (SI throughout).
//!
//! A parameter set is read from TOML (`configs/joy-bls.toml` is the default, docs/model.md's corrected
//! set). Loading rejects unknown and missing fields, and [`Params::validate`] rejects non-finite and
//! out-of-range values, each with one error naming the field, the value and what is allowed.

mod load;
mod validate;

pub use load::{ConfigError, load_params, load_params_str, load_params_text};

use serde::{Deserialize, Serialize};

/// The whole parameter set of one simulated conveyor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub supply: Supply,
    pub motor: Motor,
    pub coupling: Coupling,
    pub shaft: Shaft,
    pub gearbox: Gearbox,
    pub chain: Chain,
    pub material: Material,
    pub resistance: Resistance,
    pub transducers: Transducers,
    pub numerics: Numerics,
    pub protection: Protection,
    pub breaker: Breaker,
    pub sequencer: Sequencer,
    pub sprocket: Sprocket,
}

/// Three-phase supply of the face (docs/model.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Supply {
    /// Rated line-to-line RMS voltage U_n (V).
    pub line_voltage_v: f64,
    /// Supply frequency (Hz); 1/f must be a whole number of substeps.
    pub frequency_hz: f64,
    /// Phase angle φ0 at sim time 0 (rad).
    pub phase_angle_rad: f64,
}

/// Induction motor, double-cage (or single-cage) rotor in the stationary α-β frame (docs/model.md §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    /// Number of rotor cages: 2 (the default double-cage fit) or 1 (the paper's Table 3).
    pub rotor_cages: u32,
    pub stator_resistance_ohm: f64,
    pub stator_leakage_inductance_h: f64,
    pub magnetising_inductance_h: f64,
    /// Leakage inductance common to both cages, L_r0 (H).
    pub rotor_common_leakage_inductance_h: f64,
    pub cage1_resistance_ohm: f64,
    pub cage1_leakage_inductance_h: f64,
    /// Ignored when `rotor_cages = 1`.
    pub cage2_resistance_ohm: f64,
    /// Ignored when `rotor_cages = 1`.
    pub cage2_leakage_inductance_h: f64,
    pub pole_pairs: u32,
    /// Rotor + coupling pump inertia J_1 (kg·m²).
    pub rotor_inertia_kg_m2: f64,
    /// Rated current I_n (A RMS): the current transducers' reference and the protections' base.
    pub rated_current_a: f64,
    /// Rated torque M_n (N·m).
    pub rated_torque_nm: f64,
    /// Rated mechanical speed ω_sn (rad/s).
    pub rated_speed_rad_s: f64,
    /// Rated slip s_n, for the data sheet (`scraper-sim motor`).
    pub rated_slip: f64,
}

/// Hydrodynamic fluid coupling (docs/model.md §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    /// Slip at which the coupling transmits the motor's rated torque at rated pump speed.
    pub nominal_slip: f64,
    /// Stall torque (turbine held) as a multiple of the rated torque, k_st.
    pub stall_torque_ratio: f64,
    /// Regularisation ε of the slip denominator (rad/s).
    pub epsilon_rad_s: f64,
    /// Turbine + gear input inertia J_2 (kg·m²).
    pub turbine_inertia_kg_m2: f64,
    /// Delayed-fill coupling: starts at `initial_fill` and fills while the motor turns.
    pub delayed_fill: bool,
    /// Initial fill f0 when `delayed_fill` is on (1 = full).
    pub initial_fill: f64,
    pub fill_time_constant_s: f64,
    /// Motor speed above which the delayed-fill coupling fills (rad/s).
    pub fill_speed_threshold_rad_s: f64,
}

/// Torsional shaft between turbine and gearbox input (docs/model.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shaft {
    pub stiffness_nm_per_rad: f64,
    pub damping_nm_s_per_rad: f64,
}

/// Gearbox and sprocket (docs/model.md §5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gearbox {
    /// Motor speed / sprocket speed.
    pub ratio: f64,
    /// Gear efficiency η_p.
    pub efficiency: f64,
    /// Torque scale of the smooth motoring/back-driven efficiency switch (N·m).
    pub efficiency_smoothing_torque_nm: f64,
    pub sprocket_radius_m: f64,
    pub sprocket_inertia_kg_m2: f64,
    /// Teeth of the gear on the sprocket shaft (the output stage's wheel): its tooth-mesh
    /// frequency is `mesh_teeth`·ω_s/2π, where gear wear (GW) puts its torque ripple.
    pub mesh_teeth: u32,
}

/// Elastic chain loop of 2N nodes (docs/model.md §6–7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chain {
    /// Length of the face L (m): each tendon is this long.
    pub length_m: f64,
    /// N, nodes per tendon (the loop has 2N nodes and 2N springs).
    pub nodes_per_tendon: u32,
    /// Effective axial stiffness EA of one tendon (N).
    pub axial_stiffness_n: f64,
    /// Pretension F0 of every spring at t = 0 (N).
    pub pretension_n: f64,
    /// Mass of one chain per metre (kg/m).
    pub chain_mass_kg_per_m: f64,
    pub chains_per_tendon: u32,
    pub scraper_mass_kg: f64,
    pub scraper_pitch_m: f64,
    /// Kelvin–Voigt damping ratio ζ of the highest lumped mode (0 = pure elastic, as the paper).
    pub damping_ratio: f64,
    /// Tension-only segments: a segment's force is never negative and its damping acts only
    /// while it is taut (docs/model.md §6). Off (the paper's linear chain) when absent.
    pub slack: bool,
}

/// Excavated material on the upper tendon (docs/model.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Rated mass of material per metre m_u (kg/m), at k_z = 1.
    pub mass_kg_per_m: f64,
    /// Mass coefficient c_uw.
    pub mass_coefficient: f64,
}

/// Motion resistance (docs/model.md §8, paper eq. 39).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resistance {
    /// Constant friction coefficient a.
    pub friction_a: f64,
    /// Coefficient b of |v| (s/m).
    pub friction_b_s_per_m: f64,
    /// Coefficient c of v² (s²/m²).
    pub friction_c_s2_per_m2: f64,
    /// Coefficient d of |v|³ (s³/m³).
    pub friction_d_s3_per_m3: f64,
    /// Speed scale v_ε of the smoothed sign (m/s).
    pub smoothing_speed_m_s: f64,
    /// Inclination γ of the face, positive when the head end is higher (rad).
    pub slope_rad: f64,
    pub gravity_m_s2: f64,
}

/// Transducers (docs/model.md §9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Transducers {
    /// Noise and quantisation on; off gives y = x exactly.
    pub noise_enabled: bool,
    pub snr_db: f64,
    /// Sampling rate f_p (Hz); its period must be a whole number of substeps.
    pub sample_rate_hz: f64,
    pub resolution_bits: u32,
}

/// Integration and control tick (docs/model.md §11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// RK4 substep h (µs), at most 1500.
    pub substep_us: u32,
    /// Control tick (µs): one published sample per tick; a whole number of substeps.
    pub tick_us: u32,
}

/// Overload protection model (docs/model.md §10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OverloadModel {
    /// Thermal image, dθ/dt = (I² − θ)/τ_th.
    Thermal,
    /// Paper eq. 36: all phases above the pickup for a fixed time.
    DefiniteTime,
}

/// Protection relay of each drive (docs/model.md §10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protection {
    /// Short-circuit setting I_zn on the one-cycle RMS (A).
    pub short_circuit_a: f64,
    /// Also trip on a raw instantaneous phase current above `instantaneous_a`.
    pub instantaneous_enabled: bool,
    pub instantaneous_a: f64,
    pub overload_model: OverloadModel,
    /// Overload pickup I_pn (A RMS).
    pub overload_pickup_a: f64,
    pub thermal_time_constant_s: f64,
    /// Reset is refused while θ exceeds this fraction of I_pn².
    pub thermal_reset_fraction: f64,
    /// Definite-time overload delay t_pnu (s).
    pub definite_time_s: f64,
    /// Trip when (I_max − I_min)/I_max reaches this ratio...
    pub asymmetry_ratio: f64,
    /// ...for this long (s)...
    pub asymmetry_delay_s: f64,
    /// ...while the mean phase current exceeds this fraction of I_n.
    pub asymmetry_min_current_ratio: f64,
}

/// Mine breaker upstream of all drives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Breaker {
    /// Opens when the line-to-line voltage is below this fraction of U_n...
    pub undervoltage_ratio: f64,
    /// ...for this long (s).
    pub undervoltage_delay_s: f64,
}

/// Order in which the local sequencer closes the drives on `start`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartOrder {
    /// Auxiliary (tail) drive first, the main drives `main_delay_s` later.
    AuxiliaryFirst,
    /// All three at once (the paper's scenarios).
    AllAtOnce,
}

/// The PLC's built-in start/stop sequencer for local control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sequencer {
    pub start_order: StartOrder,
    pub main_delay_s: f64,
    /// A local start is refused until this long after the drives last conducted: reclosing
    /// onto a running-down motor's residual flux trips short-circuit.
    pub restart_lockout_s: f64,
}

/// The sprockets' teeth, for the polygon (chordal) effect (docs/model.md §6). The section is
/// optional: without it, 7 teeth and the effect off.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sprocket {
    /// Teeth z of each sprocket: the chain wraps it as a polygon of z sides of radius
    /// `gearbox.sprocket_radius_m`.
    pub teeth: u32,
    /// Chordal action on: the chain's speed and force at each sprocket ripple at the
    /// tooth-pass frequency.
    pub polygon: bool,
}

/// Rotor cages at most (the state layout reserves room for two).
pub const MAX_CAGES: usize = 2;

impl Params {
    /// The default parameter set (docs/model.md's corrected JOY BLS), identical to `configs/joy-bls.toml`.
    pub fn joy_bls() -> Self {
        load_params_str(DEFAULT_TOML, "configs/joy-bls.toml").expect("built-in config is valid")
    }

    /// Substep h in integer nanoseconds.
    pub fn substep_ns(&self) -> u64 {
        u64::from(self.numerics.substep_us) * 1000
    }

    /// Control tick in integer nanoseconds.
    pub fn tick_ns(&self) -> u64 {
        u64::from(self.numerics.tick_us) * 1000
    }

    /// Substeps per control tick.
    pub fn substeps_per_tick(&self) -> u32 {
        self.numerics.tick_us / self.numerics.substep_us
    }

    /// Chain speed at rated motor speed, v_ref = ω_sn·r/i (m/s).
    pub fn reference_speed_m_s(&self) -> f64 {
        self.motor.rated_speed_rad_s * self.gearbox.sprocket_radius_m / self.gearbox.ratio
    }

    /// Coupling slip constant s_c and torque coefficient C (N·m·s²), docs/model.md §4.
    pub fn coupling_constants(&self) -> (f64, f64) {
        let s_n = self.coupling.nominal_slip;
        let k_st = self.coupling.stall_torque_ratio;
        let s_c = s_n * (k_st - 1.0) / (1.0 - k_st * s_n);
        let w = self.motor.rated_speed_rad_s;
        let c = k_st * self.motor.rated_torque_nm * (1.0 + s_c) / (w * w);
        (s_c, c)
    }

    /// Chain + scrapers per metre of tendon, m_c (kg/m), docs/model.md §7.
    pub fn chain_mass_per_m(&self) -> f64 {
        f64::from(self.chain.chains_per_tendon) * self.chain.chain_mass_kg_per_m
            + self.chain.scraper_mass_kg / self.chain.scraper_pitch_m
    }
}

/// The text of `configs/joy-bls.toml`, compiled in so the library has a default without a file.
pub const DEFAULT_TOML: &str = include_str!("../../../configs/joy-bls.toml");
