//! Range checks of a parameter set: finite values within physically meaningful bounds, and the
//! numerical constraints of docs/model.md §11 (whole substeps per tick, per supply cycle, per sample).

use super::{ConfigError, Params};

/// Collects the first out-of-range field with the range that was allowed.
struct Check<'a> {
    file: &'a str,
}

impl Check<'_> {
    /// `lo < v ≤ hi` when `open_lo`, else `lo ≤ v ≤ hi`.
    fn real(&self, field: &str, v: f64, lo: f64, hi: f64, open_lo: bool) -> Result<(), ConfigError> {
        let ok = v.is_finite() && v <= hi && if open_lo { v > lo } else { v >= lo };
        if ok {
            return Ok(());
        }
        let op = if open_lo { "<" } else { "≤" };
        Err(ConfigError::OutOfRange {
            file: self.file.to_string(),
            field: field.to_string(),
            value: fmt_value(v),
            allowed: format!("{lo} {op} x ≤ {hi}"),
        })
    }

    fn non_negative(&self, field: &str, v: f64, hi: f64) -> Result<(), ConfigError> {
        self.real(field, v, 0.0, hi, false)
    }

    fn int(&self, field: &str, v: u32, lo: u32, hi: u32) -> Result<(), ConfigError> {
        if (lo..=hi).contains(&v) {
            return Ok(());
        }
        Err(ConfigError::OutOfRange {
            file: self.file.to_string(),
            field: field.to_string(),
            value: v.to_string(),
            allowed: format!("an integer {lo} ≤ x ≤ {hi}"),
        })
    }

    fn rule(&self, field: &str, value: String, ok: bool, allowed: &str) -> Result<(), ConfigError> {
        if ok {
            return Ok(());
        }
        Err(ConfigError::OutOfRange {
            file: self.file.to_string(),
            field: field.to_string(),
            value,
            allowed: allowed.to_string(),
        })
    }
}

fn fmt_value(v: f64) -> String {
    if v.is_nan() { "NaN".into() } else { format!("{v}") }
}

impl Params {
    /// Checks every field; `file` names the source in the error.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let c = Check { file };
        let s = &self.supply;
        c.real("supply.line_voltage_v", s.line_voltage_v, 1.0, 20_000.0, false)?;
        c.real("supply.frequency_hz", s.frequency_hz, 1.0, 400.0, false)?;
        c.real("supply.phase_angle_rad", s.phase_angle_rad, -7.0, 7.0, false)?;

        let m = &self.motor;
        c.int("motor.rotor_cages", m.rotor_cages, 1, 2)?;
        c.real("motor.stator_resistance_ohm", m.stator_resistance_ohm, 1.0e-4, 100.0, false)?;
        c.real("motor.stator_leakage_inductance_h", m.stator_leakage_inductance_h, 1.0e-6, 1.0, false)?;
        c.real("motor.magnetising_inductance_h", m.magnetising_inductance_h, 1.0e-4, 10.0, false)?;
        c.non_negative("motor.rotor_common_leakage_inductance_h", m.rotor_common_leakage_inductance_h, 1.0)?;
        c.real("motor.cage1_resistance_ohm", m.cage1_resistance_ohm, 1.0e-4, 100.0, false)?;
        c.real("motor.cage1_leakage_inductance_h", m.cage1_leakage_inductance_h, 1.0e-6, 1.0, false)?;
        if m.rotor_cages == 2 {
            c.real("motor.cage2_resistance_ohm", m.cage2_resistance_ohm, 1.0e-4, 100.0, false)?;
            c.real("motor.cage2_leakage_inductance_h", m.cage2_leakage_inductance_h, 1.0e-6, 1.0, false)?;
        } else {
            c.non_negative("motor.cage2_resistance_ohm", m.cage2_resistance_ohm, 100.0)?;
            c.non_negative("motor.cage2_leakage_inductance_h", m.cage2_leakage_inductance_h, 1.0)?;
        }
        c.int("motor.pole_pairs", m.pole_pairs, 1, 12)?;
        c.real("motor.rotor_inertia_kg_m2", m.rotor_inertia_kg_m2, 0.5, 1000.0, false)?;
        c.real("motor.rated_current_a", m.rated_current_a, 1.0, 100_000.0, false)?;
        c.real("motor.rated_torque_nm", m.rated_torque_nm, 1.0, 1.0e6, false)?;
        c.real("motor.rated_speed_rad_s", m.rated_speed_rad_s, 1.0, 1000.0, false)?;
        c.real("motor.rated_slip", m.rated_slip, 0.0, 0.5, true)?;

