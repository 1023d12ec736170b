//! Verification (Theorem 7, Appendix C): Lambda = SymBlockDiag_d(Q~ Y^T Y), S = Q~ - Lambda, and a
//! proof that lambda_min(S) >= -eta by one sparse LDL^T of the explicit certificate matrix with the
//! translation of PIN pinned and only the rotation block shifted (`../shared/notes-certificate.md`):
//!
//! [ L_r  V_r ; V_r^T  L(G~rho) + Sigma~ - Lambda + eta I ] > 0  <=>  S + eta I > 0.
//!
//! When the factorization fails, [`min_eigenpair`] (block LOBPCG, preconditioned, block size 1 to
//! [`MAX_EIG_BLOCK`] = 5 from `Options::eig_block_size`, default 1) finds the direction of negative
//! curvature that the staircase uses to escape the saddle.

use crate::matrices::{fill_certificate, fill_certificate_eps, CertificateData, Factor, RowFloors};
use crate::sparse::SparseError;
use crate::stiefel::{inner, sub_block_products, Rng, Shape};
use crate::trust_region::{Counters, OptError, Problem};
use crate::workspace::{Arena, OutOfMemory, Req};

/// Result of trying one shift.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShiftTest {
    /// S + eta I factored: lambda_min(S) > -eta (up to `floor`, the factorization's rounding bound).
    Proven {
        /// The shift tried.
        eta: f64,
        /// Rounding floor of the explicit matrix (factorization and assembly), to add to eta.
        floor: f64,
        /// The floor carried through the Schur complement onto S itself: with it added to eta,
        /// lambda_min(S) >= -(eta + floor_schur) holds for the exactly assembled data.
        floor_schur: f64,
        /// The row floors both come from (all zero when no floor was asked for).
        rows: RowFloors,
    },
    /// A non-positive pivot at this (original) column: S + eta I is not positive definite.
    Failed {
        /// Column of the explicit matrix where the pivot failed.
        column: usize,
    },
}

/// Try one shift: fill the explicit certificate with Lambda and eta, factor, report. The rounding
/// floor costs about one more factorization; `floor` = Some((a bound on ||L_r^-1 V_r||_2, the
/// floor that would be small enough)) asks for it (see [`rounding_floor`]), `None` reports 0.
pub fn test_shift(
    factor: &mut Factor<'_>,
    data: &CertificateData<'_>,
    eta: f64,
    floor: Option<(f64, f64)>,
) -> Result<ShiftTest, SparseError> {
    let (sym, values) = factor.fill_target();
    fill_certificate(&sym, data, eta, values);
    match factor.factor() {
        Ok(()) => {
            let (floor, floor_schur, rows) = match floor {
                Some((a, enough)) => rounding_floor(factor, data, eta, a, enough),
                None => (0.0, 0.0, RowFloors::default()),
            };
            Ok(ShiftTest::Proven {
                eta,
                floor,
                floor_schur,
                rows,
            })
        }
        Err(SparseError::NotPositiveDefinite { column }) => Ok(ShiftTest::Failed { column }),
        Err(e) => Err(e),
    }
}

/// Floating-point floor of a successful shift test, per unit of shift: with rho_i the row floors
/// of [`Factor::row_floors`] (factorization residual + exact assembly error, row by row), the
/// exactly assembled matrix M(eta) of the data satisfies M(eta) + diag(rho) >= L D L^T >= 0.
///
/// Returns (floor, floor_schur), both to be added to eta and multiplied by d n in the bound, and
/// the row floors they come from.
/// * `floor` = sum_i rho_i / (d n) over all rows: each row's error counted once at unit weight.
///   For the rotation rows this is exact accounting: tr(diag(rho_R) Z) = sum rho_i for every Z
///   with unit diagonal (diag(R^T R) = 1), so it replaces d n max_i rho_i. Translation rows are
///   counted the same way, which does not cover how the Schur complement amplifies them.
/// * `floor_schur` covers it: for a rotation direction x the minimizing translations t have
///   ||t|| <= a ||x|| (`amplification` >= ||L_r^-1 V_r||_2), so x^T (S + eta I) x =
///   z^T M(eta) z >= -sum_t rho_i t_i^2 - sum_R rho_i x_i^2, which is at least
///   -(max_t rho_i a^2) ||x||^2 - sum_R rho_i x_i^2: the dual bound holds with eta +
///   floor_schur, floor_schur = max_t rho_i a^2 + sum_R rho_i / (d n) (no cross term: the row
///   sums already hold it).
pub fn rounding_floor(
    factor: &mut Factor<'_>,
    data: &CertificateData<'_>,
    eta: f64,
    amplification: f64,
    enough: f64,
) -> (f64, f64, RowFloors) {
    let dn = (data.d * data.n) as f64;
    let rows = factor.row_floors(data, eta, 0.0, enough);
    let a = amplification;
    let floor = (rows.rot_sum + rows.trans_sum) / dn;
    let schur = rows.rot_sum / dn + rows.trans_max * a * a;
    (
        if floor.is_nan() { f64::INFINITY } else { floor },
        if schur.is_nan() { f64::INFINITY } else { schur },
        rows,
    )
}

