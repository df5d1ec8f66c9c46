//! A counting global allocator for the tests that prove a path allocates nothing.
//!
//! A test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: crane_alloc_count::Counting = crane_alloc_count::Counting;
//! ```
//!
//! and reads [`total`] (every thread of the process) or [`this_thread`] (the calling
//! thread only, for tests that run on parallel threads). It forwards every call to the
//! system allocator unchanged and only counts allocations and reallocations.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

static TOTAL: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static THIS_THREAD: Cell<u64> = const { Cell::new(0) };
}

/// The counting allocator.
pub struct Counting;

fn count_one() {
    TOTAL.fetch_add(1, Ordering::SeqCst);
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = THIS_THREAD.try_with(|n| n.set(n.get() + 1));
}

/// Allocations so far by every thread of the process.
pub fn total() -> u64 {
    TOTAL.load(Ordering::SeqCst)
}

/// Allocations so far by the calling thread.
pub fn this_thread() -> u64 {
    THIS_THREAD.with(Cell::get)
}

// The one unsafe impl of the tests: a `GlobalAlloc` impl is unsafe by definition.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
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
        // SAFETY: every allocation comes from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        // SAFETY: as `dealloc`, and `new_size` is the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
