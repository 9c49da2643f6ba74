//! Three-phase supply (docs/model.md §2): positive sequence, per-phase sag, general Clarke transform.

use std::f64::consts::PI;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Phase voltages → (u_α, u_β) for the supply angle θ = ωt + φ0 and peak phase voltage `u_m`;
/// `scale[x]` = 1 − sag depth of phase x.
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
    fn balanced_line_to_line_is_rated() {
        assert!((min_line_to_line_rms(500.0, [1.0; 3]) - 500.0).abs() < 1e-9);
        assert!(min_line_to_line_rms(500.0, [0.5, 1.0, 1.0]) < 500.0);
    }
}
