//! The sprockets' polygon (chordal) effect (docs/model.md §6): a sprocket of z teeth carries the
//! chain on a polygon of z sides, so the chain leaves it at the radius r·cos θ, θ the angle of
//! the engaged side from its middle (|θ| ≤ π/z). Turning at a steady ω, the chain's speed
//! ripples between ω·r·cos(π/z) and ω·r at the tooth-pass frequency z·ω/2π, and the drive's
//! force on the chain, i·η·M_sh/(r·cos θ), with it.

use crate::params::Params;

/// Constants of the polygon effect, and whether it is on.
#[derive(Debug, Clone)]
pub struct SprocketModel {
    enabled: bool,
    radius_m: f64,
    /// 2π/z: the sprocket's turn per tooth (rad).
    tooth_angle_rad: f64,
}

/// The two sprockets' angles follow the chain state: tail first, then head. They are states
/// whether the polygon effect is on or not: gear wear (GW) takes its mesh phase from them.
pub const SPROCKET_ANGLES: usize = 2;
pub const TAIL: usize = 0;
pub const HEAD: usize = 1;

impl SprocketModel {
    pub fn new(p: &Params) -> Self {
        Self {
            enabled: p.sprocket.polygon,
            radius_m: p.gearbox.sprocket_radius_m,
            tooth_angle_rad: 2.0 * std::f64::consts::PI / f64::from(p.sprocket.teeth),
        }
    }

    /// Whether the polygon effect is on (the sprockets' angles set their effective radius).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// States this model adds: the two sprocket angles, with the polygon effect on or off.
    pub fn states(&self) -> usize {
        SPROCKET_ANGLES
    }

    /// The effective radius r·cos θ at sprocket angle `angle_rad`; θ runs from −π/z to π/z
    /// over each tooth, so the angle 0 is a side's start.
    pub fn effective_radius_m(&self, angle_rad: f64) -> f64 {
        let within = angle_rad.rem_euclid(self.tooth_angle_rad);
        self.radius_m * libm::cos(within - 0.5 * self.tooth_angle_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_runs_between_r_cos_pi_over_z_and_r_once_per_tooth() {
        let mut p = Params::joy_bls();
        p.sprocket.polygon = true;
        p.sprocket.teeth = 7;
        let m = SprocketModel::new(&p);
        let r = p.gearbox.sprocket_radius_m;
        let z = 7.0;
        let low = r * libm::cos(std::f64::consts::PI / z);
        assert!((m.effective_radius_m(0.0) - low).abs() < 1e-15);
        assert!((m.effective_radius_m(std::f64::consts::PI / z) - r).abs() < 1e-15);
        let tooth = 2.0 * std::f64::consts::PI / z;
        for k in 0..50 {
            let a = 0.037 * k as f64;
            assert!((m.effective_radius_m(a) - m.effective_radius_m(a + 3.0 * tooth)).abs() < 1e-14);
            assert!((low - 1e-15..=r + 1e-15).contains(&m.effective_radius_m(a)));
        }
    }
}
