//! Determinism: the same params, seed and commands give bit-identical outputs and state; the seed
//! reaches only the transducer noise (docs/model.md §9, §11).

// Channels and drives are indexed in parallel arrays, as in the model.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;

const TICKS: u64 = 5 * TICKS_PER_S;

#[test]
fn same_seed_is_bit_identical() {
    let mut a = Player::scenario("S8", 42);
    let mut b = Player::scenario("S8", 42);
    for _ in 0..TICKS {
        let oa = a.step().clone();
        let ob = b.step();
        let diff = differing_floats(&oa, ob);
        assert!(diff.is_empty(), "tick {}: {diff:?} differ", oa.tick);
        assert_eq!(discrete(&oa, false), discrete(ob, false));
    }
    let (ca, cb) = (a.sim.state().checksum(), b.sim.state().checksum());
    println!("S8, 5 s, seed 42: state checksum {ca:#018x} in both runs");
    assert_eq!(ca, cb);
    assert_eq!(a.sim.state(), b.sim.state());
    // The run actually moved: a checksum of a plant at rest would prove little.
    assert!(a.sim.outputs().v_n_m_s > 1.0 && a.sim.outputs().k_z > 0.4);
}

#[test]
fn other_seed_changes_only_the_measured_columns() {
    let mut a = Player::scenario("S8", 42);
    let mut b = Player::scenario("S8", 43);
    let mut measured_differs = [0u64; 6];
    for _ in 0..TICKS {
        let oa = a.step().clone();
        let ob = b.step();
        for name in differing_floats(&oa, ob) {
            let c = name
                .strip_prefix("measured[")
                .and_then(|s| s.strip_suffix(']'))
                .and_then(|s| s.parse::<usize>().ok())
                .unwrap_or_else(|| panic!("tick {}: `{name}` differs between seeds", oa.tick));
            measured_differs[c] += 1;
        }
        assert_eq!(discrete(&oa, false), discrete(ob, false));
    }
    println!(
        "ticks of {TICKS} where each measured channel differs between seeds 42 and 43: {measured_differs:?}"
    );
    for (c, n) in measured_differs.iter().enumerate() {
        assert!(*n > TICKS / 2, "measured channel {c} differs in only {n} ticks");
    }
    let (xa, xb) = (a.sim.plant_state(), b.sim.plant_state());
    assert!(xa.iter().zip(xb).all(|(p, q)| p.to_bits() == q.to_bits()), "plant states differ");
    // The held samples are part of the checksum, so the checksums differ.
    assert_ne!(a.sim.state().checksum(), b.sim.state().checksum());
}

#[test]
fn snapshot_and_clone_continue_bit_identically() {
    let mut a = Player::scenario("S8", 5);
    a.run(2 * TICKS_PER_S, |_| {});
    let mut cloned = a.sim.clone();
    let mut restored = sim_core::Simulation::from_state(a.sim.params().clone(), 5, a.sim.state().clone());
    // No scenario command falls in (2 s, 3 s]: the three can be stepped without commands.
    for _ in 0..TICKS_PER_S {
        let oa = a.sim.step(&sim_core::Inputs::default()).clone();
        let oc = cloned.step(&sim_core::Inputs::default()).clone();
        let or = restored.step(&sim_core::Inputs::default());
        assert!(
            differing_floats(&oa, &oc).is_empty() && differing_floats(&oa, or).is_empty(),
            "tick {}",
            oa.tick
        );
        assert_eq!(discrete(&oa, false), discrete(or, false));
    }
    let c = a.sim.state().checksum();
    assert_eq!(c, cloned.state().checksum());
    assert_eq!(c, restored.state().checksum());
}
