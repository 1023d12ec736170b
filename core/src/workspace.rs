//! Caller-provided memory: a size requirement type ([`Req`], composable like dyn-stack's `StackReq`)
//! and a bump arena ([`Arena`]) that carves typed slices out of two borrowed buffers, one of `f64`
//! and one of `u32` indices. No `unsafe`: slices are split off with `split_at_mut`.
//!
//! Every routine that needs memory has a companion `*_req` function that states exactly how much;
//! the [`crate::plan::Plan`] adds them up, and asking an arena for more than it holds is a typed
//! error ([`crate::error::Buffer::F64`] / [`crate::error::Buffer::Index`]), never a panic.

use crate::error::{Buffer, GraphError};

/// Bytes of one f64 element.
pub const F64_BYTES: usize = core::mem::size_of::<f64>();
/// Bytes of one index element.
pub const INDEX_BYTES: usize = core::mem::size_of::<u32>();

/// A memory requirement: a count of f64 and of u32 elements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Req {
    /// Number of f64 elements.
    pub f64s: usize,
    /// Number of u32 index elements.
    pub idx: usize,
}

impl Req {
    /// Nothing.
    pub const EMPTY: Req = Req { f64s: 0, idx: 0 };

    /// `n` f64 elements.
    pub const fn f64s(n: usize) -> Req {
        Req { f64s: n, idx: 0 }
    }
    /// `n` index elements.
    pub const fn idx(n: usize) -> Req {
        Req { f64s: 0, idx: n }
    }
    /// Both at once (held simultaneously). Saturates instead of overflowing.
    pub const fn and(self, other: Req) -> Req {
        Req {
            f64s: self.f64s.saturating_add(other.f64s),
            idx: self.idx.saturating_add(other.idx),
        }
    }
    /// One or the other (memory reused between phases).
    pub const fn or(self, other: Req) -> Req {
        Req {
            f64s: if self.f64s > other.f64s {
                self.f64s
            } else {
                other.f64s
            },
            idx: if self.idx > other.idx {
                self.idx
            } else {
                other.idx
            },
        }
    }
    /// Total bytes.
    pub const fn bytes(self) -> usize {
        self.f64s
            .saturating_mul(F64_BYTES)
            .saturating_add(self.idx.saturating_mul(INDEX_BYTES))
    }
}

/// Out of workspace memory: which buffer, how much was asked and how much was left.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct OutOfMemory {
    /// F64 or Index.
    pub buffer: Buffer,
    /// Elements requested by the failing call.
    pub requested: usize,
    /// Elements still free when it failed.
    pub available: usize,
}

impl From<OutOfMemory> for GraphError {
    fn from(e: OutOfMemory) -> Self {
        GraphError::Capacity {
            buffer: e.buffer,
            capacity: e.available,
        }
    }
}

/// A bump arena over borrowed buffers. Slices handed out live as long as the buffers (`'a`).
///
/// Scratch that is needed only for a phase comes from [`Arena::scope`], whose memory returns to the
/// parent when the scope is dropped; the high-water mark includes it.
pub struct Arena<'a> {
    f: &'a mut [f64],
    i: &'a mut [u32],
    /// Elements handed out by this arena (not its scopes).
    used: Req,
    /// Elements in use before this arena's buffers start (for nested scopes).
    base: Req,
    /// Highest `base + used` ever seen, including scopes.
    peak: Req,
}

impl<'a> Arena<'a> {
    /// An arena over two caller buffers.
    pub fn new(f: &'a mut [f64], i: &'a mut [u32]) -> Self {
        Arena {
            f,
            i,
            used: Req::EMPTY,
            base: Req::EMPTY,
            peak: Req::EMPTY,
        }
    }

    /// Elements still free.
    pub fn available(&self) -> Req {
        Req {
            f64s: self.f.len(),
            idx: self.i.len(),
        }
    }

    /// Elements in use now, counting from the outermost arena.
    pub fn in_use(&self) -> Req {
        self.base.and(self.used)
    }

    /// Highest use ever seen, counting from the outermost arena and including dropped scopes.
    pub fn high_water(&self) -> Req {
        self.peak
    }

    fn bump_peak(&mut self) {
        self.peak = self.peak.or(self.base.and(self.used));
    }

    /// `n` f64s set to zero.
    pub fn f64s(&mut self, n: usize) -> Result<&'a mut [f64], OutOfMemory> {
        if n > self.f.len() {
            return Err(OutOfMemory {
                buffer: Buffer::F64,
                requested: n,
                available: self.f.len(),
            });
        }
        let buf = core::mem::take(&mut self.f);
        let (head, tail) = buf.split_at_mut(n);
        self.f = tail;
        self.used.f64s += n;
        self.bump_peak();
        head.fill(0.0);
        Ok(head)
    }

    /// `n` indices set to zero.
    pub fn idx(&mut self, n: usize) -> Result<&'a mut [u32], OutOfMemory> {
        if n > self.i.len() {
            return Err(OutOfMemory {
                buffer: Buffer::Index,
                requested: n,
                available: self.i.len(),
            });
        }
        let buf = core::mem::take(&mut self.i);
        let (head, tail) = buf.split_at_mut(n);
        self.i = tail;
        self.used.idx += n;
        self.bump_peak();
        head.fill(0);
        Ok(head)
    }

    /// Check that `req` fits before starting work that would fail half-way.
    pub fn check(&self, req: Req) -> Result<(), OutOfMemory> {
        if req.f64s > self.f.len() {
            return Err(OutOfMemory {
                buffer: Buffer::F64,
                requested: req.f64s,
                available: self.f.len(),
            });
        }
        if req.idx > self.i.len() {
            return Err(OutOfMemory {
                buffer: Buffer::Index,
                requested: req.idx,
                available: self.i.len(),
            });
        }
        Ok(())
    }

    /// A child arena over the free memory; what it hands out is returned when it is dropped, and
    /// [`Arena::absorb`] folds its high-water mark back into this one.
    pub fn scope(&mut self) -> Arena<'_> {
        Arena {
            f: &mut *self.f,
            i: &mut *self.i,
            used: Req::EMPTY,
            base: self.base.and(self.used),
            peak: self.base.and(self.used),
        }
    }

    /// Record a finished scope's high-water mark (pass `scope.high_water()`).
    pub fn absorb(&mut self, scope_peak: Req) {
        self.peak = self.peak.or(scope_peak);
    }
}
