//! Branch-free `exp` and `tanh` for the plant's hot loops. libm's versions branch on the
//! argument and cannot be vectorised; these are plain f64 arithmetic (no FMA, no table), so a
//! loop over the chain's nodes vectorises and every build gives the same bits. Accuracy, tested
//! against libm: `exp` within 2 ulp on [−700, 700], `tanh` within 4·10⁻¹⁶ absolute everywhere.

/// 1.5·2⁵²: adding it rounds a double of magnitude < 2⁵¹ to an integer, held in the low bits.
const ROUND_SHIFT: f64 = 6_755_399_441_055_744.0;
/// ln 2 split so that k·LN2_HI is exact for |k| < 2²⁰ (fdlibm's and musl's ln2hi, ln2lo).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const INV_LN2: f64 = std::f64::consts::LOG2_E;

/// eᶻ for |z| ≤ 700 (no overflow or subnormal handling: the plant never goes there).
#[inline(always)]
pub fn exp(z: f64) -> f64 {
    // z = k·ln2 + r with |r| ≤ ln2/2, eᶻ = 2ᵏ·eʳ.
    let shifted = z * INV_LN2 + ROUND_SHIFT;
    let k = shifted - ROUND_SHIFT;
    let r = (z - k * LN2_HI) - k * LN2_LO;
    // Taylor to r¹³ (remainder below 5·10⁻¹⁸ relative for |r| ≤ ln2/2), in Estrin's scheme:
    // a short dependency chain, for scalar callers as much as for vector loops.
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let c = |a: f64, b: f64| a + b * r;
    let q0 = c(1.0, 1.0) + r2 * c(1.0 / 2.0, 1.0 / 6.0);
    let q1 = c(1.0 / 24.0, 1.0 / 120.0) + r2 * c(1.0 / 720.0, 1.0 / 5040.0);
    let q2 = c(1.0 / 40_320.0, 1.0 / 362_880.0) + r2 * c(1.0 / 3_628_800.0, 1.0 / 39_916_800.0);
    let q3 = c(1.0 / 479_001_600.0, 1.0 / 6_227_020_800.0);
    let p = (q0 + r4 * q1) + r8 * (q2 + r4 * q3);
    // 2ᵏ from k's bits, which sit in the low bits of `shifted`.
    let k_bits = shifted.to_bits().wrapping_sub(ROUND_SHIFT.to_bits());
    p * f64::from_bits(k_bits.wrapping_add(1023) << 52)
}

/// tanh x; exactly ±1 for |x| > 19.1 (as in f64 arithmetic), NaN for NaN.
#[inline(always)]
pub fn tanh(x: f64) -> f64 {
    let y = x.abs();
    let t = if y < TANH_NEAR { near(y) } else { far(y) };
    f64::copysign(t, x)
}

/// tanh y for y ≥ 0 by its exp form, which [`tanh`] takes from [`TANH_NEAR`] on.
#[inline(always)]
fn far(y: f64) -> f64 {
    // Beyond 20 the result is 1 in f64 anyway; the clamp keeps exp in range.
    let y_clamped = if y > 20.0 { 20.0 } else { y };
    1.0 - 2.0 / (exp(2.0 * y_clamped) + 1.0)
}

/// [`tanh`] of four values, with the same bits lane by lane. Each of tanh's two forms is
/// computed only when a lane needs it: the chain's nodes come in runs of like speeds, so a group
/// of four is mostly near 0 or mostly not, and a vector loop of [`tanh`] pays for both forms.
#[inline(always)]
pub fn tanh4(x: [f64; 4]) -> [f64; 4] {
    // Plain loops over the lanes, not `array::map`, which is not always inlined.
    let lanes = |f: &dyn Fn(usize) -> f64| {
        let mut v = [0.0; 4];
        for (l, v) in v.iter_mut().enumerate() {
            *v = f(l);
        }
        v
    };
    let mut y = [0.0; 4];
    let mut near_count = 0;
    for l in 0..4 {
        y[l] = x[l].abs();
        near_count += usize::from(y[l] < TANH_NEAR);
    }
    let t = match near_count {
        4 => lanes(&|l| near(y[l])),
        0 => lanes(&|l| far(y[l])),
        _ => {
            let (far, near) = (lanes(&|l| far(y[l])), lanes(&|l| near(y[l])));
            lanes(&|l| if y[l] < TANH_NEAR { near[l] } else { far[l] })
        }
    };
    lanes(&|l| f64::copysign(t[l], x[l]))
}

