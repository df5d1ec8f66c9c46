//! After construction, recording into the histograms, running the ticker and polling
//! the shutdown flag allocate nothing: a counting global allocator proves it.

use crane_tick::{Shutdown, Ticker, TimingStats, monotonic_ns};

#[global_allocator]
static GLOBAL: crane_alloc_count::Counting = crane_alloc_count::Counting;

/// Allocations made by this thread (tests run on parallel threads).
fn allocations() -> u64 {
    crane_alloc_count::this_thread()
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
