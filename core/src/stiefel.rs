//! The product manifold St(d, r)^n (Section 5.1). A point Y is an r x dn matrix stored column-major,
//! so block Y_i (r x d, leading dimension r) is the contiguous slice `[i*r*d, (i+1)*r*d)` and Y^T is
//! the row-major dn x r matrix the sparse solves take.

use crate::dense::{stiefel_projection, DenseError, MAX_SMALL};
use crate::graph::MAX_D;

/// Shape of a point of St(d, r)^n.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Rank r of the relaxation (rows of Y).
    pub r: usize,
    /// Dimension d.
    pub d: usize,
    /// Number of blocks n.
    pub n: usize,
}

impl Shape {
    /// Number of entries r * d * n.
    pub fn len(&self) -> usize {
        self.r * self.d * self.n
    }
    /// Whether the shape is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Entries of one block.
    pub fn block(&self) -> usize {
        self.r * self.d
    }
}

/// Frobenius inner product <a, b>.
pub fn inner(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Frobenius norm.
pub fn norm(a: &[f64]) -> f64 {
    libm::sqrt(inner(a, a))
}

/// out += alpha * x.
pub fn axpy(alpha: f64, x: &[f64], out: &mut [f64]) {
    for (o, v) in out.iter_mut().zip(x) {
        *o += alpha * v;
    }
}

/// sym(Y_i^T X_i) for block i into `out` (d x d column-major): one block of SymBlockDiag_d(Y^T X).
pub fn sym_block(y: &[f64], x: &[f64], r: usize, d: usize, out: &mut [f64; MAX_D * MAX_D]) {
    for p in 0..d {
        for q in 0..=p {
            let mut a = 0.0;
            let mut b = 0.0;
            for k in 0..r {
                a += y[p * r + k] * x[q * r + k];
                b += y[q * r + k] * x[p * r + k];
            }
            let s = 0.5 * (a + b);
            out[q * d + p] = s;
            out[p * d + q] = s;
        }
    }
}

/// out_i -= a_i * s_i for every block, with s the d x d blocks given in `blocks` (n * d * d).
pub fn sub_block_products(a: &[f64], blocks: &[f64], shape: Shape, out: &mut [f64]) {
    if let Some(()) = with_dim_rank_or_vector!(
        shape.d,
        shape.r,
        sub_block_products_dr,
        a,
        blocks,
        out,
        shape.n
    ) {
        return;
    }
    let (r, d) = (shape.r, shape.d);
    let bs = shape.block();
    for i in 0..shape.n {
        let ai = &a[i * bs..(i + 1) * bs];
        let si = &blocks[i * d * d..(i + 1) * d * d];
        let oi = &mut out[i * bs..(i + 1) * bs];
        for q in 0..d {
            let oq = &mut oi[q * r..(q + 1) * r];
            for p in 0..d {
                let s = si[q * d + p];
                if s != 0.0 {
                    for (o, &av) in oq.iter_mut().zip(&ai[p * r..(p + 1) * r]) {
                        *o -= av * s;
                    }
                }
            }
        }
    }
}

/// [`sub_block_products`] for d = D and r = R known at compile time: the same operations in the
/// same order per entry, zero entries of s skipped as there (bit-identical).
fn sub_block_products_dr<const D: usize, const R: usize>(
    a: &[f64],
    blocks: &[f64],
    out: &mut [f64],
    n: usize,
) {
    let (ab, _) = a[..n * D * R].as_chunks::<R>();
    let (sb, _) = blocks[..n * D * D].as_chunks::<D>();
    let (ob, _) = out[..n * D * R].as_chunks_mut::<R>();
    for ((ai, si), oi) in ab
        .chunks_exact(D)
        .zip(sb.chunks_exact(D))
        .zip(ob.chunks_exact_mut(D))
    {
        for q in 0..D {
            for p in 0..D {
                let s = si[q][p];
                if s != 0.0 {
                    for k in 0..R {
                        oi[q][k] -= ai[p][k] * s;
                    }
                }
            }
        }
    }
}

/// Tangent-space projection (41) in place: X <- X - Y SymBlockDiag_d(Y^T X).
pub fn project_tangent(y: &[f64], x: &mut [f64], shape: Shape) {
    if let Some(()) = with_dim_rank!(shape.d, shape.r, project_tangent_dr, y, x, shape.n) {
        return;
    }
    let (r, d) = (shape.r, shape.d);
    let bs = shape.block();
    let mut s = [0.0; MAX_D * MAX_D];
    for i in 0..shape.n {
        let yi = &y[i * bs..(i + 1) * bs];
        sym_block(yi, &x[i * bs..(i + 1) * bs], r, d, &mut s);
        let xi = &mut x[i * bs..(i + 1) * bs];
        for q in 0..d {
            let xq = &mut xi[q * r..(q + 1) * r];
            for p in 0..d {
                let sv = s[q * d + p];
                for (xv, &yv) in xq.iter_mut().zip(&yi[p * r..(p + 1) * r]) {
                    *xv -= yv * sv;
                }
            }
        }
    }
}

/// [`project_tangent`] for d = D and r = R known at compile time: [`sym_block`]'s sums and the
/// update in the same order (bit-identical).
fn project_tangent_dr<const D: usize, const R: usize>(y: &[f64], x: &mut [f64], n: usize) {
    let (yb, _) = y[..n * D * R].as_chunks::<R>();
    let (xb, _) = x[..n * D * R].as_chunks_mut::<R>();
    for (yi, xi) in yb.chunks_exact(D).zip(xb.chunks_exact_mut(D)) {
        let mut s = [[0.0; D]; D];
        for p in 0..D {
            for q in 0..=p {
                let (mut a, mut b) = (0.0, 0.0);
                for k in 0..R {
                    a += yi[p][k] * xi[q][k];
                    b += yi[q][k] * xi[p][k];
                }
                let v = 0.5 * (a + b);
                s[q][p] = v;
                s[p][q] = v;
            }
        }
        for q in 0..D {
            for p in 0..D {
                // s[q][p] is entry q * d + p of sym_block's column-major output.
                let sv = s[q][p];
                for k in 0..R {
                    xi[q][k] -= yi[p][k] * sv;
                }
            }
        }
    }
}

/// Retraction: out_i = polar(Y_i + V_i), the Stiefel projection of each block.
pub fn retract(y: &[f64], v: &[f64], shape: Shape, out: &mut [f64]) -> Result<(), DenseError> {
    let (r, d) = (shape.r, shape.d);
    if r > MAX_SMALL {
        return Err(DenseError::TooLarge);
    }
    let bs = shape.block();
    let mut tmp = [0.0; MAX_SMALL * MAX_D];
    for i in 0..shape.n {
        for k in 0..bs {
            tmp[k] = y[i * bs + k] + v[i * bs + k];
        }
        stiefel_projection(&tmp[..bs], r, d, &mut out[i * bs..(i + 1) * bs])?;
    }
    Ok(())
}

/// A small deterministic generator (SplitMix64) for random starting points and eigen-solver starts.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }
    /// Standard normal (Box-Muller; one of the pair is discarded to keep the stream simple).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform();
        let u2 = self.uniform();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
    }
}

/// A uniformly random point of St(d, r)^n: Gaussian blocks projected by their polar factor.
pub fn random_point(rng: &mut Rng, shape: Shape, out: &mut [f64]) -> Result<(), DenseError> {
    let bs = shape.block();
    let mut tmp = [0.0; MAX_SMALL * MAX_D];
    if shape.r > MAX_SMALL {
        return Err(DenseError::TooLarge);
    }
    for i in 0..shape.n {
        for t in tmp[..bs].iter_mut() {
            *t = rng.normal();
        }
        stiefel_projection(&tmp[..bs], shape.r, shape.d, &mut out[i * bs..(i + 1) * bs])?;
    }
    Ok(())
}

/// Lift Y (r x dn) to rank r + extra by appending zero rows: [Y; 0].
pub fn lift(y: &[f64], from: Shape, to_r: usize, out: &mut [f64]) {
    let cols = from.d * from.n;
    for c in 0..cols {
        for k in 0..to_r {
            out[c * to_r + k] = if k < from.r { y[c * from.r + k] } else { 0.0 };
        }
    }
}
