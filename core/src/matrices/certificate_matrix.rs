//! The explicit certificate matrix: M (17b) with the translation of PIN pinned, minus Lambda, plus
//! eta on the rotation diagonal; and the sums of absolute terms that bound its assembly error.

use super::laplacian::{add_connection_laplacian, add_translation_block};
use super::pattern::{add, Out, Positions};
use super::PIN;
use crate::graph::Edge;

/// Values of the explicit certificate matrix: M (17b) with the translation of PIN pinned, minus
/// Lambda on the rotation block, plus `eta` on the rotation diagonal only (notes-certificate.md).
#[allow(clippy::too_many_arguments)]
pub fn fill_certificate<P: Positions>(
    p: &P,
    d: usize,
    n: usize,
    edges: &[Edge],
    lambda: &[f64],
    eta: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, d, n, edges, lambda, eta, values, false);
}

/// The certificate matrix's entries as sums of the absolute values of their terms: entry-wise,
/// the floating-point assembly of [`fill_certificate`] errs by at most gamma_t times this, with t
/// the number of terms of the entry.
#[allow(clippy::too_many_arguments)]
pub fn fill_certificate_abs_terms<P: Positions>(
    p: &P,
    d: usize,
    n: usize,
    edges: &[Edge],
    lambda: &[f64],
    eta: f64,
    values: &mut [f64],
) {
    assemble_certificate(p, d, n, edges, lambda, eta, values, true);
}

#[allow(clippy::too_many_arguments)]
fn assemble_certificate<P: Positions>(
    p: &P,
    d: usize,
    n: usize,
    edges: &[Edge],
    lambda: &[f64],
    eta: f64,
    values: &mut [f64],
    abs: bool,
) {
    values.fill(0.0);
    let values = &mut Out { values, abs };
    add_translation_block(p, n, edges, values);
    add_connection_laplacian(p, d, n, edges, eta, n, values);
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        // V~ (14): V_ii += tau t^T, V_ji -= tau t^T (rows are translations, pinned row dropped).
        for a in 0..d {
            let v = e.tau * e.t[a];
            if i != PIN {
                add(p, values, i, n + d * i + a, v);
            }
            if j != PIN {
                add(p, values, j, n + d * i + a, -v);
            }
            // Sigma~ (15): Sigma_i += tau t t^T.
            for b in a..d {
                add(
                    p,
                    values,
                    n + d * i + a,
                    n + d * i + b,
                    e.tau * e.t[a] * e.t[b],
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
