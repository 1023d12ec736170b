//! Compressed sparse column matrices on borrowed slices, with u32 indices.
//!
//! Symmetric matrices are given by their upper triangle (diagonal included); [`CscRef::validate_upper`]
//! checks that shape once, so later routines may index without further checks.

use super::{SparseError, MAX_DIM};

/// A borrowed CSC matrix; `values` may be empty when only the pattern matters.
#[derive(Clone, Copy, Debug)]
pub struct CscRef<'a> {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Start of each column in `row_idx`, `ncols + 1` entries.
    pub col_ptr: &'a [u32],
    /// Row index of each entry.
    pub row_idx: &'a [u32],
    /// Value of each entry (same length as `row_idx`, or empty for a pattern).
    pub values: &'a [f64],
}

/// A CSC matrix with a borrowed fixed pattern and mutable values (refilled between factorizations).
#[derive(Debug)]
pub struct CscMut<'a> {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Start of each column in `row_idx`, `ncols + 1` entries.
    pub col_ptr: &'a [u32],
    /// Row index of each entry.
    pub row_idx: &'a [u32],
    /// Value of each entry.
    pub values: &'a mut [f64],
}

impl<'a> CscRef<'a> {
    /// A matrix from its parts (not validated: call a `validate_*` method).
    pub fn new(
        nrows: usize,
        ncols: usize,
        col_ptr: &'a [u32],
        row_idx: &'a [u32],
        values: &'a [f64],
    ) -> Self {
        CscRef {
            nrows,
            ncols,
            col_ptr,
            row_idx,
            values,
        }
    }

    /// A pattern-only matrix (no values), enough for symbolic analysis.
    pub fn pattern(n: usize, col_ptr: &'a [u32], row_idx: &'a [u32]) -> Self {
        CscRef::new(n, n, col_ptr, row_idx, &[])
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Entry range `start..end` of column `j` (caller guarantees a validated pattern and `j < ncols`).
    #[inline]
    pub fn col_range(&self, j: usize) -> core::ops::Range<usize> {
        self.col_ptr[j] as usize..self.col_ptr[j + 1] as usize
    }

    /// Check the general CSC structure: pointer array shape, monotone, rows in range.
    pub fn validate_pattern(&self) -> Result<(), SparseError> {
        if self.nrows > MAX_DIM || self.ncols > MAX_DIM || self.row_idx.len() > u32::MAX as usize {
            return Err(SparseError::TooLarge {
                n: self.nrows.max(self.ncols),
                nnz: self.row_idx.len(),
            });
        }
        if self.col_ptr.len() != self.ncols + 1 {
            return Err(SparseError::ColPtrLength {
                expected: self.ncols + 1,
                found: self.col_ptr.len(),
            });
        }
        if self.col_ptr[0] != 0 || self.col_ptr[self.ncols] as usize != self.row_idx.len() {
            return Err(SparseError::ColPtrEnds);
        }
        for j in 0..self.ncols {
            if self.col_ptr[j + 1] < self.col_ptr[j] {
                return Err(SparseError::ColPtrDecreasing { col: j });
            }
        }
        for j in 0..self.ncols {
            for &r in &self.row_idx[self.col_range(j)] {
                if r as usize >= self.nrows {
                    return Err(SparseError::RowOutOfRange {
                        col: j,
                        row: r as usize,
                    });
                }
            }
        }
        Ok(())
    }

    /// Check a symmetric upper-triangle pattern: square, valid, rows strictly increasing and <= column.
    pub fn validate_upper(&self) -> Result<(), SparseError> {
        if self.nrows != self.ncols {
            return Err(SparseError::NotSquare {
                nrows: self.nrows,
                ncols: self.ncols,
            });
        }
        self.validate_pattern()?;
        for j in 0..self.ncols {
            let mut prev: Option<u32> = None;
            for &r in &self.row_idx[self.col_range(j)] {
                if r as usize > j {
                    return Err(SparseError::BelowDiagonal {
                        col: j,
                        row: r as usize,
                    });
                }
                if prev.is_some_and(|p| r <= p) {
                    return Err(SparseError::UnsortedRows {
                        col: j,
                        row: r as usize,
                    });
                }
                prev = Some(r);
            }
        }
        Ok(())
    }

    /// Check that the values array matches the pattern.
    pub fn validate_values(&self) -> Result<(), SparseError> {
        if self.values.len() != self.row_idx.len() {
            return Err(SparseError::ValuesLength {
                expected: self.row_idx.len(),
                found: self.values.len(),
            });
        }
        Ok(())
    }

    /// `y = A x` for a symmetric A stored by its upper triangle (validates shape and lengths).
    pub fn sym_upper_matvec(&self, x: &[f64], y: &mut [f64]) -> Result<(), SparseError> {
        self.sym_upper_matmul(x, y, 1)
    }

    /// `Y = A X` for symmetric upper-stored A and row-major n x nrhs blocks X, Y.
    pub fn sym_upper_matmul(
        &self,
        x: &[f64],
        y: &mut [f64],
        nrhs: usize,
    ) -> Result<(), SparseError> {
        self.validate_upper()?;
        self.validate_values()?;
        let n = self.ncols;
        let len = n.saturating_mul(nrhs);
        check_len(x.len(), len)?;
        check_len(y.len(), len)?;
        y.fill(0.0);
        for j in 0..n {
            let xj = &x[j * nrhs..(j + 1) * nrhs];
            for p in self.col_range(j) {
                let i = self.row_idx[p] as usize;
                let v = self.values[p];
                axpy_row(y, i, nrhs, v, xj);
                if i != j {
                    let xi = &x[i * nrhs..(i + 1) * nrhs];
                    axpy_row(y, j, nrhs, v, xi);
                }
            }
        }
        Ok(())
    }
}

impl<'a> CscMut<'a> {
    /// A mutable-values matrix from its parts (not validated).
    pub fn new(
        nrows: usize,
        ncols: usize,
        col_ptr: &'a [u32],
        row_idx: &'a [u32],
        values: &'a mut [f64],
    ) -> Self {
        CscMut {
            nrows,
            ncols,
            col_ptr,
            row_idx,
            values,
        }
    }

    /// A read-only view for validation, products and factorization.
    pub fn as_ref(&self) -> CscRef<'_> {
        CscRef::new(
            self.nrows,
            self.ncols,
            self.col_ptr,
            self.row_idx,
            self.values,
        )
    }
}

/// `y[row i] += v * x` on a row-major block with `nrhs` columns.
#[inline]
fn axpy_row(y: &mut [f64], i: usize, nrhs: usize, v: f64, x: &[f64]) {
    for (yk, xk) in y[i * nrhs..(i + 1) * nrhs].iter_mut().zip(x) {
        *yk += v * xk;
    }
}

/// A length error unless `found == expected`.
#[inline]
pub(crate) fn check_len(found: usize, expected: usize) -> Result<(), SparseError> {
    if found != expected {
        return Err(SparseError::DimensionMismatch { expected, found });
    }
    Ok(())
}
