//! The no_std link check (see README.md): an x86_64 Linux program that links `sesync-core` with only
//! `core`. If anything in the core's dependency tree links `std`, this crate fails to build with a
//! duplicate `panic_impl` lang item (std's panic handler next to ours); if anything needs `alloc`, it
//! fails with "no global memory allocator found".
//!
//! There is no `std`, but the C runtime is used as any freestanding program on Linux would: crt1's
//! `_start` calls our `main`, and libc provides `memcpy`/`memset` (which `core` needs) and `write`.
#![no_std]
#![no_main]

mod exercise;

// Load every dependency of the core even if the core does not use it yet (see Cargo.toml).
extern crate bytemuck as _;
extern crate embedded_io as _;
extern crate heapless as _;
extern crate libm as _;
extern crate nalgebra as _;

use core::fmt::Write;

// libc without std: the C start files and libc are linked, so `main` below is the entry point.
#[link(name = "c")]
extern "C" {
    fn write(fd: i32, buf: *const u8, count: usize) -> isize;
    fn _exit(status: i32) -> !;
}

/// Called by the C runtime. Exit status: 0 on success, 10.. for a failed step, 101 on panic.
#[no_mangle]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    let mut out = Out::default();
    match exercise::run() {
        Ok(r) => {
            let _ = writeln!(
                out,
                "nostd-check: ok: n={} m={} components={} arena high water={} f64 + {} idx",
                r.n, r.m, r.components, r.high_water.0, r.high_water.1
            );
            out.flush();
            0
        }
        Err(f) => {
            let _ = writeln!(out, "nostd-check: FAILED: {f:?}");
            out.flush();
            f.code()
        }
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    let mut out = Out::default();
    let _ = writeln!(out, "nostd-check: panic: {info}");
    out.flush();
    // SAFETY: _exit takes no pointers and ends the process.
    unsafe { _exit(101) }
}

/// The prebuilt `core` of the host target has unwind tables that name this symbol; with
/// `panic = "abort"` it is never called. (If `std` were linked, its own definition would clash too.)
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

/// A line buffer written to stdout with libc's `write`.
struct Out {
    buf: [u8; 256],
    len: usize,
}

impl Default for Out {
    fn default() -> Self {
        Out {
            buf: [0; 256],
            len: 0,
        }
    }
}

impl Write for Out {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        let take = s.len().min(self.buf.len() - self.len);
        self.buf[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        Ok(())
    }
}

impl Out {
    fn flush(&mut self) {
        let mut done = 0;
        while done < self.len {
            let rest = &self.buf[done..self.len];
            // SAFETY: `rest` is valid for reads of `rest.len()` bytes for the duration of the call.
            let ret = unsafe { write(1, rest.as_ptr(), rest.len()) };
            if ret <= 0 {
                break;
            }
            done += ret as usize;
        }
        self.len = 0;
    }
}
