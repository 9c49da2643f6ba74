//! Induction motor with a double-cage (or single-cage) rotor in the stationary α-β frame
//! (docs/model.md §3). Flux linkages are the states; currents follow from the inverse inductance matrix.

use crate::params::Motor as MotorParams;
use nalgebra::{Matrix2, Matrix3};

/// Flux states of one axis: stator, rotor cage 1, rotor cage 2.
pub const FLUXES_PER_AXIS: usize = 3;

/// Precomputed electrical constants of one motor.
#[derive(Debug, Clone)]
pub struct MotorModel {
    /// Γ = L⁻¹ of the 3×3 axis inductance matrix (cage-2 row/column zero for a single cage).
    pub(super) gamma: [[f64; 3]; 3],
    /// L_rr⁻¹ of the rotor block (for an open stator), embedded as 2×2.
    pub(super) rotor_inv: [[f64; 2]; 2],
    /// L_sr·L_rr⁻¹: ψ_s of an open stator from the rotor fluxes.
    pub(super) open_stator_row: [f64; 2],
    pub(super) stator_r: f64,
    pub(super) rotor_r: [f64; 2],
    pub(super) pole_pairs: f64,
}

/// Currents and torque of one motor at one instant.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MotorCurrents {
    pub stator_alpha_a: f64,
    pub stator_beta_a: f64,
    pub torque_nm: f64,
}

impl MotorModel {
    pub fn new(p: &MotorParams) -> Self {
        let lm = p.magnetising_inductance_h;
        let ls = lm + p.stator_leakage_inductance_h;
        let lr0 = lm + p.rotor_common_leakage_inductance_h;
        let l1 = lr0 + p.cage1_leakage_inductance_h;
        let (gamma, rotor_inv, rotor_r) = if p.rotor_cages == 2 {
            let l2 = lr0 + p.cage2_leakage_inductance_h;
            let l = Matrix3::new(ls, lm, lm, lm, l1, lr0, lm, lr0, l2);
            let g = l.try_inverse().expect("validated inductances give an invertible matrix");
            let lrr = Matrix2::new(l1, lr0, lr0, l2);
            let ri = lrr.try_inverse().expect("invertible rotor block");
            (
                [
                    [g[(0, 0)], g[(0, 1)], g[(0, 2)]],
                    [g[(1, 0)], g[(1, 1)], g[(1, 2)]],
                    [g[(2, 0)], g[(2, 1)], g[(2, 2)]],
                ],
                [[ri[(0, 0)], ri[(0, 1)]], [ri[(1, 0)], ri[(1, 1)]]],
                [p.cage1_resistance_ohm, p.cage2_resistance_ohm],
            )
        } else {
            let l = Matrix2::new(ls, lm, lm, l1);
            let g = l.try_inverse().expect("validated inductances give an invertible matrix");
            (
                [[g[(0, 0)], g[(0, 1)], 0.0], [g[(1, 0)], g[(1, 1)], 0.0], [0.0, 0.0, 0.0]],
                [[1.0 / l1, 0.0], [0.0, 0.0]],
                [p.cage1_resistance_ohm, 0.0],
            )
        };
        let open_stator_row =
            [lm * rotor_inv[0][0] + lm * rotor_inv[1][0], lm * rotor_inv[0][1] + lm * rotor_inv[1][1]];
        Self {
            gamma,
            rotor_inv,
            open_stator_row,
            stator_r: p.stator_resistance_ohm,
            rotor_r,
            pole_pairs: f64::from(p.pole_pairs),
        }
    }

    /// Flux derivatives of one motor. `psi` is [ψsα, ψr1α, ψr2α, ψsβ, ψr1β, ψr2β]; an axis that
    /// does not conduct has i_s = 0 and its ψ_s follows the rotor (docs/model.md §3, §2 phase loss).
    #[inline(always)]
    pub fn derivatives(
        &self,
        psi: &[f64],
        omega_m: f64,
        u: [f64; 2],
        conducts: [bool; 2],
        dpsi: &mut [f64],
    ) -> MotorCurrents {
        let w = self.pole_pairs * omega_m;
        let mut i_s = [0.0; 2];
        let mut ir = [[0.0; 2]; 2];
        for axis in 0..2 {
            let f = &psi[axis * 3..axis * 3 + 3];
            if conducts[axis] {
                let g = &self.gamma;
                i_s[axis] = g[0][0] * f[0] + g[0][1] * f[1] + g[0][2] * f[2];
                ir[axis][0] = g[1][0] * f[0] + g[1][1] * f[1] + g[1][2] * f[2];
                ir[axis][1] = g[2][0] * f[0] + g[2][1] * f[1] + g[2][2] * f[2];
            } else {
                let ri = &self.rotor_inv;
                ir[axis][0] = ri[0][0] * f[1] + ri[0][1] * f[2];
                ir[axis][1] = ri[1][0] * f[1] + ri[1][1] * f[2];
            }
        }
        // Rotor: dψ_rk/dt = −R_k i_rk + j·p·ω·ψ_rk, with j·(a + jb) = −b + ja.
        for k in 0..2 {
            let (a, b) = (psi[1 + k], psi[4 + k]);
            dpsi[1 + k] = -self.rotor_r[k] * ir[0][k] - w * b;
            dpsi[4 + k] = -self.rotor_r[k] * ir[1][k] + w * a;
        }
        for axis in 0..2 {
            let o = axis * 3;
            dpsi[o] = if conducts[axis] {
                u[axis] - self.stator_r * i_s[axis]
            } else {
                self.open_stator_row[0] * dpsi[o + 1] + self.open_stator_row[1] * dpsi[o + 2]
            };
        }
        let torque_nm = 1.5 * self.pole_pairs * (psi[0] * i_s[1] - psi[3] * i_s[0]);
        MotorCurrents { stator_alpha_a: i_s[0], stator_beta_a: i_s[1], torque_nm }
    }

    /// ψ_s of an axis whose stator current has just been interrupted.
    pub fn open_stator_flux(&self, psi_r1: f64, psi_r2: f64) -> f64 {
        self.open_stator_row[0] * psi_r1 + self.open_stator_row[1] * psi_r2
    }
}
