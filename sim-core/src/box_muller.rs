//! Box–Muller for every channel of a sampling instant at once. `libm::log` and `libm::cos` are
//! ported here operation for operation (musl's algorithms, as the libm crate has them), but with
//! their branches as selects, so that a loop over the channels vectorises. The results are
//! libm's to the bit: the few arguments where libm takes another path (tiny, huge, not finite,
//! or cos's argument-reduction cancellations next to multiples of π/2) go to libm itself. The
//! transducers called libm once per channel, and those calls were about a tenth of a whole run.

/// Channels in one call: the six transducers padded to a whole number of vectors.
pub const WIDTH: usize = 8;
type Channels = [f64; WIDTH];

#[cfg(test)]
use crate::integrator::Lanes;

/// [`normals`] in the build `lanes` names (a test compares the two).
#[cfg(test)]
fn standard_normals(lanes: Lanes, u1: &Channels, u2: &Channels) -> Channels {
    match lanes {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Avx2` is only made by `Lanes::detect`, after the CPU reported AVX2.
        Lanes::Avx2 => unsafe { standard_normals_avx2(u1, u2) },
        _ => normals(u1, u2),
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
#[target_feature(enable = "avx2")]
fn standard_normals_avx2(u1: &Channels, u2: &Channels) -> Channels {
    normals(u1, u2)
}

/// √(−2 ln u1)·cos(2π u2) lane by lane, each lane the bits of
/// `libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * PI * u2)`. Inlined into the caller's
/// build: the simulation's tick, built twice as the integrator's substep is (the same
/// operations, no FMA, so the same bits).
#[inline(always)]
pub fn normals(u1: &Channels, u2: &Channels) -> Channels {
    let radius = log(u1).map(|l| (-2.0 * l).sqrt());
    let angle = u2.map(|u| 2.0 * std::f64::consts::PI * u);
    let cos = cos(&angle);
    let mut z = [0.0; WIDTH];
    for l in 0..WIDTH {
        z[l] = radius[l] * cos[l];
    }
    z
}

/// The high word of a double, as libm reads it.
#[inline(always)]
fn high_word(x: f64) -> u32 {
    (x.to_bits() >> 32) as u32
}

/// A small whole number held in a u32 (below 2³¹), as a double, exactly (`k as f64`).
#[inline(always)]
fn small_int_to_f64(k: u32) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    f64::from_bits(TWO_52.to_bits() | u64::from(k)) - TWO_52
}

/// libm's constants, by their bits (the decimal after each is libm's own spelling).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 6.93147180369123816490e-01
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // 1.90821492927058770002e-10
const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593); // 6.666666666666735130e-01
const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04); // 3.999999999940941908e-01
const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359); // 2.857142874366239149e-01
const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af); // 2.222219843214978396e-01
const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de); // 1.818357216161805012e-01
const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f); // 1.531383769920937332e-01
const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244); // 1.479819860511658591e-01

/// `libm::log` of each lane.
#[inline(always)]
pub fn log(x: &Channels) -> Channels {
    let mut out = [0.0; WIDTH];
    let mut other_path = [false; WIDTH];
    for l in 0..WIDTH {
        let ui = x[l].to_bits();
        let hx = (ui >> 32) as u32;
        // libm's own path for zero, negative, subnormal, infinite and NaN arguments. (x = 1
        // takes a shortcut there that gives +0, as this path does.)
        other_path[l] = !(0x0010_0000..0x7ff0_0000).contains(&hx);
        // Reduce x into [√2/2, √2]: x = 2ᵏ·(1 + f).
        let hx = hx.wrapping_add(0x3ff0_0000 - 0x3fe6_a09e);
        // k + 1023 ≥ 0 on this path, so the sum is done unsigned and 1023 taken off as a double.
        let dk = small_int_to_f64(hx >> 20) - 1023.0;
        let hx = (hx & 0x000f_ffff) + 0x3fe6_a09e;
        let x = f64::from_bits((u64::from(hx) << 32) | (ui & 0xffff_ffff));
        let f = x - 1.0;
        let hfsq = 0.5 * f * f;
        let s = f / (2.0 + f);
        let z = s * s;
        let w = z * z;
        let t1 = w * (LG2 + w * (LG4 + w * LG6));
        let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
        let r = t2 + t1;
        out[l] = s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI;
    }
    for l in 0..WIDTH {
        if other_path[l] {
            out[l] = libm::log(x[l]);
        }
    }
    out
}

const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000); // 1.57079632673412561417e+00
const PIO2_1T: f64 = f64::from_bits(0x3dd0_b461_1a62_6331); // 6.07710050650619224932e-11

const C1: f64 = f64::from_bits(0x3fa5_5555_5555_554c); // 4.16666666666666019037e-02
const C2: f64 = f64::from_bits(0xbf56_c16c_16c1_5177); // -1.38888888888741095749e-03
const C3: f64 = f64::from_bits(0x3efa_01a0_19cb_1590); // 2.48015872894767294178e-05
const C4: f64 = f64::from_bits(0xbe92_7e4f_809c_52ad); // -2.75573143513906633035e-07
const C5: f64 = f64::from_bits(0x3e21_ee9e_bdb4_b1c4); // 2.08757232129817482790e-09
const C6: f64 = f64::from_bits(0xbda8_fae9_be88_38d4); // -1.13596475577881948265e-11
const S1: f64 = f64::from_bits(0xbfc5_5555_5555_5549); // -1.66666666666666324348e-01
const S2: f64 = f64::from_bits(0x3f81_1111_1110_f8a6); // 8.33333333332248946124e-03
const S3: f64 = f64::from_bits(0xbf2a_01a0_19c1_61d5); // -1.98412698298579493134e-04
const S4: f64 = f64::from_bits(0x3ec7_1de3_57b1_fe7d); // 2.75573137070700676789e-06
const S5: f64 = f64::from_bits(0xbe5a_e5e6_8a2b_9ceb); // -2.50507602534068634195e-08
const S6: f64 = f64::from_bits(0x3de5_d93a_5acf_d57c); // 1.58969099521155010221e-10

/// `libm::cos` of each lane. Channels in [0, 9π/4] (the transducers' 2π·u2 is in [0, 2π)) take
/// the port; any other goes to libm.
#[inline(always)]
pub fn cos(x: &Channels) -> Channels {
    let mut out = [0.0; WIDTH];
    let mut other_path = [false; WIDTH];
    for l in 0..WIDTH {
        let hx = high_word(x[l]);
        // Negative, tiny, beyond 9π/4, or where libm's reduction takes its "medium" path for
        // the cancellation next to π/2, π, 3π/2 and 2π.
        other_path[l] =
            !(0x3e46_a09e..=0x401c_463b).contains(&hx) || (hx & 0xfffff) == 0x921fb || hx == 0x4012_d97c;
        // The multiple n of π/2 that libm's reduction takes off, from the high word alone
        // (selects, not a table, so that the loop vectorises).
        let step = |above: bool| if above { 1.0 } else { 0.0 };
        let (q1, q2, q3) = (hx > 0x3fe9_21fb, hx > 0x4002_d97c, hx > 0x400f_6a7a);
        let q4 = hx > 0x4015_fdbc;
        let n = step(q1) + step(q2) + step(q3) + step(q4);
        // One round of reduction: x − n·π/2 = y0 + y1 (n = 0: x itself, y1 = 0). n·PIO2_1 is
        // exact, and n·PIO2_1T rounds as libm's own constant n·PIO2_1T does.
        let (c, ct) = (n * PIO2_1, n * PIO2_1T);
        let z = x[l] - c;
        let y0 = z - ct;
        let y1 = (z - y0) - ct;
        // The cosine and sine kernels of (y0, y1), as libm's k_cos and k_sin (iy = 1).
        let zz = y0 * y0;
        let ww = zz * zz;
        let r = zz * (C1 + zz * (C2 + zz * C3)) + ww * ww * (C4 + zz * (C5 + zz * C6));
        let hz = 0.5 * zz;
        let w = 1.0 - hz;
        let k_cos = w + (((1.0 - w) - hz) + (zz * r - y0 * y1));
        let r = S2 + zz * (S3 + zz * S4) + zz * ww * (S5 + zz * S6);
        let v = zz * y0;
        let k_sin = y0 - ((zz * (0.5 * y1 - v * r) - y1) - v * S1);
        // n mod 4 = 0: cos, 1: −sin, 2: −cos, 3: sin.
        let odd = (q1 && !q2) || (q3 && !q4);
        let negative = q1 && !q3;
        let kernel = if odd { k_sin } else { k_cos };
        out[l] = if negative { -kernel } else { kernel };
    }
    for l in 0..WIDTH {
        if other_path[l] {
            out[l] = libm::cos(x[l]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transducers' uniform draws: (m + 1)·2⁻⁵³ and m·2⁻⁵³ for 53-bit m.
    fn uniforms(seed: &mut u64) -> (f64, f64) {
        let mut next = || {
            *seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            *seed >> 11
        };
        const SCALE: f64 = 1.0 / (1u64 << 53) as f64;
        ((next() + 1) as f64 * SCALE, next() as f64 * SCALE)
    }

    fn check_log(x: &Channels) {
        let got = log(x);
        for l in 0..WIDTH {
            assert_eq!(got[l].to_bits(), libm::log(x[l]).to_bits(), "log({:e})", x[l]);
        }
    }

    fn check_cos(x: &Channels) {
        let got = cos(x);
        for l in 0..WIDTH {
            assert_eq!(got[l].to_bits(), libm::cos(x[l]).to_bits(), "cos({:e})", x[l]);
        }
    }

    #[test]
    fn log_and_cos_give_libms_bits_over_the_transducers_draws() {
        let mut seed = 0x2545_f491_4f6c_dd1d;
        for _ in 0..300_000 {
            let mut u1 = [0.0; WIDTH];
            let mut angle = [0.0; WIDTH];
            for l in 0..WIDTH {
                let (a, b) = uniforms(&mut seed);
                (u1[l], angle[l]) = (a, 2.0 * std::f64::consts::PI * b);
            }
            check_log(&u1);
            check_cos(&angle);
        }
    }

    #[test]
    fn log_and_cos_give_libms_bits_at_the_edges_of_their_paths() {
        let ulp_steps = |x: f64| (-40i64..=40).map(move |k| f64::from_bits((x.to_bits() as i64 + k) as u64));
        let mut cases: Vec<f64> = Vec::new();
        // Every quadrant and path boundary of cos on [0, 9π/4], and the multiples of π/4.
        for hx in [0x3e46_a09e_u32, 0x3fe9_21fb, 0x3ff9_21fb, 0x4002_d97c, 0x4009_21fb, 0x400f_6a7a] {
            cases.extend(ulp_steps(f64::from_bits(u64::from(hx) << 32)));
            cases.extend(ulp_steps(f64::from_bits((u64::from(hx) << 32) | 0xffff_ffff)));
        }
        for hx in [0x4012_d97c_u32, 0x4015_fdbc, 0x4019_21fb, 0x401c_463b] {
            cases.extend(ulp_steps(f64::from_bits(u64::from(hx) << 32)));
            cases.extend(ulp_steps(f64::from_bits((u64::from(hx) << 32) | 0xffff_ffff)));
        }
        for k in 0..=9 {
            cases.extend(ulp_steps(k as f64 * std::f64::consts::FRAC_PI_4));
        }
        cases.extend([0.0, -0.0, 1.0e-300, 1.0, 0.5, 2.0 * std::f64::consts::PI, 10.0, -1.0]);
        cases.extend([f64::INFINITY, f64::NAN, f64::MIN_POSITIVE, 5.0e-324, 1.0 - f64::EPSILON / 2.0]);
        cases.extend((1..=53).map(|k| libm::exp2(-f64::from(k))));
        for chunk in cases.chunks(WIDTH) {
            let mut x = [1.0; WIDTH];
            x[..chunk.len()].copy_from_slice(chunk);
            check_log(&x);
            check_cos(&x);
        }
    }

    #[test]
    fn standard_normals_are_the_scalar_box_muller() {
        let mut seed = 7;
        for _ in 0..50_000 {
            let (mut u1, mut u2) = ([0.0; WIDTH], [0.0; WIDTH]);
            for l in 0..WIDTH {
                (u1[l], u2[l]) = uniforms(&mut seed);
            }
            // The widest build this CPU has, and the baseline.
            let (z, baseline) = (standard_normals(Lanes::detect(), &u1, &u2), normals(&u1, &u2));
            for l in 0..WIDTH {
                let want =
                    libm::sqrt(-2.0 * libm::log(u1[l])) * libm::cos(2.0 * std::f64::consts::PI * u2[l]);
                assert_eq!(z[l].to_bits(), want.to_bits());
                assert_eq!(baseline[l].to_bits(), want.to_bits());
            }
        }
    }
}
