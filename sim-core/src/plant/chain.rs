//! The elastic chain loop of 2N lumped nodes (MODEL.md §6–8): node 0 = tail sprocket, 1..N−1 the
//! upper (loaded) tendon, N = head sprocket, N+1..2N−1 the lower (return) tendon.

use super::{AUX_DRIVE, DRIVES, StageInputs};
use crate::params::Params;

/// Constants of the chain loop.
#[derive(Debug, Clone)]
pub struct ChainModel {
    n: usize,
    stiffness: f64,
    damping: f64,
    /// Chain + scrapers per node, m_c·l (kg).
    chain_mass: f64,
    /// J_g/r² at the sprocket nodes (kg).
    sprocket_mass: f64,
    /// Material weight w_j per node (m): l on the upper tendon, l/2 at the sprockets, 0 below.
    material_weight: Vec<f64>,
    friction_a: f64,
    b: f64,
    c: f64,
    d: f64,
    inv_v_eps: f64,
    gravity: f64,
    cos_slope: f64,
    sin_slope: f64,
    mass_coefficient: f64,
}

/// Which tendon a node is on, for its friction coefficient and slope sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Place {
    Sprocket,
    Upper,
    Lower,
}

impl ChainModel {
    pub fn new(p: &Params) -> Self {
        let n = p.chain.nodes_per_tendon as usize;
        let l = p.chain.length_m / n as f64;
        let m_c = p.chain_mass_per_m();
        let stiffness = p.chain.axial_stiffness_n / l;
        let material_weight = (0..2 * n)
            .map(|j| match Self::place_of(n, j) {
                Place::Sprocket => l / 2.0,
                Place::Upper => l,
                Place::Lower => 0.0,
            })
            .collect();
        let r = p.gearbox.sprocket_radius_m;
        Self {
            n,
            stiffness,
            damping: p.chain.damping_ratio * (stiffness * m_c * l).sqrt(),
            chain_mass: m_c * l,
            sprocket_mass: p.gearbox.sprocket_inertia_kg_m2 / (r * r),
            material_weight,
            friction_a: p.resistance.friction_a,
            b: p.resistance.friction_b_s_per_m,
            c: p.resistance.friction_c_s2_per_m2,
            d: p.resistance.friction_d_s3_per_m3,
            inv_v_eps: 1.0 / p.resistance.smoothing_speed_m_s,
            gravity: p.resistance.gravity_m_s2,
            cos_slope: libm::cos(p.resistance.slope_rad),
            sin_slope: libm::sin(p.resistance.slope_rad),
            mass_coefficient: p.material.mass_coefficient,
        }
    }

    fn place_of(n: usize, j: usize) -> Place {
        if j == 0 || j == n {
            Place::Sprocket
        } else if j < n {
            Place::Upper
        } else {
            Place::Lower
        }
    }

    /// Number of nodes (= number of springs), 2N.
    pub fn nodes(&self) -> usize {
        2 * self.n
    }

    /// The node a drive acts on: main drives on the head (N), the auxiliary on the tail (0).
    pub fn sprocket_node(&self, drive: usize) -> usize {
        if drive == AUX_DRIVE { 0 } else { self.n }
    }

    /// The head sprocket node, where v_n is measured.
    pub fn head_node(&self) -> usize {
        self.n
    }

    /// Total spring force of spring j (elastic + Kelvin–Voigt), N.
    pub fn spring_force(&self, chain: &[f64], j: usize) -> f64 {
        let m = self.nodes();
        let (v, f) = chain.split_at(m);
        f[j] + self.damping * (v[(j + 1) % m] - v[j])
    }

    /// Motion resistance W_j of node j at speed q with material mass `m_mat` (eq. 39).
    fn resistance(&self, j: usize, q: f64, m_mat: f64, friction_lower: f64) -> f64 {
        let (a, slope_sign) = match Self::place_of(self.n, j) {
            Place::Upper => (self.friction_a, 1.0),
            Place::Lower => (friction_lower, -1.0),
            Place::Sprocket => (0.5 * (self.friction_a + friction_lower), 0.0),
        };
        let aq = q.abs();
        let poly = a + aq * (self.b + aq * (self.c + aq * self.d));
        let m_f = self.chain_mass + m_mat;
        self.gravity * m_f * (poly * libm::tanh(q * self.inv_v_eps) * self.cos_slope + slope_sign * self.sin_slope)
    }

    /// Chain derivatives: `chain` = [v_0..v_2N−1, F_0..F_2N−1].
    pub fn derivatives(&self, chain: &[f64], d: &mut [f64], drive_force: [f64; DRIVES], s: &StageInputs) {
        let m = self.nodes();
        let (v, f) = chain.split_at(m);
        let (dv, df) = d.split_at_mut(m);
        let material = s.k_z * self.mass_coefficient * s.material_kg_per_m;
        let head = self.n;
        for j in 0..m {
            let next = if j + 1 == m { 0 } else { j + 1 };
            let rel = v[next] - v[j];
            df[j] = self.stiffness * rel;
        }
        for j in 0..m {
            let prev = if j == 0 { m - 1 } else { j - 1 };
            let next = if j + 1 == m { 0 } else { j + 1 };
            let ahead = f[j] + self.damping * (v[next] - v[j]);
            let behind = f[prev] + self.damping * (v[j] - v[prev]);
            let m_mat = material * self.material_weight[j];
            let mut push = 0.0;
            let mut inertia = self.chain_mass + m_mat;
            if j == head {
                push = drive_force[0] + drive_force[1];
                inertia += self.sprocket_mass;
            } else if j == 0 {
                push = drive_force[AUX_DRIVE];
                inertia += self.sprocket_mass;
            }
            let w = self.resistance(j, v[j], m_mat, s.friction_lower);
            dv[j] = (ahead - behind + push - w) / inertia;
        }
    }

    /// Total motion resistance Σ W_j of a state (N), for the hand force balance of MODEL.md §13.
    pub fn total_resistance(&self, chain: &[f64], s: &StageInputs) -> f64 {
        let m = self.nodes();
        let material = s.k_z * self.mass_coefficient * s.material_kg_per_m;
        (0..m)
            .map(|j| self.resistance(j, chain[j], material * self.material_weight[j], s.friction_lower))
            .sum()
    }
}
