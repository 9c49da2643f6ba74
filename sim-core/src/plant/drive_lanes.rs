//! The three drives evaluated as one vector of four lanes (docs/model.md §3–5): lane d is drive
//! d, lane 3 a copy of drive 0 whose results are dropped. Each lane does exactly the IEEE
//! operations, in the same order, that [`MotorModel::derivatives`] and
//! [`DrivetrainModel::derivatives`] do for one drive; their branches (an axis conducting or not,
//! the gear efficiency saturated, the coupling filling) become selects between values computed as
//! the scalar code computes them. So the bits are the scalar code's, and the loops over the lanes
//! vectorise: one AVX2 instruction for all four lanes, two SSE2 ones, in the integrator's twin
//! builds.

use super::drivetrain::DrivetrainModel;
use super::motor::MotorModel;
use super::{DRIVES, FILL, STATES_PER_DRIVE, TWIST, W_M, W_T};
use crate::vecmath;

pub const LANES: usize = 4;
/// One value per drive, and a spare lane.
pub type V = [f64; LANES];

#[inline(always)]
fn lanes(f: impl Fn(usize) -> f64) -> V {
    // A plain loop, not `array::from_fn`: that one is not always inlined, and what is not
    // inlined into the AVX2 build of the substep runs as the baseline build.
    let mut v = [0.0; LANES];
    for (l, x) in v.iter_mut().enumerate() {
        *x = f(l);
    }
    v
}

/// Drive `d` of each lane, for values from outside the state (the spare lane repeats drive 0).
const DRIVE_OF_LANE: [usize; LANES] = [0, 1, 2, 0];

/// A value per drive, as lanes.
#[inline(always)]
pub fn per_drive(f: impl Fn(usize) -> f64) -> V {
    lanes(|l| f(DRIVE_OF_LANE[l]))
}

/// A flag per drive, as lanes.
#[inline(always)]
pub fn per_drive_flag(f: impl Fn(usize) -> bool) -> [bool; LANES] {
    [f(0), f(1), f(2), f(0)]
}

/// The states of the three drives as lanes: `x[k][d]` is state k of drive d, read from the
/// interleaved layout ([`super::drive_state`]) four at a time. The spare lane reads the next
/// state along (drive 0's next state, or the chain's first speed after the last): a finite
/// value whose results are dropped, as every operation on the lanes is lane by lane.
#[inline(always)]
pub fn load(x: &[f64]) -> [V; STATES_PER_DRIVE] {
    let x = &x[..DRIVES * STATES_PER_DRIVE + 1];
    let mut v = [[0.0; LANES]; STATES_PER_DRIVE];
    for (k, v) in v.iter_mut().enumerate() {
        v.copy_from_slice(&x[k * DRIVES..k * DRIVES + LANES]);
    }
    v
}

/// Writes the drives' rates into `dx` in the interleaved layout, four lanes at a time and in
/// order, so that each spare lane is overwritten by the next state's drive 0; the last one lands
/// on the chain's first rate, which the caller writes afterwards.
#[inline(always)]
pub fn scatter(d: &[V; STATES_PER_DRIVE], dx: &mut [f64]) {
    let dx = &mut dx[..DRIVES * STATES_PER_DRIVE + 1];
    for (k, d) in d.iter().enumerate() {
        dx[k * DRIVES..k * DRIVES + LANES].copy_from_slice(d);
    }
}

/// Per drive, what one stage gives it from outside: its stator voltage, which axes conduct, the
/// chain speed at its sprocket and that sprocket's effective radius.
#[derive(Debug, Clone, Copy)]
pub struct DriveStage {
    pub u: [V; 2],
    pub conducts: [[bool; LANES]; 2],
    /// Per axis, whether all lanes of `conducts` agree, decided once per stage.
    pub conduction: [Conduction; 2],
    pub v_sprocket: V,
    pub radius_m: V,
}

