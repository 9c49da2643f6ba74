//! The paper's qualitative claims about scenarios (Table 4) and faults (Table 5), as docs/model.md
//! §11–12 state them.

// Channels and drives are indexed in parallel arrays, as in the model.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use sim_core::{FaultKind, Params};

/// Switch-on time of every scenario (s).
const ON_S: f64 = 1.0;

#[test]
fn run_up_with_material_needs_more_torque_and_takes_longer() {
    let vr = v_ref(&Params::joy_bls());
    let s1 = Player::scenario("S1", 1).collect(4 * TICKS_PER_S);
    let s5 = Player::scenario("S5", 1).collect(4 * TICKS_PER_S);
    let summary = |outs: &[sim_core::Outputs]| {
        let t90 =
            first_time(outs, ON_S, |o| o.v_n_m_s >= 0.9 * vr).expect("reaches 0.9·v_ref within 3 s") - ON_S;
        let mean_me = mean_over(outs, ON_S, ON_S + 2.0, |o| o.motor_torque_nm.iter().sum());
        let mean_mgn = mean_over(outs, ON_S, ON_S + 2.0, |o| o.m_gn_nm);
        let peak_me = outs.iter().map(|o| o.motor_torque_nm[0]).fold(f64::MIN, f64::max);
        (t90, mean_me, mean_mgn, peak_me)
    };
    let (t1, me1, mgn1, pk1) = summary(&s1);
    let (t5, me5, mgn5, pk5) = summary(&s5);
    println!(
        "S1: 0.9·v_ref {t1:.3} s after switch-on, mean Σ M_e over the first 2 s {me1:.0} N·m, mean M_gn {mgn1:.0} N·m, peak M_e {pk1:.0} N·m"
    );
    println!(
        "S5: 0.9·v_ref {t5:.3} s after switch-on, mean Σ M_e over the first 2 s {me5:.0} N·m, mean M_gn {mgn5:.0} N·m, peak M_e {pk5:.0} N·m"
    );
    assert!(t5 > 2.0 * t1, "S5 reaches speed at {t5} s, S1 at {t1} s");
    assert!(me5 > 2.0 * me1, "mean motor torque S5 {me5} vs S1 {me1}");
    assert!(mgn5 > 2.0 * mgn1, "mean M_gn S5 {mgn5} vs S1 {mgn1}");
}

#[test]
fn run_up_with_loading_does_not_overload() {
    let mut pl = Player::scenario("S7", 1);
    let mut worst = (0.0f64, 0.0, 0);
    pl.run(40 * TICKS_PER_S, |o| {
        assert!(o.trips.iter().all(Option::is_none), "trip at {}", o.t_ns);
        if o.t_ns >= 2_500_000_000 {
            for d in 0..3 {
                if o.current_a[d] > worst.0 {
                    worst = (o.current_a[d], o.t_ns as f64 * 1e-9, d);
                }
            }
        }
    });
    println!(
        "S7: largest drive current from 2.5 s to 40 s: {:.1} A (drive {} at {:.3} s), I_pn = {I_PN} A",
        worst.0, worst.2, worst.1
    );
    assert!(worst.0 < I_PN && worst.0 > 200.0, "largest current {} A", worst.0);
}

/// Plays U0 and `faults` side by side and hands both outputs of each tick to `f`.
fn lockstep(
    scenario: &str,
    seed: u64,
    faults: &[sim_core::FaultSpec],
    ticks: u64,
    mut f: impl FnMut(&sim_core::Outputs, &sim_core::Outputs),
) {
    let mut healthy = Player::new(Params::joy_bls(), seed, Some(scenario), &[]);
    let mut faulty = Player::new(Params::joy_bls(), seed, Some(scenario), faults);
    for _ in 0..ticks {
        let h = healthy.step().clone();
        f(&h, faulty.step());
    }
}

/// Index of the truth/measured column a float name belongs to, if any.
fn column(name: &str, prefix: &str) -> Option<usize> {
    name.strip_prefix(prefix)?.strip_suffix(']')?.parse().ok()
}

