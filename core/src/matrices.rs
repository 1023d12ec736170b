//! The SE-Sync data matrices (Section 4.1, Appendix B), kept sparse, and the products built on them.
//!
//! Storage conventions: symmetric matrices are assembled as their upper triangle in CSC (the form
//! the sparse LDL^T takes). The translational gauge is fixed by *pinning* vertex [`PIN`]: its row and
//! column of L(W^tau) are replaced by the identity, which decouples it and leaves the reduced
//! Laplacian A Omega A^T (38a) on the other vertices, so the same pattern serves every solve.
//!
//! Products with Q~ (23) are evaluated edge by edge without forming Q~: the connection Laplacian part
//! from the measurements directly, the translational part T~^T Omega^1/2 Pi Omega^1/2 T~ (23c) with Pi
//! from the cached factor (38b): two passes over the edges around one multi-RHS sparse solve.

use crate::error::GraphError;
use crate::graph::{Edge, Graph};
use crate::sparse::{CscRef, NumericCholesky, SparseError, SymbolicCholesky};
use crate::workspace::{Arena, OutOfMemory, Req};

/// The vertex whose translation (and, for the chordal initialization, rotation) is pinned.
pub const PIN: usize = 0;

/// Errors while building or using the data matrices.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum MatrixError {
    /// A sparse routine failed (out of memory, or a factorization that must succeed did not).
    Sparse(SparseError),
    /// The graph is unusable (e.g. disconnected where a connected one is needed).
    Graph(GraphError),
}

impl From<SparseError> for MatrixError {
    fn from(e: SparseError) -> Self {
        MatrixError::Sparse(e)
    }
}
impl From<OutOfMemory> for MatrixError {
    fn from(e: OutOfMemory) -> Self {
        MatrixError::Sparse(e.into())
    }
}

/// A symmetric sparsity pattern: upper triangle, CSC, rows sorted and unique within columns.
#[derive(Clone, Copy, Debug)]
pub struct Pattern<'a> {
    /// Order of the matrix.
    pub dim: usize,
    /// Column pointers (dim + 1).
    pub col_ptr: &'a [u32],
    /// Row indices.
    pub row_idx: &'a [u32],
}

impl<'a> Pattern<'a> {
    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Position of entry (row, col) with row <= col, if in the pattern.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let (row, col) = if row <= col { (row, col) } else { (col, row) };
        let lo = *self.col_ptr.get(col)? as usize;
        let hi = *self.col_ptr.get(col + 1)? as usize;
        let rows = self.row_idx.get(lo..hi)?;
        rows.binary_search(&(row as u32)).ok().map(|k| lo + k)
    }

    /// The CSC view with `values`.
    pub fn with_values<'v>(&self, values: &'v [f64]) -> CscRef<'v>
    where
        'a: 'v,
    {
        CscRef {
            nrows: self.dim,
            ncols: self.dim,
            col_ptr: self.col_ptr,
            row_idx: self.row_idx,
            values,
        }
    }
}

/// Which of the project's three symmetric matrices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// L(W^tau) (12a) with vertex PIN pinned: n x n.
    Translational,
    /// The rotation block L(G~rho) (13) with full diagonal d x d blocks: dn x dn.
    Rotational,
    /// The explicit certificate form of M (17b) with the translation of PIN pinned: (n + dn).
    Certificate,
}

/// Order of a matrix of `kind`.
pub fn kind_dim(kind: Kind, d: usize, n: usize) -> usize {
    match kind {
        Kind::Translational => n,
        Kind::Rotational => d * n,
        Kind::Certificate => n + d * n,
    }
}

/// Call `f(row, col)` for every upper-triangle entry of the pattern of `kind` (duplicates allowed).
fn for_each_entry(kind: Kind, d: usize, n: usize, edges: &[Edge], f: &mut dyn FnMut(usize, usize)) {
    let rot0 = match kind {
        Kind::Translational => 0,
        Kind::Rotational => 0,
        Kind::Certificate => n,
    };
    if kind != Kind::Rotational {
        // Translation block: diagonal everywhere, off-diagonals of edges not touching PIN.
        for k in 0..n {
            f(k, k);
        }
        for e in edges {
            let (i, j) = (e.i as usize, e.j as usize);
            if i != PIN && j != PIN {
                f(i.min(j), i.max(j));
            }
        }
    }
    if kind != Kind::Translational {
        // Rotation block: full d x d diagonal blocks (Sigma, Lambda are dense blocks) and edge blocks.
        for k in 0..n {
            for a in 0..d {
                for b in a..d {
                    f(rot0 + d * k + a, rot0 + d * k + b);
                }
            }
        }
        for e in edges {
            let (lo, hi) = if e.i < e.j {
                (e.i as usize, e.j as usize)
            } else {
                (e.j as usize, e.i as usize)
            };
            for a in 0..d {
                for b in 0..d {
                    f(rot0 + d * lo + a, rot0 + d * hi + b);
                }
            }
        }
    }
    if kind == Kind::Certificate {
        // Coupling block V~ (14): rows i and j, columns of tail i's rotation; pinned row skipped.
        for e in edges {
            let i = e.i as usize;
            for t in [i, e.j as usize] {
                if t != PIN {
                    for a in 0..d {
                        f(t, rot0 + d * i + a);
                    }
                }
            }
        }
    }
}

