//! The incidence-side matrices of Section 3.1 and (21)-(22): the reduced incidence matrix A, the
//! precision diagonal Omega and T~, as explicit CSC (the products never form them; tests do).

use super::PIN;
use crate::graph::Edge;
use crate::sparse::CscRef;
use crate::workspace::{Arena, OutOfMemory, Req};

/// Memory of [`reduced_incidence`]: m + 1 column pointers, at most 2m entries.
pub fn reduced_incidence_req(m: usize) -> Req {
    Req::idx(m + 1 + 2 * m).and(Req::f64s(2 * m))
}

/// The reduced incidence matrix A (Section 3.1) as CSC, n x m: column e = (i, j) holds -1 at the
/// tail i and +1 at the head j, with the row of PIN left out (its entries are structurally absent,
/// so A Omega A^T is the pinned L(W^tau) of [`fill_translational`](super::laplacian::fill_translational) without its identity entry).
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
