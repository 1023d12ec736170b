//! The connection Laplacian L(G~rho) (13) and the translational Laplacian L(W^tau) (12a): their
//! values in the patterns, the product with L(G~rho) edge by edge, and bounds on its spectrum.

use super::pattern::{add, add_prod, Out, Positions};
use super::PIN;
use crate::graph::Edge;

/// Values of L(W^tau) (12a) with vertex PIN pinned to the identity.
pub fn fill_translational<P: Positions>(p: &P, n: usize, edges: &[Edge], values: &mut [f64]) {
    values.fill(0.0);
    let values = &mut Out {
        values,
        abs: false,
        errors: None,
    };
    add_translation_block(p, n, edges, values);
}

pub(super) fn add_translation_block<P: Positions>(
    p: &P,
    n: usize,
    edges: &[Edge],
    values: &mut Out<'_>,
) {
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        for k in [i, j] {
            if k != PIN {
                add(p, values, k, k, e.tau);
            }
        }
        if i != PIN && j != PIN {
            add(p, values, i, j, -e.tau);
        }
    }
    if n > PIN {
        add(p, values, PIN, PIN, 1.0);
    }
}

/// Add L(G~rho) (13) into the rotation block starting at `off`, plus `shift` on the diagonal.
pub(super) fn add_connection_laplacian<P: Positions>(
    p: &P,
    d: usize,
    off: usize,
    edges: &[Edge],
    shift: f64,
    n: usize,
    values: &mut Out<'_>,
) {
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let rm = e.rotation(d);
        for a in 0..d {
            add(p, values, off + d * i + a, off + d * i + a, e.kappa);
            add(p, values, off + d * j + a, off + d * j + a, e.kappa);
            for b in 0..d {
                // Block (i, j) is -kappa R~_ij; the upper-triangle entry is the same number either way.
                add_prod(
                    p,
                    values,
                    off + d * i + a,
                    off + d * j + b,
                    -e.kappa,
                    rm[b * d + a],
                );
            }
        }
    }
    if shift != 0.0 {
        for c in 0..d * n {
            add(p, values, off + c, off + c, shift);
        }
    }
}

/// Values of L(G~rho) + shift I (13): the preconditioner matrix when shift = lambda_max / 1e6.
pub fn fill_rotational<P: Positions>(
    p: &P,
    d: usize,
    n: usize,
    edges: &[Edge],
    shift: f64,
    values: &mut [f64],
) {
    values.fill(0.0);
    let values = &mut Out {
        values,
        abs: false,
        errors: None,
    };
    add_connection_laplacian(p, d, 0, edges, shift, n, values);
}

/// Values of L(G~rho) with the rotation of PIN pinned to the identity (chordal initialization).
pub fn fill_rotational_pinned<P: Positions>(
    p: &P,
    d: usize,
    n: usize,
    edges: &[Edge],
    values: &mut [f64],
) {
    values.fill(0.0);
    let values = &mut Out {
        values,
        abs: false,
        errors: None,
    };
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let rm = e.rotation(d);
        for a in 0..d {
            if i != PIN {
                add(p, values, d * i + a, d * i + a, e.kappa);
            }
            if j != PIN {
                add(p, values, d * j + a, d * j + a, e.kappa);
            }
            if i != PIN && j != PIN {
                for b in 0..d {
                    add_prod(p, values, d * i + a, d * j + b, -e.kappa, rm[b * d + a]);
                }
            }
        }
    }
    for a in 0..d.min(d * n) {
        add(p, values, d * PIN + a, d * PIN + a, 1.0);
    }
}

/// out = Y L(G~rho) (13) for Y (r x dn, column-major), edge by edge; `out` has r d n entries.
pub fn connection_laplacian_product(
    d: usize,
    edges: &[Edge],
    y: &[f64],
    r: usize,
    out: &mut [f64],
) {
    if let Some(()) = with_dim_rank_or_vector!(d, r, product_dr, edges, y, out) {
        return;
    }
    out.fill(0.0);
    for e in edges {
        edge_product(d, e, y, r, out);
    }
}

/// One edge's terms of (13): out_i += k Y_i - k Y_j R^T, out_j += k Y_j - k Y_i R.
fn edge_product(d: usize, e: &Edge, y: &[f64], r: usize, out: &mut [f64]) {
    let bs = r * d;
    let (i, j) = (e.i as usize, e.j as usize);
    let k = e.kappa;
    let rm = e.rotation(d);
    for a in 0..d {
        for row in 0..r {
            let yi = y[i * bs + a * r + row];
            let yj = y[j * bs + a * r + row];
            out[i * bs + a * r + row] += k * yi;
            out[j * bs + a * r + row] += k * yj;
        }
        for b in 0..d {
            let rab = k * rm[b * d + a];
            for row in 0..r {
                // (Y_j R^T)[:, a] = sum_b Y_j[:, b] R[a, b]; (Y_i R)[:, b] = sum_a Y_i[:, a] R[a, b]
                let yjb = y[j * bs + b * r + row];
                let yia = y[i * bs + a * r + row];
                out[i * bs + a * r + row] -= rab * yjb;
                out[j * bs + b * r + row] -= rab * yia;
            }
        }
    }
}

