//! The matrices' orders ([`Analysis::order`]): one AMD order of the pose graph, expanded to each
//! matrix pose by pose (rotation, then translation). Checked on the fixtures and the datasets:
//! each order is a permutation with exactly that block structure, and L fills no more than
//! [`MAX_RATIO`] times what the matrix's own AMD order (the scalar pattern ordered directly) gives.
//! The host's lent analyses are the arena's, index for index.

use std::path::{Path, PathBuf};

use sesync_core::matrices::{build_pattern, kind_dim, Analysis, Kind};
use sesync_core::sparse::{Ordering, SymbolicCholesky};
use sesync_core::workspace::Arena;
use sesync_core::Edge;
use sesync_tests::{datasets_dir, g2o_files};

/// Largest accepted nnz(L) in the pose order over nnz(L) in the matrix's own AMD order. The
/// largest seen: +5.5% (cube3d_s4's certificate); most are within 1%, and some below.
const MAX_RATIO: f64 = 1.06;

/// Graphs below this many poses are printed, not checked: a handful of entries decides their ratio
/// (pose3example, 5 poses: +13%).
const MIN_POSES: usize = 50;

/// nnz(L) of `kind`'s pattern in `ordering`.
fn fill(kind: Kind, d: usize, n: usize, edges: &[Edge], ordering: Ordering) -> usize {
    let mut buf = vec![0.0f64; 1 << 24];
    let mut arena = Arena::new(&mut buf);
    let pattern = build_pattern(kind, d, n, edges, &mut arena).expect("pattern");
    let sym = SymbolicCholesky::analyze_with(pattern.with_values(&[]), ordering, &mut arena);
    sym.expect("analysis").nnz_l()
}

/// The host's lent analysis ([`Analysis::make_lent`], which builds C in the order directly when
/// it keeps no pattern) is the arena's ([`Analysis::new_ordered`]), index for index.
fn same_lent_analysis(name: &str, kind: Kind, d: usize, n: usize, edges: &[Edge], perm: &[u32]) {
    for keep in [false, true] {
        let mut buf = vec![0.0f64; 1 << 23];
        let want = Analysis::new_ordered(kind, d, n, edges, keep, perm, &mut Arena::new(&mut buf))
            .expect("arena analysis")
            .symbolic;
        let (mut slot_buf, mut scratch_buf) = (vec![0.0f64; 1 << 23], vec![0.0f64; 1 << 23]);
        let mut rows = vec![0u32; want.nnz_l() + want.n() + 1];
        let mut rows = Some(&mut rows[..]);
        let mut rows_for = |len: usize| rows.take().and_then(|r| r.get_mut(..len));
        let got = Analysis::make_lent(
            kind,
            d,
            n,
            edges,
            keep,
            perm,
            &mut Arena::new(&mut slot_buf),
            &mut Arena::new(&mut scratch_buf),
            &mut rows_for,
        )
        .expect("lent analysis")
        .symbolic;
        let at = format!("{name} {kind:?} keep {keep}");
        assert_eq!(got.perm(), want.perm(), "{at}: order");
        assert_eq!(got.parent(), want.parent(), "{at}: tree");
        assert_eq!(got.l_col_ptr(), want.l_col_ptr(), "{at}: L's pointers");
        assert_eq!(got.has_pattern(), want.has_pattern(), "{at}: C kept");
        let (lg, lw) = (got.l_rows(), want.l_rows());
        for j in 0..want.n() {
            assert_eq!(lg.col(j), lw.col(j), "{at}: L's rows of column {j}");
        }
        if let (Some(cg), Some(cw)) = (got.permuted_pattern(), want.permuted_pattern()) {
            assert_eq!(cg.col_ptr, cw.col_ptr, "{at}: C's pointers");
            assert_eq!(cg.row_idx, cw.row_idx, "{at}: C's rows");
        }
    }
}

/// Checks one graph; returns its printed row and whether its fill is within the ratio.
fn check(path: &Path) -> (String, bool) {
    let loaded = sesync_std::read_graph(path, &Default::default()).expect("read");
    let g = loaded.graph();
    let (d, n, edges) = (g.d(), g.n(), g.edges());
    let name = path.file_stem().unwrap().to_string_lossy().into_owned();
    let mut buf = vec![0.0f64; 1 << 22];
    let mut order = |kind| {
        let mut perm = vec![0u32; kind_dim(kind, d, n)];
        Analysis::order(kind, d, n, edges, &mut perm, &mut Arena::new(&mut buf)).expect("order");
        perm
    };
    let poses = order(Kind::Translational);
    let mut row = format!("{name:>16} n {n:>5}");
    let mut ok = true;
    for kind in [Kind::Translational, Kind::Rotational, Kind::Certificate] {
        let perm = order(kind);
        let mut seen = vec![false; perm.len()];
        for &p in &perm {
            assert!(!seen[p as usize], "{name} {kind:?}: {p} twice");
            seen[p as usize] = true;
        }
        // Pose k's block: its rotation's d unknowns (after the n translations in the
        // certificate), then its translation (the certificate only).
        let (w, rot0) = match kind {
            Kind::Translational => (1, None),
            Kind::Rotational => (d, Some(0)),
            Kind::Certificate => (d + 1, Some(n)),
        };
        for (k, &v) in poses.iter().enumerate() {
            let v = v as usize;
            let block = &perm[w * k..w * k + w];
            let want: Vec<u32> = match rot0 {
                None => vec![v as u32],
                Some(r0) => (0..d)
                    .map(|a| (r0 + d * v + a) as u32)
                    .chain((kind == Kind::Certificate).then_some(v as u32))
                    .collect(),
            };
            assert_eq!(block, want.as_slice(), "{name} {kind:?}: pose {k}'s block");
        }
        same_lent_analysis(&name, kind, d, n, edges, &perm);
        let ours = fill(kind, d, n, edges, Ordering::Given(&perm));
        let own = fill(kind, d, n, edges, Ordering::Amd);
        let ratio = ours as f64 / own as f64;
        row += &format!(" | {kind:?} {ours} / {own} = {ratio:.3}");
        if n >= MIN_POSES && ratio > MAX_RATIO {
            ok = false;
            row += " (over)";
        }
    }
    (row, ok)
}

fn run(files: &[PathBuf]) {
    let mut over = Vec::new();
    for f in files {
        let (row, ok) = check(f);
        println!("{row}");
        if !ok {
            over.push(row);
        }
    }
    assert!(over.is_empty(), "fill above {MAX_RATIO}x: {over:#?}");
}

#[test]
fn fixtures_pose_order_blocks_and_fill() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures");
    let files = g2o_files(&dir);
    assert!(files.len() >= 10, "fixtures missing in {}", dir.display());
    run(&files);
}

#[test]
fn datasets_pose_order_blocks_and_fill() {
    let Some(dir) = datasets_dir() else {
        return;
    };
    run(&g2o_files(&dir));
}