/// How the lanes of one axis conduct. When every drive or none does (running, at rest), the
/// values that the selects between the two cases would all drop are not computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Conduction {
    None,
    All,
    Mixed,
}

impl Conduction {
    pub fn of(on: &[bool; LANES]) -> Self {
        match on {
            [false, false, false, false] => Self::None,
            [true, true, true, true] => Self::All,
            _ => Self::Mixed,
        }
    }
}

/// The three drives' derivatives and signals, as lanes.
#[derive(Debug, Clone, Copy)]
pub struct DriveRates {
    /// d/dt of the drive's 10 states, in the block's order.
    pub d_state: [V; STATES_PER_DRIVE],
    pub stator_alpha_a: V,
    pub stator_beta_a: V,
    pub motor_torque_nm: V,
    pub shaft_torque_nm: V,
    pub sprocket_torque_nm: V,
    /// F_d = i·η·M_sh/r (N).
    pub chain_force_n: V,
}

#[cfg(test)]
impl DriveRates {
    /// Drive d's motor currents and torque.
    pub fn motor(&self, d: usize) -> super::motor::MotorCurrents {
        super::motor::MotorCurrents {
            stator_alpha_a: self.stator_alpha_a[d],
            stator_beta_a: self.stator_beta_a[d],
            torque_nm: self.motor_torque_nm[d],
        }
    }
}

/// The flux derivatives, stator currents and torque of the three motors (as
/// [`MotorModel::derivatives`] for each).
#[inline(always)]
fn motors(
    m: &MotorModel,
    x: &[V; STATES_PER_DRIVE],
    s: &DriveStage,
    d: &mut [V; STATES_PER_DRIVE],
) -> [V; 3] {
    let c = m;
    let w = lanes(|l| c.pole_pairs * x[W_M][l]);
    let mut i_s = [[0.0; LANES]; 2];
    let mut ir = [[[0.0; LANES]; 2]; 2];
    for axis in 0..2 {
        let f = [x[axis * 3], x[axis * 3 + 1], x[axis * 3 + 2]];
        let on = s.conducts[axis];
        let g = &c.gamma;
        let ri = &c.rotor_inv;
        let row = |r: &[f64; 3]| lanes(|l| r[0] * f[0][l] + r[1] * f[1][l] + r[2] * f[2][l]);
        let open = |r: &[f64; 2]| lanes(|l| r[0] * f[1][l] + r[1] * f[2][l]);
        if s.conduction[axis] == Conduction::None {
            (i_s[axis], ir[axis]) = ([0.0; LANES], [open(&ri[0]), open(&ri[1])]);
            continue;
        }
        let (is_on, ir0_on, ir1_on) = (row(&g[0]), row(&g[1]), row(&g[2]));
        if s.conduction[axis] == Conduction::All {
            (i_s[axis], ir[axis]) = (is_on, [ir0_on, ir1_on]);
            continue;
        }
        let (ir0_open, ir1_open) = (open(&ri[0]), open(&ri[1]));
        i_s[axis] = lanes(|l| if on[l] { is_on[l] } else { 0.0 });
        ir[axis][0] = lanes(|l| if on[l] { ir0_on[l] } else { ir0_open[l] });
        ir[axis][1] = lanes(|l| if on[l] { ir1_on[l] } else { ir1_open[l] });
    }
    // Rotor: dψ_rk/dt = −R_k i_rk + j·p·ω·ψ_rk, with j·(a + jb) = −b + ja.
    for k in 0..2 {
        let (a, b) = (x[1 + k], x[4 + k]);
        let r = c.rotor_r[k];
        d[1 + k] = lanes(|l| -r * ir[0][k][l] - w[l] * b[l]);
        d[4 + k] = lanes(|l| -r * ir[1][k][l] + w[l] * a[l]);
    }
    for axis in 0..2 {
        let o = axis * 3;
        let on = s.conducts[axis];
        let (d1, d2) = (d[o + 1], d[o + 2]);
        let open = || lanes(|l| c.open_stator_row[0] * d1[l] + c.open_stator_row[1] * d2[l]);
        if s.conduction[axis] == Conduction::None {
            d[o] = open();
            continue;
        }
        let driven = lanes(|l| s.u[axis][l] - c.stator_r * i_s[axis][l]);
        d[o] = if s.conduction[axis] == Conduction::All {
            driven
        } else {
            let open = open();
            lanes(|l| if on[l] { driven[l] } else { open[l] })
        };
    }
    let torque = lanes(|l| 1.5 * c.pole_pairs * (x[0][l] * i_s[1][l] - x[3][l] * i_s[0][l]));
    [i_s[0], i_s[1], torque]
}

