//! ROUNDSOLUTION (Algorithm 2): from Y in St(d, r)^n to R^ in SO(d)^n via the rank-d truncated SVD.

use crate::dense::{det, nearest_rotation, sym_eig, DenseError, MAX_SMALL};
use crate::stiefel::Shape;

/// Singular values of Y (decreasing), from the eigenvalues of the r x r Gram matrix Y Y^T.
pub struct Spectrum {
    /// sigma_1 >= ... >= sigma_r.
    pub singular_values: [f64; MAX_SMALL],
    /// r.
    pub r: usize,
}

impl Spectrum {
    /// Numerical rank: singular values above `rel_tol * sigma_1`.
    pub fn rank(&self, rel_tol: f64) -> usize {
        let top = self.singular_values[0];
        self.singular_values[..self.r]
            .iter()
            .filter(|&&s| s > rel_tol * top)
            .count()
    }
}

/// Round Y (r x dn column-major) to R^ (d x dn column-major, block i at [i d^2, (i+1) d^2)).
/// Returns the singular values of Y (rank information for the exactness report).
pub fn round_solution(y: &[f64], shape: Shape, rot: &mut [f64]) -> Result<Spectrum, DenseError> {
    let (r, d, n) = (shape.r, shape.d, shape.n);
    if r > MAX_SMALL || r < d {
        return Err(DenseError::TooLarge);
    }
    let cols = d * n;
    // G = Y Y^T (r x r).
    let mut g = [0.0f64; MAX_SMALL * MAX_SMALL];
    for c in 0..cols {
        let yc = &y[c * r..c * r + r];
        for q in 0..r {
            for p in 0..=q {
                g[q * r + p] += yc[p] * yc[q];
            }
        }
    }
    for q in 0..r {
        for p in 0..q {
            g[p * r + q] = g[q * r + p];
        }
    }
    let mut w = [0.0f64; MAX_SMALL];
    let mut u = [0.0f64; MAX_SMALL * MAX_SMALL];
    sym_eig(&g[..r * r], r, &mut w, &mut u)?;
    // R_bar = U_d^T Y = Xi_d V_d^T (46).
    for c in 0..cols {
        let yc = &y[c * r..c * r + r];
        for a in 0..d {
            let mut s = 0.0;
            for p in 0..r {
                s += u[a * r + p] * yc[p];
            }
            rot[c * d + a] = s;
        }
    }
    // Majority orientation: flip the last row if most blocks have negative determinant.
    let positive = (0..n)
        .filter(|&i| det(&rot[i * d * d..(i + 1) * d * d], d) > 0.0)
        .count();
    if positive < n.div_ceil(2) {
        for c in 0..cols {
            rot[c * d + d - 1] = -rot[c * d + d - 1];
        }
    }
    let mut tmp = [0.0f64; 9];
    for i in 0..n {
        let blk = &mut rot[i * d * d..(i + 1) * d * d];
        // A singular block (possible far from exactness) still yields a rotation (identity fallback).
        match nearest_rotation(blk, d, &mut tmp) {
            Ok(()) | Err(DenseError::Singular) => blk.copy_from_slice(&tmp[..d * d]),
            Err(e) => return Err(e),
        }
    }
    let mut spectrum = Spectrum {
        singular_values: [0.0; MAX_SMALL],
        r,
    };
    for k in 0..r {
        spectrum.singular_values[k] = libm::sqrt(w[k].max(0.0));
    }
    Ok(spectrum)
}
