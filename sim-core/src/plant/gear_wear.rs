//! Gear wear (GW, docs/model.md §13 "Gear wear"): the mesh stiffness of a gear pair varies as its
//! teeth pass between single and double contact, and worn profiles deepen the variation, so the
//! torque the mesh passes ripples at the tooth-mesh frequency. Modelled on the output stage,
//! whose wheel of z_m teeth turns with the sprocket: the torque into the sprocket is
//! i·η·M_sh·(1 + a·sin(z_m·α)), α the sprocket's angle (a state: the phase follows the chain,
//! never a clock) and a = r(t)·m the fault's amplitude on that drive. Without GW the torque path
//! is not touched at all, so a healthy run keeps its bits.

use super::DRIVES;
use crate::fault::{FaultKind, FaultTable};
use crate::params::Params;

/// The output stage's mesh: its wheel's teeth.
#[derive(Debug, Clone)]
pub struct GearMesh {
    teeth: f64,
}

impl GearMesh {
    pub fn new(p: &Params) -> Self {
        Self { teeth: f64::from(p.gearbox.mesh_teeth) }
    }

    /// The factor 1 + a·sin(z_m·α) on the torque into the sprocket at sprocket angle `angle_rad`,
    /// for a ripple of relative amplitude `amplitude`.
    #[inline]
    pub fn torque_scale(&self, amplitude: f64, angle_rad: f64) -> f64 {
        1.0 + amplitude * libm::sin(self.teeth * angle_rad)
    }

    /// The mesh frequency z_m·ω_s/2π (Hz) at chain speed `v_m_s` on a sprocket of radius `radius_m`.
    pub fn frequency_hz(&self, v_m_s: f64, radius_m: f64) -> f64 {
        self.teeth * v_m_s / (radius_m * 2.0 * std::f64::consts::PI)
    }
}

/// Each drive's ripple amplitude a = r(t)·m at `t_ns`: 0 on the drives GW does not act on and
/// before its onset, so those drives' torques are computed as if healthy.
pub fn amplitudes(table: &FaultTable, t_ns: u64) -> [f64; DRIVES] {
    let mut out = [0.0; DRIVES];
    if let Some(f) = table.get(FaultKind::GearWear) {
        let a = f.effect(t_ns);
        for (d, slot) in out.iter_mut().enumerate() {
            if f.acts_on_drive(d) {
                *slot = a;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault::FaultSpec;

    #[test]
    fn the_ripple_has_z_periods_per_turn_and_acts_on_its_drives_after_its_onset() {
        let mut p = Params::joy_bls();
        p.gearbox.mesh_teeth = 40;
        let m = GearMesh::new(&p);
        let tooth = 2.0 * std::f64::consts::PI / 40.0;
        assert_eq!(m.torque_scale(0.2, 0.0), 1.0);
        assert!((m.torque_scale(0.2, 0.25 * tooth) - 1.2).abs() < 1e-12);
        assert!((m.torque_scale(0.2, 3.75 * tooth) - 0.8).abs() < 1e-12);
        assert!((m.frequency_hz(1.0, 0.1) - 40.0 / (0.2 * std::f64::consts::PI)).abs() < 1e-12);
        let mut table = FaultTable::default();
        assert_eq!(amplitudes(&table, 5), [0.0; DRIVES]);
        let mut f = FaultSpec::new(FaultKind::GearWear, 1_000);
        f.drive_mask = 0b100;
        f.magnitude = 0.3;
        table.insert(f);
        assert_eq!(amplitudes(&table, 999), [0.0; DRIVES]);
        assert_eq!(amplitudes(&table, 1_000), [0.0, 0.0, 0.3]);
    }
}
