//! Three-phase supply (docs/model.md §2): positive sequence, per-phase sag, general Clarke transform.

use std::f64::consts::PI;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Phase voltages → (u_α, u_β) for the supply angle θ = ωt + φ0 and peak phase voltage `u_m`;
/// `scale[x]` = 1 − sag depth of phase x.
#[inline(always)]
pub fn space_vector(sin_t: f64, cos_t: f64, u_m: f64, scale: [f64; 3]) -> [f64; 2] {
    // sin(θ ∓ 2π/3) = sinθ·(−½) ∓ cosθ·(√3/2)
    let ua = u_m * scale[0] * sin_t;
    let ub = u_m * scale[1] * (-0.5 * sin_t - 0.5 * SQRT3 * cos_t);
    let uc = u_m * scale[2] * (-0.5 * sin_t + 0.5 * SQRT3 * cos_t);
    // General Clarke form: with an isolated neutral the zero sequence drives no current.
    let alpha = (2.0 * ua - ub - uc) / 3.0;
    let beta = (ub - uc) / SQRT3;
    [alpha, beta]
}

/// Peak phase voltage of a line-to-line RMS voltage: U_m = U_LL·√(2/3).
pub fn peak_phase_voltage(line_to_line_rms_v: f64) -> f64 {
    line_to_line_rms_v * (2.0f64 / 3.0).sqrt()
}

/// Supply angle θ at integer sim time; the time is reduced modulo the period first so that
/// hours of sim time lose no precision.
pub fn angle(t_ns: u64, period_ns: u64, phase_rad: f64) -> f64 {
    let within = (t_ns % period_ns) as f64;
    2.0 * PI * within / period_ns as f64 + phase_rad
}

/// (sin θ, cos θ), exactly as `libm::sin` and `libm::cos` give them.
pub fn sin_cos(theta: f64) -> (f64, f64) {
    (libm::sin(theta), libm::cos(theta))
}

/// sin θ and cos θ at every multiple of `step_ns` within one supply cycle. θ depends on the time
/// only through t mod period, so the table holds exactly what [`sin_cos`]`(`[`angle`]`(t))` gives
/// for those times (the RK4 stage times), without the libm calls; other times are computed.
#[derive(Debug, Clone)]
pub struct SinCosTable {
    period_ns: u64,
    step_ns: u64,
    phase_rad: f64,
    values: Vec<(f64, f64)>,
}

impl SinCosTable {
    pub fn new(period_ns: u64, step_ns: u64, phase_rad: f64) -> Self {
        let whole = step_ns > 0 && period_ns.is_multiple_of(step_ns);
        let len = if whole { period_ns / step_ns } else { 0 };
        let values = (0..len).map(|k| sin_cos(angle(k * step_ns, period_ns, phase_rad))).collect();
        Self { period_ns, step_ns, phase_rad, values }
    }

    /// (sin θ, cos θ) at sim time `t_ns`, bit for bit as `sin_cos(angle(t_ns, …))`.
    #[inline]
    pub fn at(&self, t_ns: u64) -> (f64, f64) {
        let within = t_ns % self.period_ns;
        if !self.values.is_empty() && within.is_multiple_of(self.step_ns) {
            self.values[(within / self.step_ns) as usize]
        } else {
            sin_cos(angle(t_ns, self.period_ns, self.phase_rad))
        }
    }
}

/// Smallest line-to-line RMS voltage of three phases with per-phase `scale`, for undervoltage.
pub fn min_line_to_line_rms(line_to_line_rms_v: f64, scale: [f64; 3]) -> f64 {
    // Phasors a∠0, b∠−120°, c∠120° with magnitudes scale·U_ph; |x − y| for each pair.
    let half = 0.5;
    let s3 = 0.5 * SQRT3;
    let p = [(scale[0], 0.0), (-half * scale[1], -s3 * scale[1]), (-half * scale[2], s3 * scale[2])];
    let u_ph = line_to_line_rms_v / SQRT3;
    let mut min = f64::INFINITY;
    for (x, y) in [(0, 1), (1, 2), (2, 0)] {
        let d = libm::hypot(p[x].0 - p[y].0, p[x].1 - p[y].1) * u_ph;
        min = min.min(d);
    }
    min
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_space_vector_is_minus_j_um_e_jtheta() {
        for k in 0..20 {
            let th = 0.31 * k as f64;
            let [a, b] = space_vector(libm::sin(th), libm::cos(th), 400.0, [1.0; 3]);
            // −j·U_m·e^{jθ} = U_m·(sinθ − j cosθ)
            assert!((a - 400.0 * libm::sin(th)).abs() < 1e-9);
            assert!((b + 400.0 * libm::cos(th)).abs() < 1e-9);
        }
    }

    #[test]
    fn table_gives_the_computed_bits() {
        let t = SinCosTable::new(20_000_000, 250_000, 0.3);
        for t_ns in (0..100_000_000).step_by(125_000) {
            let (s, c) = t.at(t_ns);
            let (s0, c0) = sin_cos(angle(t_ns, 20_000_000, 0.3));
            assert_eq!((s.to_bits(), c.to_bits()), (s0.to_bits(), c0.to_bits()), "{t_ns}");
        }
    }

    #[test]
    fn balanced_line_to_line_is_rated() {
        assert!((min_line_to_line_rms(500.0, [1.0; 3]) - 500.0).abs() < 1e-9);
        assert!(min_line_to_line_rms(500.0, [0.5, 1.0, 1.0]) < 500.0);
    }
}
