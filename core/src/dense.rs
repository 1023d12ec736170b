//! Small dense kernels on fixed-size stack buffers (no allocation): a cyclic Jacobi eigensolver for
//! symmetric matrices up to [`MAX_SMALL`] (r x r Gram matrices in rounding, d x d in retraction), the
//! polar factor, and the nearest rotation. Jacobi is slow asymptotically but exact to roundoff,
//! deterministic and branch-simple on these sizes.

use crate::graph::MAX_D;

/// Largest matrix order these kernels accept (the staircase rank is capped by it).
pub const MAX_SMALL: usize = 16;

/// A small-kernel failure: non-finite input or no convergence (both mean bad numbers upstream).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DenseError {
    /// A NaN or infinity in the input.
    NonFinite,
    /// Jacobi sweeps did not converge.
    NoConvergence,
    /// Order above [`MAX_SMALL`].
    TooLarge,
    /// A matrix that must be full rank is (numerically) singular.
    Singular,
}

/// Eigen-decomposition of the symmetric k x k matrix `a` (column-major, first k*k entries, only
/// read). Eigenvalues in decreasing order go to `w[..k]`, eigenvectors to the columns of `v` (k x k,
/// column-major, its first k*k entries); shorter `w` or `v` are `TooLarge`.
///
/// The working copy lives on a buffer of the order's size, in a frame of its own for the large
/// orders: the d x d blocks of retraction and rounding (most calls, and all of them on firmware at
/// rank d) neither clear 2 KiB each nor carry it on the stack.
pub fn sym_eig(a: &[f64], k: usize, w: &mut [f64], v: &mut [f64]) -> Result<(), DenseError> {
    if k > MAX_SMALL || a.len() < k * k || w.len() < k || v.len() < k * k {
        return Err(DenseError::TooLarge);
    }
    if k == 3 {
        // The 3D retraction's and rounding's size, fixed at compile time: the same operations
        // with the loops unrolled and the bounds checks folded away.
        jacobi::<3>(a, k, w, v, &mut [0.0f64; MAX_D * MAX_D])
    } else if k <= MAX_D {
        jacobi::<0>(a, k, w, v, &mut [0.0f64; MAX_D * MAX_D])
    } else {
        jacobi_large(a, k, w, v)
    }
}

/// [`jacobi`] with a working copy of up to [`MAX_SMALL`]^2 entries.
#[inline(never)]
fn jacobi_large(a: &[f64], k: usize, w: &mut [f64], v: &mut [f64]) -> Result<(), DenseError> {
    jacobi::<0>(a, k, w, v, &mut [0.0f64; MAX_SMALL * MAX_SMALL])
}