/// A shift test that is rigorous in floating point (issue #9, item 5): factor the certificate
/// matrix with `eps` subtracted from its translation diagonal. Returns the row floors of that
/// factorization when it succeeds and every translation row's floor is at most `eps`; then, with
/// M(eta) the exact matrix of the data (exact L_r, V_r, S22, Lambda as given),
///
///   S + eta I + diag(rho_R) >= 0  exactly,  so  p*_SDP >= tr(Lambda) - eta d n - sum_R rho_i.
///
/// Proof: the factored C is fl(M(eta) - diag(eps I, 0)) = M(eta) - diag(eps I, 0) + E_a, with
/// E_a the assembly error (the subtraction's rounding included: it is one more term of the fill),
/// and L D L^T = C - R with D > 0. So M(eta) = L D L^T + diag(eps I, 0) + R - E_a, and with the
/// row bound x^T (R - E_a) x >= -sum_i rho_i x_i^2 ([`Factor::row_floors`]),
/// M(eta) >= diag((eps - rho_t) I, -rho_R) >= diag(0, -rho_R) when rho_t <= eps. L_r is positive
/// definite (connected graph, tau > 0), so the Schur complement of M(eta) + diag(0, rho_R) onto
/// the rotations, S + eta I + diag(rho_R), is positive semidefinite; and tr(diag(rho_R) Z) =
/// sum_R rho_i for every Z with unit diagonal. The Schur complement's amplification of the
/// translational error is carried by the factorization itself: it succeeds only when eta covers
/// eps ||L_r^-1 V_r x||^2 in the directions x where S is small, not the worst case over all x.
/// `enough` as in [`Factor::row_floors`] (0 forces the a posteriori residual when possible).
pub fn rigorous_shift_test(
    factor: &mut Factor<'_>,
    data: &CertificateData<'_>,
    eta: f64,
    eps: f64,
    enough: f64,
) -> Result<Option<RowFloors>, SparseError> {
    if !(eps > 0.0 && eps.is_finite()) {
        return Ok(None);
    }
    let (sym, values) = factor.fill_target();
    fill_certificate_eps(&sym, data, eta, eps, values);
    match factor.factor() {
        Ok(()) => {
            let rows = factor.row_floors(data, eta, eps, enough);
            Ok((rows.trans_max <= eps && rows.rot_sum.is_finite()).then_some(rows))
        }
        Err(SparseError::NotPositiveDefinite { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

/// Largest LOBPCG block: the Rayleigh-Ritz basis [X, W, P] has 3 b <= [`crate::dense::MAX_SMALL`]
/// columns.
pub const MAX_EIG_BLOCK: usize = crate::dense::MAX_SMALL / 3;

/// Vectors of one block kind: X, S X, W, S W, P, S P and two blocks for the update.
const BLOCKS: usize = 8;

/// Memory of [`min_eigenpair`] with block size `b`: eight blocks of b vectors and one more vector,
/// each of d n entries.
pub fn eig_req(d: usize, n: usize, b: usize) -> Req {
    Req::f64s((BLOCKS * b.clamp(1, MAX_EIG_BLOCK) + 1) * d * n)
}

/// Scratch for the eigen-solver, in one buffer.
pub struct EigScratch<'a> {
    buf: &'a mut [f64],
    len: usize,
    b: usize,
}

impl<'a> EigScratch<'a> {
    /// Carve from an arena for block size `b` (clamped to 1..=[`MAX_EIG_BLOCK`]).
    pub fn new(d: usize, n: usize, b: usize, arena: &mut Arena<'a>) -> Result<Self, OutOfMemory> {
        let b = b.clamp(1, MAX_EIG_BLOCK);
        Ok(EigScratch {
            buf: arena.f64s(eig_req(d, n, b).f64s)?,
            len: d * n,
            b,
        })
    }

    /// The eigenvector estimate of the smallest Ritz value (unit norm).
    pub fn vector(&self) -> &[f64] {
        &self.buf[..self.len]
    }
}

/// When [`min_eigenpair`] stops, besides its iteration limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigStop {
    /// Converged: ||S x - theta x|| <= rel_tol * (the largest |Ritz value| seen).
    pub rel_tol: f64,
    /// Usable: theta < `below` and its last decrease was at most `stall` |theta|.
    pub below: f64,
    /// See `below`.
    pub stall: f64,
}

impl EigStop {
    /// Stop on the residual tolerance only.
    pub const fn residual(rel_tol: f64) -> Self {
        EigStop {
            rel_tol,
            below: f64::NEG_INFINITY,
            stall: 0.0,
        }
    }

    /// For a saddle escape after S + eta I failed to factor (so lambda_min(S) < -eta): a Ritz
    /// value below -eta / 2 is a usable direction (the reference's rule); waiting until it has
    /// stopped improving (a decrease of at most `stall` |theta| per iteration: within about 20%
    /// of lambda_min at stall 0.03 and a convergence rate of 0.85) keeps the escape step long.
    pub fn escape(eta: f64, rel_tol: f64, stall: f64) -> Self {
        EigStop {
            rel_tol,
            below: -0.5 * eta,
            stall,
        }
    }
}

/// Why the eigen-solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EigEnd {
    /// The residual tolerance was met.
    Converged,
    /// A usable Ritz value stopped improving ([`EigStop::below`]).
    Usable,
    /// The iteration limit (or the wall-time budget) ran out.
    Limit,
    /// The search space collapsed (no new directions).
    Exhausted,
}

/// Outcome of the eigen-solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigResult {
    /// Smallest Ritz value (an upper bound on lambda_min(S)).
    pub theta: f64,
    /// Residual norm ||S x - theta x|| of its vector.
    pub residual: f64,
    /// Why it stopped.
    pub end: EigEnd,
    /// Iterations used.
    pub iterations: u64,
}

