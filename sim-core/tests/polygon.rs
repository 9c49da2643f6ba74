//! The sprockets' polygon effect (docs/model.md §6) against its closed form: a sprocket of z teeth
//! turning at a steady ω moves the chain at ω·r·cos θ, |θ| ≤ π/z, so the chain's speed at the
//! sprocket ripples by v·(1 − cos(π/z)) peak to peak, v = ω·r, at the tooth-pass frequency z·ω/2π.
//! The limit where the sprocket turns steadily: heavy drives on a stiff shaft, a light chain.

mod common;

use common::*;
use sim_core::Params;

/// The polygon limit: z teeth, drives heavy and stiff enough that the chain cannot make the
/// sprocket's speed ripple, the substep short enough for the stiff shaft.
fn polygon_params(teeth: u32) -> Params {
    let mut p = Params::joy_bls();
    p.sprocket.polygon = true;
    p.sprocket.teeth = teeth;
    p.transducers.noise_enabled = false;
    p.motor.rotor_inertia_kg_m2 = 20.0;
    p.coupling.turbine_inertia_kg_m2 = 100.0;
    p.shaft.stiffness_nm_per_rad = 1.0e6;
    p.shaft.damping_nm_s_per_rad = 100.0;
    p.numerics.substep_us = 100;
    p.chain.chain_mass_kg_per_m = 2.0;
    p.chain.scraper_mass_kg = 0.0;
    p
}

/// The amplitude of v's component at `f_hz` over samples 1 ms apart (a one-bin DFT).
fn amplitude_at(v: &[f64], f_hz: f64) -> f64 {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, x) in v.iter().enumerate() {
        let ph = 2.0 * std::f64::consts::PI * f_hz * k as f64 * 1.0e-3;
        re += (x - mean) * ph.cos();
        im += (x - mean) * ph.sin();
    }
    2.0 * (re * re + im * im).sqrt() / v.len() as f64
}

/// Runs S1 (idle run-up at 1 s) to `settle_s`, then returns v_n over the next `window_s`.
fn head_speed(p: Params, settle_s: f64, window_s: f64) -> Vec<f64> {
    let mut pl = Player::new(p, 1, Some("S1"), &[]);
    let settle = (settle_s * 1000.0) as u64;
    pl.run(settle, |o| assert!(!o.numerical_fault && o.trips.iter().all(Option::is_none)));
    pl.collect((window_s * 1000.0) as u64).iter().map(|o| o.v_n_m_s).collect()
}

#[test]
fn speed_ripple_is_v_times_one_minus_cos_pi_over_z_at_the_tooth_pass_frequency() {
    for teeth in [5, 7] {
        let p = polygon_params(teeth);
        let r = p.gearbox.sprocket_radius_m;
        let v = head_speed(p, 25.0, 4.0);
        let (max, min) = v.iter().fold((f64::MIN, f64::MAX), |(a, b), &x| (a.max(x), b.min(x)));
        let z = f64::from(teeth);
        let want = max * (1.0 - (std::f64::consts::PI / z).cos());
        let ripple = max - min;
        println!("z = {teeth}: v max {max:.5} m/s, ripple {ripple:.6} m/s, closed form {want:.6}");
        assert!((ripple / want - 1.0).abs() < 0.05, "z = {teeth}: ripple {ripple} vs {want}");
        // The strongest line of the spectrum is the tooth-pass frequency z·ω/2π, ω = v/r.
        let f_tp = z * max / r / (2.0 * std::f64::consts::PI);
        let (f_peak, _) = (4..=400)
            .map(|k| k as f64 * 0.25)
            .map(|f| (f, amplitude_at(&v, f)))
            .fold((0.0, 0.0), |best, c| if c.1 > best.1 { c } else { best });
        println!("z = {teeth}: tooth-pass {f_tp:.3} Hz, spectral peak {f_peak:.2} Hz");
        assert!((f_peak - f_tp).abs() <= 0.25, "z = {teeth}: peak at {f_peak} Hz, tooth pass {f_tp} Hz");
    }
}