/// [`sym_eig`] on the working copy `m` (at least k*k entries; the caller checked the lengths).
/// `K` > 0 is k known at compile time (a different `k` is an error); 0 takes `k` as given.
///
/// About 100 lines because the algorithm is: cyclic Jacobi sweeps with Rutishauser's rotations on
/// one local copy, then the eigenpairs sorted. Never inlined: inlined into its callers, the
/// unrolled d = 3 sweep grew the Cortex-M7 image's stack high-water mark by 184 bytes (32 as it is).
#[inline(never)]
fn jacobi<const K: usize>(
    a: &[f64],
    k: usize,
    w: &mut [f64],
    v: &mut [f64],
    m: &mut [f64],
) -> Result<(), DenseError> {
    if K > 0 && k != K {
        return Err(DenseError::TooLarge);
    }
    let k = if K > 0 { K } else { k };
    let (a, w, v) = (&a[..k * k], &mut w[..k], &mut v[..k * k]);
    let m = &mut m[..k * k];
    let mut scale: f64 = 0.0;
    for c in 0..k {
        for r in 0..k {
            // Symmetrize so the caller's rounding asymmetry cannot stall convergence.
            let x = 0.5 * (a[c * k + r] + a[r * k + c]);
            if !x.is_finite() {
                return Err(DenseError::NonFinite);
            }
            m[c * k + r] = x;
            scale = scale.max(libm::fabs(x));
        }
    }
    v[..k * k].fill(0.0);
    for c in 0..k {
        v[c * k + c] = 1.0;
    }
    if scale == 0.0 {
        w[..k].fill(0.0);
        return Ok(());
    }
    // Off-diagonal entries below a few ulps of the scale are rounding noise: stop there.
    let tol = scale * 4.0 * f64::EPSILON;
    let mut converged = false;
    for _sweep in 0..60 {
        let mut off: f64 = 0.0;
        for q in 1..k {
            for p in 0..q {
                off = off.max(libm::fabs(m[q * k + p]));
            }
        }
        if off <= tol {
            converged = true;
            break;
        }
        for q in 1..k {
            for p in 0..q {
                let apq = m[q * k + p];
                if libm::fabs(apq) <= tol {
                    continue;
                }
                let app = m[p * k + p];
                let aqq = m[q * k + q];
                // Rutishauser's stable rotation angle.
                let theta = (aqq - app) / (2.0 * apq);
                let t = libm::copysign(1.0, theta)
                    / (libm::fabs(theta) + libm::sqrt(theta * theta + 1.0));
                let c = 1.0 / libm::sqrt(t * t + 1.0);
                let s = t * c;
                for i in 0..k {
                    let mip = m[p * k + i];
                    let miq = m[q * k + i];
                    m[p * k + i] = c * mip - s * miq;
                    m[q * k + i] = s * mip + c * miq;
                }
                for i in 0..k {
                    let mpi = m[i * k + p];
                    let mqi = m[i * k + q];
                    m[i * k + p] = c * mpi - s * mqi;
                    m[i * k + q] = s * mpi + c * mqi;
                }
                for i in 0..k {
                    let vip = v[p * k + i];
                    let viq = v[q * k + i];
                    v[p * k + i] = c * vip - s * viq;
                    v[q * k + i] = s * vip + c * viq;
                }
            }
        }
    }
    if !converged {
        return Err(DenseError::NoConvergence);
    }
    for i in 0..k {
        w[i] = m[i * k + i];
    }
    // Selection sort by decreasing eigenvalue, moving eigenvector columns along (k <= 16).
    for i in 0..k {
        let mut best = i;
        for j in i + 1..k {
            if w[j] > w[best] {
                best = j;
            }
        }
        if best != i {
            w.swap(i, best);
            for r in 0..k {
                v.swap(i * k + r, best * k + r);
            }
        }
    }
    Ok(())
}

/// A^T A (d x d, column-major) of the r x d column-major block `a`.
fn gram(a: &[f64], r: usize, d: usize) -> [f64; MAX_D * MAX_D] {
    let mut g = [0.0f64; MAX_D * MAX_D];
    for p in 0..d {
        for q in 0..d {
            let mut s = 0.0;
            for i in 0..r {
                s += a[p * r + i] * a[q * r + i];
            }
            g[q * d + p] = s;
        }
    }
    g
}

/// Polar factor of the r x d block `a` (column-major, leading dimension r), written to `out`:
/// a (a^T a)^{-1/2}, the closest matrix with orthonormal columns (Stiefel projection).
pub fn stiefel_projection(
    a: &[f64],
    r: usize,
    d: usize,
    out: &mut [f64],
) -> Result<(), DenseError> {
    if d > MAX_D || r > MAX_SMALL || a.len() < r * d || out.len() < r * d {
        return Err(DenseError::TooLarge);
    }
    if d == 3 {
        project::<3>(a, r, d, out)
    } else {
        project::<0>(a, r, d, out)
    }
}

/// [`stiefel_projection`] after its checks; `D` > 0 is d known at compile time (as in
/// [`jacobi`]): the same operations either way.
fn project<const D: usize>(
    a: &[f64],
    r: usize,
    d: usize,
    out: &mut [f64],
) -> Result<(), DenseError> {
    if D > 0 && d != D {
        return Err(DenseError::TooLarge);
    }
    let d = if D > 0 { D } else { d };
    let g = gram(a, r, d);
    let h = if d == 2 {
        inv_sqrt_2x2(&g)?
    } else {
        inv_sqrt_eig(&g, d)?
    };
    for q in 0..d {
        for i in 0..r {
            let mut s = 0.0;
            for p in 0..d {
                s += a[p * r + i] * h[q * d + p];
            }
            out[q * r + i] = s;
        }
    }
    Ok(())
}

/// A Gram matrix whose smallest eigenvalue is below this times its largest has lost rank.
const GRAM_RANK_TOL: f64 = 1e-24;