// Block kinds inside EigScratch::buf.
const X: usize = 0;
const AX: usize = 1;
const W: usize = 2;
const AW: usize = 3;
const P: usize = 4;
const AP: usize = 5;
const N1: usize = 6;
const N2: usize = 7;

/// Offset of vector `k` of block kind `blk`.
#[inline]
fn at(blk: usize, k: usize, b: usize, len: usize) -> usize {
    (blk * b + k) * len
}

fn dot_in(buf: &[f64], i: usize, j: usize, len: usize) -> f64 {
    inner(&buf[i..i + len], &buf[j..j + len])
}

/// buf[dst..] += c * buf[src..] (two distinct vectors of one buffer).
fn axpy_in(buf: &mut [f64], dst: usize, src: usize, c: f64, len: usize) {
    for t in 0..len {
        buf[dst + t] += c * buf[src + t];
    }
}

/// Copy the first `count` vectors of two block kinds (vectors and images) onto two others.
fn copy_blocks(
    buf: &mut [f64],
    from: (usize, usize),
    to: (usize, usize),
    count: usize,
    b: usize,
    len: usize,
) {
    for j in 0..count {
        for (src, dst) in [(from.0, to.0), (from.1, to.1)] {
            let s = at(src, j, b, len);
            buf.copy_within(s..s + len, at(dst, j, b, len));
        }
    }
}

/// Orthonormalize vector `v` (and its image `av`, consistently) against the unit vectors `basis`
/// (with images), Gram-Schmidt twice. Returns false if `v` was (numerically) in their span.
fn orthonormalize_in(
    buf: &mut [f64],
    v: usize,
    av: usize,
    basis: &[(usize, usize)],
    len: usize,
) -> bool {
    let before = libm::sqrt(dot_in(buf, v, v, len));
    for _ in 0..2 {
        for &(q, aq) in basis {
            let c = dot_in(buf, v, q, len);
            axpy_in(buf, v, q, -c, len);
            axpy_in(buf, av, aq, -c, len);
        }
    }
    let nv = libm::sqrt(dot_in(buf, v, v, len));
    if !(nv > 1e-10 * before) || !nv.is_finite() {
        return false;
    }
    for t in 0..len {
        buf[v + t] /= nv;
        buf[av + t] /= nv;
    }
    true
}

