//! Fill of our AMD against faer's, on the patterns the solver factors: the reduced translational
//! Laplacian and the explicit certificate matrix of every dataset. Prints a table; asserts
//! nnz(L) ours <= 1.3 nnz(L) faer. Timings are printed only.

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Par, Side};
use sesync_core::sparse::{CscRef, NumericCholesky, Ordering, SymbolicCholesky};
use sesync_core::workspace::{Arena, Req};
use sesync_tests::{datasets_dir, g2o_files, skip_unless_ci};

/// Largest accepted ratio nnz(L) ours / nnz(L) faer.
const MAX_RATIO: f64 = 1.3;

/// Timed runs per measurement (the best is printed).
const REPEAT: usize = 3;

/// Vertex count, dimension d, and edges as dense index pairs (ids mapped in sorted order).
fn read_edges(text: &str) -> (usize, usize, Vec<(usize, usize)>) {
    let mut raw = Vec::new();
    let mut d = 2;
    for line in text.lines() {
        let line = line.trim();
        if !line.starts_with("EDGE_") {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        if f[0].starts_with("EDGE_SE3") {
            d = 3;
        }
        let i: u64 = f[1].parse().expect("vertex id");
        let j: u64 = f[2].parse().expect("vertex id");
        raw.push((i, j));
    }
    let mut ids: Vec<u64> = raw.iter().flat_map(|&(i, j)| [i, j]).collect();
    ids.sort_unstable();
    ids.dedup();
    let index = |v: u64| ids.binary_search(&v).expect("known id");
    let edges = raw.iter().map(|&(i, j)| (index(i), index(j))).collect();
    (ids.len(), d, edges)
}

/// Upper-triangle pattern under construction: sorted, deduplicated row lists per column.
struct Upper {
    cols: Vec<Vec<u32>>,
}

impl Upper {
    fn new(n: usize) -> Self {
        Upper {
            cols: vec![Vec::new(); n],
        }
    }
    /// Adds the symmetric entry (i, j), stored at (min, max).
    fn add(&mut self, i: usize, j: usize) {
        let (r, c) = if i <= j { (i, j) } else { (j, i) };
        self.cols[c].push(r as u32);
    }
    /// CSC arrays with diagonally dominant values (-1 off the diagonal): SPD by construction.
    fn finish(mut self) -> (usize, Vec<u32>, Vec<u32>, Vec<f64>) {
        let n = self.cols.len();
        let mut deg = vec![0.0f64; n];
        for (c, col) in self.cols.iter_mut().enumerate() {
            col.push(c as u32);
            col.sort_unstable();
            col.dedup();
            for &r in col.iter() {
                if r as usize != c {
                    deg[r as usize] += 1.0;
                    deg[c] += 1.0;
                }
            }
        }
        let mut cp = vec![0u32];
        let mut ri = Vec::new();
        let mut v = Vec::new();
        for (c, col) in self.cols.iter().enumerate() {
            for &r in col {
                ri.push(r);
                v.push(if r as usize == c { deg[c] + 1.0 } else { -1.0 });
            }
            cp.push(ri.len() as u32);
        }
        (n, cp, ri, v)
    }
}

/// (a) The Laplacian pattern with the last vertex's row and column removed.
fn reduced_laplacian(n: usize, edges: &[(usize, usize)]) -> Upper {
    let mut u = Upper::new(n - 1);
    for &(i, j) in edges {
        if i < n - 1 && j < n - 1 && i != j {
            u.add(i, j);
        }
    }
    u
}

/// (b) The certificate pattern: [L_tau, V; V^T, L_rho (x) 1_dxd], order n + d n.
fn certificate(n: usize, d: usize, edges: &[(usize, usize)]) -> Upper {
    let mut u = Upper::new(n + d * n);
    let rot = |v: usize, a: usize| n + d * v + a;
    for v in 0..n {
        for a in 0..d {
            for b in 0..d {
                u.add(rot(v, a), rot(v, b));
            }
            u.add(v, rot(v, a));
        }
    }
    for &(i, j) in edges {
        if i == j {
            continue;
        }
        u.add(i, j);
        for a in 0..d {
            for b in 0..d {
                u.add(rot(i, a), rot(j, b));
            }
            u.add(j, rot(i, a));
            u.add(i, rot(j, a));
        }
    }
    u
}

/// One row of the table.
struct Row {
    name: String,
    n: usize,
    nnz_a: usize,
    ours: usize,
    faer: usize,
    t_analyze: f64,
    t_factor: f64,
    t_faer_symbolic: f64,
    t_faer_factor: f64,
}

/// Our analysis and factorization, and faer's, on one pattern; nnz(L) counts the diagonal.
fn measure(name: String, pattern: Upper) -> Row {
    let (n, cp, ri, v) = pattern.finish();
    let a = CscRef::new(n, n, &cp, &ri, &v);

    let total = {
        let t = SymbolicCholesky::total_req(n, ri.len());
        let mut fb = vec![0.0f64; t.buffer_len()];
        let nnz_l = SymbolicCholesky::rows_len_of(a, Ordering::Amd, &mut Arena::new(&mut fb))
            .expect("analyze");
        t.and(Req::idx(nnz_l))
    };
    let mut fb = vec![0.0f64; total.buffer_len()];
    let mut arena = Arena::new(&mut fb);
    // Best of a few runs (the first one also pays for page faults in fresh buffers).
    let mut t_analyze = f64::INFINITY;
    for _ in 0..REPEAT - 1 {
        let mut fb0 = vec![0.0; total.buffer_len()];
        let mut arena0 = Arena::new(&mut fb0);
        let t = Instant::now();
        SymbolicCholesky::analyze(a, &mut arena0).expect("analyze");
        t_analyze = t_analyze.min(t.elapsed().as_secs_f64());
    }
    let t = Instant::now();
    let sym = SymbolicCholesky::analyze(a, &mut arena).expect("analyze");
    t_analyze = t_analyze.min(t.elapsed().as_secs_f64());
    let req: Req = NumericCholesky::req(&sym);
    let mut fb2 = vec![0.0f64; req.buffer_len()];
    let mut arena2 = Arena::new(&mut fb2);
    let mut scratch = vec![0.0; NumericCholesky::scratch_len(sym.n())];
    let mut num = NumericCholesky::new(&sym, &mut arena2).expect("numeric");
    let mut t_factor = f64::INFINITY;
    for _ in 0..REPEAT {
        let t = Instant::now();
        num.factor(&sym, &v, &mut scratch)
            .expect("SPD by construction");
        t_factor = t_factor.min(t.elapsed().as_secs_f64());
    }
    let ours = sym.nnz_l() + n;

    // faer: simplicial symbolic Cholesky with its AMD ordering, then a simplicial LDL^T.
    let cpu: Vec<usize> = cp.iter().map(|&x| x as usize).collect();
    let riu: Vec<usize> = ri.iter().map(|&x| x as usize).collect();
    let fa = SymbolicSparseColMatRef::new_checked(n, n, &cpu, None, &riu);
    let params = CholeskySymbolicParams {
        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
        ..Default::default()
    };
    let mut t_faer_symbolic = f64::INFINITY;
    for _ in 0..REPEAT - 1 {
        let t = Instant::now();
        factorize_symbolic_cholesky(fa, Side::Upper, SymmetricOrdering::Amd, params)
            .expect("faer symbolic");
        t_faer_symbolic = t_faer_symbolic.min(t.elapsed().as_secs_f64());
    }
    let t = Instant::now();
    let fsym = factorize_symbolic_cholesky(fa, Side::Upper, SymmetricOrdering::Amd, params)
        .expect("faer symbolic");
    t_faer_symbolic = t_faer_symbolic.min(t.elapsed().as_secs_f64());
    let faer = fsym.len_val();
    let mut lx = vec![0.0f64; faer];
    let mut mem =
        MemBuffer::new(fsym.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()));
    let mut t_faer_factor = f64::INFINITY;
    for _ in 0..REPEAT {
        let t = Instant::now();
        fsym.factorize_numeric_ldlt(
            &mut lx,
            SparseColMatRef::new(fa, &v),
            Side::Upper,
            LdltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .expect("faer ldlt");
        t_faer_factor = t_faer_factor.min(t.elapsed().as_secs_f64());
    }

    // Same count convention: our symbolic on faer's permutation reproduces faer's count.
    if let Some(p) = fsym.perm() {
        let (fwd, _) = p.arrays();
        let perm: Vec<u32> = fwd.iter().map(|&x| x as u32).collect();
        let mut fb3 = vec![0.0; total.buffer_len()];
        let mut arena3 = Arena::new(&mut fb3);
        let s2 = SymbolicCholesky::analyze_with_perm(a, &perm, &mut arena3).expect("analyze");
        assert_eq!(s2.nnz_l() + n, faer, "{name}: count convention");
    }
    Row {
        name,
        n,
        nnz_a: ri.len(),
        ours,
        faer,
        t_analyze,
        t_factor,
        t_faer_symbolic,
        t_faer_factor,
    }
}

#[test]
fn fill_within_ratio_of_faer() {
    let Some(dir) = datasets_dir() else {
        return;
    };
    let files = g2o_files(&dir);
    if files.is_empty() {
        skip_unless_ci(&format!("no .g2o files in {}", dir.display()));
        return;
    }
    let mut rows = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("read dataset");
        let (n, d, edges) = read_edges(&text);
        let stem = f.file_stem().map(|s| s.to_string_lossy().into_owned());
        let stem = stem.unwrap_or_default();
        if n >= 2 {
            rows.push(measure(format!("{stem} lap"), reduced_laplacian(n, &edges)));
        }
        rows.push(measure(format!("{stem} cert"), certificate(n, d, &edges)));
    }
    report(&rows);
}