/// g^{-1/2} for a d x d Gram matrix g, by its eigen-decomposition V diag(w^{-1/2}) V^T.
fn inv_sqrt_eig(g: &[f64; MAX_D * MAX_D], d: usize) -> Result<[f64; MAX_D * MAX_D], DenseError> {
    let mut w = [0.0; MAX_D];
    let mut v = [0.0; MAX_D * MAX_D];
    sym_eig(&g[..d * d], d, &mut w, &mut v)?;
    if !(w[d - 1] > w[0] * GRAM_RANK_TOL) || w[d - 1] <= 0.0 {
        return Err(DenseError::Singular);
    }
    let mut sq = [0.0f64; MAX_D];
    for (x, &wl) in sq.iter_mut().zip(&w[..d]) {
        *x = libm::sqrt(wl);
    }
    let mut h = [0.0f64; MAX_D * MAX_D];
    for p in 0..d {
        for q in 0..d {
            let mut s = 0.0;
            for l in 0..d {
                s += v[l * d + p] * v[l * d + q] / sq[l];
            }
            h[q * d + p] = s;
        }
    }
    Ok(h)
}

/// g^{-1/2} for a 2 x 2 Gram matrix g (column-major in the first four entries), in closed form:
/// for c = g / tr g (so that det c cannot underflow), sqrt(c) = (c + s I) / t with s = sqrt(det c),
/// t = sqrt(1 + 2 s) (Cayley-Hamilton), so g^{-1/2} = adj(c + s I) / (s t sqrt(tr g)). The rank
/// test is the eigen path's, through lambda_min lambda_max = det c and lambda_max <= 1.
fn inv_sqrt_2x2(g: &[f64; MAX_D * MAX_D]) -> Result<[f64; MAX_D * MAX_D], DenseError> {
    let tr = g[0] + g[3];
    if !tr.is_finite() || g[1..3].iter().any(|x| !x.is_finite()) {
        return Err(DenseError::NonFinite);
    }
    if !(tr > 0.0) {
        return Err(DenseError::Singular);
    }
    let (c00, c01, c11) = (g[0] / tr, 0.5 * (g[1] + g[2]) / tr, g[3] / tr);
    let det = c00 * c11 - c01 * c01;
    if !(det > GRAM_RANK_TOL) {
        return Err(DenseError::Singular);
    }
    let s = libm::sqrt(det);
    let st = s * libm::sqrt(1.0 + 2.0 * s) * libm::sqrt(tr);
    let mut h = [0.0f64; MAX_D * MAX_D];
    h[0] = (c11 + s) / st;
    h[1] = -c01 / st;
    h[2] = h[1];
    h[3] = (c00 + s) / st;
    Ok(h)
}

/// Determinant of a column-major d x d matrix (d = 2 or 3).
pub fn det(m: &[f64], d: usize) -> f64 {
    if d == 2 {
        m[0] * m[3] - m[2] * m[1]
    } else {
        m[0] * (m[4] * m[8] - m[7] * m[5]) - m[3] * (m[1] * m[8] - m[7] * m[2])
            + m[6] * (m[1] * m[5] - m[4] * m[2])
    }
}

/// [`nearest_rotation`] in 2D, in closed form: R(theta) maximizes tr(R^T m) = cos theta (a + d) +
/// sin theta (c - b) for m = [a b; c d], so (cos, sin) is (a + d, c - b) normalized. Halved and
/// scaled by their larger magnitude first, so neither the sum nor the norm can overflow. When both
/// vanish (m a scaled reflection, or 0) every rotation is nearest: the identity, as for m = 0.
fn nearest_rotation_2d(m: &[f64], out: &mut [f64]) {
    let p = 0.5 * m[0] + 0.5 * m[3];
    let q = 0.5 * m[1] - 0.5 * m[2];
    let s = libm::fabs(p).max(libm::fabs(q));
    let (c, sn) = if s > 0.0 {
        let (p, q) = (p / s, q / s);
        let h = libm::sqrt(p * p + q * q);
        (p / h, q / h)
    } else {
        (1.0, 0.0)
    };
    out[..4].copy_from_slice(&[c, sn, -sn, c]);
}