/// Upper bound on entries (duplicates included) the pattern builder stores for `kind`.
pub fn pattern_bound(kind: Kind, d: usize, n: usize, m: usize) -> usize {
    let tr = n + m;
    let rot = n * d * (d + 1) / 2 + m * d * d;
    match kind {
        Kind::Translational => tr,
        Kind::Rotational => rot,
        Kind::Certificate => tr + rot + 2 * m * d,
    }
}

/// Memory of [`build_pattern`]: column pointers and the (duplicate-including) row buffer.
pub fn pattern_req(kind: Kind, d: usize, n: usize, m: usize) -> Req {
    Req::idx(kind_dim(kind, d, n) + 1 + pattern_bound(kind, d, n, m))
}

/// Build the pattern of `kind` in the arena: count, fill, then sort and deduplicate each column.
pub fn build_pattern<'a>(
    kind: Kind,
    d: usize,
    n: usize,
    edges: &[Edge],
    arena: &mut Arena<'a>,
) -> Result<Pattern<'a>, OutOfMemory> {
    let dim = kind_dim(kind, d, n);
    let col_ptr = arena.idx(dim + 1)?;
    let mut total = 0usize;
    for_each_entry(kind, d, n, edges, &mut |_, c| {
        col_ptr[c + 1] += 1;
        total += 1;
    });
    for c in 0..dim {
        col_ptr[c + 1] += col_ptr[c];
    }
    let rows = arena.idx(total)?;
    // Fill using col_ptr[c] as the insertion cursor, then shift back.
    for_each_entry(kind, d, n, edges, &mut |r, c| {
        let p = col_ptr[c] as usize;
        rows[p] = r as u32;
        col_ptr[c] += 1;
    });
    for c in (1..=dim).rev() {
        col_ptr[c] = col_ptr[c - 1];
    }
    col_ptr[0] = 0;
    // Sort and compact each column (write position never passes read position).
    let mut write = 0usize;
    for c in 0..dim {
        let (lo, hi) = (col_ptr[c] as usize, col_ptr[c + 1] as usize);
        rows[lo..hi].sort_unstable();
        col_ptr[c] = write as u32;
        let mut last = u32::MAX;
        for p in lo..hi {
            let r = rows[p];
            if r != last {
                rows[write] = r;
                write += 1;
                last = r;
            }
        }
    }
    col_ptr[dim] = write as u32;
    let (rows, _unused) = rows.split_at_mut(write);
    Ok(Pattern {
        dim,
        col_ptr,
        row_idx: rows,
    })
}

/// Add `v` at (row, col) of a symmetric matrix stored by its upper triangle.
#[inline]
fn add(p: &Pattern<'_>, out: &mut Out<'_>, row: usize, col: usize, v: f64) {
    // Every entry written here is generated by `for_each_entry`, so it is in the pattern.
    if let Some(k) = p.position(row, col) {
        out.values[k] += if out.abs { libm::fabs(v) } else { v };
    }
}

/// Destination of an assembly: the values, or (`abs`) the sums of the terms' absolute values,
/// which bound the rounding error of the assembly itself.
struct Out<'v> {
    values: &'v mut [f64],
    abs: bool,
}

/// Values of L(W^tau) (12a) with vertex PIN pinned to the identity.
pub fn fill_translational(p: &Pattern<'_>, n: usize, edges: &[Edge], values: &mut [f64]) {
    values.fill(0.0);
    let values = &mut Out { values, abs: false };
    add_translation_block(p, n, edges, values);
}

fn add_translation_block(p: &Pattern<'_>, n: usize, edges: &[Edge], values: &mut Out<'_>) {
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        for k in [i, j] {
            if k != PIN {
                add(p, values, k, k, e.tau);
            }
        }
        if i != PIN && j != PIN {
            add(p, values, i, j, -e.tau);
        }
    }
    if n > PIN {
        add(p, values, PIN, PIN, 1.0);
    }
}