#[test]
fn plant_faults_change_the_true_signals_in_s4() {
    let names = ["M_gn", "M_gp", "v_n", "I0", "I1", "I2"];
    for (u, kind) in
        [(1, FaultKind::SupplyDrop), (2, FaultKind::LowerGutterDust), (3, FaultKind::MaterialOverload)]
    {
        let mut truth_differs = [0u64; 6];
        let mut first_difference_s = f64::INFINITY;
        // Means over the idle stretch (5–8 s) and the full-load stretch (17–22 s): [healthy, faulty].
        let (mut idle_mgn, mut full_mgn, mut full_speed, mut full_i) =
            ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        lockstep("S4", 1, &[fault(kind)], 40 * TICKS_PER_S, |h, f| {
            let t = h.t_ns as f64 * 1e-9;
            for c in 0..6 {
                if h.truth[c].to_bits() != f.truth[c].to_bits() {
                    truth_differs[c] += 1;
                    first_difference_s = first_difference_s.min(t);
                }
            }
            for (i, o) in [h, f].into_iter().enumerate() {
                if (5.0..8.0).contains(&t) {
                    idle_mgn[i] += o.m_gn_nm / 3000.0;
                }
                if (17.0..22.0).contains(&t) {
                    full_mgn[i] += o.m_gn_nm / 5000.0;
                    full_speed[i] += o.motor_speed_rad_s[0] / 5000.0;
                    full_i[i] += o.current_a[0] / 5000.0;
                }
            }
        });
        println!(
            "S4 U{u}: ticks with a differing truth column {truth_differs:?} (first at {first_difference_s:.3} s); \
             idle M_gn {:.0} → {:.0} N·m; full load M_gn {:.0} → {:.0} N·m, ω_m {:.3} → {:.3} rad/s, I0 {:.1} → {:.1} A",
            idle_mgn[0],
            idle_mgn[1],
            full_mgn[0],
            full_mgn[1],
            full_speed[0],
            full_speed[1],
            full_i[0],
            full_i[1]
        );
        for (c, n) in truth_differs.iter().enumerate() {
            assert!(*n > 1000, "U{u}: truth column {} differs in only {n} ticks", names[c]);
        }
        match kind {
            // Less voltage: more slip at the same load, more current.
            FaultKind::SupplyDrop => {
                assert!(full_speed[1] < full_speed[0] && full_i[1] > full_i[0]);
                assert!(first_difference_s < ON_S + 0.0015);
            }
            // More friction on the return tendon: more torque from the start.
            FaultKind::LowerGutterDust => {
                assert!(idle_mgn[1] > 1.2 * idle_mgn[0] && full_mgn[1] > full_mgn[0]);
                assert!(first_difference_s < ON_S + 0.0015);
            }
            // More material: no effect while empty (k_z = 0 until 8 s), more torque when loaded.
            FaultKind::MaterialOverload => {
                assert!(first_difference_s > 8.0, "U3 acted while empty, at {first_difference_s} s");
                assert_eq!(idle_mgn[1].to_bits(), idle_mgn[0].to_bits());
                assert!(full_mgn[1] > 1.1 * full_mgn[0]);
            }
            _ => unreachable!(),
        }
    }
}

#[test]
fn material_overload_without_material_equals_healthy_exactly() {
    let u3_bit = 1 << FaultKind::MaterialOverload.index();
    for scenario in ["S1", "S2"] {
        let mut ticks = 0;
        lockstep(scenario, 9, &[fault(FaultKind::MaterialOverload)], 40 * TICKS_PER_S, |h, f| {
            let diff = differing_floats(h, f);
            assert!(diff.is_empty(), "{scenario} U3 at tick {}: {diff:?} differ from U0", h.tick);
            assert_eq!(discrete(h, true), discrete(f, true));
            // Only the label differs: U3 is active (also at k_z = 0), U0 has none.
            assert_eq!((h.fault_mask, f.fault_mask), (0, u3_bit));
            ticks += 1;
        });
        println!("{scenario}: U3 and U0 bit-identical in all {ticks} ticks but the fault label");
    }
}

#[test]
fn transducer_faults_change_only_their_own_measured_channel() {
    // U4 → M_gp (column 1), U5 → M_gn (column 0), U6 → v_n (column 2).
    for (u, kind, own) in
        [(4, FaultKind::MgpTransducer, 1), (5, FaultKind::MgnTransducer, 0), (6, FaultKind::VnTransducer, 2)]
    {
        let ticks = 10 * TICKS_PER_S;
        let mut own_differs = 0u64;
        let (mut healthy_sq, mut faulty_sq) = (0.0, 0.0);
        lockstep("S8", 3, &[fault(kind)], ticks, |h, f| {
            for name in differing_floats(h, f) {
                assert_eq!(
                    column(&name, "measured["),
                    Some(own),
                    "U{u} at tick {}: `{name}` differs",
                    h.tick
                );
                own_differs += 1;
            }
            assert_eq!(discrete(h, true), discrete(f, true));
            // The noise each run adds to the same true value.
            healthy_sq += (h.measured[own] - h.truth[own]).powi(2);
            faulty_sq += (f.measured[own] - f.truth[own]).powi(2);
        });
        let sigma_ratio = (faulty_sq / healthy_sq).sqrt();
        println!(
            "U{u}: own measured column differs in {own_differs} of {ticks} ticks; noise σ ratio {sigma_ratio:.1} (magnitude 50)"
        );
        assert!(own_differs > ticks * 9 / 10);
        // σ × 50, a little less where the range clamps the wider noise.
        assert!((35.0..55.0).contains(&sigma_ratio), "σ ratio {sigma_ratio}");
    }
}

#[test]
fn transducer_faults_do_nothing_with_noise_off() {
    let mut p = Params::joy_bls();
    p.transducers.noise_enabled = false;
    let faults =
        [fault(FaultKind::MgpTransducer), fault(FaultKind::MgnTransducer), fault(FaultKind::VnTransducer)];
    let mut healthy = Player::new(p.clone(), 3, Some("S8"), &[]);
    let mut faulty = Player::new(p, 3, Some("S8"), &faults);
    for _ in 0..3 * TICKS_PER_S {
        let h = healthy.step().clone();
        let f = faulty.step();
        assert!(differing_floats(&h, f).is_empty(), "tick {}", h.tick);
        assert!(h.measured.iter().zip(&h.truth).all(|(m, t)| m.to_bits() == t.to_bits()), "noise off: y = x");
        assert_eq!(discrete(&h, true), discrete(f, true));
    }
}