/// Blocks i and j (of `bs` entries) of `out`, both writable; `None` when i == j.
fn two_blocks_mut(
    out: &mut [f64],
    i: usize,
    j: usize,
    bs: usize,
) -> Option<(&mut [f64], &mut [f64])> {
    match i.cmp(&j) {
        core::cmp::Ordering::Less => {
            let (lo, hi) = out.split_at_mut(j * bs);
            Some((&mut lo[i * bs..(i + 1) * bs], &mut hi[..bs]))
        }
        core::cmp::Ordering::Greater => {
            let (lo, hi) = out.split_at_mut(i * bs);
            Some((&mut hi[..bs], &mut lo[j * bs..(j + 1) * bs]))
        }
        core::cmp::Ordering::Equal => None,
    }
}

/// [`connection_laplacian_product`] for d = D and r = R known at compile time: block columns as
/// `[f64; R]` rows, the same operations in the same order per entry (bit-identical).
fn product_dr<const D: usize, const R: usize>(edges: &[Edge], y: &[f64], out: &mut [f64]) {
    let bs = R * D;
    out.fill(0.0);
    for e in edges {
        let (i, j) = (e.i as usize, e.j as usize);
        let (yi, yj) = (&y[i * bs..(i + 1) * bs], &y[j * bs..(j + 1) * bs]);
        // Disjoint output blocks; a self-loop (which a graph never holds) takes the general path.
        let Some((oi, oj)) = two_blocks_mut(out, i, j, bs) else {
            edge_product(D, e, y, R, out);
            continue;
        };
        let (yi, yj) = (yi.as_chunks::<R>().0, yj.as_chunks::<R>().0);
        let (oi, oj) = (oi.as_chunks_mut::<R>().0, oj.as_chunks_mut::<R>().0);
        // The two output blocks in locals: the compiler cannot tell the slices apart, so it would
        // store and reload them around every update; the locals take the same operations in the
        // same order, and are written back once.
        let mut li: [[f64; R]; D] = core::array::from_fn(|a| oi[a]);
        let mut lj: [[f64; R]; D] = core::array::from_fn(|a| oj[a]);
        let k = e.kappa;
        let rm = e.rotation(D);
        for a in 0..D {
            for c in 0..R {
                li[a][c] += k * yi[a][c];
                lj[a][c] += k * yj[a][c];
            }
            for b in 0..D {
                let rab = k * rm[b * D + a];
                for c in 0..R {
                    li[a][c] -= rab * yj[b][c];
                    lj[b][c] -= rab * yi[a][c];
                }
            }
        }
        oi[..D].copy_from_slice(&li);
        oj[..D].copy_from_slice(&lj);
    }
}

/// An estimate of lambda_max(L(G~rho)) by power iteration (the reference's regularization scale
/// for the preconditioner), from a deterministic start; `v`, `w` need d n entries each. Any
/// positive value is a valid regularization; lambda_max / 1e6 is the reference's scale.
pub fn connection_laplacian_lambda_max(
    d: usize,
    n: usize,
    edges: &[Edge],
    iterations: usize,
    v: &mut [f64],
    w: &mut [f64],
) -> f64 {
    let len = d * n;
    let (v, w) = (&mut v[..len], &mut w[..len]);
    for (k, x) in v.iter_mut().enumerate() {
        // A fixed, non-symmetric pattern so the start is not orthogonal to the top eigenvector.
        *x = 1.0 + ((k * 7919) % 13) as f64 / 13.0;
    }
    let mut lambda = 0.0;
    for _ in 0..iterations {
        let nv = libm::sqrt(v.iter().map(|x| x * x).sum::<f64>());
        if !(nv > 0.0) || !nv.is_finite() {
            break;
        }
        for x in v.iter_mut() {
            *x /= nv;
        }
        connection_laplacian_product(d, edges, v, 1, w);
        lambda = v.iter().zip(w.iter()).map(|(a, b)| a * b).sum();
        v.copy_from_slice(w);
    }
    lambda
}

/// Gershgorin upper bound on lambda_max(L(G~rho)): max over rows of the absolute row sums.
pub fn connection_laplacian_norm_bound(
    d: usize,
    n: usize,
    edges: &[Edge],
    row_sums: &mut [f64],
) -> f64 {
    let rs = &mut row_sums[..n];
    rs.fill(0.0);
    for e in edges {
        // Diagonal kappa plus the absolute row sum of -kappa R~ (at most kappa sqrt(d)).
        let mut worst: f64 = 0.0;
        let rm = e.rotation(d);
        for a in 0..d {
            let mut s = 0.0;
            for b in 0..d {
                s += libm::fabs(rm[b * d + a]);
            }
            worst = worst.max(s);
        }
        rs[e.i as usize] += e.kappa * (1.0 + worst);
        rs[e.j as usize] += e.kappa * (1.0 + worst);
    }
    rs.iter().fold(0.0f64, |a, &b| a.max(b))
}
