//! The elastic chain loop of 2N lumped nodes (docs/model.md §6–8): node 0 = tail sprocket, 1..N−1 the
//! upper (loaded) tendon, N = head sprocket, N+1..2N−1 the lower (return) tendon.

use super::{AUX_DRIVE, DRIVES, StageInputs};
use crate::params::Params;
use crate::vecmath;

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
    /// Class of each node: 0 upper, 1 lower, 2 sprocket.
    class: Vec<u8>,
    /// Material weight of an upper node, l (m).
    upper_weight: f64,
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

/// Masses and forces shared by all nodes of a class (upper, lower, sprocket).
#[derive(Debug, Clone, Copy, Default)]
struct ClassConstants {
    inv_mass: [f64; 3],
    g_mf_cos: [f64; 3],
    friction: [f64; 3],
    slope_force: [f64; 3],
}

const UPPER: usize = 0;
const LOWER: usize = 1;
const SPROCKET: usize = 2;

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
        let class = (0..2 * n)
            .map(|j| match Self::place_of(n, j) {
                Place::Upper => 0,
                Place::Lower => 1,
                Place::Sprocket => 2,
            })
            .collect();
        let r = p.gearbox.sprocket_radius_m;
        Self {
            class,
            upper_weight: l,
            n,
            stiffness,
            damping: p.chain.damping_ratio * (stiffness * m_c * l).sqrt(),
            chain_mass: m_c * l,
            sprocket_mass: p.gearbox.sprocket_inertia_kg_m2 / (r * r),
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

    /// Motion resistance W_j of node j at speed q (eq. 39).
    fn node_resistance(&self, cc: &ClassConstants, j: usize, q: f64) -> f64 {
        self.class_resistance(cc, self.class[j] as usize, q)
    }

    /// Motion resistance of a node of class `c` at speed q.
    #[inline(always)]
    fn class_resistance(&self, cc: &ClassConstants, c: usize, q: f64) -> f64 {
        let aq = q.abs();
        let poly = cc.friction[c] + aq * (self.b + aq * (self.c + aq * self.d));
        cc.g_mf_cos[c] * poly * vecmath::tanh(q * self.inv_v_eps) + cc.slope_force[c]
    }

    /// Per-class constants at this stage's loading: the node classes share their masses, so
    /// the hot loop needs no division per node.
    fn class_constants(&self, s: &StageInputs) -> ClassConstants {
        let material = s.k_z * self.mass_coefficient * s.material_kg_per_m;
        let mut c = ClassConstants::default();
        for (k, place) in [Place::Upper, Place::Lower, Place::Sprocket].into_iter().enumerate() {
            let (weight, a, slope_sign) = match place {
                Place::Upper => (self.upper_weight, self.friction_a, 1.0),
                Place::Lower => (0.0, s.friction_lower, -1.0),
                Place::Sprocket => (0.5 * self.upper_weight, 0.5 * (self.friction_a + s.friction_lower), 0.0),
            };
            let m_f = self.chain_mass + material * weight;
            let inertia = m_f + if place == Place::Sprocket { self.sprocket_mass } else { 0.0 };
            c.inv_mass[k] = 1.0 / inertia;
            c.g_mf_cos[k] = self.gravity * m_f * self.cos_slope;
            c.friction[k] = a;
            c.slope_force[k] = self.gravity * m_f * slope_sign * self.sin_slope;
        }
        c
    }

    /// Chain derivatives: `chain` = [v_0..v_2N−1, F_0..F_2N−1].
    pub fn derivatives(&self, chain: &[f64], d: &mut [f64], drive_force: [f64; DRIVES], s: &StageInputs) {
        let m = self.nodes();
        let (v, f) = chain.split_at(m);
        let (dv, df) = d.split_at_mut(m);
        let cc = self.class_constants(s);
        let (k, cd) = (self.stiffness, self.damping);
        assert!(m >= 2 && v.len() == m && f.len() == m && dv.len() == m && df.len() == m);
        // Tension of spring j (between nodes j and j+1 of the loop): elastic + Kelvin–Voigt.
        let tension = |j: usize, next: usize| f[j] + cd * (v[next] - v[j]);
        // Spring rates, and each node's net spring force T_j − T_{j−1}. Each tension is computed
        // twice rather than carried from the last node, so that the interior loop has no
        // dependency between iterations and vectorises (same arithmetic, so the same bits).
        for j in 0..m - 1 {
            df[j] = k * (v[j + 1] - v[j]);
        }
        df[m - 1] = k * (v[0] - v[m - 1]);
        dv[0] = tension(0, 1) - tension(m - 1, 0);
        for j in 1..m - 1 {
            dv[j] = tension(j, j + 1) - tension(j - 1, j);
        }
        dv[m - 1] = tension(m - 1, 0) - tension(m - 2, m - 1);
        // Pass 3, per run of nodes of one class: drive force, resistance, inverse mass.
        let n = self.n;
        self.accelerate(&mut dv[0..1], &v[0..1], &cc, SPROCKET, drive_force[AUX_DRIVE]);
        self.accelerate(&mut dv[1..n], &v[1..n], &cc, UPPER, 0.0);
        self.accelerate(&mut dv[n..n + 1], &v[n..n + 1], &cc, SPROCKET, drive_force[0] + drive_force[1]);
        self.accelerate(&mut dv[n + 1..m], &v[n + 1..m], &cc, LOWER, 0.0);
    }

    /// dv = (net spring force + push − W(v))/m over a run of nodes of one class.
    #[inline(always)]
    fn accelerate(&self, dv: &mut [f64], v: &[f64], cc: &ClassConstants, class: usize, push: f64) {
        let (a, g_mf_cos, slope, inv_m) =
            (cc.friction[class], cc.g_mf_cos[class], cc.slope_force[class], cc.inv_mass[class]);
        let (b, c, d, inv_v_eps) = (self.b, self.c, self.d, self.inv_v_eps);
        let node = |dv: f64, q: f64, sign: f64| {
            let aq = q.abs();
            let poly = a + aq * (b + aq * (c + aq * d));
            let w = g_mf_cos * poly * sign + slope;
            (dv + push - w) * inv_m
        };
        // Running, every node's tanh is exactly ±1: then the sign alone (same bits, less
        // work); at low speed, the branch-free tanh. Both loops vectorise.
        let all_saturated = v.iter().fold(true, |all, &q| all & ((q * inv_v_eps).abs() > 20.0));
        if all_saturated {
            for (dv, &q) in dv.iter_mut().zip(v) {
                *dv = node(*dv, q, f64::copysign(1.0, q));
            }
        } else {
            for (dv, &q) in dv.iter_mut().zip(v) {
                *dv = node(*dv, q, vecmath::tanh(q * inv_v_eps));
            }
        }
    }

    /// Total motion resistance Σ W_j of a state (N), for the hand force balance of docs/model.md §11.
    pub fn total_resistance(&self, chain: &[f64], s: &StageInputs) -> f64 {
        let cc = self.class_constants(s);
        (0..self.nodes()).map(|j| self.node_resistance(&cc, j, chain[j])).sum()
    }
}
