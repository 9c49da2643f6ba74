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
    /// Tension-only segments (`chain.slack`).
    slack: bool,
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
    /// 20·v_ε: above this speed a node's tanh(v/v_ε) is exactly ±1 (it is from |v/v_ε| > 19.1
    /// in f64), so comparing |v| with it needs no product.
    running_speed: f64,
    /// Whether b, c or d is non-zero (otherwise the resistance polynomial is the constant a).
    polynomial: bool,
    gravity: f64,
    cos_slope: f64,
    sin_slope: f64,
    mass_coefficient: f64,
}

/// Masses and forces shared by all nodes of a class (upper, lower, sprocket).
#[derive(Debug, Clone, Copy, Default)]
pub struct ClassConstants {
    inv_mass: [f64; 3],
    g_mf_cos: [f64; 3],
    friction: [f64; 3],
    /// g·m_f·cos γ·a: the resistance's magnitude when b = c = d = 0.
    coulomb: [f64; 3],
    slope_force: [f64; 3],
}

/// Nodes of the loop at most: 2 × the largest `chain.nodes_per_tendon` validation allows.
const MAX_NODES: usize = 400;

const UPPER: usize = 0;
const LOWER: usize = 1;
const SPROCKET: usize = 2;

/// Which tendon a node is on, for its friction coefficient and slope sign.
/// The force a segment carries, from its elastic force `f` (the state) and its Kelvin–Voigt
/// term: linear, or with `SLACK` tension-only, never negative and damped only while taut (f > 0).
/// Taut and never compressed, both give the same bits.
#[inline(always)]
fn segment_force<const SLACK: bool>(f: f64, damping_term: f64) -> f64 {
    let t = f + damping_term;
    if !SLACK {
        t
    } else if f > 0.0 {
        t.max(0.0)
    } else {
        0.0
    }
}

/// Each node's net spring force T_j − T_{j−1} into `dv`, T_j the force of segment j (between
/// nodes j and j+1 of the loop). Each force is computed twice rather than carried from the last
/// node, so that the interior loop has no dependency between iterations and vectorises (same
/// arithmetic, so the same bits).
#[inline(always)]
fn net_spring_forces<const SLACK: bool>(v: &[f64], f: &[f64], dv: &mut [f64], cd: f64) {
    let m = v.len();
    let tension = |j: usize, next: usize| segment_force::<SLACK>(f[j], cd * (v[next] - v[j]));
    dv[0] = tension(0, 1) - tension(m - 1, 0);
    for j in 1..m - 1 {
        dv[j] = tension(j, j + 1) - tension(j - 1, j);
    }
    dv[m - 1] = tension(m - 1, 0) - tension(m - 2, m - 1);
}

