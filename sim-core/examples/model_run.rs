//! Times whole scenario runs of the model alone and prints a hash of every output row, so that
//! two builds can be compared for speed (alternately, in the same minutes) and for bit identity.
//!
//! `cargo run --release -p sim-core --example model_run -- S8 U0 9 [config.toml]` prints the
//! FNV-1a hash of the bits of every row's outputs of a 40 s run of S8 and the median wall and CPU
//! time of 9 more runs that format nothing; a repeat of 0 prints the hash alone.

use sim_core::outputs::Outputs;
use sim_core::{Command, Inputs, Params, Scenario, Simulation};
use std::time::Instant;

/// FNV-1a over 64-bit words.
struct Fnv(u64);

impl Fnv {
    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.word(x.to_bits());
    }
}

/// The bits of one row: every physical and measured value, the fault mask and the trips.
fn hash_row(h: &mut Fnv, o: &Outputs) {
    for x in [o.k_z, o.v_n_m_s, o.m_gn_nm, o.m_gp_nm, o.spring_force_max_n, o.spring_force_min_n] {
        h.f(x);
    }
    for d in 0..3 {
        h.f(o.motor_torque_nm[d]);
        h.f(o.current_a[d]);
        h.f(o.motor_speed_rad_s[d]);
        h.f(o.thermal_fraction[d]);
        h.word(u64::from(o.contactor_closed[d]));
        h.word(o.trips[d].map_or(0, |t| t.tick + 1));
    }
    for x in o.measured.iter().chain(o.truth.iter()) {
        h.f(*x);
    }
    h.word(u64::from(o.fault_mask));
    h.word(u64::from(o.numerical_fault));
}

/// CPU time this thread has run (s), from the scheduler's own count (Linux): on a loaded machine
/// the wall time also counts the time other processes held the core.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|ns| ns.parse::<f64>().ok()))
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// One 40 s run; returns (wall seconds, CPU seconds, hash), the hash only when `hashing` (a timed
/// run hashes nothing, as `scraper-sim bench` formats nothing). tools/model-pair/run_s8.rs
/// builds this file into its library too, against other commits' sim-core.
pub(crate) fn run(
    params: &Params,
    scenario: Scenario,
    faults: &str,
    seed: u64,
    hashing: bool,
) -> (f64, f64, u64) {
    run_split(params, scenario, faults, seed, hashing, &mut [])
}

/// [`run`], with the wall time of each simulated second s in `seconds[s]` (as many as it holds):
/// where in a scenario the time goes (`scripts/model-pair.sh --phases`).
pub(crate) fn run_split(
    params: &Params,
    scenario: Scenario,
    faults: &str,
    seed: u64,
    hashing: bool,
    seconds: &mut [f64],
) -> (f64, f64, u64) {
    let mut sim = Simulation::new(params.clone(), seed);
    let mut timeline = scenario.timeline(sim.tick_ns());
    for f in sim_core::fault::parse_fault_arg(faults).unwrap_or_else(|e| refuse(e)) {
        timeline.push(sim_core::scenario::TimedCommand { tick: 0, command: Command::InjectFault(f) });
    }
    timeline.sort_by_key(|c| c.tick);
    let mut hash = Fnv(0xcbf2_9ce4_8422_2325);
    let mut next = 0;
    let mut batch: Vec<Command> = Vec::with_capacity(timeline.len());
    let t = Instant::now();
    let cpu = thread_cpu_s();
    let mut second_start = t;
    for k in 0..40_000 {
        let second = (k / 1000) as usize;
        if k % 1000 == 0 && second > 0 && second <= seconds.len() {
            let now = Instant::now();
            seconds[second - 1] = (now - second_start).as_secs_f64();
            second_start = now;
        }
        batch.clear();
        while next < timeline.len() && timeline[next].tick == k {
            batch.push(timeline[next].command);
            next += 1;
        }
        let o = sim.step(&Inputs { commands: &batch });
        if hashing {
            hash_row(&mut hash, o);
        } else {
            std::hint::black_box(o.v_n_m_s);
        }
    }
    if let Some(last) = seconds.get_mut(39) {
        *last = second_start.elapsed().as_secs_f64();
    }
    (t.elapsed().as_secs_f64(), thread_cpu_s() - cpu, hash.0)
}

/// A bad argument: one line and exit 2, as the CLIs do.
fn refuse(what: impl std::fmt::Display) -> ! {
    eprintln!("model_run: {what} (usage: model_run [SCENARIO] [FAULTS] [REPEAT] [CONFIG.toml])");
    std::process::exit(2)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario: Scenario = args.get(1).map_or("S8", String::as_str).parse().unwrap_or_else(|e| refuse(e));
    let faults = args.get(2).map_or("U0", String::as_str);
    let repeat: usize = args
        .get(3)
        .map_or(Ok(1), |s| s.parse())
        .unwrap_or_else(|_| refuse(format!("repeat `{}`: a whole number", args[3])));
    let params = match args.get(4) {
        Some(path) => {
            sim_core::params::load_params(std::path::Path::new(path), &[]).unwrap_or_else(|e| refuse(e))
        }
        None => Params::joy_bls(),
    };
    let (mut wall, mut cpu) = (Vec::new(), Vec::new());
    let (_, _, hash) = run(&params, scenario, faults, 1, true);
    for _ in 0..repeat {
        let (w, c, _) = run(&params, scenario, faults, 1, false);
        wall.push(w);
        cpu.push(c);
    }
    if repeat == 0 {
        println!("{scenario} {faults} hash {hash:016x}");
        return;
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2] * 1e3
    };
    let n = wall.len();
    println!(
        "{scenario} {faults} median of {n}: wall {:.2} ms, cpu {:.2} ms; hash {hash:016x}",
        median(wall),
        median(cpu)
    );
}