/// Add L(G~rho) (13) into the rotation block starting at `off`, plus `shift` on the diagonal.
fn add_connection_laplacian(
    p: &Pattern<'_>,
    d: usize,
    off: usize,
    edges: &[Edge],
    shift: f64,
    n: usize,
    values: &mut Out<'_>,
) {
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        for a in 0..d {
            add(p, values, off + d * i + a, off + d * i + a, e.kappa);
            add(p, values, off + d * j + a, off + d * j + a, e.kappa);
            for b in 0..d {
                // Block (i, j) is -kappa R~_ij; the upper-triangle entry is the same number either way.
                add(
                    p,
                    values,
                    off + d * i + a,
                    off + d * j + b,
                    -e.kappa * e.rot(d, a, b),
                );
            }
        }
    }
    if shift != 0.0 {
        for c in 0..d * n {
            add(p, values, off + c, off + c, shift);
        }
    }
}

/// Values of L(G~rho) + shift I (13): the preconditioner matrix when shift = lambda_max / 1e6.
pub fn fill_rotational(
    p: &Pattern<'_>,
    d: usize,
    n: usize,
    edges: &[Edge],
    shift: f64,
    values: &mut [f64],
) {
    values.fill(0.0);
    let values = &mut Out { values, abs: false };
    add_connection_laplacian(p, d, 0, edges, shift, n, values);
}

/// Values of L(G~rho) with the rotation of PIN pinned to the identity (chordal initialization).
pub fn fill_rotational_pinned(
    p: &Pattern<'_>,
    d: usize,
    n: usize,
    edges: &[Edge],
    values: &mut [f64],
) {
    values.fill(0.0);
    let values = &mut Out { values, abs: false };
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        for a in 0..d {
            if i != PIN {
                add(p, values, d * i + a, d * i + a, e.kappa);
            }
            if j != PIN {
                add(p, values, d * j + a, d * j + a, e.kappa);
            }
            if i != PIN && j != PIN {
                for b in 0..d {
                    add(p, values, d * i + a, d * j + b, -e.kappa * e.rot(d, a, b));
                }
            }
        }
    }
    for a in 0..d.min(d * n) {
        add(p, values, d * PIN + a, d * PIN + a, 1.0);
    }
}

/// Values of the explicit certificate matrix: M (17b) with the translation of PIN pinned, minus
/// Lambda on the rotation block, plus `eta` on the rotation diagonal only (notes-certificate.md).
#[allow(clippy::too_many_arguments)]
pub fn fill_certificate(
    p: &Pattern<'_>,
    d: usize,
    n: usize,
    edges: &[Edge],
    lambda: &[f64],
    eta: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, d, n, edges, lambda, eta, values, false);
}

/// The certificate matrix's entries as sums of the absolute values of their terms: entry-wise,
/// the floating-point assembly of [`fill_certificate`] errs by at most gamma_t times this, with t
/// the number of terms of the entry.
#[allow(clippy::too_many_arguments)]
pub fn fill_certificate_abs_terms(
    p: &Pattern<'_>,
    d: usize,
    n: usize,
    edges: &[Edge],
    lambda: &[f64],
    eta: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, d, n, edges, lambda, eta, values, true);
}

#[allow(clippy::too_many_arguments)]
fn assemble_certificate(
    p: &Pattern<'_>,
    d: usize,
    n: usize,
    edges: &[Edge],
    lambda: &[f64],
    eta: f64,
    values: &mut [f64],
    abs: bool,
) {
    values.fill(0.0);
    let values = &mut Out { values, abs };
    add_translation_block(p, n, edges, values);
    add_connection_laplacian(p, d, n, edges, eta, n, values);
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        // V~ (14): V_ii += tau t^T, V_ji -= tau t^T (rows are translations, pinned row dropped).
        for a in 0..d {
            let v = e.tau * e.t[a];
            if i != PIN {
                add(p, values, i, n + d * i + a, v);
            }
            if j != PIN {
                add(p, values, j, n + d * i + a, -v);
            }
            // Sigma~ (15): Sigma_i += tau t t^T.
            for b in a..d {
                add(
                    p,
                    values,
                    n + d * i + a,
                    n + d * i + b,
                    e.tau * e.t[a] * e.t[b],
                );
            }
        }
    }
    for k in 0..n {
        for a in 0..d {
            for b in a..d {
                add(
                    p,
                    values,
                    n + d * k + a,
                    n + d * k + b,
                    -lambda[k * d * d + b * d + a],
                );
            }
        }
    }
}

/// Memory of [`reduced_incidence`]: m + 1 column pointers, at most 2m entries.
pub fn reduced_incidence_req(m: usize) -> Req {
    Req::idx(m + 1 + 2 * m).and(Req::f64s(2 * m))
}

