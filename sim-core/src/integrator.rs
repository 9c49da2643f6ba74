//! The RK4 substep of the plant (docs/model.md §11), compiled twice: for the x86-64 baseline
//! (SSE2, two lanes) and with AVX2 (four lanes), the second chosen at run time where the CPU has
//! it. Both are the same IEEE-754 operations in the same order (no FMA: Rust never contracts
//! a·b + c), so they give the same bits; only the width of the vectorised loops differs.

use crate::plant::{ClassCache, Plant, PlantSignals, SignalLanes, Stage, StageInputs};

/// RK4 work vectors, allocated once.
#[derive(Debug, Clone)]
pub struct Scratch {
    pub k: [Vec<f64>; 4],
    /// A stage's state, then the new state, swapped in when finite (so a state that is not
    /// needs no copy to be kept).
    pub tmp: Vec<f64>,
    /// The chain's class constants of the last stage's loading (of the one plant this scratch
    /// is used with: each simulation has its own).
    pub classes: ClassCache,
}

impl Scratch {
    pub fn new(n: usize) -> Self {
        Self { k: std::array::from_fn(|_| vec![0.0; n]), tmp: vec![0.0; n], classes: ClassCache::default() }
    }
}

/// Which build of the substep runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lanes {
    /// The x86-64 baseline (or whatever the target gives by default).
    Portable,
    /// AVX2, detected at run time.
    Avx2,
}

impl Lanes {
    /// The widest this CPU runs.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            return Self::Avx2;
        }
        Self::Portable
    }

    /// One RK4 step of `x` by `h` over the stage inputs at [t, t + h/2, t + h] (`s.k[0]` holds
    /// f(x, t) already), then the derivative at the new x with `st[2]` into `s.k[0]`: the
    /// step-end signals, returned, and the next step's first stage. `None` when the new x is not
    /// finite: `x` is then left as it was (the caller quarantines the step; `s.k[0]` is stale).
    pub fn step(
        self,
        plant: &Plant,
        x: &mut Vec<f64>,
        s: &mut Scratch,
        h: f64,
        st: [&StageInputs; 3],
    ) -> Option<PlantSignals> {
        match self {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Avx2` is only made by `detect`, after the CPU reported AVX2.
            Self::Avx2 => unsafe { step_avx2(plant, x, s, h, st) },
            _ => step(plant, x, s, h, st, |x, dx, s| derivatives(plant, x, dx, s)),
        }
    }
}

/// The plant's derivative, out of line: one copy of its code that the four calls of a step share
/// (inlined four times, the step's code outgrew the instruction cache).
#[inline(never)]
fn derivatives(plant: &Plant, x: &[f64], dx: &mut [f64], s: &Stage<'_>) -> SignalLanes {
    plant.stage_derivatives(x, dx, s)
}

/// [`derivatives`] built with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn derivatives_avx2(plant: &Plant, x: &[f64], dx: &mut [f64], s: &Stage<'_>) -> SignalLanes {
    plant.stage_derivatives(x, dx, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn step_avx2(
    plant: &Plant,
    x: &mut Vec<f64>,
    s: &mut Scratch,
    h: f64,
    st: [&StageInputs; 3],
) -> Option<PlantSignals> {
    // The closure inherits AVX2, so it may call the AVX2 build.
    step(plant, x, s, h, st, |x, dx, s| derivatives_avx2(plant, x, dx, s))
}

/// Classical RK4 over the three distinct stage times, then the step-end derivative. A state that
/// is no longer finite is left for the caller to quarantine.
#[inline(always)]
fn step(
    plant: &Plant,
    x: &mut Vec<f64>,
    s: &mut Scratch,
    h: f64,
    st: [&StageInputs; 3],
    derivatives: impl Fn(&[f64], &mut [f64], &Stage<'_>) -> SignalLanes,
) -> Option<PlantSignals> {
    let (mid, end) = (plant.stage_with(st[1], &mut s.classes), plant.stage_with(st[2], &mut s.classes));
    let [k1, k2, k3, k4] = &mut s.k;
    let tmp = &mut s.tmp;
    // Zipped slices, so that the combinations need no bounds checks and vectorise.
    let euler = |tmp: &mut [f64], x: &[f64], k: &[f64], dt: f64| {
        for ((t, &x), &k) in tmp.iter_mut().zip(x).zip(k) {
            *t = x + dt * k;
        }
    };
    euler(tmp, x, k1, 0.5 * h);
    derivatives(tmp, k2, &mid);
    euler(tmp, x, k2, 0.5 * h);
    derivatives(tmp, k3, &mid);
    euler(tmp, x, k3, h);
    derivatives(tmp, k4, &end);
    let sixth = h / 6.0;
    // The finite check in the same pass, on the bits: a value is not finite when its exponent
    // field is all ones, and adding one to that field then carries into the sign bit. An OR of
    // those sums, with no early exit, vectorises as three integer operations per vector.
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    const EXPONENT_ONE: u64 = 0x0010_0000_0000_0000;
    let mut carries = 0u64;
    for (((((n, &x), &a), &b), &c), &d) in tmp.iter_mut().zip(&**x).zip(&*k1).zip(&*k2).zip(&*k3).zip(&*k4) {
        *n = x + sixth * (a + 2.0 * b + 2.0 * c + d);
        carries |= (n.to_bits() & EXPONENT).wrapping_add(EXPONENT_ONE);
    }
    if carries >> 63 != 0 {
        return None;
    }
    std::mem::swap(x, tmp);
    Some(derivatives(x, k1, &end).signals())
}
