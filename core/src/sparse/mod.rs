//! Preallocated sparse LDL^T (CSparse / QDLDL style): every routine takes its memory from an
//! [`crate::Arena`] sized by a `*_req` function, and never panics on numeric input.
//!
//! Pipeline: [`csc`] (borrowed CSC, pattern validation) -> [`amd`] (fill-reducing order) ->
//! [`etree`] (elimination tree, column counts) -> [`symbolic`] (permuted pattern, L's columns;
//! made in stages: slots, tree, rows) ->
//! [`numeric`] (LDL^T storage; up-looking kernel) and [`supernodal`] (the factorization) -> [`solve`] (multi-RHS triangular solves, row-major).

pub mod amd;
pub mod csc;
pub mod etree;
mod lrows;
pub mod numeric;
mod permute;
pub mod solve;
mod staged;
pub mod supernodal;
pub mod symbolic;
mod work;

pub use csc::{CscMut, CscRef};
pub use numeric::{LPositions, NumericCholesky};
pub use solve::{permute_rows, solve_req, unpermute_rows};
pub use symbolic::{Kept, LRows, Ordering, SymbolicCholesky, SymbolicSlots, SymbolicTree};

use crate::error::Buffer;
use crate::workspace::{Arena, OutOfMemory};

/// Marks "no node" in u32 index arrays (tree roots, empty lists).
pub const NONE: u32 = u32::MAX;

/// Largest supported dimension: node ids and list markers must fit in a u32 with room to spare.
pub const MAX_DIM: usize = (u32::MAX / 2 - 2) as usize;

/// What went wrong in a sparse routine; `NotPositiveDefinite` is information, the rest are misuse.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SparseError {
    /// The arena ran out of one of its buffers.
    OutOfMemory {
        /// F64 or Index.
        buffer: Buffer,
        /// Elements asked for.
        requested: usize,
        /// Elements that were free.
        available: usize,
    },
    /// The matrix is not square.
    NotSquare { nrows: usize, ncols: usize },
    /// Dimension or entry count too large for 32-bit indices.
    TooLarge { n: usize, nnz: usize },
    /// `col_ptr` does not have `ncols + 1` entries.
    ColPtrLength { expected: usize, found: usize },
    /// `col_ptr[0] != 0`, or `col_ptr[ncols]` differs from the length of `row_idx`.
    ColPtrEnds,
    /// `col_ptr` decreases at this column.
    ColPtrDecreasing { col: usize },
    /// A row index at or past `nrows`.
    RowOutOfRange { col: usize, row: usize },
    /// An entry below the diagonal in an upper-triangle matrix.
    BelowDiagonal { col: usize, row: usize },
    /// Rows not strictly increasing within a column (unsorted or duplicate).
    UnsortedRows { col: usize, row: usize },
    /// `values` length differs from the pattern's entry count.
    ValuesLength { expected: usize, found: usize },
    /// A permutation of the wrong length, with an out-of-range or repeated entry.
    InvalidPermutation { index: usize },
    /// A vector or buffer of the wrong length.
    DimensionMismatch { expected: usize, found: usize },
    /// The numeric factor was built for a different symbolic analysis.
    SymbolicMismatch,
    /// A solve was asked of a factor whose last factorization failed or never ran.
    NotFactored,
    /// A solve was asked of a factor made without solves (no 1 / D kept, see
    /// [`NumericCholesky::new_with`]).
    FactorOnly,
    /// The a posteriori residual needs the copy of A that this factor does not keep.
    NoCopyOfA,
    /// Pivot D_k <= 0 or non-finite; `column` is the original (unpermuted) index.
    NotPositiveDefinite { column: usize },
    /// An internal invariant failed (a bug, reported instead of panicking).
    Internal,
}

impl From<OutOfMemory> for SparseError {
    fn from(e: OutOfMemory) -> Self {
        SparseError::OutOfMemory {
            buffer: e.buffer,
            requested: e.requested,
            available: e.available,
        }
    }
}

impl core::fmt::Display for SparseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self, f)
    }
}

/// Runs `f` on a scratch scope of `arena`, then folds the scope's high-water mark back.
pub(crate) fn scoped<T>(
    arena: &mut Arena<'_>,
    f: impl FnOnce(&mut Arena<'_>) -> Result<T, SparseError>,
) -> Result<T, SparseError> {
    let (result, peak) = {
        let mut s = arena.scope();
        let r = f(&mut s);
        (r, s.high_water())
    };
    arena.absorb(peak);
    result
}