/// The reduced incidence matrix A (Section 3.1) as CSC, n x m: column e = (i, j) holds -1 at the
/// tail i and +1 at the head j, with the row of PIN left out (its entries are structurally absent,
/// so A Omega A^T is the pinned L(W^tau) of [`fill_translational`] without its identity entry).
pub fn reduced_incidence<'a>(
    n: usize,
    edges: &[Edge],
    arena: &mut Arena<'a>,
) -> Result<CscRef<'a>, OutOfMemory> {
    let m = edges.len();
    let col_ptr = arena.idx(m + 1)?;
    let nnz: usize = edges
        .iter()
        .map(|e| usize::from(e.i as usize != PIN) + usize::from(e.j as usize != PIN))
        .sum();
    let rows = arena.idx(nnz)?;
    let vals = arena.f64s(nnz)?;
    let mut p = 0usize;
    for (k, e) in edges.iter().enumerate() {
        // Rows sorted within the column.
        let (first, second) = if e.i < e.j {
            ((e.i, -1.0), (e.j, 1.0))
        } else {
            ((e.j, 1.0), (e.i, -1.0))
        };
        for (r, v) in [first, second] {
            if r as usize != PIN {
                rows[p] = r;
                vals[p] = v;
                p += 1;
            }
        }
        col_ptr[k + 1] = p as u32;
    }
    Ok(CscRef {
        nrows: n,
        ncols: m,
        col_ptr,
        row_idx: rows,
        values: vals,
    })
}

/// Memory of [`t_tilde`]: dn + 1 column pointers and d m entries.
pub fn t_tilde_req(d: usize, n: usize, m: usize) -> Req {
    Req::idx(d * n + 1 + d * m).and(Req::f64s(d * m))
}

/// T~ (22) as CSC, m x dn: row e = (i, j) holds -t~_e^T in the column block of its tail i.
pub fn t_tilde<'a>(
    d: usize,
    n: usize,
    edges: &[Edge],
    arena: &mut Arena<'a>,
) -> Result<CscRef<'a>, OutOfMemory> {
    let m = edges.len();
    let cols = d * n;
    let col_ptr = arena.idx(cols + 1)?;
    let rows = arena.idx(d * m)?;
    let vals = arena.f64s(d * m)?;
    for e in edges {
        for a in 0..d {
            col_ptr[d * e.i as usize + a + 1] += 1;
        }
    }
    for c in 0..cols {
        col_ptr[c + 1] += col_ptr[c];
    }
    // Edges in index order fill each column in increasing row order; col_ptr[c] is the cursor.
    for (k, e) in edges.iter().enumerate() {
        for a in 0..d {
            let c = d * e.i as usize + a;
            let p = col_ptr[c] as usize;
            rows[p] = k as u32;
            vals[p] = -e.t[a];
            col_ptr[c] += 1;
        }
    }
    for c in (1..=cols).rev() {
        col_ptr[c] = col_ptr[c - 1];
    }
    col_ptr[0] = 0;
    Ok(CscRef {
        nrows: m,
        ncols: cols,
        col_ptr,
        row_idx: rows,
        values: vals,
    })
}

/// Omega (21), the diagonal of the translational precisions tau_e, into `out` (m entries).
pub fn omega_diagonal(edges: &[Edge], out: &mut [f64]) {
    for (o, e) in out.iter_mut().zip(edges) {
        *o = e.tau;
    }
}

/// A symbolic analysis with its numeric factor: one sparse LDL^T of a fixed pattern.
pub struct Factor<'a> {
    /// The pattern (upper triangle) this factor was analysed for.
    pub pattern: Pattern<'a>,
    /// Values in pattern order (refilled before each numeric factorization).
    pub values: &'a mut [f64],
    /// Symbolic analysis (ordering, elimination tree, column counts).
    pub symbolic: SymbolicCholesky<'a>,
    /// Numeric factor, refactored in place.
    pub numeric: NumericCholesky<'a>,
    /// Solve scratch for up to `max_rhs` right-hand sides.
    work: &'a mut [f64],
    /// Index scratch of the residual bound (2 dim).
    iwork: &'a mut [u32],
    max_rhs: usize,
}

/// Sizes of one factor (for the plan and reports).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FactorSizes {
    /// Order of the matrix.
    pub dim: usize,
    /// Entries of its upper triangle.
    pub nnz_a: usize,
    /// Entries of L (strictly lower part).
    pub nnz_l: usize,
}

impl<'a> Factor<'a> {
    /// Build the pattern of `kind`, analyse it once, and allocate the numeric factor and solve
    /// scratch for `max_rhs` right-hand sides. Analysis scratch is returned to the arena.
    pub fn new(
        kind: Kind,
        d: usize,
        n: usize,
        edges: &[Edge],
        max_rhs: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        let pattern = build_pattern(kind, d, n, edges, arena)?;
        let values = arena.f64s(pattern.nnz())?;
        let symbolic = SymbolicCholesky::analyze(pattern.with_values(&*values), arena)?;
        let numeric = NumericCholesky::new(&symbolic, arena)?;
        // At least two vectors (and two index vectors): the rounding bound needs them.
        let work = arena.f64s(Self::work_len(pattern.dim, max_rhs, n))?;
        let iwork = arena.idx(2 * pattern.dim)?;
        Ok(Factor {
            pattern,
            values,
            symbolic,
            numeric,
            work,
            iwork,
            max_rhs,
        })
    }

