//! Verification (Theorem 7, Appendix C): Lambda = SymBlockDiag_d(Q~ Y^T Y), S = Q~ - Lambda, and a
//! proof that lambda_min(S) >= -eta by one sparse LDL^T of the explicit certificate matrix with the
//! translation of PIN pinned and only the rotation block shifted (`../shared/notes-certificate.md`):
//!
//! [ L_r  V_r ; V_r^T  L(G~rho) + Sigma~ - Lambda + eta I ] > 0  <=>  S + eta I > 0.
//!
//! When the factorization fails, [`min_eigenpair`] (LOBPCG, block size 1, preconditioned) finds the
//! direction of negative curvature that the staircase uses to escape the saddle.

use crate::matrices::{fill_certificate, Factor};
use crate::sparse::SparseError;
use crate::stiefel::{inner, norm, sub_block_products, Rng, Shape};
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
#[allow(clippy::too_many_arguments)]
pub fn test_shift(
    factor: &mut Factor<'_>,
    d: usize,
    n: usize,
    edges: &[crate::graph::Edge],
    lambda: &[f64],
    eta: f64,
    floor: Option<(f64, f64)>,
) -> Result<ShiftTest, SparseError> {
    fill_certificate(&factor.pattern, d, n, edges, lambda, eta, factor.values);
    match factor.factor() {
        Ok(()) => {
            let (floor, floor_schur) = match floor {
                Some((a, enough)) => rounding_floor(factor, d, n, edges, lambda, eta, a, enough),
                None => (0.0, 0.0),
            };
            Ok(ShiftTest::Proven {
                eta,
                floor,
                floor_schur,
            })
        }
        Err(SparseError::NotPositiveDefinite { column }) => Ok(ShiftTest::Failed { column }),
        Err(e) => Err(e),
    }
}

/// Floating-point floor of a successful shift test: lambda_min of the exactly assembled matrix is at
/// least minus (the factorization's error bound + the assembly's error bound).
///
/// The factorization part is min(a priori: |dA| <= gamma_c |L||D||L^T| componentwise, Higham
/// Thm 10.3 with per-row inner-product lengths; a posteriori: the computed residual C - L D L^T in
/// double-double), since L D L^T with D > 0 is exactly positive semidefinite.
///
/// Returns (floor, floor_schur). `floor` bounds the error E of the whole explicit matrix. The Schur
/// complement S sees it amplified: with rho_t, rho_R bounds on the row sums of E over translation
/// and rotation rows and `a` >= ||L_r^-1 V_r||_2 (the minimizing translations of a unit rotation
/// direction have norm <= a), x^T E x >= -(rho_t a^2 + 2 sqrt(rho_t rho_R) a + rho_R) at the
/// minimizer, so lambda_min(S) >= -(eta + floor_schur) with floor_schur that sum.
#[allow(clippy::too_many_arguments)]
pub fn rounding_floor(
    factor: &mut Factor<'_>,
    d: usize,
    n: usize,
    edges: &[crate::graph::Edge],
    lambda: &[f64],
    eta: f64,
    amplification: f64,
    enough: f64,
) -> (f64, f64) {
    let fact = factor.backward_error_bound(n, enough);
    let asm = factor.assembly_error_bound(d, n, edges, lambda, eta);
    let (rho_t, rho_r) = (fact[0] + asm[0], fact[1] + asm[1]);
    let a = amplification;
    let schur = rho_r + 2.0 * libm::sqrt(rho_t * rho_r) * a + rho_t * a * a;
    (
        rho_t.max(rho_r),
        if schur.is_nan() { f64::INFINITY } else { schur },
    )
}

/// Memory of [`min_eigenpair`]: seven vectors of dn.
pub fn eig_req(d: usize, n: usize) -> Req {
    Req::f64s(7 * d * n)
}