        let k = &self.coupling;
        c.real("coupling.nominal_slip", k.nominal_slip, 0.0, 0.2, true)?;
        c.real("coupling.stall_torque_ratio", k.stall_torque_ratio, 1.0, 10.0, true)?;
        c.rule(
            "coupling.stall_torque_ratio",
            format!("{}", k.stall_torque_ratio),
            k.stall_torque_ratio * k.nominal_slip < 1.0,
            "stall_torque_ratio × nominal_slip < 1",
        )?;
        c.real("coupling.epsilon_rad_s", k.epsilon_rad_s, 1.0e-6, 1.0, false)?;
        c.real("coupling.turbine_inertia_kg_m2", k.turbine_inertia_kg_m2, 0.1, 1000.0, false)?;
        c.real("coupling.initial_fill", k.initial_fill, 0.0, 1.0, true)?;
        c.real("coupling.fill_time_constant_s", k.fill_time_constant_s, 0.01, 1000.0, false)?;
        c.non_negative("coupling.fill_speed_threshold_rad_s", k.fill_speed_threshold_rad_s, 1000.0)?;

        c.real("shaft.stiffness_nm_per_rad", self.shaft.stiffness_nm_per_rad, 1.0, 1.0e9, false)?;
        c.non_negative("shaft.damping_nm_s_per_rad", self.shaft.damping_nm_s_per_rad, 1.0e3)?;

        let g = &self.gearbox;
        c.real("gearbox.ratio", g.ratio, 1.0, 200.0, false)?;
        c.real("gearbox.efficiency", g.efficiency, 0.5, 1.0, false)?;
        c.real(
            "gearbox.efficiency_smoothing_torque_nm",
            g.efficiency_smoothing_torque_nm,
            0.01,
            1.0e4,
            false,
        )?;
        c.real("gearbox.sprocket_radius_m", g.sprocket_radius_m, 0.01, 2.0, false)?;
        c.real("gearbox.sprocket_inertia_kg_m2", g.sprocket_inertia_kg_m2, 0.01, 1000.0, false)?;
        c.int("gearbox.mesh_teeth", g.mesh_teeth, 10, 200)?;

        let ch = &self.chain;
        c.real("chain.length_m", ch.length_m, 1.0, 1000.0, false)?;
        c.int("chain.nodes_per_tendon", ch.nodes_per_tendon, 2, 200)?;
        c.real("chain.axial_stiffness_n", ch.axial_stiffness_n, 1.0e3, 1.0e11, false)?;
        c.non_negative("chain.pretension_n", ch.pretension_n, 1.0e7)?;
        c.real("chain.chain_mass_kg_per_m", ch.chain_mass_kg_per_m, 0.1, 1000.0, false)?;
        c.int("chain.chains_per_tendon", ch.chains_per_tendon, 1, 4)?;
        c.non_negative("chain.scraper_mass_kg", ch.scraper_mass_kg, 1000.0)?;
        c.real("chain.scraper_pitch_m", ch.scraper_pitch_m, 0.1, 100.0, false)?;
        c.non_negative("chain.damping_ratio", ch.damping_ratio, 1.0)?;
        // Fewer than 3 teeth is no polygon; beyond 60 the ripple is below 0.14 % (docs/model.md §6).
        c.int("sprocket.teeth", self.sprocket.teeth, 3, 60)?;

        c.non_negative("material.mass_kg_per_m", self.material.mass_kg_per_m, 10_000.0)?;
        c.non_negative("material.mass_coefficient", self.material.mass_coefficient, 10.0)?;

        let r = &self.resistance;
        c.non_negative("resistance.friction_a", r.friction_a, 10.0)?;
        c.non_negative("resistance.friction_b_s_per_m", r.friction_b_s_per_m, 10.0)?;
        c.non_negative("resistance.friction_c_s2_per_m2", r.friction_c_s2_per_m2, 10.0)?;
        c.non_negative("resistance.friction_d_s3_per_m3", r.friction_d_s3_per_m3, 10.0)?;
        // g·a/v_ε must stay inside RK4's stability at h (docs/model.md §8).
        c.real("resistance.smoothing_speed_m_s", r.smoothing_speed_m_s, 0.003, 1.0, false)?;
        c.real("resistance.slope_rad", r.slope_rad, -0.8, 0.8, false)?;
        c.real("resistance.gravity_m_s2", r.gravity_m_s2, 0.1, 30.0, false)?;

