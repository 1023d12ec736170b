//! The explicit certificate matrix: M (17b) with the translation of PIN pinned, minus Lambda, plus
//! eta on the rotation diagonal; and the sums of absolute terms that bound its assembly error.

use super::laplacian::{add_connection_laplacian, add_translation_block};
use super::pattern::{add, add_prod, add_prod3, Out, Positions};
use super::PIN;
use crate::graph::Edge;

/// What the certificate matrix is assembled from: the graph (d, n, its edges) and the Lambda blocks
/// (n d^2) of the point being verified.
#[derive(Clone, Copy, Debug)]
pub struct CertificateData<'a> {
    pub d: usize,
    pub n: usize,
    pub edges: &'a [Edge],
    pub lambda: &'a [f64],
}

/// Values of the explicit certificate matrix: M (17b) with the translation of PIN pinned, minus
/// Lambda on the rotation block, plus `eta` on the rotation diagonal only (notes-certificate.md).
pub fn fill_certificate<P: Positions>(
    p: &P,
    data: &CertificateData<'_>,
    eta: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, data, eta, 0.0, values, false, None);
}

/// [`fill_certificate`] with `eps` subtracted from every translation diagonal entry (the pinned
/// one included, which stays decoupled): the matrix whose factorization proves the rigorous
/// bound ([`crate::certificate::rigorous_shift_test`]).
pub fn fill_certificate_eps<P: Positions>(
    p: &P,
    data: &CertificateData<'_>,
    eta: f64,
    eps: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, data, eta, eps, values, false, None);
}

/// The certificate matrix's entries as sums of the absolute values of their terms: entry-wise,
/// the floating-point assembly of [`fill_certificate`] errs by at most gamma_t times this, with t
/// the number of terms of the entry.
pub fn fill_certificate_abs_terms<P: Positions>(
    p: &P,
    data: &CertificateData<'_>,
    eta: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, data, eta, 0.0, values, true, None);
}

/// [`fill_certificate_eps`] (bit for bit the same values), and in `rows` (original order, n + d n
/// entries, added to) the absolute row sums of the exact assembly error fl(A) - A: every
/// addition's error by TwoSum and every product's by fma, against the exact matrix of the data
/// (the edges' f64 measurements, Lambda, eta and eps as given). A posteriori, so usually far below
/// the a priori gamma_t bound of [`fill_certificate_abs_terms`], which it never exceeds.
pub fn fill_certificate_with_errors<P: Positions>(
    p: &P,
    data: &CertificateData<'_>,
    eta: f64,
    eps: f64,
    values: &mut [f64],
    rows: &mut [f64],
) {
    assemble_certificate(p, data, eta, eps, values, false, Some(rows));
}

fn assemble_certificate<P: Positions>(
    p: &P,
    data: &CertificateData<'_>,
    eta: f64,
    eps: f64,
    values: &mut [f64],
    abs: bool,
    errors: Option<&mut [f64]>,
) {
    let CertificateData {
        d,
        n,
        edges,
        lambda,
    } = *data;
    values.fill(0.0);
    let values = &mut Out {
        values,
        abs,
        errors,
    };
    add_translation_block(p, n, edges, values);
    if eps != 0.0 {
        for k in 0..n {
            add(p, values, k, k, -eps);
        }
    }
    add_connection_laplacian(p, d, n, edges, eta, n, values);
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        // V~ (14): V_ii += tau t^T, V_ji -= tau t^T (rows are translations, pinned row dropped).
        for a in 0..d {
            // fl(-(tau t_a)) = fl((-tau) t_a): rounding to nearest is symmetric.
            if i != PIN {
                add_prod(p, values, i, n + d * i + a, e.tau, e.t[a]);
            }
            if j != PIN {
                add_prod(p, values, j, n + d * i + a, -e.tau, e.t[a]);
            }
            // Sigma~ (15): Sigma_i += tau t t^T.
            for b in a..d {
                add_prod3(
                    p,
                    values,
                    n + d * i + a,
                    n + d * i + b,
                    e.tau,
                    e.t[a],
                    e.t[b],
                );
            }
        }
    }
    for k in 0..n {
        for a in 0..d {
            for b in a..d {
                add(
                    p,
                    values,
                    n + d * k + a,
                    n + d * k + b,
                    -lambda[k * d * d + b * d + a],
                );
            }
        }
    }
}
