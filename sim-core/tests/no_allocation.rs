//! `Simulation::step` allocates nothing: a counting global allocator watches 2 s of a loaded,
//! faulted run with commands, sampling and switchgear at work.

use sim_core::{Command, FaultKind, FaultSpec, Inputs, Params, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_does_not_allocate() {
    let mut sim = Simulation::new(Params::joy_bls(), 5);
    let start = [
        Command::Start { order: None },
        Command::SetLoad { target: 1.0, ramp_ns: 2_000_000_000 },
        Command::InjectFault(FaultSpec::new(FaultKind::VnTransducer, 500_000_000)),
        Command::InjectFault(FaultSpec::new(FaultKind::LowerGutterDust, 1_000_000_000)),
    ];
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    sim.step(&Inputs { commands: &start });
    let mut top_speed = 0.0f64;
    for k in 0..2000 {
        let stop = [Command::Stop];
        let cmds: &[Command] = if k == 1500 { &stop } else { &[] };
        let o = sim.step(&Inputs { commands: cmds });
        top_speed = top_speed.max(o.v_n_m_s);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
    assert!(top_speed > 1.0, "the conveyor ran ({top_speed} m/s)");
}
