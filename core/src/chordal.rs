//! Chordal initialization: the relaxed linear least-squares rotation estimate
//! min sum kappa_ij ||R_j - R_i R~_ij||_F^2 with R_PIN = I, solved with the sparse Cholesky of the
//! pinned connection Laplacian (d right-hand sides), each block then projected to SO(d).

use crate::dense::{nearest_rotation, DenseError};
use crate::graph::Edge;
use crate::matrices::{fill_rotational_pinned, Factor, PIN};
use crate::sparse::SparseError;

/// Chordal failures: a singular system (disconnected graph) or bad numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ChordalError {
    /// The pinned connection Laplacian did not factor or solve.
    Sparse(SparseError),
    /// A block could not be projected.
    Dense(DenseError),
}

/// Rotations R (d x dn column-major) from the chordal relaxation. `factor` must have the
/// rotational pattern; its values are overwritten (refill them before reuse).
pub fn chordal_initialization(
    d: usize,
    n: usize,
    edges: &[Edge],
    factor: &mut Factor<'_>,
    rot: &mut [f64],
) -> Result<(), ChordalError> {
    let (sym, values) = factor.fill_target();
    fill_rotational_pinned(&sym, d, n, edges, values);
    factor.factor().map_err(ChordalError::Sparse)?;
    // Right-hand side B (dn x d row-major) = -L_{k,PIN} for k != PIN, identity for PIN. Row-major
    // X = R^T has exactly the memory layout of R column-major, so the solution lands in place.
    let x = &mut rot[..d * d * n];
    x.fill(0.0);
    for a in 0..d {
        x[(d * PIN + a) * d + a] = 1.0;
    }
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let rm = e.rotation(d);
        if j == PIN && i != PIN {
            for a in 0..d {
                for b in 0..d {
                    x[(d * i + a) * d + b] += e.kappa * rm[b * d + a];
                }
            }
        } else if i == PIN && j != PIN {
            for a in 0..d {
                for b in 0..d {
                    x[(d * j + a) * d + b] += e.kappa * rm[a * d + b];
                }
            }
        }
    }
    factor.solve(x, d).map_err(ChordalError::Sparse)?;
    let mut tmp = [0.0f64; 9];
    for k in 0..n {
        let blk = &mut x[k * d * d..(k + 1) * d * d];
        match nearest_rotation(blk, d, &mut tmp) {
            Ok(()) | Err(DenseError::Singular) => blk.copy_from_slice(&tmp[..d * d]),
            Err(e) => return Err(ChordalError::Dense(e)),
        }
    }
    Ok(())
}
