//! Chain faults (docs/model.md §13, "Chain faults"): a break (CB) scales the tension of the
//! segment at a position to (1 − r·m), down to none, as a correction to the net node forces
//! after the healthy spring pass, so that without it the chain's arithmetic is untouched. A jam
//! (CJ) is a Coulomb obstruction of up to F at the node nearest a position: it opposes the
//! force that would keep the node moving, f = clamp(N + m·v/τ, −F, F) with N the node's net
//! spring force and τ = 2h, so a held node's speed decays as e^(−t/τ) and a sliding one meets F.
//! As a smooth force F·tanh(v/v_ε) it would be far too stiff for explicit RK4 at 0.5 ms
//! (F/v_ε ≈ 10⁸ N·s/m on a node of some hundred kg); this form has the rate 1/τ at most
//! (h/τ = 0.5, well inside RK4's limit of 2.78) for any F, and holds a true stall.
//!
//! Positions are metres from the tail sprocket along a tendon: the upper tendon runs from the
//! tail (node 0) to the head (node N), the lower one back from the head to the tail.

use super::ChainModel;
use crate::fault::{FaultKind, FaultTable, Target, Tendon};

/// The chain faults at one stage time, as spring and node indices.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ChainFaults {
    /// Up to one parted spring per tendon: (spring index, tension scale 1 − r·m).
    pub breaks: [Option<(usize, f64)>; 2],
    /// Up to one jammed node per tendon: (node index, resistance F in N).
    pub jams: [Option<(usize, f64)>; 2],
    /// τ of the jam's hold (s): twice the substep.
    pub hold_time_s: f64,
}

impl ChainFaults {
    /// The chain faults of `table` at `t_ns` on `chain`, integrated with substeps of `h_s`.
    pub fn at(table: &FaultTable, t_ns: u64, chain: &ChainModel, h_s: f64) -> Self {
        let mut out = Self::default();
        if table.get(FaultKind::ChainJam).is_some() {
            out.hold_time_s = 2.0 * h_s;
        }
        if let Some(f) = table.get(FaultKind::ChainBreak).filter(|f| f.activation.is_active(t_ns))
            && let Target::Chain { tendon, position_m } = f.target
        {
            let scale = 1.0 - f.activation.value(t_ns) * f.magnitude;
            for (slot, spring) in out.breaks.iter_mut().zip(springs_at(chain, tendon, position_m)) {
                *slot = spring.map(|j| (j, scale));
            }
        }
        if let Some(f) = table.get(FaultKind::ChainJam).filter(|f| f.activation.is_active(t_ns))
            && let Target::Chain { tendon, position_m } = f.target
        {
            let force_n = f.activation.value(t_ns) * f.magnitude * 1.0e3;
            for (slot, node) in out.jams.iter_mut().zip(nodes_at(chain, tendon, position_m)) {
                *slot = node.map(|j| (j, force_n));
            }
        }
        out
    }

    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    /// The tension scale of spring `j` (1 when intact).
    pub fn tension_scale(&self, j: usize) -> f64 {
        self.breaks.iter().flatten().find(|(s, _)| *s == j).map_or(1.0, |(_, k)| *k)
    }
}

/// The springs at `position_m` on the upper and on the lower tendon (as `tendon` selects).
fn springs_at(chain: &ChainModel, tendon: Tendon, position_m: f64) -> [Option<usize>; 2] {
    let n = chain.nodes() / 2;
    let segments = position_m / chain.segment_length_m();
    let upper = (segments.floor() as usize).min(n - 1);
    let lower = n + ((n as f64 - segments).floor().max(0.0) as usize).min(n - 1);
    [tendon.includes_upper().then_some(upper), tendon.includes_lower().then_some(lower)]
}

/// The nodes nearest `position_m` on the upper and on the lower tendon.
fn nodes_at(chain: &ChainModel, tendon: Tendon, position_m: f64) -> [Option<usize>; 2] {
    let n = chain.nodes() / 2;
    let k = (position_m / chain.segment_length_m()).round().clamp(0.0, n as f64) as usize;
    // Lower node N + i lies i segments from the head; i = N is the tail again (node 0).
    let lower = (n + (n - k)) % (2 * n);
    [tendon.includes_upper().then_some(k), tendon.includes_lower().then_some(lower)]
}

/// Applies the breaks to the net spring forces `dv` (before the per-class pass): a broken
/// spring's lost tension T_j·(1 − scale) is taken back from its two nodes. `tension(j)` is the
/// healthy tension of spring j.
pub fn apply_breaks(faults: &ChainFaults, dv: &mut [f64], tension: impl Fn(usize) -> f64) {
    let m = dv.len();
    for &(j, scale) in faults.breaks.iter().flatten() {
        let lost = (1.0 - scale) * tension(j);
        dv[j] -= lost;
        dv[(j + 1) % m] += lost;
    }
}

/// Applies the jams to the net spring forces `dv` (before the per-class pass) at node speeds
/// `v`; `mass(j)` is node j's inertia (kg).
pub fn apply_jams(faults: &ChainFaults, v: &[f64], dv: &mut [f64], mass: impl Fn(usize) -> f64) {
    for &(j, force_n) in faults.jams.iter().flatten() {
        let holding = dv[j] + mass(j) * v[j] / faults.hold_time_s;
        dv[j] -= holding.clamp(-force_n, force_n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    #[test]
    fn positions_map_to_the_springs_and_nodes_of_their_tendon() {
        let p = Params::joy_bls();
        let chain = ChainModel::new(&p);
        let (n, l) = (chain.nodes() / 2, chain.segment_length_m());
        assert_eq!(springs_at(&chain, Tendon::Both, 0.5 * l), [Some(0), Some(2 * n - 1)]);
        assert_eq!(springs_at(&chain, Tendon::Upper, p.chain.length_m), [Some(n - 1), None]);
        assert_eq!(springs_at(&chain, Tendon::Lower, p.chain.length_m - 0.5 * l), [None, Some(n)]);
        assert_eq!(nodes_at(&chain, Tendon::Both, 0.0), [Some(0), Some(0)]);
        assert_eq!(nodes_at(&chain, Tendon::Both, p.chain.length_m), [Some(n), Some(n)]);
        assert_eq!(nodes_at(&chain, Tendon::Lower, 2.0 * l), [None, Some(2 * n - 2)]);
    }
}
