//! The core's data matrices as Matrix Market files (through `sprs`), and the chordal
//! initialization as poses: host views of what the solver builds in its arena.
//!
//! [`export_matrices`] writes, for a connected graph and its solution:
//! - `connection_laplacian.mtx`: L(G~rho) (13), dn x dn, symmetric;
//! - `reduced_incidence.mtx`: A (Section 3.1), n x m, the row of the pinned vertex empty;
//! - `translational_factor_L.mtx`, `translational_factor_D.mtx`, `translational_perm.mtx`: the
//!   core's sparse LDL^T of the pinned L(W^tau) (38a), P A P^T = L D L^T with L unit lower
//!   triangular (n x n), D diagonal and P the permutation matrix (`P[k, perm[k]] = 1`);
//! - `certificate.mtx`: the explicit certificate matrix at the solution (M (17b) with the
//!   translation of the pinned vertex pinned, minus Lambda = SymBlockDiag(Q~ R^T R)), (n + dn)
//!   square, symmetric, unshifted (eta = 0).

use std::path::{Path, PathBuf};

use sesync_core::chordal::chordal_initialization;
use sesync_core::matrices::{
    build_pattern, fill_certificate, fill_rotational, reduced_incidence, reduced_incidence_req,
    CertificateData, DataMatrices, Factor, Kind,
};
use sesync_core::plan::Plan;
use sesync_core::sparse::CscRef;
use sesync_core::stiefel::Shape;
use sesync_core::trust_region::lambda_blocks;
use sesync_core::{Arena, Graph, Pose, Req};
use sprs::io::SymmetryMode;
use sprs::{CsMat, TriMat};

/// Owned arena storage.
struct Storage {
    f: Vec<f64>,
}

impl Storage {
    /// Room for what a solve of this plan uses, plus `extra`.
    fn for_plan(plan: &Plan, extra: Req) -> Storage {
        let req = plan.total.and(extra);
        Storage {
            f: vec![0.0; req.buffer_len()],
        }
    }

    fn arena(&mut self) -> Arena<'_> {
        Arena::new(&mut self.f)
    }
}

/// Both products are defined for one connected graph (one pinned vertex).
fn connected(plan: &Plan, what: &str) -> Result<(), String> {
    if plan.components == 1 {
        return Ok(());
    }
    Err(format!(
        "{what} needs a connected graph (this one has {} components)",
        plan.components
    ))
}

/// The chordal initialization with its optimal translations (what the staircase starts from),
/// as poses in dense order; `plan` is the solve's plan (for the workspace size).
pub fn chordal_poses(graph: &Graph<'_>, plan: &Plan) -> Result<Vec<Pose>, String> {
    connected(plan, "the chordal initialization")?;
    let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
    let mut st = Storage::for_plan(plan, Req::f64s(d * d * n + d * n));
    let mut arena = st.arena();
    let fail = |e: &dyn std::fmt::Debug| format!("chordal initialization failed: {e:?}");
    let mut dm = DataMatrices::new(graph, d, &mut arena).map_err(|e| fail(&e))?;
    let mut rot_factor =
        Factor::new(Kind::Rotational, d, n, edges, d, &mut arena).map_err(|e| fail(&e))?;
    let mut rot = vec![0.0; d * d * n];
    let mut t = vec![0.0; d * n];
    chordal_initialization(d, n, edges, &mut rot_factor, &mut rot).map_err(|e| fail(&e))?;
    dm.recover_translations(&rot, &mut t)
        .map_err(|e| fail(&e))?;
    Ok(poses_from(d, &rot, &t))
}

/// Poses from rotations (d x dn column-major) and translations (n x d row-major).
fn poses_from(d: usize, rot: &[f64], t: &[f64]) -> Vec<Pose> {
    rot.chunks_exact(d * d)
        .zip(t.chunks_exact(d))
        .map(|(r, t)| {
            let (mut rm, mut tv) = ([0.0; 9], [0.0; 3]);
            rm[..d * d].copy_from_slice(r);
            tv[..d].copy_from_slice(t);
            Pose::new(d, &rm, tv)
        })
        .collect()
}

/// One written file: name, rows, columns, stored entries.
#[derive(Clone, Debug)]
pub struct Written {
    /// The file.
    pub path: PathBuf,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Entries in the file (one triangle for symmetric files).
    pub entries: usize,
}