    /// f64 solve scratch of a factor of order `dim` for `max_rhs` right-hand sides.
    pub fn work_len(dim: usize, max_rhs: usize, n: usize) -> usize {
        crate::sparse::solve_req(dim, max_rhs)
            .f64s
            .max(2 * dim)
            .max(dim + n)
    }

    /// Sizes for reports.
    pub fn sizes(&self) -> FactorSizes {
        FactorSizes {
            dim: self.pattern.dim,
            nnz_a: self.pattern.nnz(),
            nnz_l: self.symbolic.nnz_l(),
        }
    }

    /// Bound on ||C - L D L^T||_2 for the last successful factorization: the smaller of the a priori
    /// componentwise bound and the computed residual (see [`crate::certificate::rounding_floor`]).
    ///
    /// Returned per block of rows: `[rows with original index < split, the others]`.
    /// The a posteriori residual (about five factorizations' work in double-double) is computed only
    /// when the a priori bound exceeds `enough`.
    pub fn backward_error_bound(&mut self, split: usize, enough: f64) -> [f64; 2] {
        let lp = self.symbolic.l_col_ptr();
        let li = self.numeric.l_row_idx();
        let lx = self.numeric.l_values();
        let dv = self.numeric.d();
        let n = dv.len();
        // Componentwise |dA_ij| <= gamma_{k_ij} (|L||D||L^T|)_ij with k_ij <= (entries of row i of L) + 1,
        // so row i of dA sums to at most gamma_{c_i + 1} (|L||D||L^T| 1)_i: a per-row gamma.
        let (rows, rest) = self.work.split_at_mut(n);
        let arr = &mut rest[..n];
        rows.fill(0.0);
        for &i in li.iter().take(lx.len()) {
            rows[i as usize] += 1.0;
        }
        let u = f64::EPSILON * 0.5;
        // s = |L^T| 1 (unit diagonal included), t = |D| s, then |L| t computed in place in
        // decreasing column order (column k only updates rows below k, so t_k is intact when read).
        arr.fill(1.0);
        for k in 0..n {
            let (lo, hi) = (lp[k] as usize, lp[k + 1] as usize);
            for p in lo..hi {
                arr[k] += libm::fabs(lx[p]);
            }
        }
        for k in 0..n {
            arr[k] *= libm::fabs(dv[k]);
        }
        for k in (0..n).rev() {
            let (lo, hi) = (lp[k] as usize, lp[k + 1] as usize);
            let tk = arr[k];
            for p in lo..hi {
                arr[li[p] as usize] += libm::fabs(lx[p]) * tk;
            }
        }
        // Per block of rows: original index < split ("translation" rows) or not (rotation rows).
        let perm = self.symbolic.perm();
        let block = |k: usize| usize::from(perm[k] as usize >= split);
        let mut a_priori = [0.0f64; 2];
        let mut b1_max = [0.0f64; 2];
        for i in 0..n {
            let c = rows[i] + 2.0;
            let gamma = c * u / (1.0 - c * u);
            let b = block(i);
            a_priori[b] = a_priori[b].max(gamma * arr[i]);
            b1_max[b] = b1_max[b].max(arr[i]);
        }
        // A posteriori: the actual residual C - L D L^T, computed in double-double arithmetic
        // (exact up to 8 u^2 |L||D||L^T|). Usually far below the a priori bound.
        let (xl, rest) = self.work.split_at_mut(n);
        let (seen, list) = self.iwork.split_at_mut(n);
        let mut a_posteriori = [f64::INFINITY; 2];
        let needed = a_priori[0].max(a_priori[1]) > enough;
        if needed
            && self
                .numeric
                .residual_row_sums(&self.symbolic, xl, &mut rest[..n], seen, list)
                .is_ok()
        {
            a_posteriori = [0.0; 2];
            for (k, &r) in rest[..n].iter().enumerate() {
                let b = block(k);
                a_posteriori[b] = a_posteriori[b].max(r);
            }
            for b in 0..2 {
                a_posteriori[b] += 8.0 * u * u * b1_max[b];
            }
        }
        [
            a_priori[0].min(a_posteriori[0]),
            a_priori[1].min(a_posteriori[1]),
        ]
    }

