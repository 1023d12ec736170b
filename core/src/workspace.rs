//! Caller-provided memory: a size requirement type ([`Req`], composable like dyn-stack's `StackReq`)
//! and a bump arena ([`Arena`]) that carves typed slices out of one borrowed `f64` buffer: `f64`
//! slices from its front, `u32` index slices from its back, so the two kinds share every byte and a
//! phase that needs many indices can use what another phase used for values. No `unsafe`: the buffer
//! is viewed as 4-byte words with `bytemuck`'s checked casts, and slices are split off with
//! `split_at_mut`.
//!
//! Every routine that needs memory has a companion `*_req` function that states exactly how much;
//! the [`crate::plan::Plan`] adds them up, and asking an arena for more than it holds is a typed
//! error ([`crate::error::Buffer::F64`] / [`crate::error::Buffer::Index`]: the kind that did not
//! fit), never a panic.

use crate::error::{Buffer, GraphError};

/// Bytes of one f64 element.
pub const F64_BYTES: usize = core::mem::size_of::<f64>();
/// Bytes of one index element.
pub const INDEX_BYTES: usize = core::mem::size_of::<u32>();
/// Index elements per f64 element of the arena's buffer.
const WORDS_PER_F64: usize = F64_BYTES / INDEX_BYTES;

/// A memory requirement: a count of f64 and of u32 elements, held at the same time. Both kinds
/// come from one buffer, so what matters is [`Req::bytes`]; the counts say what the bytes are.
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
    /// One or the other (memory reused between phases): the one with more bytes (the first of
    /// equals), since both kinds share the arena's one buffer.
    /// What `self` holds beyond `other`, per kind (saturating at zero).
    pub const fn minus(self, other: Req) -> Req {
        Req {
            f64s: self.f64s.saturating_sub(other.f64s),
            idx: self.idx.saturating_sub(other.idx),
        }
    }

    pub const fn or(self, other: Req) -> Req {
        if other.bytes() > self.bytes() {
            other
        } else {
            self
        }
    }
    /// Total bytes.
    pub const fn bytes(self) -> usize {
        self.f64s
            .saturating_mul(F64_BYTES)
            .saturating_add(self.idx.saturating_mul(INDEX_BYTES))
    }
    /// Length of an `f64` buffer that holds this requirement (what to give [`Arena::new`]).
    pub const fn buffer_len(self) -> usize {
        self.bytes().div_ceil(F64_BYTES)
    }
}

/// Out of workspace memory: which kind of element did not fit, how many were asked and how many
/// of that kind the free part of the buffer still held.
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

/// A bump arena over one borrowed buffer. Slices handed out live as long as the buffer (`'a`).
///
/// Scratch that is needed only for a phase comes from [`Arena::scope`], whose memory returns to the
/// parent when the scope is dropped; the high-water mark includes it.
pub struct Arena<'a> {
    /// The free part, as 4-byte words: f64s are cut from its front, indices from its back. The
    /// front starts 8-byte aligned (it begins as an `f64` buffer) and only ever moves by whole
    /// f64s, so every f64 slice cut from it is aligned.
    free: &'a mut [u32],
    /// Elements handed out by this arena (not its scopes).
    used: Req,
    /// Elements in use before this arena's buffer starts (for nested scopes).
    base: Req,
    /// Highest `base + used` ever seen (in bytes), including scopes.
    peak: Req,
}

impl<'a> Arena<'a> {
    /// An arena over one caller buffer (size it with [`Req::buffer_len`] of the plan).
    pub fn new(buf: &'a mut [f64]) -> Self {
        Arena {
            free: bytemuck::cast_slice_mut(buf),
            used: Req::EMPTY,
            base: Req::EMPTY,
            peak: Req::EMPTY,
        }
    }

    /// Bytes still free.
    pub fn available_bytes(&self) -> usize {
        self.free.len() * INDEX_BYTES
    }

    /// Elements in use now, counting from the outermost arena.
    pub fn in_use(&self) -> Req {
        self.base.and(self.used)
    }

    /// Highest use ever seen (in bytes), counting from the outermost arena and including dropped
    /// scopes.
    pub fn high_water(&self) -> Req {
        self.peak
    }

    fn bump_peak(&mut self) {
        self.peak = self.peak.or(self.base.and(self.used));
    }

    /// `n` f64s set to zero, from the front of the free part.
    pub fn f64s(&mut self, n: usize) -> Result<&'a mut [f64], OutOfMemory> {
        let short = OutOfMemory {
            buffer: Buffer::F64,
            requested: n,
            available: self.free.len() / WORDS_PER_F64,
        };
        let words = n.checked_mul(WORDS_PER_F64).ok_or(short)?;
        if words > self.free.len() {
            return Err(short);
        }
        let buf = core::mem::take(&mut self.free);
        let (head, tail) = buf.split_at_mut(words);
        // Cannot fail (the front is 8-byte aligned and `head` a whole number of f64s); if it did,
        // those words would only be lost to this arena, and it is reported as a shortage.
        let head: &'a mut [f64] = match bytemuck::try_cast_slice_mut(head) {
            Ok(h) => h,
            Err(_) => {
                self.free = tail;
                return Err(short);
            }
        };
        self.free = tail;
        self.used.f64s += n;
        self.bump_peak();
        head.fill(0.0);
        Ok(head)
    }

    /// `n` indices set to zero, from the back of the free part.
    pub fn idx(&mut self, n: usize) -> Result<&'a mut [u32], OutOfMemory> {
        if n > self.free.len() {
            return Err(OutOfMemory {
                buffer: Buffer::Index,
                requested: n,
                available: self.free.len(),
            });
        }
        let buf = core::mem::take(&mut self.free);
        let at = buf.len() - n;
        let (rest, tail) = buf.split_at_mut(at);
        self.free = rest;
        self.used.idx += n;
        self.bump_peak();
        tail.fill(0);
        Ok(tail)
    }

    /// Check that `req` fits before starting work that would fail half-way.
    pub fn check(&self, req: Req) -> Result<(), OutOfMemory> {
        if req.bytes() <= self.available_bytes() {
            return Ok(());
        }
        // Report the f64 part if it alone does not fit, else the indices beside it.
        let words = req.f64s.saturating_mul(WORDS_PER_F64);
        Err(if words > self.free.len() {
            OutOfMemory {
                buffer: Buffer::F64,
                requested: req.f64s,
                available: self.free.len() / WORDS_PER_F64,
            }
        } else {
            OutOfMemory {
                buffer: Buffer::Index,
                requested: req.idx,
                available: self.free.len() - words,
            }
        })
    }

    /// A child arena over the free memory; what it hands out is returned when it is dropped, and
    /// [`Arena::absorb`] folds its high-water mark back into this one.
    pub fn scope(&mut self) -> Arena<'_> {
        Arena {
            free: &mut *self.free,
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
