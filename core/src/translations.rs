//! Translation recovery (20): given rotations R, the optimal translations t* = -vec(R V~^T L(W^tau)^+),
//! by one multi-RHS solve with the cached factor of the pinned translational Laplacian (gauge:
//! the translation of [`PIN`] is 0).

use crate::matrices::{DataMatrices, PIN};
use crate::sparse::SparseError;

/// t* = -vec(R V~^T L(W^tau)^+) (20) for R (d x dn column-major), gauge t_PIN = 0.
/// `t` receives n x d row-major (row i is t_i).
pub fn recover_translations(
    dm: &mut DataMatrices<'_, '_>,
    rot: &[f64],
    t: &mut [f64],
) -> Result<(), SparseError> {
    let (d, n) = (dm.d, dm.n);
    if rot.len() < d * d * n || t.len() < d * n {
        return Err(SparseError::DimensionMismatch {
            expected: d * n,
            found: t.len(),
        });
    }
    let t = &mut t[..d * n];
    t.fill(0.0);
    // rhs = -(V~ R^T): rhs_i -= tau R_i t_e, rhs_j += tau R_i t_e.
    for e in dm.edges {
        let (i, j) = (e.i as usize, e.j as usize);
        for a in 0..d {
            let mut s = 0.0;
            for b in 0..d {
                s += rot[i * d * d + b * d + a] * e.t[b];
            }
            t[i * d + a] -= e.tau * s;
            t[j * d + a] += e.tau * s;
        }
    }
    t[PIN * d..PIN * d + d].fill(0.0);
    dm.translational.solve(t, d)
}

impl DataMatrices<'_, '_> {
    /// t* (20) for rotations R: see [`recover_translations`].
    pub fn recover_translations(&mut self, rot: &[f64], t: &mut [f64]) -> Result<(), SparseError> {
        recover_translations(self, rot, t)
    }
}
