//! Sparsity patterns: the upper triangle of each of the three symmetric matrices, in CSC, and the
//! assembly of values into them.

use super::PIN;
use crate::graph::Edge;
use crate::sparse::{CscRef, LPositions, SymbolicCholesky};
use crate::workspace::{Arena, OutOfMemory, Req};

/// Where entry (row, col) of a symmetric matrix is stored: the fills write through this, so the
/// same assembly serves A's own pattern and a factor's storage (see `sparse::LPositions`).
pub trait Positions {
    /// Position of entry (row, col) (either triangle), if stored.
    fn position(&self, row: usize, col: usize) -> Option<usize>;
}

impl Positions for Pattern<'_> {
    fn position(&self, row: usize, col: usize) -> Option<usize> {
        Pattern::position(self, row, col)
    }
}

impl Positions for LPositions<'_> {
    fn position(&self, row: usize, col: usize) -> Option<usize> {
        LPositions::position(self, row, col)
    }
}

impl Positions for SymbolicCholesky<'_> {
    fn position(&self, row: usize, col: usize) -> Option<usize> {
        SymbolicCholesky::position(self, row, col)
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
/// Generic, not `dyn`: the two passes of [`build_pattern`] inline their closures.
fn for_each_entry(kind: Kind, d: usize, n: usize, edges: &[Edge], mut f: impl FnMut(usize, usize)) {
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
    let entries = KindEntries { kind, d, n, edges };
    build(kind_dim(kind, d, n), &entries, arena)
}

/// [`build_pattern`] in another order: the upper triangle of P A P^T, entry (i, j) of A at
/// (iperm[i], iperm[j]), so that an analysis in that order need not permute A's pattern.
/// `iperm` must be a permutation of 0..dim (the inverse of the analysis' order).
pub fn build_pattern_permuted<'a>(
    kind: Kind,
    d: usize,
    n: usize,
    edges: &[Edge],
    iperm: &[u32],
    arena: &mut Arena<'a>,
) -> Result<Pattern<'a>, OutOfMemory> {
    let entries = Permuted {
        inner: KindEntries { kind, d, n, edges },
        iperm,
    };
    build(kind_dim(kind, d, n), &entries, arena)
}

/// The pattern of the pose graph, one node per pose: its diagonal and one entry per edge (no pose
/// pinned). Each of the three matrices is this graph with every node replaced by its unknowns.
pub fn pose_pattern<'a>(
    n: usize,
    edges: &[Edge],
    arena: &mut Arena<'a>,
) -> Result<Pattern<'a>, OutOfMemory> {
    build(n, &PoseEntries { n, edges }, arena)
}

/// What generates a pattern's upper entries (duplicates allowed), for [`build`].
trait Entries {
    /// Call `f(row, col)` for every entry.
    fn each(&self, f: impl FnMut(usize, usize));
}

struct KindEntries<'e> {
    kind: Kind,
    d: usize,
    n: usize,
    edges: &'e [Edge],
}

impl Entries for KindEntries<'_> {
    fn each(&self, f: impl FnMut(usize, usize)) {
        for_each_entry(self.kind, self.d, self.n, self.edges, f);
    }
}

/// Another pattern's entries at their permuted places (upper triangle kept).
struct Permuted<'e, E> {
    inner: E,
    iperm: &'e [u32],
}

impl<E: Entries> Entries for Permuted<'_, E> {
    fn each(&self, mut f: impl FnMut(usize, usize)) {
        let ip = self.iperm;
        self.inner.each(|r, c| {
            let (a, b) = (ip[r], ip[c]);
            f(a.min(b) as usize, a.max(b) as usize)
        });
    }
}

struct PoseEntries<'e> {
    n: usize,
    edges: &'e [Edge],
}

impl Entries for PoseEntries<'_> {
    fn each(&self, mut f: impl FnMut(usize, usize)) {
        for k in 0..self.n {
            f(k, k);
        }
        for e in self.edges {
            f(e.i.min(e.j) as usize, e.i.max(e.j) as usize);
        }
    }
}