        let t = &self.transducers;
        c.real("transducers.snr_db", t.snr_db, -20.0, 200.0, false)?;
        c.real("transducers.sample_rate_hz", t.sample_rate_hz, 1.0, 100_000.0, false)?;
        c.int("transducers.resolution_bits", t.resolution_bits, 2, 32)?;

        let n = &self.numerics;
        c.int("numerics.substep_us", n.substep_us, 10, 1500)?;
        c.int("numerics.tick_us", n.tick_us, 10, 1_000_000)?;
        c.rule(
            "numerics.tick_us",
            n.tick_us.to_string(),
            n.tick_us.is_multiple_of(n.substep_us),
            "a whole number of substeps (numerics.substep_us)",
        )?;
        let cycle_ns = 1.0e9 / s.frequency_hz;
        let h_ns = f64::from(n.substep_us) * 1000.0;
        let per_cycle = cycle_ns / h_ns;
        c.rule(
            "numerics.substep_us",
            n.substep_us.to_string(),
            per_cycle.fract() == 0.0 && (1.0e9 % s.frequency_hz) == 0.0,
            "one supply cycle must be a whole number of substeps (e.g. 500 at 50 Hz)",
        )?;
        // The gear mesh's period at the reference speed, 2π·i/(z_m·ω_sn), must span 8 substeps
        // or more, so that RK4 resolves gear wear's ripple (docs/model.md §13, "Gear wear").
        let mesh_period_ns =
            2.0e9 * std::f64::consts::PI * g.ratio / (f64::from(g.mesh_teeth) * self.motor.rated_speed_rad_s);
        c.rule(
            "gearbox.mesh_teeth",
            g.mesh_teeth.to_string(),
            mesh_period_ns >= 8.0 * h_ns,
            "a mesh period at the rated speed of 8 substeps or more (fewer teeth, or a smaller numerics.substep_us)",
        )?;
        let sample_ns = 1.0e9 / t.sample_rate_hz;
        c.rule(
            "transducers.sample_rate_hz",
            format!("{}", t.sample_rate_hz),
            (sample_ns / h_ns).fract() == 0.0 && (1.0e9 % t.sample_rate_hz) == 0.0,
            "its period must be a whole number of substeps",
        )?;

        let p = &self.protection;
        c.real("protection.short_circuit_a", p.short_circuit_a, 1.0, 1.0e6, false)?;
        c.real("protection.instantaneous_a", p.instantaneous_a, 1.0, 1.0e6, false)?;
        c.real("protection.overload_pickup_a", p.overload_pickup_a, 1.0, 1.0e6, false)?;
        c.real("protection.thermal_time_constant_s", p.thermal_time_constant_s, 1.0, 1.0e5, false)?;
        c.real("protection.thermal_reset_fraction", p.thermal_reset_fraction, 0.0, 1.0, true)?;
        c.real("protection.definite_time_s", p.definite_time_s, 0.001, 3600.0, false)?;
        c.real("protection.asymmetry_ratio", p.asymmetry_ratio, 0.0, 1.0, true)?;
        c.real("protection.asymmetry_delay_s", p.asymmetry_delay_s, 0.001, 3600.0, false)?;
        c.non_negative("protection.asymmetry_min_current_ratio", p.asymmetry_min_current_ratio, 10.0)?;

        c.real("breaker.undervoltage_ratio", self.breaker.undervoltage_ratio, 0.0, 1.0, false)?;
        c.real("breaker.undervoltage_delay_s", self.breaker.undervoltage_delay_s, 0.001, 3600.0, false)?;
        c.non_negative("sequencer.main_delay_s", self.sequencer.main_delay_s, 600.0)?;
        c.non_negative("sequencer.restart_lockout_s", self.sequencer.restart_lockout_s, 600.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::params::Params;

    #[test]
    fn default_is_valid_and_range_errors_name_field() {
        let mut p = Params::joy_bls();
        assert!(p.validate("x").is_ok());
        p.shaft.stiffness_nm_per_rad = f64::INFINITY;
        let e = p.validate("x.toml").unwrap_err().to_string();
        assert_eq!(e, "x.toml: shaft.stiffness_nm_per_rad = inf is out of range: allowed 1 ≤ x ≤ 1000000000");
    }

    #[test]
    fn tick_must_be_whole_substeps() {
        let mut p = Params::joy_bls();
        p.numerics.tick_us = 1200;
        p.numerics.substep_us = 500;
        let e = p.validate("x").unwrap_err().to_string();
        assert!(e.contains("numerics.tick_us"), "{e}");
    }
}
