//! Proof that the core does not allocate: a global allocator that forwards to the system allocator
//! and counts every call made by a thread while that thread has a counting window open.
//!
//! The host process allocates freely for its own bookkeeping (file bytes, the arena `Vec`, report
//! strings); the simulated firmware opens a window with [`count`] around the core's read, plan and
//! solve, and the window's [`AllocStats`] must come back all zero.
//!
//! The window is per thread (a thread-local flag), so allocations made at the same time by other
//! threads (the test harness, the main thread waiting in `join`) are not attributed to the core.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Calls to the allocator seen inside a window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AllocStats {
    /// `alloc` and `alloc_zeroed` calls.
    pub allocs: u64,
    /// `realloc` calls.
    pub reallocs: u64,
    /// `dealloc` calls.
    pub frees: u64,
    /// Bytes requested by `alloc`, `alloc_zeroed` and `realloc` (new sizes).
    pub bytes: u64,
}

impl AllocStats {
    /// No allocator call at all.
    pub fn is_zero(&self) -> bool {
        self.allocs == 0 && self.reallocs == 0 && self.frees == 0
    }
}

thread_local! {
    // `const` initialisers without destructors: reading or writing these never allocates and never
    // registers a TLS destructor, so they are safe to touch from inside the allocator.
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static STATS: Cell<AllocStats> = const {
        Cell::new(AllocStats { allocs: 0, reallocs: 0, frees: 0, bytes: 0 })
    };
}

/// Record one allocator call if this thread has a window open. `try_with` keeps this silent
/// (instead of panicking) during thread teardown, when the thread-locals may already be gone.
fn note(f: impl FnOnce(&mut AllocStats)) {
    let active = ACTIVE.try_with(Cell::get).unwrap_or(false);
    if active {
        let _ = STATS.try_with(|s| {
            let mut v = s.get();
            f(&mut v);
            s.set(v);
        });
    }
}

/// The system allocator with per-thread counting windows.
pub struct CountingAlloc;

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// `GlobalAlloc` contract, and returns `System`'s result unchanged; the only extra work is `note`,
// which touches two const-initialised, destructor-free thread-locals (no allocation, so no
// re-entrancy into this allocator) and cannot unwind (`try_with` returns an error instead of
// panicking). So the wrapper satisfies exactly the contract `System` satisfies.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(|s| {
            s.allocs += 1;
            s.bytes += layout.size() as u64;
        });
        // SAFETY: the caller's contract for `alloc` is passed on unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(|s| {
            s.allocs += 1;
            s.bytes += layout.size() as u64;
        });
        // SAFETY: as for `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note(|s| s.frees += 1);
        // SAFETY: `ptr` was returned by this allocator, i.e. by `System`, with this `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(|s| {
            s.reallocs += 1;
            s.bytes += new_size as u64;
        });
        // SAFETY: `ptr` came from `System` with `layout`; the caller guarantees `new_size` is valid.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Run `f` with a counting window open on this thread; return its result and what it allocated.
/// Windows do not nest (an inner window's stats would reset the outer one's).
pub fn count<R>(f: impl FnOnce() -> R) -> (R, AllocStats) {
    STATS.with(|s| s.set(AllocStats::default()));
    ACTIVE.with(|a| a.set(true));
    let r = f();
    ACTIVE.with(|a| a.set(false));
    (r, STATS.with(Cell::get))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_only_inside_the_window() {
        let outside = [1u8; 100];
        let (v, stats) = count(|| {
            let v = vec![0u64; 10];
            std::hint::black_box(&v);
            v.len()
        });
        assert_eq!(v, 10);
        assert_eq!(stats.allocs, 1);
        assert_eq!(stats.frees, 1);
        assert_eq!(stats.bytes, 80);
        let (_, none) = count(|| std::hint::black_box(outside.len() + 1));
        assert!(none.is_zero());
    }
}
