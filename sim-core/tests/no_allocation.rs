//! `Simulation::step` allocates nothing: a counting global allocator watches 2 s of a loaded,
//! faulted run with commands, sampling and switchgear at work.

use sim_core::{Command, FaultKind, FaultSpec, Inputs, Params, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    // Per thread: the test harness's own threads may allocate meanwhile.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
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
    let before = allocations();
    sim.step(&Inputs { commands: &start });
    let mut top_speed = 0.0f64;
    for k in 0..2000 {
        let stop = [Command::Stop];
        let cmds: &[Command] = if k == 1500 { &stop } else { &[] };
        let o = sim.step(&Inputs { commands: cmds });
        top_speed = top_speed.max(o.v_n_m_s);
    }
    let after = allocations();
    assert_eq!(after - before, 0, "step allocated {} times", after - before);
    assert!(top_speed > 1.0, "the conveyor ran ({top_speed} m/s)");
}