/// out_vec = S * buf[v..v+len] via the scratch vector at `tmp` (the product cannot alias).
#[allow(clippy::too_many_arguments)]
fn s_product_in<Pr: Problem>(
    problem: &mut Pr,
    lambda: &[f64],
    shape: Shape,
    buf: &mut [f64],
    v: usize,
    out: usize,
    tmp: usize,
    counters: &mut Counters,
) -> Result<(), OptError> {
    let len = shape.len();
    buf.copy_within(v..v + len, tmp);
    let (head, tail) = buf.split_at_mut(tmp);
    problem.q_product(&tail[..len], shape, &mut head[out..out + len])?;
    counters.q_products += 1;
    sub_block_products(&tail[..len], lambda, shape, &mut head[out..out + len]);
    Ok(())
}

/// Smallest eigenpair of S = Q~ - Lambda by block LOBPCG (Knyazev 2001) with the block size of the
/// scratch, preconditioned with the problem's preconditioner, from a seeded random start. Only the
/// smallest Ritz pair is wanted (the saddle-escape direction); the others accelerate it. It stops
/// as `stop` says; `max_iterations` is a hard limit.
///
/// Long (about 160 lines) because the algorithm is: one LOBPCG iteration (residuals, their
/// preconditioning and orthonormalization, Rayleigh-Ritz on [X, W, P], the update of X and P) is
/// one pass over shared block scratch; split into steps it would pass that scratch around whole.
#[allow(clippy::too_many_arguments)]
pub fn min_eigenpair<Pr: Problem>(
    problem: &mut Pr,
    lambda: &[f64],
    d: usize,
    n: usize,
    max_iterations: u64,
    stop: EigStop,
    seed: u64,
    counters: &mut Counters,
    s: &mut EigScratch<'_>,
) -> Result<EigResult, OptError> {
    type Cols = heapless::Vec<(usize, usize), { crate::dense::MAX_SMALL }>;
    let shape = Shape { r: 1, d, n };
    let (len, b) = (s.len, s.b);
    let buf = &mut *s.buf;
    let tmp = BLOCKS * b * len;
    // Random start block, orthonormalized, with its images.
    let mut rng = Rng::new(seed);
    let mut nx = 0usize;
    for _ in 0..b {
        let (xv, axv) = (at(X, nx, b, len), at(AX, nx, b, len));
        for t in 0..len {
            buf[xv + t] = rng.normal();
        }
        s_product_in(problem, lambda, shape, buf, xv, axv, tmp, counters)?;
        let basis: Cols = (0..nx)
            .map(|k| (at(X, k, b, len), at(AX, k, b, len)))
            .collect();
        if orthonormalize_in(buf, xv, axv, &basis, len) {
            nx += 1;
        }
    }
    if nx == 0 {
        return Err(OptError::NonFinite);
    }
    let mut np = 0usize;
    let mut iterations = 0u64;
    let mut scale: f64 = 0.0;
    let mut previous = f64::INFINITY;
    loop {
        let theta = dot_in(buf, at(X, 0, b, len), at(AX, 0, b, len), len);
        // Residuals r_k = S x_k - theta_k x_k into W (the first is the one that must converge).
        for k in 0..nx {
            let (x, ax, w) = (at(X, k, b, len), at(AX, k, b, len), at(W, k, b, len));
            let th = dot_in(buf, x, ax, len);
            scale = scale.max(libm::fabs(th));
            for t in 0..len {
                buf[w + t] = buf[ax + t] - th * buf[x + t];
            }
        }
        let residual = libm::sqrt(dot_in(buf, at(W, 0, b, len), at(W, 0, b, len), len));
        if !theta.is_finite() || !residual.is_finite() {
            return Err(OptError::NonFinite);
        }
        // Rayleigh-Ritz keeps X in the basis, so theta never increases.
        let stalled = previous - theta <= stop.stall * libm::fabs(theta);
        previous = theta;
        let end = if residual <= stop.rel_tol * scale.max(1e-300) {
            Some(EigEnd::Converged)
        } else if theta < stop.below && stalled {
            Some(EigEnd::Usable)
        } else if iterations >= max_iterations || problem.out_of_time() {
            Some(EigEnd::Limit)
        } else {
            None
        };
        if let Some(end) = end {
            return Ok(EigResult {
                theta,
                residual,
                end,
                iterations,
            });
        }
        iterations += 1;
        counters.eig_iterations += 1;
        // W = preconditioned residuals, orthonormalized against X and each other, with images.
        let mut basis: Cols = (0..nx)
            .map(|k| (at(X, k, b, len), at(AX, k, b, len)))
            .collect();
        let mut nw = 0usize;
        for k in 0..nx {
            let (src, w, aw) = (at(W, k, b, len), at(W, nw, b, len), at(AW, nw, b, len));
            buf.copy_within(src..src + len, tmp);
            {
                let (head, tail) = buf.split_at_mut(tmp);
                problem.precondition(&tail[..len], shape, &mut head[w..w + len])?;
            }
            s_product_in(problem, lambda, shape, buf, w, aw, tmp, counters)?;
            if orthonormalize_in(buf, w, aw, &basis, len) {
                let _ = basis.push((w, aw));
                nw += 1;
            }
        }
        // P (previous search directions), orthonormalized against X, W and each other.
        let mut kept_p = 0usize;
        for k in 0..np {
            let (src, asrc) = (at(P, k, b, len), at(AP, k, b, len));
            let (p, ap) = (at(P, kept_p, b, len), at(AP, kept_p, b, len));
            if k != kept_p {
                buf.copy_within(src..src + len, p);
                buf.copy_within(asrc..asrc + len, ap);
            }
            if orthonormalize_in(buf, p, ap, &basis, len) {
                let _ = basis.push((p, ap));
                kept_p += 1;
            }
        }
        np = kept_p;
        if nw == 0 && np == 0 {
            return Ok(EigResult {
                theta,
                residual,
                end: EigEnd::Exhausted,
                iterations,
            });
        }
        // Rayleigh-Ritz: H = V^T S V on the orthonormal basis V = [X, W, P].
        let k = basis.len();
        let mut h = [0.0f64; crate::dense::MAX_SMALL * crate::dense::MAX_SMALL];
        for (i, &(vi, avi)) in basis.iter().enumerate() {
            for (j, &(vj, avj)) in basis.iter().enumerate() {
                h[j * k + i] = 0.5 * (dot_in(buf, vi, avj, len) + dot_in(buf, vj, avi, len));
            }
        }
        let mut wv = [0.0; crate::dense::MAX_SMALL];
        let mut ev = [0.0; crate::dense::MAX_SMALL * crate::dense::MAX_SMALL];
        crate::dense::sym_eig(&h[..k * k], k, &mut wv, &mut ev)?;
        // Ritz vector j (ascending) is eigenvector column k - 1 - j (sym_eig sorts decreasing).
        // New P_j = [W, P] part of the combination (into N1/N2, then P/AP); new X_j = X part + P_j.
        for j in 0..nx {
            let c = &ev[(k - 1 - j) * k..(k - j) * k];
            let (n1, n2) = (at(N1, j, b, len), at(N2, j, b, len));
            buf[n1..n1 + len].fill(0.0);
            buf[n2..n2 + len].fill(0.0);
            for (a, &(v, av)) in basis.iter().enumerate().skip(nx) {
                axpy_in(buf, n1, v, c[a], len);
                axpy_in(buf, n2, av, c[a], len);
            }
        }
        copy_blocks(buf, (N1, N2), (P, AP), nx, b, len);
        np = nx;
        for j in 0..nx {
            let c = &ev[(k - 1 - j) * k..(k - j) * k];
            let (n1, n2) = (at(N1, j, b, len), at(N2, j, b, len));
            for a in 0..nx {
                let (v, av) = basis[a];
                axpy_in(buf, n1, v, c[a], len);
                axpy_in(buf, n2, av, c[a], len);
            }
        }
        copy_blocks(buf, (N1, N2), (X, AX), nx, b, len);
        // Renormalize X against drift (the combination of orthonormal vectors is unit in exact
        // arithmetic).
        for j in 0..nx {
            let (x, ax) = (at(X, j, b, len), at(AX, j, b, len));
            let nxv = libm::sqrt(dot_in(buf, x, x, len));
            if !(nxv > 0.0) || !nxv.is_finite() {
                return Err(OptError::NonFinite);
            }
            for t in 0..len {
                buf[x + t] /= nxv;
                buf[ax + t] /= nxv;
            }
        }
    }
}