/// The three drives' derivatives at one stage.
#[inline(always)]
pub fn derivatives(
    motor: &MotorModel,
    drivetrain: &DrivetrainModel,
    x: &[V; STATES_PER_DRIVE],
    s: &DriveStage,
) -> DriveRates {
    let mut d = [[0.0; LANES]; STATES_PER_DRIVE];
    let [i_alpha, i_beta, torque] = motors(motor, x, s, &mut d);
    let c = drivetrain;
    let (w_m, w_t, fill) = (x[W_M], x[W_T], x[FILL]);
    // Coupling torque M_c = f·C·ω_p|ω_p|·Δω/(s_c|ω_p| + |Δω| + ε).
    let m_c = lanes(|l| {
        let slip = w_m[l] - w_t[l];
        fill[l] * c.coupling_c * w_m[l] * w_m[l].abs() * slip
            / (c.coupling_sc * w_m[l].abs() + slip.abs() + c.epsilon)
    });
    let twist_rate = lanes(|l| w_t[l] - c.ratio * s.v_sprocket[l] / s.radius_m[l]);
    let m_sh = lanes(|l| c.stiffness * x[TWIST][l] + c.damping * twist_rate[l]);
    d[FILL] = if c.delayed_fill {
        let filling = lanes(|l| (1.0 - fill[l]) / c.fill_tau);
        lanes(|l| if w_m[l] > c.fill_threshold { filling[l] } else { 0.0 })
    } else {
        [0.0; LANES]
    };
    // η = η_p^tanh(M_sh/M_ε), exactly η_p or 1/η_p beyond |x| = 20 (where tanh is ±1 in f64).
    let ex = lanes(|l| m_sh[l] / c.efficiency_torque);
    // The drives' lanes only: the spare one holds no drive (its η, 0 when this holds, is dropped).
    let saturated = ex[..DRIVES].iter().fold(true, |all, &e| all & (e.abs() > 20.0));
    // A loop, not a closure: the closure was left out of line, so out of the AVX2 build.
    let mut smooth = [0.0; LANES];
    if !saturated {
        for (s, &e) in smooth.iter_mut().zip(&ex) {
            *s = vecmath::exp(vecmath::tanh(e) * c.ln_efficiency);
        }
    }
    let eta = lanes(|l| {
        if ex[l] > 20.0 {
            c.efficiency
        } else if ex[l] < -20.0 {
            c.inverse_efficiency
        } else {
            smooth[l]
        }
    });
    let sprocket_torque = lanes(|l| c.ratio * eta[l] * m_sh[l]);
    d[W_M] = lanes(|l| (torque[l] - m_c[l]) / c.j1);
    d[W_T] = lanes(|l| (m_c[l] - m_sh[l]) / c.j2);
    d[TWIST] = twist_rate;
    DriveRates {
        d_state: d,
        stator_alpha_a: i_alpha,
        stator_beta_a: i_beta,
        motor_torque_nm: torque,
        shaft_torque_nm: m_sh,
        sprocket_torque_nm: sprocket_torque,
        chain_force_n: lanes(|l| sprocket_torque[l] / s.radius_m[l]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    /// Every output of the lanes, bit for bit the scalar code's for each drive, over states that
    /// take every branch: axes open and conducting, the efficiency saturated both ways and
    /// smooth, the coupling filling or not.
    #[test]
    fn lanes_give_the_scalar_bits() {
        let mut p = Params::joy_bls();
        p.coupling.delayed_fill = true;
        let (motor, drivetrain) = (MotorModel::new(&p.motor), DrivetrainModel::new(&p));
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |scale: f64| {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * scale
        };
        for case in 0..2000 {
            let drives: Vec<f64> = (0..DRIVES * STATES_PER_DRIVE)
                .map(|i| match i % STATES_PER_DRIVE {
                    W_M | W_T => next(200.0),
                    TWIST => next(if case % 3 == 0 { 0.05 } else { 2.0 }),
                    FILL => 0.5 + next(0.5),
                    _ => next(3.0),
                })
                .collect();
            let conducts: [[bool; 2]; DRIVES] =
                std::array::from_fn(|d| [(case >> d) & 1 == 0, (case >> (d + 3)) & 1 == 0]);
            let u: [[f64; 2]; DRIVES] = std::array::from_fn(|_| [next(400.0), next(400.0)]);
            let (v_b, r) = ([next(2.0); DRIVES], [0.3 + next(0.01); DRIVES]);
            let on = [0, 1].map(|axis| per_drive_flag(|d| conducts[d][axis]));
            let stage = DriveStage {
                u: [per_drive(|d| u[d][0]), per_drive(|d| u[d][1])],
                conducts: on,
                conduction: on.map(|on| Conduction::of(&on)),
                v_sprocket: per_drive(|d| v_b[d]),
                radius_m: per_drive(|d| r[d]),
            };
            // The interleaved state, and the chain's first speed after it (the last spare lane).
            let mut x = vec![next(2.0); DRIVES * STATES_PER_DRIVE + 1];
            for d in 0..DRIVES {
                for k in 0..STATES_PER_DRIVE {
                    x[super::super::drive_state(d, k)] = drives[d * STATES_PER_DRIVE + k];
                }
            }
            let rates = derivatives(&motor, &drivetrain, &load(&x), &stage);
            let mut rates_out = vec![f64::NAN; DRIVES * STATES_PER_DRIVE + 1];
            scatter(&rates.d_state, &mut rates_out);
            for d in 0..DRIVES {
                let xs = &drives[d * STATES_PER_DRIVE..(d + 1) * STATES_PER_DRIVE];
                let mut dx = [0.0; STATES_PER_DRIVE];
                let m = motor.derivatives(&xs[..6], xs[W_M], u[d], conducts[d], &mut dx[..6]);
                let mech = drivetrain.derivatives(xs, m.torque_nm, v_b[d], r[d]);
                dx[6..].copy_from_slice(&mech.d_state);
                let bits = |x: f64| x.to_bits();
                for (k, want) in dx.iter().enumerate() {
                    assert_eq!(bits(rates.d_state[k][d]), bits(*want), "case {case} drive {d} state {k}");
                    let stored = rates_out[super::super::drive_state(d, k)];
                    assert_eq!(bits(stored), bits(*want), "case {case} drive {d} state {k} stored");
                }
                let lanes_motor = rates.motor(d);
                for (got, want) in [
                    (lanes_motor.stator_alpha_a, m.stator_alpha_a),
                    (lanes_motor.stator_beta_a, m.stator_beta_a),
                    (lanes_motor.torque_nm, m.torque_nm),
                    (rates.shaft_torque_nm[d], mech.shaft_torque_nm),
                    (rates.sprocket_torque_nm[d], mech.sprocket_torque_nm),
                    (rates.chain_force_n[d], mech.chain_force_n),
                ] {
                    assert_eq!(bits(got), bits(want), "case {case} drive {d}");
                }
            }
        }
    }
}
