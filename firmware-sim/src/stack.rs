//! A stack of fixed size, and its high-water mark by painting.
//!
//! Method (the one firmware uses, e.g. a `.stack` filled with a pattern at reset):
//! 1. The work runs on its own thread created with `std::thread::Builder::stack_size(budget)`,
//!    so the budget is a hard limit: going past it hits the guard page below the stack and the
//!    process aborts with "thread has overflowed its stack" (the host's HardFault).
//! 2. At thread entry, one function with a local array of `P` bytes (the largest size in
//!    [`PAINT_SIZES`] that fits the budget minus [`MARGIN`]) fills that array with [`PATTERN`] and
//!    returns. Its frame lies directly below the thread's entry frame, so the pattern now covers the
//!    `P` bytes of stack the work will grow into.
//! 3. The work runs (the core's read, plan and solve), overwriting the pattern as deep as it goes.
//! 4. From the entry frame again, the painted range is scanned from its lowest address upward; the
//!    first byte that no longer holds the pattern is the deepest one written, and its distance to the
//!    top of the painted range is the high-water mark.
//!
//! Limits, stated honestly:
//! - It measures stack used *below the thread's entry frame*; what the thread start-up and the
//!   entry closure use above it (a few hundred bytes) is not included.
//! - Stack that was reserved but never written, or written with the pattern value itself at the
//!   deepest point, is not seen: the mark can be low by the size of the deepest frame's unwritten
//!   part (typically tens of bytes, at most one frame).
//! - Use beyond the painted range is reported as `saturated` (the mark is then a lower bound).
//! - A signal handler running on this stack during the work would be counted as work.
//! - Assumes the stack grows downward (x86-64, AArch64, ARM, RISC-V: every target std supports
//!   here).
//! - The scan reads stack memory that belongs to no live Rust object (the painting frame has
//!   returned). That is outside what the Rust memory model defines; it relies on the platform fact
//!   that a thread's stack stays mapped and readable while the thread runs, uses volatile byte reads
//!   (no assumption about the values), never writes, and reads only addresses that the painting
//!   frame itself occupied on this same thread. This is the whole of the crate's `unsafe` besides
//!   the allocator.

use std::hint::black_box;
use std::mem::MaybeUninit;

/// The paint byte.
pub const PATTERN: u8 = 0xA5;

/// Stack kept free of paint for the thread start-up, the entry frame and the painting frame.
pub const MARGIN: usize = 32 * 1024;

/// Smallest stack budget accepted (below this the margin would leave nothing to paint).
pub const MIN_STACK: usize = 64 * 1024;

/// Painted-window sizes (one monomorphised painting function each; the largest that fits is used).
pub const PAINT_SIZES: [usize; 12] = [
    16 << 10,
    32 << 10,
    64 << 10,
    128 << 10,
    256 << 10,
    512 << 10,
    1 << 20,
    2 << 20,
    4 << 20,
    8 << 20,
    16 << 20,
    32 << 20,
];

/// What the painted stack showed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StackUse {
    /// The budget the thread was created with (bytes).
    pub budget: usize,
    /// Bytes painted below the entry frame.
    pub painted: usize,
    /// Deepest byte written, measured from the top of the painted range (bytes).
    pub high_water: usize,
    /// The work wrote down to the bottom of the painted range (the mark is a lower bound).
    pub saturated: bool,
}

/// The painted window for a budget: the largest of [`PAINT_SIZES`] at most `budget - MARGIN`.
pub fn paint_size(budget: usize) -> usize {
    let room = budget.saturating_sub(MARGIN);
    PAINT_SIZES
        .iter()
        .copied()
        .filter(|&p| p <= room)
        .max()
        .unwrap_or(0)
}

/// Fill a local array of `P` bytes with the pattern; return its address range `[lo, lo + P)`.
#[inline(never)]
fn paint_frame<const P: usize>() -> (usize, usize) {
    let mut buf = MaybeUninit::<[u8; P]>::uninit();
    let base = buf.as_mut_ptr().cast::<u8>();
    for k in 0..P {
        // SAFETY: `base + k` for k < P lies inside `buf`, a live local of P bytes owned by this
        // frame; writing a `u8` through a pointer into a `MaybeUninit` needs no initialised value.
        // Volatile so the stores are not removed as dead (the array is never read as a value).
        unsafe { base.add(k).write_volatile(PATTERN) };
    }
    black_box(&mut buf);
    let lo = base as usize;
    (lo, lo + P)
}