    /// Bound on ||A_fp - A||_2 for the certificate matrix A assembled in floating point (A_fp):
    /// entry-wise |error| <= gamma_t sum |terms| (t terms, t <= 2 max degree + 4), and the 2-norm of
    /// the symmetric error is at most its largest absolute row sum. Overwrites `values` (they are
    /// refilled before every factorization). Per block of rows: `[translation rows, rotation rows]`.
    #[allow(clippy::too_many_arguments)]
    pub fn assembly_error_bound(
        &mut self,
        d: usize,
        n: usize,
        edges: &[Edge],
        lambda: &[f64],
        eta: f64,
    ) -> [f64; 2] {
        let dim = self.pattern.dim;
        let (deg, rs) = self.work.split_at_mut(n);
        deg.fill(0.0);
        for e in edges {
            deg[e.i as usize] += 1.0;
            deg[e.j as usize] += 1.0;
        }
        fill_certificate_abs_terms(&self.pattern, d, n, edges, lambda, eta, self.values);
        let rs = &mut rs[..dim];
        rs.fill(0.0);
        for c in 0..dim {
            for k in self.pattern.col_ptr[c] as usize..self.pattern.col_ptr[c + 1] as usize {
                let r = self.pattern.row_idx[k] as usize;
                rs[r] += self.values[k];
                if r != c {
                    rs[c] += self.values[k];
                }
            }
        }
        // Row r belongs to vertex k (translation row k, or rotation rows n + d k ..); every entry of
        // it sums at most 2 deg_k + 4 terms (diagonal: incident edges, Sigma, Lambda, eta, pin).
        let u = f64::EPSILON * 0.5;
        let mut worst = [0.0f64; 2];
        for (r, &sum) in rs.iter().enumerate() {
            let k = if r < n { r } else { (r - n) / d };
            let t = 2.0 * deg[k.min(n - 1)] + 4.0;
            let b = usize::from(r >= n);
            worst[b] = worst[b].max(t * u / (1.0 - t * u) * sum);
        }
        worst
    }

    /// Numeric factorization of the current `values`.
    pub fn factor(&mut self) -> Result<(), SparseError> {
        self.numeric.factor(&self.symbolic, self.values)
    }

    /// Solve A X = B in place; `x` is dim x nrhs row-major.
    pub fn solve(&mut self, x: &mut [f64], nrhs: usize) -> Result<(), SparseError> {
        if nrhs > self.max_rhs {
            return Err(SparseError::DimensionMismatch {
                expected: self.max_rhs,
                found: nrhs,
            });
        }
        self.numeric
            .solve_in_place(&self.symbolic, x, nrhs, self.work)
    }
}

/// Products with Q~ and translation recovery for one connected graph.
pub struct DataMatrices<'a, 'g> {
    /// Dimension.
    pub d: usize,
    /// Poses.
    pub n: usize,
    /// The measurements.
    pub edges: &'g [Edge],
    /// Factor of the pinned L(W^tau) = reduced A Omega A^T (38a).
    pub translational: Factor<'a>,
    /// Right-hand sides of the Pi solve: n x r_max row-major.
    rhs: &'a mut [f64],
    /// Largest r supported.
    pub r_max: usize,
}

impl<'a, 'g> DataMatrices<'a, 'g> {
    /// Build and factor the translational Laplacian; `r_max` is the largest product width needed.
    pub fn new(
        graph: &Graph<'g>,
        r_max: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
        let rhs_w = r_max.max(d);
        let mut translational = Factor::new(Kind::Translational, d, n, edges, rhs_w, arena)?;
        fill_translational(&translational.pattern, n, edges, translational.values);
        // A connected graph's reduced Laplacian is positive definite: failure means disconnected.
        translational.factor()?;
        let rhs = arena.f64s(n * rhs_w)?;
        Ok(DataMatrices {
            d,
            n,
            edges,
            translational,
            rhs,
            r_max: rhs_w,
        })
    }

    /// out = Y Q~ (23b) for Y (r x dn, column-major), without forming Q~.
    pub fn q_product(&mut self, y: &[f64], r: usize, out: &mut [f64]) -> Result<(), SparseError> {
        let d = self.d;
        let bs = r * d;
        let len = bs * self.n;
        if r > self.r_max || y.len() < len || out.len() < len {
            return Err(SparseError::DimensionMismatch {
                expected: len,
                found: y.len().min(out.len()),
            });
        }
        let out = &mut out[..len];
        connection_laplacian_product(d, self.edges, y, r, out);
        self.add_translational_product(y, r, out)
    }

    /// u_e = tau_e (-Y_i t_e): the e-th column of Y T~^T Omega (22), (21).
    #[inline]
    fn edge_u(y: &[f64], e: &Edge, r: usize, d: usize, u: &mut [f64]) {
        let bs = r * d;
        let i = e.i as usize;
        for row in 0..r {
            let mut s = 0.0;
            for a in 0..d {
                s += y[i * bs + a * r + row] * e.t[a];
            }
            u[row] = -e.tau * s;
        }
    }