/// Scratch for the eigen-solver.
pub struct EigScratch<'a> {
    x: &'a mut [f64],
    ax: &'a mut [f64],
    w: &'a mut [f64],
    aw: &'a mut [f64],
    p: &'a mut [f64],
    ap: &'a mut [f64],
    tmp: &'a mut [f64],
}

impl<'a> EigScratch<'a> {
    /// Carve from an arena.
    pub fn new(d: usize, n: usize, arena: &mut Arena<'a>) -> Result<Self, OutOfMemory> {
        let len = d * n;
        Ok(EigScratch {
            x: arena.f64s(len)?,
            ax: arena.f64s(len)?,
            w: arena.f64s(len)?,
            aw: arena.f64s(len)?,
            p: arena.f64s(len)?,
            ap: arena.f64s(len)?,
            tmp: arena.f64s(len)?,
        })
    }

    /// The last computed eigenvector estimate (unit norm).
    pub fn vector(&self) -> &[f64] {
        self.x
    }
}

/// Outcome of the eigen-solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigResult {
    /// Rayleigh quotient of the returned vector (an upper bound on lambda_min(S)).
    pub theta: f64,
    /// Residual norm ||S x - theta x||.
    pub residual: f64,
    /// Whether the residual tolerance was met.
    pub converged: bool,
    /// Iterations used.
    pub iterations: u64,
}

/// S v = v Q~ - v Lambda for a row vector v (shape r = 1).
fn s_product<P: Problem>(
    problem: &mut P,
    lambda: &[f64],
    shape: Shape,
    v: &[f64],
    out: &mut [f64],
    counters: &mut Counters,
) -> Result<(), OptError> {
    problem.q_product(v, shape, out)?;
    counters.q_products += 1;
    sub_block_products(v, lambda, shape, out);
    Ok(())
}

fn normalize(v: &mut [f64]) -> f64 {
    let nv = norm(v);
    if nv > 0.0 && nv.is_finite() {
        for x in v.iter_mut() {
            *x /= nv;
        }
    }
    nv
}

/// Remove from `v` (and `av`) its components along the unit vectors `basis` (with images `abasis`).
fn orthogonalize(v: &mut [f64], av: &mut [f64], basis: &[&[f64]], abasis: &[&[f64]]) {
    for _ in 0..2 {
        for (b, ab) in basis.iter().zip(abasis) {
            let c = inner(v, b);
            for ((x, ax), (bv, abv)) in v.iter_mut().zip(av.iter_mut()).zip(b.iter().zip(ab.iter()))
            {
                *x -= c * bv;
                *ax -= c * abv;
            }
        }
    }
}

