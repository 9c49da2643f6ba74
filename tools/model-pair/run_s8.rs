//! One build of sim-core behind a C function: the 40 s S8 run of `model_run` (healthy, seed 1),
//! optionally hashing every output row. `scripts/model-pair.sh` compiles this file once per
//! commit into a shared library, and `pair.py` loads several of them into one process and times
//! them in turn: the host's speed, which wanders from second to second on a shared VM, is then
//! the same for each build's runs.
//!
//! The run itself is `model_run`'s (this tree's sim-core/examples/model_run.rs, built against
//! the commit's sim-core), so the hash is the one `model_run -- S8 U0 0` prints.

#[allow(dead_code)] // its `main` and argument handling
#[path = "../../sim-core/examples/model_run.rs"]
mod model_run;

/// The 40 s S8 run; returns the row hash when `hashing`, else the FNV offset basis.
#[unsafe(no_mangle)]
pub extern "C" fn run_s8(hashing: bool) -> u64 {
    let scenario = "S8".parse().expect("S8 is a scenario");
    model_run::run(&sim_core::Params::joy_bls(), scenario, "U0", 1, hashing).2
}

/// The same run, unhashed, with the wall time (s) of each of its 40 simulated seconds written to
/// `out[0..40]`.
///
/// # Safety
/// `out` points to 40 writable f64.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn run_s8_seconds(out: *mut f64) {
    let scenario = "S8".parse().expect("S8 is a scenario");
    // SAFETY: the caller gives 40 writable f64.
    let seconds = unsafe { std::slice::from_raw_parts_mut(out, 40) };
    model_run::run_split(&sim_core::Params::joy_bls(), scenario, "U0", 1, false, seconds);
}
