//! sesync-core on a Cortex-M7 (QEMU mps2-an500): runs the shared exercise (see
//! `../nostd-check/src/exercise.rs`), prints the result over semihosting and exits QEMU with
//! status 0 on success, 1 on a failed step or a panic (panic-semihosting with `exit`).
#![no_std]
#![no_main]

#[path = "../../nostd-check/src/exercise.rs"]
mod exercise;

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;

#[entry]
fn main() -> ! {
    match exercise::run() {
        Ok(r) => {
            hprintln!(
                "cortex-m7: ok: n={} m={} components={} arena high water={} f64 + {} idx; \
                 certified SE-Sync solve: cost {:e}, workspace {} bytes (= plan); \
                 usize is {} bits; stack high water {} bytes",
                r.n,
                r.m,
                r.components,
                r.high_water.0,
                r.high_water.1,
                r.cost,
                r.solve_bytes,
                usize::BITS,
                stack_high_water()
            );
            debug::exit(debug::EXIT_SUCCESS);
        }
        Err(f) => {
            hprintln!("cortex-m7: FAILED: {:?} (code {})", f, f.code());
            debug::exit(debug::EXIT_FAILURE);
        }
    }
    // Only reached if the debugger ignores the exit request.
    loop {
        cortex_m::asm::bkpt();
    }
}

/// Bytes of stack ever used: cortex-m-rt's `paint-stack` fills `[_stack_end, _stack_start)` with
/// `STACK_PAINT_VALUE` at reset, and the stack grows down from `_stack_start`.
fn stack_high_water() -> usize {
    extern "C" {
        static _stack_end: u32;
        static _stack_start: u32;
    }
    let bottom = core::ptr::addr_of!(_stack_end) as usize;
    let top = core::ptr::addr_of!(_stack_start) as usize;
    let mut p = bottom;
    while p < top {
        // SAFETY: [bottom, top) is the RAM that cortex-m-rt reserves for the stack; both ends are
        // word-aligned (asserted by its link.x), so every word in it is valid to read.
        let word = unsafe { core::ptr::read_volatile(p as *const u32) };
        if word != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        p += 4;
    }
    top - p
}