    /// out += Y Q~tau with Q~tau = T^T (Omega - Omega A^T L^-1 A Omega) T (23c, 38b).
    fn add_translational_product(
        &mut self,
        y: &[f64],
        r: usize,
        out: &mut [f64],
    ) -> Result<(), SparseError> {
        let d = self.d;
        let bs = r * d;
        let rhs = &mut self.rhs[..self.n * r];
        rhs.fill(0.0);
        let mut u = [0.0f64; crate::dense::MAX_SMALL];
        // b = A Omega T Y^T, with A_ie = -1 at the tail, +1 at the head.
        for e in self.edges {
            Self::edge_u(y, e, r, d, &mut u);
            let (i, j) = (e.i as usize, e.j as usize);
            for row in 0..r {
                rhs[i * r + row] -= u[row];
                rhs[j * r + row] += u[row];
            }
        }
        rhs[PIN * r..PIN * r + r].fill(0.0);
        self.translational.solve(rhs, r)?;
        // c_e = u_e - tau_e (z_j - z_i); out_i += -c_e t_e^T (block of the tail, T~_ei = -t_e^T).
        for e in self.edges {
            Self::edge_u(y, e, r, d, &mut u);
            let (i, j) = (e.i as usize, e.j as usize);
            for row in 0..r {
                let c = u[row] - e.tau * (rhs[j * r + row] - rhs[i * r + row]);
                for a in 0..d {
                    out[i * bs + a * r + row] -= c * e.t[a];
                }
            }
        }
        Ok(())
    }

    /// An upper bound a >= ||L_r^-1 V_r||_2: how far the optimal translations move per unit of
    /// rotation perturbation (the amplification of translational rounding in the certificate).
    ///
    /// L_r (the reduced Laplacian) is an irreducible nonsingular M-matrix, so L_r^-1 >= 0 entrywise
    /// and ||L_r^-1||_2 <= ||L_r^-1||_inf = ||L_r^-1 1||_inf: one solve. ||V_r||_2 <= sqrt(||V_r||_1
    /// ||V_r||_inf) from absolute entry sums. The solve's own relative rounding is covered by a 1e-3
    /// margin. `scratch` needs n + d n entries.
    pub fn amplification_bound(&mut self, scratch: &mut [f64]) -> Result<f64, SparseError> {
        let (d, n) = (self.d, self.n);
        if scratch.len() < n + d * n {
            return Err(SparseError::DimensionMismatch {
                expected: n + d * n,
                found: scratch.len(),
            });
        }
        let x = &mut self.rhs[..n];
        x.fill(1.0);
        self.translational.solve(x, 1)?;
        let inv_norm = x.iter().fold(0.0f64, |m, v| m.max(libm::fabs(*v))) * (1.0 + 1e-3);
        let (rows, cols) = scratch[..n + d * n].split_at_mut(n);
        rows.fill(0.0);
        cols.fill(0.0);
        for e in self.edges {
            let i = e.i as usize;
            for a in 0..d {
                let v = e.tau * libm::fabs(e.t[a]);
                for t in [i, e.j as usize] {
                    if t != PIN {
                        rows[t] += v;
                        cols[d * i + a] += v;
                    }
                }
            }
        }
        let r = rows.iter().fold(0.0f64, |m, &v| m.max(v));
        let c = cols.iter().fold(0.0f64, |m, &v| m.max(v));
        Ok(inv_norm * libm::sqrt(r * c))
    }

    /// Pi w (38b) for w in R^m (one vector), in place: w - Omega^1/2 A^T L^-1 A Omega^1/2 w.
    pub fn pi_product(&mut self, w: &mut [f64]) -> Result<(), SparseError> {
        let m = self.edges.len();
        if w.len() < m {
            return Err(SparseError::DimensionMismatch {
                expected: m,
                found: w.len(),
            });
        }
        let rhs = &mut self.rhs[..self.n];
        rhs.fill(0.0);
        for (e, we) in self.edges.iter().zip(w.iter()) {
            let s = libm::sqrt(e.tau) * we;
            rhs[e.i as usize] -= s;
            rhs[e.j as usize] += s;
        }
        rhs[PIN] = 0.0;
        self.translational.solve(rhs, 1)?;
        for (e, we) in self.edges.iter().zip(w.iter_mut()) {
            *we -= libm::sqrt(e.tau) * (rhs[e.j as usize] - rhs[e.i as usize]);
        }
        Ok(())
    }

