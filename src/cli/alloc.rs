//! A counting global allocator, so that `rescue-sim bench` can report peak heap use.
//!
//! Counting is off until [`enable`] is called (only `bench` does): every other command, batch
//! threads included, pays one relaxed load of a flag that is never written, not two contended
//! atomic read-modify-writes per allocation.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicIsize, AtomicUsize, Ordering};

/// The system allocator, counting live and peak bytes once [`enable`]d.
pub struct Counting;

static ENABLED: AtomicBool = AtomicBool::new(false);
// Signed: a block allocated before counting began may be freed after, taking LIVE below its
// starting value; peaks are measured from the live bytes at `reset_peak`, so that is harmless.
static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);
static BASE: AtomicIsize = AtomicIsize::new(0);
/// Allocations (calls, not bytes) since counting began.
static CALLS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded to the system allocator with the caller's layout.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() && ENABLED.load(Ordering::Relaxed) {
            CALLS.fetch_add(1, Ordering::Relaxed);

            let size = layout.size() as isize;
            let now = LIVE.fetch_add(size, Ordering::Relaxed) + size;
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) };
        if ENABLED.load(Ordering::Relaxed) {
            LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        }
    }
}

/// Turns counting on for the rest of the process (`bench` calls it first).
pub fn enable() {
    ENABLED.store(true, Ordering::Relaxed);
}

/// Stops counting (a benchmark of parallel throughput: the shared counters would make the
/// threads contend on every allocation).
pub fn disable() {
    ENABLED.store(false, Ordering::Relaxed);
}

/// Starts a new peak measurement. Returns the baseline to subtract from [`peak`], which is 0:
/// `peak` already counts from the moment of this call.
pub fn reset_peak() -> usize {
    let now = LIVE.load(Ordering::Relaxed);
    BASE.store(now, Ordering::Relaxed);
    PEAK.store(now, Ordering::Relaxed);
    0
}

/// Peak heap bytes above the live bytes at the last [`reset_peak`] (0 while counting is off).
pub fn peak() -> usize {
    (PEAK.load(Ordering::Relaxed) - BASE.load(Ordering::Relaxed)).max(0) as usize
}

/// Allocations made (calls to `alloc`, every thread) since counting was enabled.
pub fn calls() -> usize {
    CALLS.load(Ordering::Relaxed)
}