/// Smallest eigenpair of S = Q~ - Lambda by LOBPCG (block size 1) preconditioned with the
/// problem's preconditioner, from a seeded random start. `max_iterations` is a hard limit.
#[allow(clippy::too_many_arguments)]
pub fn min_eigenpair<P: Problem>(
    problem: &mut P,
    lambda: &[f64],
    d: usize,
    n: usize,
    max_iterations: u64,
    rel_tol: f64,
    seed: u64,
    counters: &mut Counters,
    s: &mut EigScratch<'_>,
) -> Result<EigResult, OptError> {
    let shape = Shape { r: 1, d, n };
    let mut rng = Rng::new(seed);
    for v in s.x.iter_mut() {
        *v = rng.normal();
    }
    normalize(s.x);
    s_product(problem, lambda, shape, s.x, s.ax, counters)?;
    let mut theta = inner(s.x, s.ax);
    let mut have_p = false;
    let mut residual = f64::INFINITY;
    let mut iterations = 0u64;
    let mut scale = libm::fabs(theta).max(1e-300);
    while iterations < max_iterations && !problem.out_of_time() {
        // Residual r = S x - theta x, kept in w.
        for ((w, ax), x) in s.w.iter_mut().zip(s.ax.iter()).zip(s.x.iter()) {
            *w = ax - theta * x;
        }
        residual = norm(s.w);
        scale = scale.max(libm::fabs(theta));
        if residual <= rel_tol * scale {
            return Ok(EigResult {
                theta,
                residual,
                converged: true,
                iterations,
            });
        }
        iterations += 1;
        counters.eig_iterations += 1;
        // Preconditioned residual.
        s.tmp.copy_from_slice(s.w);
        problem.precondition(s.tmp, shape, s.w)?;
        s_product(problem, lambda, shape, s.w, s.aw, counters)?;
        // Orthonormal basis [x, w, p] with images under S.
        orthogonalize(s.w, s.aw, &[&*s.x], &[&*s.ax]);
        let nw = norm(s.w);
        let mut k = 1usize;
        if nw > 1e-14 && nw.is_finite() {
            for (w, aw) in s.w.iter_mut().zip(s.aw.iter_mut()) {
                *w /= nw;
                *aw /= nw;
            }
            k = 2;
        }
        let mut use_p = false;
        if have_p {
            if k == 2 {
                orthogonalize(s.p, s.ap, &[&*s.x, &*s.w], &[&*s.ax, &*s.aw]);
            } else {
                orthogonalize(s.p, s.ap, &[&*s.x], &[&*s.ax]);
            }
            let np = norm(s.p);
            if np > 1e-14 && np.is_finite() {
                for (p, ap) in s.p.iter_mut().zip(s.ap.iter_mut()) {
                    *p /= np;
                    *ap /= np;
                }
                use_p = true;
            }
        }
        if k == 1 && !use_p {
            return Ok(EigResult {
                theta,
                residual,
                converged: false,
                iterations,
            });
        }
        // Rayleigh-Ritz on the basis (orthonormal: standard symmetric eigenproblem, order <= 3).
        let mut h = [0.0f64; 9];
        let mut order = 0usize;
        let mut idx = [0usize; 3];
        idx[order] = 0;
        order += 1;
        if k == 2 {
            idx[order] = 1;
            order += 1;
        }
        if use_p {
            idx[order] = 2;
            order += 1;
        }
        {
            let vecs: [&[f64]; 3] = [&*s.x, &*s.w, &*s.p];
            let avecs: [&[f64]; 3] = [&*s.ax, &*s.aw, &*s.ap];
            for a in 0..order {
                for b in 0..order {
                    h[b * order + a] = 0.5
                        * (inner(vecs[idx[a]], avecs[idx[b]]) + inner(vecs[idx[b]], avecs[idx[a]]));
                }
            }
        }
        let mut wv = [0.0; crate::dense::MAX_SMALL];
        let mut ev = [0.0; crate::dense::MAX_SMALL * crate::dense::MAX_SMALL];
        crate::dense::sym_eig(&h[..order * order], order, &mut wv, &mut ev)?;
        // Smallest eigenvalue is last (decreasing order).
        let c = &ev[(order - 1) * order..order * order];
        let mut coef = [0.0f64; 3];
        for a in 0..order {
            coef[idx[a]] = c[a];
        }
        // New search direction p = cw w + cp p (the part outside x), then x = cx x + p.
        for t in 0..s.x.len() {
            let pn = coef[1] * s.w[t] + if use_p { coef[2] * s.p[t] } else { 0.0 };
            let apn = coef[1] * s.aw[t] + if use_p { coef[2] * s.ap[t] } else { 0.0 };
            s.p[t] = pn;
            s.ap[t] = apn;
            s.x[t] = coef[0] * s.x[t] + pn;
            s.ax[t] = coef[0] * s.ax[t] + apn;
        }
        have_p = true;
        let nx = norm(s.x);
        if !(nx > 0.0) || !nx.is_finite() {
            return Err(OptError::NonFinite);
        }
        for (x, ax) in s.x.iter_mut().zip(s.ax.iter_mut()) {
            *x /= nx;
            *ax /= nx;
        }
        theta = inner(s.x, s.ax);
    }
    Ok(EigResult {
        theta,
        residual,
        converged: false,
        iterations,
    })
}
