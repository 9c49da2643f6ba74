//! Fluid coupling, torsional shaft and gearbox of one drive (docs/model.md §4–5).

use super::{FILL, TWIST, W_M, W_T};
use crate::params::Params;
use crate::vecmath;

/// Constants of the mechanical part of a drive.
#[derive(Debug, Clone)]
pub struct DrivetrainModel {
    pub(super) coupling_c: f64,
    pub(super) coupling_sc: f64,
    pub(super) epsilon: f64,
    pub(super) delayed_fill: bool,
    pub(super) fill_tau: f64,
    pub(super) fill_threshold: f64,
    pub(super) j1: f64,
    pub(super) j2: f64,
    pub(super) stiffness: f64,
    pub(super) damping: f64,
    pub(super) ratio: f64,
    radius: f64,
    pub(super) ln_efficiency: f64,
    /// η_p^1 and η_p^−1, as exp(±ln η_p) gives them (the same bits as the general path).
    pub(super) efficiency: f64,
    pub(super) inverse_efficiency: f64,
    pub(super) efficiency_torque: f64,
}

/// Mechanical derivatives of one drive and its force on the chain.
#[derive(Debug, Clone, Copy)]
pub struct DrivetrainRates {
    /// d/dt of [ω_m, ω_t, φ, f].
    pub d_state: [f64; 4],
    /// F_d = i·η·M_sh/r (N).
    pub chain_force_n: f64,
    /// M_sh (N·m).
    pub shaft_torque_nm: f64,
    /// i·η·M_sh (N·m).
    pub sprocket_torque_nm: f64,
}

impl DrivetrainModel {
    pub fn new(p: &Params) -> Self {
        let (s_c, c) = p.coupling_constants();
        Self {
            coupling_c: c,
            coupling_sc: s_c,
            epsilon: p.coupling.epsilon_rad_s,
            delayed_fill: p.coupling.delayed_fill,
            fill_tau: p.coupling.fill_time_constant_s,
            fill_threshold: p.coupling.fill_speed_threshold_rad_s,
            j1: p.motor.rotor_inertia_kg_m2,
            j2: p.coupling.turbine_inertia_kg_m2,
            stiffness: p.shaft.stiffness_nm_per_rad,
            damping: p.shaft.damping_nm_s_per_rad,
            ratio: p.gearbox.ratio,
            radius: p.gearbox.sprocket_radius_m,
            ln_efficiency: libm::log(p.gearbox.efficiency),
            efficiency: vecmath::exp(libm::log(p.gearbox.efficiency)),
            inverse_efficiency: vecmath::exp(-libm::log(p.gearbox.efficiency)),
            efficiency_torque: p.gearbox.efficiency_smoothing_torque_nm,
        }
    }

    /// Coupling torque M_c = f·C·ω_p|ω_p|·Δω/(s_c|ω_p| + |Δω| + ε).
    #[inline(always)]
    pub fn coupling_torque(&self, fill: f64, w_pump: f64, w_turbine: f64) -> f64 {
        let slip = w_pump - w_turbine;
        fill * self.coupling_c * w_pump * w_pump.abs() * slip
            / (self.coupling_sc * w_pump.abs() + slip.abs() + self.epsilon)
    }

    /// The sprocket's pitch radius r (m): its effective radius without the polygon effect.
    pub fn sprocket_radius_m(&self) -> f64 {
        self.radius
    }

    /// Twist rate dφ/dt = ω_t − i·v_b/r, r the sprocket's effective radius now.
    fn twist_rate(&self, w_turbine: f64, v_sprocket: f64, radius_m: f64) -> f64 {
        w_turbine - self.ratio * v_sprocket / radius_m
    }

    /// η = η_p^tanh(M_sh/M_ε): η_p motoring, 1/η_p back-driven, smooth in between.
    #[inline(always)]
    fn efficiency(&self, m_sh: f64) -> f64 {
        // Beyond |x| = 20, tanh is exactly ±1 in f64: skip the transcendental calls.
        let x = m_sh / self.efficiency_torque;
        if x > 20.0 {
            self.efficiency
        } else if x < -20.0 {
            self.inverse_efficiency
        } else {
            vecmath::exp(vecmath::tanh(x) * self.ln_efficiency)
        }
    }

    /// Torque at the sprocket, i·η·M_sh (N·m).
    #[inline(always)]
    pub fn sprocket_torque(&self, m_sh: f64) -> f64 {
        self.ratio * self.efficiency(m_sh) * m_sh
    }

    /// Derivatives of [ω_m, ω_t, φ, f] given the motor torque, the sprocket's chain speed and
    /// its effective radius (r, or r·cos θ with the polygon effect).
    #[inline(always)]
    pub fn derivatives(
        &self,
        xs: &[f64],
        motor_torque: f64,
        v_sprocket: f64,
        radius_m: f64,
    ) -> DrivetrainRates {
        let (w_m, w_t, fill) = (xs[W_M], xs[W_T], xs[FILL]);
        let m_c = self.coupling_torque(fill, w_m, w_t);
        let twist_rate = self.twist_rate(w_t, v_sprocket, radius_m);
        let m_sh = self.stiffness * xs[TWIST] + self.damping * twist_rate;
        let d_fill =
            if self.delayed_fill && w_m > self.fill_threshold { (1.0 - fill) / self.fill_tau } else { 0.0 };
        let sprocket_torque_nm = self.sprocket_torque(m_sh);
        DrivetrainRates {
            d_state: [(motor_torque - m_c) / self.j1, (m_c - m_sh) / self.j2, twist_rate, d_fill],
            chain_force_n: sprocket_torque_nm / radius_m,
            shaft_torque_nm: m_sh,
            sprocket_torque_nm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coupling_meets_its_design_points() {
        let p = Params::joy_bls();
        let m = DrivetrainModel::new(&p);
        let w = p.motor.rated_speed_rad_s;
        let rated = m.coupling_torque(1.0, w, w * 0.98);
        assert!((rated / 1286.0 - 1.0).abs() < 1e-3, "{rated}");
        let stall = m.coupling_torque(1.0, w, 0.0);
        assert!((stall / (1.8 * 1286.0) - 1.0).abs() < 1e-3, "{stall}");
        let (s_c, c) = p.coupling_constants();
        assert!((s_c - 0.016598).abs() < 1e-6 && (c - 0.09741).abs() < 1e-5, "{s_c} {c}");
    }
}