/// Prints the table and asserts the ratio for every row.
fn report(rows: &[Row]) {
    println!(
        "{:<24} {:>7} {:>8} {:>10} {:>10} {:>6} {:>9} {:>9} {:>9} {:>9}",
        "pattern",
        "n",
        "nnz(A)",
        "nnz(L)",
        "faer",
        "ratio",
        "amd+sym",
        "factor",
        "faer sym",
        "faer ldl"
    );
    let mut worst: f64 = 0.0;
    for r in rows {
        let ratio = r.ours as f64 / r.faer as f64;
        worst = worst.max(ratio);
        println!(
            "{:<24} {:>7} {:>8} {:>10} {:>10} {:>6.3} {:>7.2}ms {:>7.2}ms {:>7.2}ms {:>7.2}ms",
            r.name,
            r.n,
            r.nnz_a,
            r.ours,
            r.faer,
            ratio,
            r.t_analyze * 1e3,
            r.t_factor * 1e3,
            r.t_faer_symbolic * 1e3,
            r.t_faer_factor * 1e3
        );
    }
    println!("worst ratio {worst:.3} (nnz(L) includes the diagonal)");
    for r in rows {
        let ratio = r.ours as f64 / r.faer as f64;
        assert!(ratio <= MAX_RATIO, "{}: ratio {ratio:.3}", r.name);
    }
}

/// Random graphs (which make our quotient graph compact) and grids: same ratio bound.
#[test]
fn synthetic_fill_within_ratio_of_faer() {
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut rows = Vec::new();
    for &(n, avg_deg) in &[(1000usize, 5usize), (2000, 4), (5000, 3), (600, 12)] {
        let mut u = Upper::new(n);
        for _ in 0..n * avg_deg / 2 {
            let i = (next() % n as u64) as usize;
            let j = (next() % n as u64) as usize;
            if i != j {
                u.add(i, j);
            }
        }
        rows.push(measure(format!("random n={n} deg={avg_deg}"), u));
    }
    for &(k, dims) in &[(100usize, 2usize), (20, 3)] {
        let n = k.pow(dims as u32);
        let mut u = Upper::new(n);
        for v in 0..n {
            let mut stride = 1;
            for _ in 0..dims {
                if (v / stride) % k + 1 < k {
                    u.add(v, v + stride);
                }
                stride *= k;
            }
        }
        rows.push(measure(format!("grid {k}^{dims}"), u));
    }
    report(&rows);
}
