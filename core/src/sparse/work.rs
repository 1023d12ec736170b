//! A factorization's scratch ([`Work`]), cut from f64 words the caller lends: one f64 vector and
//! four index vectors (bytemuck's checked casts, no `unsafe`).

use super::SparseError;

/// A factorization's scratch, lent by the caller for one call ([`NumericCholesky::scratch_len`]
/// words): nothing in it survives the call, so the caller may use the same memory in between.
pub(crate) struct Work<'s> {
    /// Dense accumulator for one row of L (also the supernodal update's accumulator).
    pub y: &'s mut [f64],
    /// `mark[i] == k` once node i joined the pattern of row k.
    pub mark: &'s mut [u32],
    /// Pattern of the current row, in topological order at `stack[top..]`.
    pub stack: &'s mut [u32],
    /// One tree path, before it is pushed on the stack.
    pub path: &'s mut [u32],
    /// Next free slot of each column of L during a factorization.
    pub l_next: &'s mut [u32],
}

impl<'s> Work<'s> {
    /// Cuts the scratch of order n from the front of `scratch`; returns it and the rest.
    pub fn split(
        scratch: &'s mut [f64],
        n: usize,
    ) -> Result<(Work<'s>, &'s mut [f64]), SparseError> {
        let (y, rest) = split_f64s(scratch, n)?;
        let (words, rest) = split_f64s(rest, 2 * n)?;
        let idx = words_as_indices(words, 4 * n)?;
        let (mark, idx) = idx.split_at_mut(n);
        let (stack, idx) = idx.split_at_mut(n);
        let (path, l_next) = idx.split_at_mut(n);
        Ok((
            Work {
                y,
                mark,
                stack,
                path,
                l_next,
            },
            rest,
        ))
    }
}

/// The first `len` entries of `buf` and the rest, or an error when `buf` is shorter.
pub(super) fn split_f64s(
    buf: &mut [f64],
    len: usize,
) -> Result<(&mut [f64], &mut [f64]), SparseError> {
    if buf.len() < len {
        return Err(SparseError::DimensionMismatch {
            expected: len,
            found: buf.len(),
        });
    }
    Ok(buf.split_at_mut(len))
}

/// The first `len` 4-byte indices of f64 words (two per word; bytemuck's checked cast, which
/// cannot fail from f64 to u32: u32's alignment and size divide f64's).
pub(super) fn words_as_indices(words: &mut [f64], len: usize) -> Result<&mut [u32], SparseError> {
    let idx: &mut [u32] = bytemuck::try_cast_slice_mut(words).map_err(|_| SparseError::Internal)?;
    let found = idx.len();
    idx.get_mut(..len).ok_or(SparseError::DimensionMismatch {
        expected: len,
        found,
    })
}