fn paint(size: usize) -> (usize, usize) {
    match size {
        s if s == PAINT_SIZES[0] => paint_frame::<{ 16 << 10 }>(),
        s if s == PAINT_SIZES[1] => paint_frame::<{ 32 << 10 }>(),
        s if s == PAINT_SIZES[2] => paint_frame::<{ 64 << 10 }>(),
        s if s == PAINT_SIZES[3] => paint_frame::<{ 128 << 10 }>(),
        s if s == PAINT_SIZES[4] => paint_frame::<{ 256 << 10 }>(),
        s if s == PAINT_SIZES[5] => paint_frame::<{ 512 << 10 }>(),
        s if s == PAINT_SIZES[6] => paint_frame::<{ 1 << 20 }>(),
        s if s == PAINT_SIZES[7] => paint_frame::<{ 2 << 20 }>(),
        s if s == PAINT_SIZES[8] => paint_frame::<{ 4 << 20 }>(),
        s if s == PAINT_SIZES[9] => paint_frame::<{ 8 << 20 }>(),
        s if s == PAINT_SIZES[10] => paint_frame::<{ 16 << 20 }>(),
        s if s == PAINT_SIZES[11] => paint_frame::<{ 32 << 20 }>(),
        _ => (0, 0),
    }
}

/// Distance from `hi` of the lowest byte in `[lo, hi)` that no longer holds the pattern.
#[inline(never)]
fn scan(lo: usize, hi: usize) -> usize {
    for addr in lo..hi {
        // SAFETY: see the module documentation: `[lo, hi)` is the range the painting frame
        // occupied on this thread's stack, below the current frame; it stays mapped for the
        // thread's lifetime and any byte is a valid `u8`. Read only, volatile, one byte at a time.
        let b = unsafe { (addr as *const u8).read_volatile() };
        if b != PATTERN {
            return hi - addr;
        }
    }
    0
}

/// Run `work` on a new thread with a stack of `budget` bytes, painted as described above; return
/// its result and the stack's high-water mark. `Err` if the thread could not be created.
pub fn run_measured<'env, R, F>(budget: usize, work: F) -> std::io::Result<(R, StackUse)>
where
    R: Send,
    F: FnOnce() -> R + Send + 'env,
{
    let painted = paint_size(budget);
    std::thread::scope(|scope| {
        let handle = std::thread::Builder::new()
            .name("firmware-solve".into())
            .stack_size(budget)
            .spawn_scoped(scope, move || {
                let (lo, hi) = paint(painted);
                let r = work();
                let high_water = if hi > lo { scan(lo, hi) } else { 0 };
                let usage = StackUse {
                    budget,
                    painted: hi - lo,
                    high_water,
                    saturated: hi > lo && high_water == hi - lo,
                };
                (r, usage)
            })?;
        handle
            .join()
            .map_err(|_| std::io::Error::other("the simulated firmware thread panicked"))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[inline(never)]
    fn use_stack(depth: usize) -> u64 {
        let mut a = [0u64; 128]; // 1 KiB per level
        for (k, x) in a.iter_mut().enumerate() {
            *x = (k + depth) as u64;
        }
        black_box(&mut a);
        if depth == 0 {
            a[3]
        } else {
            use_stack(depth - 1).wrapping_add(a[5])
        }
    }

    #[test]
    fn deeper_work_shows_a_higher_mark() {
        let (_, shallow) = run_measured(1 << 20, || use_stack(4)).unwrap();
        let (_, deep) = run_measured(1 << 20, || use_stack(64)).unwrap();
        assert_eq!(shallow.painted, 512 << 10);
        assert!(shallow.high_water >= 4 * 1024, "{shallow:?}");
        assert!(deep.high_water >= 64 * 1024, "{deep:?}");
        assert!(deep.high_water > shallow.high_water);
        assert!(!deep.saturated);
    }
}