/// dv[i] = node(i, tanh(v_i/v_ε)) over a run of nodes. Running, every node's tanh is exactly ±1:
/// then the sign alone (same bits, less work), taken first and checked in the same pass;
/// creeping, every node's tanh is its polynomial near 0 (no exp, no division); in between (a
/// run-down), four nodes at a time, each group with only the forms of tanh its nodes need
/// ([`vecmath::tanh4`]). The loops vectorise.
#[inline(always)]
fn fill_with_resistance_sign(
    dv: &mut [f64],
    v: &[f64],
    (inv_v_eps, running_speed): (f64, f64),
    node: impl Fn(usize, f64) -> f64,
) {
    let len = dv.len();
    let v = &v[..len];
    let mut saturated = true;
    for i in 0..len {
        saturated &= v[i].abs() > running_speed;
        dv[i] = node(i, f64::copysign(1.0, v[i]));
    }
    if saturated {
        return;
    }
    if v.iter().fold(true, |all, &q| all & ((q * inv_v_eps).abs() < vecmath::TANH_NEAR)) {
        for i in 0..len {
            dv[i] = node(i, vecmath::tanh_near(v[i] * inv_v_eps));
        }
        return;
    }
    let groups = len / 4;
    for g in 0..groups {
        let i = 4 * g;
        let t = vecmath::tanh4([0, 1, 2, 3].map(|l| v[i + l] * inv_v_eps));
        for l in 0..4 {
            dv[i + l] = node(i + l, t[l]);
        }
    }
    for i in 4 * groups..len {
        dv[i] = node(i, vecmath::tanh(v[i] * inv_v_eps));
    }
}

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
            slack: p.chain.slack,
            chain_mass: m_c * l,
            sprocket_mass: p.gearbox.sprocket_inertia_kg_m2 / (r * r),
            friction_a: p.resistance.friction_a,
            b: p.resistance.friction_b_s_per_m,
            c: p.resistance.friction_c_s2_per_m2,
            d: p.resistance.friction_d_s3_per_m3,
            inv_v_eps: 1.0 / p.resistance.smoothing_speed_m_s,
            running_speed: 20.0 * p.resistance.smoothing_speed_m_s,
            polynomial: p.resistance.friction_b_s_per_m != 0.0
                || p.resistance.friction_c_s2_per_m2 != 0.0
                || p.resistance.friction_d_s3_per_m3 != 0.0,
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

    /// Length of one segment, l = L/N (m).
    pub fn segment_length_m(&self) -> f64 {
        self.upper_weight
    }

    /// The head sprocket node, where v_n is measured.
    pub fn head_node(&self) -> usize {
        self.n
    }

    /// Total spring force of spring j (elastic + Kelvin–Voigt, tension-only when slack), N.
    pub fn spring_force(&self, chain: &[f64], j: usize) -> f64 {
        let m = self.nodes();
        let (v, f) = chain.split_at(m);
        let damping_term = self.damping * (v[(j + 1) % m] - v[j]);
        if self.slack {
            segment_force::<true>(f[j], damping_term)
        } else {
            segment_force::<false>(f[j], damping_term)
        }
    }

    /// The largest and smallest segment force of a chain state (N), as [`Self::spring_force`]
    /// gives them, in one pass without the loop's index wrap inside.
    #[inline(always)] // into the tick's AVX2 build
    pub fn spring_force_range(&self, chain: &[f64]) -> (f64, f64) {
        match (self.slack, self.damping == 0.0) {
            (false, false) => self.force_range::<false, false>(chain),
            (false, true) => self.force_range::<false, true>(chain),
            (true, false) => self.force_range::<true, false>(chain),
            (true, true) => self.force_range::<true, true>(chain),
        }
    }

    /// `UNDAMPED`: a segment's force is its state's alone (f + 0·Δv is f for a finite state, as
    /// in the chain's derivative), so the speeds need not be read.
    #[inline(always)]
    fn force_range<const SLACK: bool, const UNDAMPED: bool>(&self, chain: &[f64]) -> (f64, f64) {
        let m = self.nodes();
        let (v, f) = chain.split_at(m);
        let (v, f) = (&v[..m], &f[..m]);
        let cd = self.damping;
        // Segment j runs from node j to node j + 1 (j < m − 1; the wrap is taken apart below).
        let force = |j: usize| {
            let damping_term = if UNDAMPED { 0.0 } else { cd * (v[j + 1] - v[j]) };
            segment_force::<SLACK>(f[j], damping_term)
        };
        // Four running extremes, merged at the end: a finite state has no NaN and no −0 force,
        // so the order does not change the result, and the loop vectorises.
        let (mut max, mut min) = ([f64::NEG_INFINITY; 4], [f64::INFINITY; 4]);
        // Whole groups of four, lane by lane (an index modulo 4 kept the loop scalar), then the
        // rest before the segment that wraps.
        let groups = (m - 1) / 4;
        let mut extremes = |t: [f64; 4]| {
            for lane in 0..4 {
                max[lane] = if t[lane] > max[lane] { t[lane] } else { max[lane] };
                min[lane] = if t[lane] < min[lane] { t[lane] } else { min[lane] };
            }
        };
        if UNDAMPED {
            // The forces are the states': whole chunks, with no index to check.
            for c in f[..4 * groups].chunks_exact(4) {
                extremes([0, 1, 2, 3].map(|lane| segment_force::<SLACK>(c[lane], 0.0)));
            }
        } else {
            for g in 0..groups {
                let j = 4 * g;
                extremes([force(j), force(j + 1), force(j + 2), force(j + 3)]);
            }
        }
        for j in 4 * groups..m - 1 {
            let t = force(j);
            max[0] = if t > max[0] { t } else { max[0] };
            min[0] = if t < min[0] { t } else { min[0] };
        }
        let wrap = if UNDAMPED { 0.0 } else { cd * (v[0] - v[m - 1]) };
        let t = segment_force::<SLACK>(f[m - 1], wrap);
        let max = max.iter().fold(t, |a, &b| a.max(b));
        let min = min.iter().fold(t, |a, &b| a.min(b));
        (max, min)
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
    pub fn class_constants(&self, s: &StageInputs) -> ClassConstants {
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
            c.coulomb[k] = c.g_mf_cos[k] * a;
            c.slope_force[k] = self.gravity * m_f * slope_sign * self.sin_slope;
        }
        c
    }

    /// Chain derivatives: `chain` = [v_0..v_2N−1, F_0..F_2N−1].
    #[inline(always)]
    /// `cc` is [`Self::class_constants`] of `s`, computed once per stage time.
    pub fn derivatives(
        &self,
        chain: &[f64],
        d: &mut [f64],
        drive_force: [f64; DRIVES],
        s: &StageInputs,
        cc: &ClassConstants,
    ) {
        let m = self.nodes();
        let (v, f) = chain.split_at(m);
        let (dv, df) = d.split_at_mut(m);
        let (k, cd) = (self.stiffness, self.damping);
        assert!(m >= 2 && v.len() == m && f.len() == m && dv.len() == m && df.len() == m);
        // A broken or jammed chain takes the general pass, whose net spring forces the fault hooks
        // can change; the healthy chain never pays for them.
        let faulted = s.chain_faults.breaks.iter().any(Option::is_some)
            || s.chain_faults.jams.iter().any(Option::is_some);
        match (self.slack, cd == 0.0 && !faulted) {
            (false, true) => self.accelerate_undamped::<false>(dv, v, f, cc, drive_force),
            (true, true) => self.accelerate_undamped::<true>(dv, v, f, cc, drive_force),
            (false, false) => self.accelerate_damped::<false>(dv, v, f, cc, drive_force, &s.chain_faults),
            (true, false) => self.accelerate_damped::<true>(dv, v, f, cc, drive_force, &s.chain_faults),
        }
        // Spring rates, after the accelerations: the RK4 pass that follows reads the rates in
        // order, and the ones stored last are then read last. The elastic force follows the
        // stretch rate, taut or slack (when slack, −F/k is the slack length taken up).
        for ((d, &ahead), &here) in df[..m - 1].iter_mut().zip(&v[1..]).zip(&v[..m - 1]) {
            *d = k * (ahead - here);
        }
        df[m - 1] = k * (v[0] - v[m - 1]);
    }

    /// Without Kelvin–Voigt damping (the default) a segment's force depends on its own state
    /// alone, so each node's net force, resistance and acceleration are one pass per run of nodes
    /// of one class. (f + 0·Δv is f for every finite state, so this gives the damped pass's bits.)
    #[inline(always)]
    fn accelerate_undamped<const SLACK: bool>(
        &self,
        dv: &mut [f64],
        v: &[f64],
        f: &[f64],
        cc: &ClassConstants,
        drive_force: [f64; DRIVES],
    ) {
        let (n, m) = (self.n, self.nodes());
        let t = |f: f64| segment_force::<SLACK>(f, 0.0);
        // The tail sprocket (node 0) closes the loop: its trailing segment is the last one.
        let net0 = t(f[0]) - t(f[m - 1]);
        self.accelerate(&mut dv[0..1], &v[0..1], &[net0], cc, SPROCKET, drive_force[AUX_DRIVE]);
        self.accelerate_run::<SLACK>(dv, v, f, (1, n), cc, UPPER, 0.0);
        self.accelerate_run::<SLACK>(dv, v, f, (n, n + 1), cc, SPROCKET, drive_force[0] + drive_force[1]);
        self.accelerate_run::<SLACK>(dv, v, f, (n + 1, m), cc, LOWER, 0.0);
    }

    /// Nodes lo..hi (lo ≥ 1) of one class, undamped: net force T_j − T_{j−1} from the states.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn accelerate_run<const SLACK: bool>(
        &self,
        dv: &mut [f64],
        v: &[f64],
        f: &[f64],
        (lo, hi): (usize, usize),
        cc: &ClassConstants,
        class: usize,
        push: f64,
    ) {
        let len = hi - lo;
        let (f_run, f_prev) = (&f[lo..hi], &f[lo - 1..hi - 1]);
        let (f_run, f_prev) = (&f_run[..len], &f_prev[..len]);
        let t = |f: f64| segment_force::<SLACK>(f, 0.0);
        self.accelerate_with(&mut dv[lo..hi], &v[lo..hi], |i| t(f_run[i]) - t(f_prev[i]), cc, class, push);
    }

    /// With Kelvin–Voigt damping: the net spring forces first, then drive force, resistance
    /// and inverse mass per run of nodes of one class.
    fn accelerate_damped<const SLACK: bool>(
        &self,
        dv: &mut [f64],
        v: &[f64],
        f: &[f64],
        cc: &ClassConstants,
        drive_force: [f64; DRIVES],
        faults: &super::chain_faults::ChainFaults,
    ) {
        let (n, m) = (self.n, self.nodes());
        let mut net = [0.0; MAX_NODES];
        net_spring_forces::<SLACK>(v, f, &mut net[..m], self.damping);
        let cd = self.damping;
        let tension = |j: usize| segment_force::<SLACK>(f[j], cd * (v[(j + 1) % m] - v[j]));
        // Fault hook (CB): the parted springs' lost tension.
        if faults.breaks.iter().any(Option::is_some) {
            super::chain_faults::apply_breaks(faults, &mut net[..m], tension);
        }
        // Fault hook (CJ): the obstruction's hold.
        if faults.jams.iter().any(Option::is_some) {
            let mass = |j: usize| 1.0 / cc.inv_mass[self.class[j] as usize];
            super::chain_faults::apply_jams(faults, v, &mut net[..m], mass);
        }
        for (lo, hi, class, push) in [
            (0, 1, SPROCKET, drive_force[AUX_DRIVE]),
            (1, n, UPPER, 0.0),
            (n, n + 1, SPROCKET, drive_force[0] + drive_force[1]),
            (n + 1, m, LOWER, 0.0),
        ] {
            self.accelerate(&mut dv[lo..hi], &v[lo..hi], &net[lo..hi], cc, class, push);
        }
    }

    /// dv = (net + push − W(v))/m over a run of nodes of one class, `net` their net spring
    /// forces.
    #[inline(always)]
    fn accelerate(
        &self,
        dv: &mut [f64],
        v: &[f64],
        net: &[f64],
        cc: &ClassConstants,
        class: usize,
        push: f64,
    ) {
        let len = dv.len();
        let net = &net[..len];
        self.accelerate_with(dv, v, |i| net[i], cc, class, push);
    }

    /// As [`Self::accelerate`], with node i's net spring force `net(i)`.
    #[inline(always)]
    fn accelerate_with(
        &self,
        dv: &mut [f64],
        v: &[f64],
        net: impl Fn(usize) -> f64,
        cc: &ClassConstants,
        class: usize,
        push: f64,
    ) {
        let len = dv.len();
        let v = &v[..len];
        let (slope, inv_m, inv_v_eps) = (cc.slope_force[class], cc.inv_mass[class], self.inv_v_eps);
        if self.polynomial {
            let (a, g_mf_cos) = (cc.friction[class], cc.g_mf_cos[class]);
            let (b, c, d) = (self.b, self.c, self.d);
            let node = |i: usize, sign: f64| {
                let aq = v[i].abs();
                let poly = a + aq * (b + aq * (c + aq * d));
                let w = g_mf_cos * poly * sign + slope;
                (net(i) + push - w) * inv_m
            };
            fill_with_resistance_sign(dv, v, (inv_v_eps, self.running_speed), node);
        } else {
            // b = c = d = 0: the polynomial is a to the bit, so W = (g·m_f·cos γ·a)·sgn + slope.
            let coulomb = cc.coulomb[class];
            let node = |i: usize, sign: f64| (net(i) + push - (coulomb * sign + slope)) * inv_m;
            fill_with_resistance_sign(dv, v, (inv_v_eps, self.running_speed), node);
        }
    }

    /// Total motion resistance Σ W_j of a state (N), for the hand force balance of docs/model.md §11.
    pub fn total_resistance(&self, chain: &[f64], s: &StageInputs) -> f64 {
        let cc = self.class_constants(s);
        (0..self.nodes()).map(|j| self.node_resistance(&cc, j, chain[j])).sum()
    }
}