    /// t* (20) for rotations R: see [`crate::translations::recover_translations`].
    pub fn recover_translations(&mut self, rot: &[f64], t: &mut [f64]) -> Result<(), SparseError> {
        crate::translations::recover_translations(self, rot, t)
    }
}

/// out = Y L(G~rho) (13) for Y (r x dn, column-major), edge by edge; `out` has r d n entries.
pub fn connection_laplacian_product(
    d: usize,
    edges: &[Edge],
    y: &[f64],
    r: usize,
    out: &mut [f64],
) {
    let bs = r * d;
    out.fill(0.0);
    // Connection Laplacian (13): out_i += k Y_i - k Y_j R^T, out_j += k Y_j - k Y_i R.
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let k = e.kappa;
        for a in 0..d {
            for row in 0..r {
                let yi = y[i * bs + a * r + row];
                let yj = y[j * bs + a * r + row];
                out[i * bs + a * r + row] += k * yi;
                out[j * bs + a * r + row] += k * yj;
            }
            for b in 0..d {
                let rab = k * e.rot(d, a, b);
                for row in 0..r {
                    // (Y_j R^T)[:, a] = sum_b Y_j[:, b] R[a, b]; (Y_i R)[:, b] = sum_a Y_i[:, a] R[a, b]
                    let yjb = y[j * bs + b * r + row];
                    let yia = y[i * bs + a * r + row];
                    out[i * bs + a * r + row] -= rab * yjb;
                    out[j * bs + b * r + row] -= rab * yia;
                }
            }
        }
    }
}

/// An estimate of lambda_max(L(G~rho)) by power iteration (the reference's regularization scale
/// for the preconditioner), from a deterministic start; `v`, `w` need d n entries each. Any
/// positive value is a valid regularization; this one matches the reference's choice.
pub fn connection_laplacian_lambda_max(
    d: usize,
    n: usize,
    edges: &[Edge],
    iterations: usize,
    v: &mut [f64],
    w: &mut [f64],
) -> f64 {
    let len = d * n;
    let (v, w) = (&mut v[..len], &mut w[..len]);
    for (k, x) in v.iter_mut().enumerate() {
        // A fixed, non-symmetric pattern so the start is not orthogonal to the top eigenvector.
        *x = 1.0 + ((k * 7919) % 13) as f64 / 13.0;
    }
    let mut lambda = 0.0;
    for _ in 0..iterations {
        let nv = libm::sqrt(v.iter().map(|x| x * x).sum::<f64>());
        if !(nv > 0.0) || !nv.is_finite() {
            break;
        }
        for x in v.iter_mut() {
            *x /= nv;
        }
        connection_laplacian_product(d, edges, v, 1, w);
        lambda = v.iter().zip(w.iter()).map(|(a, b)| a * b).sum();
        v.copy_from_slice(w);
    }
    lambda
}

/// Objective (11) of poses (R column-major d x dn blocks, t n x d row-major), edge by edge.
pub fn objective(d: usize, edges: &[Edge], rot: &[f64], t: &[f64]) -> f64 {
    let mut total = 0.0;
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let ri = &rot[i * d * d..(i + 1) * d * d];
        let rj = &rot[j * d * d..(j + 1) * d * d];
        let mut rot_term = 0.0;
        for a in 0..d {
            for b in 0..d {
                // (R_i R~_ij)[a, b]
                let mut s = 0.0;
                for c in 0..d {
                    s += ri[c * d + a] * e.rot(d, c, b);
                }
                let diff = rj[b * d + a] - s;
                rot_term += diff * diff;
            }
        }
        let mut tr_term = 0.0;
        for a in 0..d {
            let mut s = 0.0;
            for c in 0..d {
                s += ri[c * d + a] * e.t[c];
            }
            let diff = t[j * d + a] - t[i * d + a] - s;
            tr_term += diff * diff;
        }
        total += e.kappa * rot_term + e.tau * tr_term;
    }
    total
}

/// Gershgorin upper bound on lambda_max(L(G~rho)): max over rows of the absolute row sums.
pub fn connection_laplacian_norm_bound(
    d: usize,
    n: usize,
    edges: &[Edge],
    row_sums: &mut [f64],
) -> f64 {
    let rs = &mut row_sums[..n];
    rs.fill(0.0);
    for e in edges {
        // Diagonal kappa plus the absolute row sum of -kappa R~ (at most kappa sqrt(d)).
        let mut worst: f64 = 0.0;
        for a in 0..d {
            let mut s = 0.0;
            for b in 0..d {
                s += libm::fabs(e.rot(d, a, b));
            }
            worst = worst.max(s);
        }
        rs[e.i as usize] += e.kappa * (1.0 + worst);
        rs[e.j as usize] += e.kappa * (1.0 + worst);
    }
    rs.iter().fold(0.0f64, |a, &b| a.max(b))
}