/// A pattern of order `dim` with the entries of `entries`: count, fill, then sort and
/// deduplicate each column. Generic, so that both passes inline the entries' closures.
fn build<'a>(
    dim: usize,
    entries: &impl Entries,
    arena: &mut Arena<'a>,
) -> Result<Pattern<'a>, OutOfMemory> {
    let col_ptr = arena.idx(dim + 1)?;
    let mut total = 0usize;
    entries.each(|_, c| {
        col_ptr[c + 1] += 1;
        total += 1;
    });
    for c in 0..dim {
        col_ptr[c + 1] += col_ptr[c];
    }
    let rows = arena.idx(total)?;
    // Fill using col_ptr[c] as the insertion cursor, then shift back.
    entries.each(|r, c| {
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

/// Add the exact term `v` at (row, col) of a symmetric matrix stored by its upper triangle.
#[inline]
pub(super) fn add<P: Positions>(p: &P, out: &mut Out<'_>, row: usize, col: usize, v: f64) {
    add_term(p, out, row, col, v, 0.0);
}

/// Add the term fl(a b) at (row, col): one rounding, whose exact error fma gives.
#[inline]
pub(super) fn add_prod<P: Positions>(
    p: &P,
    out: &mut Out<'_>,
    row: usize,
    col: usize,
    a: f64,
    b: f64,
) {
    let v = a * b;
    let err = if out.errors.is_some() {
        libm::fabs(libm::fma(a, b, -v)) + UNDERFLOW
    } else {
        0.0
    };
    add_term(p, out, row, col, v, err);
}

/// Add the term fl(fl(a b) c) at (row, col): with a b = v1 + e1 and v1 c = v + e2 exactly,
/// a b c - v = e2 + e1 c, bounded by |e2| + |e1| |c| (the product rounded, hence the 1 + 2u).
#[inline]
pub(super) fn add_prod3<P: Positions>(
    p: &P,
    out: &mut Out<'_>,
    row: usize,
    col: usize,
    a: f64,
    b: f64,
    c: f64,
) {
    let v1 = a * b;
    let v = v1 * c;
    let err = if out.errors.is_some() {
        let (e1, e2) = (libm::fma(a, b, -v1), libm::fma(v1, c, -v));
        libm::fabs(e2) + libm::fabs(e1) * libm::fabs(c) * (1.0 + f64::EPSILON) + 2.0 * UNDERFLOW
    } else {
        0.0
    };
    add_term(p, out, row, col, v, err);
}

/// fma's error term is exact unless it underflows, and then off by at most half the smallest
/// subnormal.
const UNDERFLOW: f64 = f64::from_bits(1);

#[inline]
fn add_term<P: Positions>(p: &P, out: &mut Out<'_>, row: usize, col: usize, v: f64, err: f64) {
    // Every entry written here is generated by `for_each_entry`, so it is in the pattern.
    let Some(k) = p.position(row, col) else {
        return;
    };
    if out.abs {
        out.values[k] += libm::fabs(v);
        return;
    }
    let s = out.values[k];
    let sum = s + v;
    out.values[k] = sum;
    if let Some(rows) = out.errors.as_deref_mut() {
        // TwoSum: s + v = sum + e exactly (Knuth), so the entry's exact value minus its computed
        // one is the sum of these e and of the terms' product errors.
        let bv = sum - s;
        let e = (s - (sum - bv)) + (v - bv);
        let total = libm::fabs(e) + err;
        // The error matrix is symmetric: an upper entry counts in its row and its column.
        if let Some(r) = rows.get_mut(row) {
            *r += total;
        }
        if row != col {
            if let Some(c) = rows.get_mut(col) {
                *c += total;
            }
        }
    }
}

/// Destination of an assembly: the values, or (`abs`) the sums of the terms' absolute values,
/// which bound the rounding error of the assembly itself a priori. With `errors`, the values are
/// assembled exactly as without (the same operations in the same order) and the absolute values
/// of their exact rounding errors are summed per row (original order): the absolute row sums of
/// the assembly error matrix fl(A) - A, a posteriori.
pub(super) struct Out<'v> {
    pub values: &'v mut [f64],
    pub abs: bool,
    pub errors: Option<&'v mut [f64]>,
}