/// Write the matrices (see the module docs) into `dir` for `graph` at the estimate `poses`.
pub fn export_matrices(
    dir: &Path,
    graph: &Graph<'_>,
    plan: &Plan,
    poses: &[Pose],
) -> Result<Vec<Written>, String> {
    connected(plan, "export")?;
    let (d, n, m, edges) = (graph.d(), graph.n(), graph.m(), graph.edges());
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut st = Storage::for_plan(plan, reduced_incidence_req(m).and(Req::f64s(3 * d * d * n)));
    let mut arena = st.arena();
    let fail = |e: &dyn std::fmt::Debug| format!("export failed: {e:?}");
    let mut out = Vec::new();
    let mut save = |name: &str, mat: &CsMat<f64>, sym: SymmetryMode| -> Result<(), String> {
        let path = dir.join(name);
        sprs::io::write_matrix_market_sym(&path, mat, sym)
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
        let entries = match sym {
            SymmetryMode::General => mat.nnz(),
            _ => mat.iter().filter(|(_, (r, c))| r >= c).count(),
        };
        out.push(Written {
            path,
            rows: mat.rows(),
            cols: mat.cols(),
            entries,
        });
        Ok(())
    };

    // L(G~rho): the rotational pattern, unshifted.
    let rp = build_pattern(Kind::Rotational, d, n, edges, &mut arena).map_err(|e| fail(&e))?;
    let mut rv = vec![0.0; rp.nnz()];
    fill_rotational(&rp, d, n, edges, 0.0, &mut rv);
    save(
        "connection_laplacian.mtx",
        &upper_to_symmetric(&rp.with_values(&rv)),
        SymmetryMode::Symmetric,
    )?;

    let a = reduced_incidence(n, edges, &mut arena).map_err(|e| fail(&e))?;
    save("reduced_incidence.mtx", &csc(&a), SymmetryMode::General)?;

    // The translational factor, and Y Q~ at the solution's rotations for Lambda.
    let mut dm = DataMatrices::new(graph, d, &mut arena).map_err(|e| fail(&e))?;
    let f = &dm.translational;
    let (sym, num) = (&f.symbolic, &f.numeric);
    let lcp = sym.l_col_ptr();
    let mut l = TriMat::new((n, n));
    for c in 0..n {
        l.add_triplet(c, c, 1.0);
        for k in lcp[c] as usize..lcp[c + 1] as usize {
            l.add_triplet(
                sym.l_rows().col(c)[k - lcp[c] as usize] as usize,
                c,
                num.l_values()[k],
            );
        }
    }
    save(
        "translational_factor_L.mtx",
        &l.to_csc(),
        SymmetryMode::General,
    )?;
    let mut dmat = TriMat::new((n, n));
    let mut pmat = TriMat::new((n, n));
    for (k, (&dk, &pk)) in num.d().iter().zip(sym.perm()).enumerate() {
        dmat.add_triplet(k, k, dk);
        pmat.add_triplet(k, pk as usize, 1.0);
    }
    save(
        "translational_factor_D.mtx",
        &dmat.to_csc(),
        SymmetryMode::General,
    )?;
    save(
        "translational_perm.mtx",
        &pmat.to_csc(),
        SymmetryMode::General,
    )?;

    let shape = Shape { r: d, d, n };
    let y: Vec<f64> = poses
        .iter()
        .flat_map(|p| p.rotation(d)[..d * d].to_vec())
        .collect();
    let mut yq = vec![0.0; y.len()];
    dm.q_product(&y, d, &mut yq).map_err(|e| fail(&e))?;
    let mut lambda = vec![0.0; d * d * n];
    lambda_blocks(&y, &yq, shape, &mut lambda);
    let cp = build_pattern(Kind::Certificate, d, n, edges, &mut arena).map_err(|e| fail(&e))?;
    let mut cv = vec![0.0; cp.nnz()];
    fill_certificate(
        &cp,
        &CertificateData {
            d,
            n,
            edges,
            lambda: &lambda,
        },
        0.0,
        &mut cv,
    );
    save(
        "certificate.mtx",
        &upper_to_symmetric(&cp.with_values(&cv)),
        SymmetryMode::Symmetric,
    )?;
    Ok(out)
}

/// A core CSC matrix as an sprs one.
fn csc(a: &CscRef<'_>) -> CsMat<f64> {
    let mut t = TriMat::new((a.nrows, a.ncols));
    for c in 0..a.ncols {
        for k in a.col_ptr[c] as usize..a.col_ptr[c + 1] as usize {
            t.add_triplet(a.row_idx[k] as usize, c, a.values[k]);
        }
    }
    t.to_csc()
}

/// The full symmetric matrix of an upper-triangle CSC (the Matrix Market writer keeps r >= c).
fn upper_to_symmetric(a: &CscRef<'_>) -> CsMat<f64> {
    let mut t = TriMat::new((a.nrows, a.ncols));
    for c in 0..a.ncols {
        for k in a.col_ptr[c] as usize..a.col_ptr[c + 1] as usize {
            let r = a.row_idx[k] as usize;
            t.add_triplet(r, c, a.values[k]);
            if r != c {
                t.add_triplet(c, r, a.values[k]);
            }
        }
    }
    t.to_csc()
}
