//! A counting global allocator that counts only on the node's loop thread: the node calls
//! [`edge`] (its `on_loop_edge` hook) when the thread starts and stops, and allocations made
//! in between are counted. Shared by `bus/tests/loop_allocations.rs` and the end-to-end tests'
//! `tests/node_record.rs` (included by path into both test crates; in `tests/e2e.rs` it is the
//! allocator of the whole binary, and counts only on the thread `node_record`'s node arms).

use bus::client::{Bus, Subscription};
use bus::node::LoopEdge;
use bus::wire::Sample;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}
static LOOP_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.try_with(Cell::get).unwrap_or(false) {
            LOOP_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The node's `on_loop_edge` hook: arms the counter on the loop thread.
pub fn edge(e: LoopEdge) {
    let _ = ARMED.try_with(|a| a.set(e == LoopEdge::Start));
}

/// Allocations counted on the loop thread so far.
pub fn loop_allocations() -> u64 {
    LOOP_ALLOCATIONS.load(Ordering::Relaxed)
}

/// Waits for the node of `instance` and subscribes to its samples (the node may still be
/// creating its services).
pub fn open_when_up(instance: &str) -> (Bus, Subscription<Sample>) {
    loop {
        if let Ok(bus) = Bus::open(instance)
            && bus.ticks().is_ok()
            && let Ok(s) = bus.samples(8192)
        {
            return (bus, s);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