/// Below this |x|, [`tanh`] is its Taylor polynomial.
pub const TANH_NEAR: f64 = 0.0625;

/// [`tanh`] for |x| < [`TANH_NEAR`] (the same bits; the exp and the division skipped).
#[inline(always)]
pub fn tanh_near(x: f64) -> f64 {
    f64::copysign(near(x.abs()), x)
}

/// tanh y for 0 ≤ y < 1/16: near 0 the exp form loses relative accuracy, so Taylor to y¹³
/// (remainder < 2·10⁻²⁰ relative below 1/16), in Estrin's scheme over y².
#[inline(always)]
fn near(y: f64) -> f64 {
    let y2 = y * y;
    let y4 = y2 * y2;
    let y8 = y4 * y4;
    let c = |a: f64, b: f64| a + b * y2;
    let even = (c(1.0, -1.0 / 3.0) + y4 * c(2.0 / 15.0, -17.0 / 315.0))
        + y8 * (c(62.0 / 2835.0, -1382.0 / 155_925.0) + y4 * (21_844.0 / 6_081_075.0));
    y * even
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn exp_is_within_two_ulp_of_libm() {
        let mut worst = 0;
        for i in 0..=1_400_000 {
            let z = -700.0 + i as f64 * 1.0e-3 + 1.234_567e-7;
            worst = worst.max(ulps(exp(z), libm::exp(z)));
        }
        assert!(worst <= 2, "worst {worst} ulp");
        assert_eq!(exp(0.0), 1.0);
    }

    #[test]
    fn tanh_is_within_4e_16_of_libm_and_relatively_close_near_zero() {
        let mut worst_abs = 0.0f64;
        let mut worst_rel = 0.0f64;
        for i in 0..=2_000_000 {
            let x = -25.0 + i as f64 * 2.5e-5 + 3.3e-9;
            let (ours, theirs) = (tanh(x), libm::tanh(x));
            worst_abs = worst_abs.max((ours - theirs).abs());
            if theirs != 0.0 {
                worst_rel = worst_rel.max(((ours - theirs) / theirs).abs());
            }
        }
        assert!(worst_abs <= 4.0e-16, "worst absolute error {worst_abs:e}");
        assert!(worst_rel <= 1.0e-14, "worst relative error {worst_rel:e}");
        for tiny in [1.0e-300, 1.0e-20, 1.0e-9, -3.0e-5] {
            assert!(ulps(tanh(tiny), libm::tanh(tiny)) <= 1, "{tiny:e}");
        }
    }

    #[test]
    fn tanh_near_gives_tanhs_bits_below_its_bound() {
        for i in 0..=100_000 {
            let x = i as f64 * (TANH_NEAR / 100_000.0) * 0.999_999;
            for x in [x, -x] {
                assert_eq!(tanh_near(x).to_bits(), tanh(x).to_bits(), "{x:e}");
            }
        }
    }

    #[test]
    fn tanh4_gives_tanhs_bits_in_every_mix_of_near_and_far_lanes() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for case in 0..200_000u64 {
            // Per lane: near 0 (|x| < 1/16), between, or beyond the saturation, by the case's bits.
            let x: [f64; 4] = std::array::from_fn(|l| {
                let u = (next() >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                let scale = [0.1, 4.0, 50.0][((case >> (2 * l)) % 3) as usize];
                u * scale
            });
            let want = x.map(tanh);
            let got = tanh4(x);
            for l in 0..4 {
                assert_eq!(got[l].to_bits(), want[l].to_bits(), "case {case} lane {l}: x {:e}", x[l]);
            }
        }
        // The bounds of the two forms, the signed zeros, and NaN.
        let edges = [TANH_NEAR, -TANH_NEAR, 0.0, -0.0];
        assert_eq!(tanh4(edges).map(f64::to_bits), edges.map(tanh).map(f64::to_bits));
        assert_eq!(tanh4([20.0, -20.0, 19.5, 1.0e3]), [1.0, -1.0, 1.0, 1.0]);
        assert!(tanh4([f64::NAN, 0.01, 1.0, 30.0])[0].is_nan());
    }

    #[test]
    fn tanh_saturates_exactly_keeps_its_sign_and_passes_nan() {
        for x in [19.5, 20.0, 25.0, 1.0e3, f64::INFINITY] {
            assert_eq!(tanh(x), 1.0, "{x}");
            assert_eq!(tanh(-x), -1.0, "{x}");
        }
        assert_eq!(tanh(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(tanh(-0.0).to_bits(), (-0.0f64).to_bits());
        assert!(tanh(f64::NAN).is_nan());
    }
}
