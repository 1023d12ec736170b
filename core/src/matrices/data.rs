//! The data matrix Q~ (23) of one connected graph, never formed: products with it edge by edge (the
//! connection Laplacian part directly, the translational part through the cached factor of the
//! pinned translational Laplacian), Pi (38b), and the objective (11) of poses.

use super::analysis::Analysis;
use super::factor::{worse, Factor};
use super::laplacian::{connection_laplacian_product, fill_translational};
use super::pattern::Kind;
use super::{MatrixError, PIN};
use crate::graph::{Edge, Graph};
use crate::sparse::SparseError;
use crate::workspace::Arena;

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
    /// Analyse, build and factor the translational Laplacian; `r_max` is the largest product
    /// width needed.
    pub fn new(
        graph: &Graph<'g>,
        r_max: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
        let analysis = Analysis::new(Kind::Translational, d, n, edges, false, arena)?;
        Self::from_analysis(graph, &analysis, r_max, arena)
    }

    /// [`Self::new`] from an existing analysis of the translational Laplacian (kept by the caller).
    pub fn from_analysis(
        graph: &Graph<'g>,
        analysis: &Analysis<'a>,
        r_max: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError> {
        Self::with_analysis(graph.d(), graph.n(), graph.edges(), analysis, r_max, arena)
    }

    /// [`Self::from_analysis`] from the graph's parts: a phase builds its own data matrices in its
    /// scope (one numeric factorization of the translational Laplacian, whose analysis is held).
    pub fn with_analysis<'s>(
        d: usize,
        n: usize,
        edges: &'g [Edge],
        analysis: &Analysis<'s>,
        r_max: usize,
        arena: &mut Arena<'a>,
    ) -> Result<Self, MatrixError>
    where
        's: 'a,
    {
        let rhs_w = r_max.max(d);
        let mut translational = analysis.factor(rhs_w, n, arena)?;
        let (sym, values) = translational.fill_target();
        fill_translational(&sym, n, edges, values);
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
        let yi = &y[i * bs..(i + 1) * bs];
        for (row, ur) in u[..r].iter_mut().enumerate() {
            let mut s = 0.0;
            for (a, &ta) in e.t[..d].iter().enumerate() {
                s += yi[a * r + row] * ta;
            }
            *ur = -e.tau * s;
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
        if let Some(r) = with_dim_rank_or_vector!(
            d,
            r,
            translational_dr,
            self.edges,
            y,
            rhs,
            &mut self.translational,
            out
        ) {
            return r;
        }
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
            let (zi, zj) = (&rhs[i * r..(i + 1) * r], &rhs[j * r..(j + 1) * r]);
            let oi = &mut out[i * bs..(i + 1) * bs];
            for row in 0..r {
                let c = u[row] - e.tau * (zj[row] - zi[row]);
                for (a, &ta) in e.t[..d].iter().enumerate() {
                    oi[a * r + row] -= c * ta;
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
        let inv_norm = x.iter().fold(0.0f64, |m, v| worse(m, libm::fabs(*v))) * (1.0 + 1e-3);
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
        let r = rows.iter().fold(0.0f64, |m, &v| worse(m, v));
        let c = cols.iter().fold(0.0f64, |m, &v| worse(m, v));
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
}

/// Objective (11) of poses (R column-major d x dn blocks, t n x d row-major), edge by edge.
pub fn objective(d: usize, edges: &[Edge], rot: &[f64], t: &[f64]) -> f64 {
    // Neumaier-compensated sum over the edges: long trajectories add thousands of small terms.
    let (mut total, mut carry) = (0.0f64, 0.0f64);
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let ri = &rot[i * d * d..(i + 1) * d * d];
        let rj = &rot[j * d * d..(j + 1) * d * d];
        let rm = e.rotation(d);
        let mut rot_term = 0.0;
        for a in 0..d {
            for b in 0..d {
                // (R_i R~_ij)[a, b]
                let mut s = 0.0;
                for c in 0..d {
                    s += ri[c * d + a] * rm[b * d + c];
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
        let term = e.kappa * rot_term + e.tau * tr_term;
        let sum = total + term;
        carry += if libm::fabs(total) >= libm::fabs(term) {
            (total - sum) + term
        } else {
            (term - sum) + total
        };
        total = sum;
    }
    total + carry
}

/// u_e = tau_e (-Y_i t_e) for d = D, r = R ([`DataMatrices::edge_u`], the same sums).
#[inline]
fn edge_u_dr<const D: usize, const R: usize>(yi: &[[f64; R]], e: &Edge) -> [f64; R] {
    let mut u = [0.0; R];
    for row in 0..R {
        let mut s = 0.0;
        for a in 0..D {
            s += yi[a][row] * e.t[a];
        }
        u[row] = -e.tau * s;
    }
    u
}

/// The translational product of [`DataMatrices::q_product`] for d = D and r = R known at compile
/// time: the same operations in the same order (bit-identical).
fn translational_dr<const D: usize, const R: usize>(
    edges: &[Edge],
    y: &[f64],
    rhs: &mut [f64],
    factor: &mut Factor<'_>,
    out: &mut [f64],
) -> Result<(), SparseError> {
    let (yb, _) = y.as_chunks::<R>();
    {
        let (z, _) = rhs.as_chunks_mut::<R>();
        z.fill([0.0; R]);
        for e in edges {
            let (i, j) = (e.i as usize, e.j as usize);
            let u = edge_u_dr::<D, R>(&yb[i * D..(i + 1) * D], e);
            for row in 0..R {
                z[i][row] -= u[row];
                z[j][row] += u[row];
            }
        }
        z[PIN] = [0.0; R];
    }
    factor.solve(rhs, R)?;
    let (z, _) = rhs.as_chunks::<R>();
    let (ob, _) = out.as_chunks_mut::<R>();
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let u = edge_u_dr::<D, R>(&yb[i * D..(i + 1) * D], e);
        let oi = &mut ob[i * D..(i + 1) * D];
        for row in 0..R {
            let c = u[row] - e.tau * (z[j][row] - z[i][row]);
            for a in 0..D {
                oi[a][row] -= c * e.t[a];
            }
        }
    }
    Ok(())
}
