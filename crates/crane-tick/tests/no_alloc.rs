//! After construction, recording into the histograms, running the ticker and polling
//! the shutdown flag allocate nothing: a counting global allocator proves it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use crane_tick::{Shutdown, Ticker, TimingStats, monotonic_ns};

thread_local! {
    /// Allocations made by this thread (tests run on parallel threads).
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

struct CountingAllocator;

fn count_one() {
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// The only unsafe in the crate's targets: a `GlobalAlloc` impl is unsafe by definition.
// It forwards every call to `System` unchanged and only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: forwarded with the caller's layout, as `GlobalAlloc::alloc` requires.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count_one();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` with `layout` (all allocations are).
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: as `dealloc`, and `new_size` is the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_counter_counts() {
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 100]);
    drop(v);
    assert_eq!(allocations() - before, 1);
}

#[test]
fn record_ns_allocates_nothing() {
    let mut stats = TimingStats::new();
    let before = allocations();
    for i in 0..100_000u64 {
        stats.lateness.record_ns(i.wrapping_mul(7_919));
        stats.compute.record_ns(i);
        // Out of range: clamped, never a resize.
        stats.latency.record_ns(u64::MAX - i);
    }
    let _ = std::hint::black_box(stats.lateness.count());
    assert_eq!(allocations() - before, 0);
    assert_eq!(stats.latency.count(), 100_000);
}

#[test]
fn ticker_loop_allocates_nothing() {
    let shutdown = Shutdown::manual();
    let mut stats = TimingStats::new();
    // 100 µs period, 30 ticks: a few milliseconds of sleeping, no spinning.
    let mut ticker = Ticker::starting_now(100_000);
    let before = allocations();
    let mut n = 0;
    while !shutdown.requested() {
        let tick = ticker.wait();
        stats.lateness.record_ns(tick.lateness_ns);
        stats
            .compute
            .record_ns(monotonic_ns().saturating_sub(tick.woke_ns));
        n += 1;
        if n == 30 {
            shutdown.request();
        }
    }
    let counted = allocations() - before;
    assert_eq!(counted, 0);
    assert_eq!(ticker.ticks(), 30);
    assert_eq!(stats.lateness.count(), 30);
}