/// NEARESTROTATION of Algorithm 2: the closest element of SO(d) to the d x d matrix `m`
/// (column-major) in Frobenius norm: in closed form for d = 2, else [`nearest_rotation_svd`].
pub fn nearest_rotation(m: &[f64], d: usize, out: &mut [f64]) -> Result<(), DenseError> {
    if d == 2 && m.len() >= 4 && out.len() >= 4 {
        if m[..4].iter().any(|x| !x.is_finite()) {
            return Err(DenseError::NonFinite);
        }
        nearest_rotation_2d(m, out);
        return Ok(());
    }
    nearest_rotation_svd(m, d, out)
}

/// [`nearest_rotation`] for any d <= 3 by the SVD m = U S V^T: U diag(1, .., det(U V^T)) V^T.
pub fn nearest_rotation_svd(m: &[f64], d: usize, out: &mut [f64]) -> Result<(), DenseError> {
    if d > MAX_D || m.len() < d * d || out.len() < d * d {
        return Err(DenseError::TooLarge);
    }
    if m[..d * d].iter().any(|x| !x.is_finite()) {
        return Err(DenseError::NonFinite);
    }
    // SVD via the eigen-decomposition of m^T m = V S^2 V^T, then U_k = m v_k / s_k; the smallest
    // singular direction is completed by a cross product / orthogonal complement so a rank-deficient
    // input still yields a rotation.
    let g = gram(m, d, d);
    let mut w = [0.0; MAX_D];
    let mut v = [0.0; MAX_D * MAX_D];
    sym_eig(&g[..d * d], d, &mut w, &mut v)?;
    let mut vv = [0.0f64; MAX_D * MAX_D];
    for c in 0..d {
        for r in 0..d {
            vv[c * d + r] = v[c * d + r];
        }
    }
    let mut u = [0.0f64; MAX_D * MAX_D];
    let top = libm::sqrt(w[0].max(0.0));
    if !(top > 0.0) {
        // m = 0: every rotation is nearest; return the identity.
        out[..d * d].fill(0.0);
        for k in 0..d {
            out[k * d + k] = 1.0;
        }
        return Ok(());
    }
    for k in 0..d - 1 {
        let s = libm::sqrt(w[k].max(0.0));
        for i in 0..d {
            let mut acc = 0.0;
            for p in 0..d {
                acc += m[p * d + i] * vv[k * d + p];
            }
            u[k * d + i] = if s > top * 1e-300 { acc / s } else { 0.0 };
        }
        // Re-orthogonalise against previous columns (Gram-Schmidt) for rank-deficient inputs.
        for j in 0..k {
            let mut dot = 0.0;
            for i in 0..d {
                dot += u[j * d + i] * u[k * d + i];
            }
            for i in 0..d {
                u[k * d + i] -= dot * u[j * d + i];
            }
        }
        let mut nrm = 0.0;
        for i in 0..d {
            nrm += u[k * d + i] * u[k * d + i];
        }
        let nrm = libm::sqrt(nrm);
        if nrm < 1e-150 {
            // Fall back to a basis vector orthogonal to previous columns.
            return complete_fallback(d, out);
        }
        for i in 0..d {
            u[k * d + i] /= nrm;
        }
    }
    // Last column of U: the unit vector completing a right-handed frame, so det(U) = +1; then flip
    // V's last column if needed so that U V^T is a rotation with det(V) accounted for.
    let last = d - 1;
    if d == 2 {
        u[last * d] = -u[1];
        u[last * d + 1] = u[0];
    } else {
        let (a, b) = ([u[0], u[1], u[2]], [u[3], u[4], u[5]]);
        u[6] = a[1] * b[2] - a[2] * b[1];
        u[7] = a[2] * b[0] - a[0] * b[2];
        u[8] = a[0] * b[1] - a[1] * b[0];
    }
    if det(&vv, d) < 0.0 {
        for i in 0..d {
            vv[last * d + i] = -vv[last * d + i];
        }
    }
    // out = U V^T
    for c in 0..d {
        for r in 0..d {
            let mut s = 0.0;
            for k in 0..d {
                s += u[k * d + r] * vv[k * d + c];
            }
            out[c * d + r] = s;
        }
    }
    Ok(())
}

fn complete_fallback(d: usize, out: &mut [f64]) -> Result<(), DenseError> {
    out[..d * d].fill(0.0);
    for k in 0..d {
        out[k * d + k] = 1.0;
    }
    Err(DenseError::Singular)
}
