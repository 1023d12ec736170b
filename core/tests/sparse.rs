//! Sparse LDL^T against dense references: factors, multi-RHS solves, failures, bad input.

use nalgebra::DMatrix;
use sesync_core::error::Buffer;
use sesync_core::matrices::CertificateData;
use sesync_core::sparse::{
    amd, etree, permute_rows, solve_req, unpermute_rows, CscRef, Kept, NumericCholesky, Ordering,
    SparseError, SymbolicCholesky, SymbolicSlots, NONE,
};
use sesync_core::workspace::{Arena, Req};

/// Deterministic xorshift64* generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}

/// A symmetric matrix: dense values plus which entries are stored (the pattern).
struct Sym {
    n: usize,
    a: DMatrix<f64>,
    pat: Vec<bool>,
}

impl Sym {
    fn new(n: usize) -> Self {
        Sym {
            n,
            a: DMatrix::zeros(n, n),
            pat: vec![false; n * n],
        }
    }
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.a[(i, j)] = v;
        self.a[(j, i)] = v;
        self.pat[i * self.n + j] = true;
        self.pat[j * self.n + i] = true;
    }
    fn has(&self, i: usize, j: usize) -> bool {
        self.pat[i * self.n + j]
    }
    /// Upper-triangle CSC (col_ptr, row_idx, values).
    fn upper(&self) -> (Vec<u32>, Vec<u32>, Vec<f64>) {
        let mut cp = vec![0u32];
        let mut ri = Vec::new();
        let mut v = Vec::new();
        for j in 0..self.n {
            for i in 0..=j {
                if self.has(i, j) {
                    ri.push(i as u32);
                    v.push(self.a[(i, j)]);
                }
            }
            cp.push(ri.len() as u32);
        }
        (cp, ri, v)
    }
    /// Make it diagonally dominant (hence SPD), keeping the pattern; diagonal always stored.
    fn make_spd(&mut self, rng: &mut Rng) {
        for i in 0..self.n {
            let s: f64 = (0..self.n)
                .filter(|&j| j != i)
                .map(|j| self.a[(i, j)].abs())
                .sum();
            self.set(i, i, s + 0.1 + rng.unit());
        }
    }
}

/// Random sparse SPD matrix of order n with edge probability about `p`.
fn random_spd(rng: &mut Rng, n: usize, p: f64) -> Sym {
    let mut m = Sym::new(n);
    for j in 0..n {
        for i in 0..j {
            if rng.unit() < p {
                m.set(i, j, rng.sym());
            }
        }
    }
    m.make_spd(rng);
    m
}

/// Random SPD matrix with dense b x b blocks on a random block graph (like the solver's matrices).
fn random_block_spd(rng: &mut Rng, nb: usize, b: usize, p: f64) -> Sym {
    let n = nb * b;
    let mut m = Sym::new(n);
    for bj in 0..nb {
        for bi in 0..=bj {
            if bi == bj || rng.unit() < p {
                for r in 0..b {
                    for c in 0..b {
                        let (i, j) = (bi * b + r, bj * b + c);
                        if i < j {
                            m.set(i, j, rng.sym());
                        }
                    }
                }
            }
        }
    }
    m.make_spd(rng);
    m
}

/// A buffer large enough for `req`.
fn buffer(req: Req) -> Vec<f64> {
    vec![0.0; req.buffer_len()]
}

/// What a full analysis of `a` in `ordering` needs: [`SymbolicCholesky::total_req`] and L's rows.
fn analysis_req(a: CscRef<'_>, ordering: Ordering<'_>) -> Req {
    let total = SymbolicCholesky::total_req(a.ncols, a.nnz());
    let mut fb = buffer(total);
    let nnz_l = SymbolicCholesky::rows_len_of(a, ordering, &mut Arena::new(&mut fb)).unwrap_or(0);
    total.and(Req::idx(nnz_l))
}

/// P A P^T as a dense matrix.
fn permuted(a: &DMatrix<f64>, perm: &[u32]) -> DMatrix<f64> {
    let n = perm.len();
    DMatrix::from_fn(n, n, |r, c| a[(perm[r] as usize, perm[c] as usize)])
}

/// Dense unit-lower L from the sparse factor.
fn dense_l(sym: &SymbolicCholesky<'_>, num: &NumericCholesky<'_>) -> DMatrix<f64> {
    let n = sym.n();
    let mut l = DMatrix::identity(n, n);
    let lp = sym.l_col_ptr();
    for j in 0..n {
        for p in lp[j] as usize..lp[j + 1] as usize {
            l[(sym.l_rows().col(j)[p - lp[j] as usize] as usize, j)] = num.l_values()[p];
        }
    }
    l
}

/// Relative Frobenius distance.
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1e-300)
}

/// Dense LDL^T without pivoting: D, or the first index k with a non-positive pivot.
fn dense_ldl(a: &DMatrix<f64>) -> Result<Vec<f64>, usize> {
    let n = a.nrows();
    let mut m = a.clone();
    let mut d = vec![0.0; n];
    for k in 0..n {
        let dk = m[(k, k)];
        if !(dk > 0.0 && dk.is_finite()) {
            return Err(k);
        }
        d[k] = dk;
        for i in k + 1..n {
            let lik = m[(i, k)] / dk;
            for j in k + 1..n {
                m[(i, j)] -= lik * m[(k, j)];
            }
        }
    }
    Ok(d)
}

/// Analysis + factor + checks against nalgebra for one matrix and ordering.
fn check_matrix(m: &Sym, ordering: Ordering<'_>, rng: &mut Rng) {
    let n = m.n;
    let (cp, ri, v) = m.upper();
    let a = CscRef::new(n, n, &cp, &ri, &v);
    let total = analysis_req(a, ordering);
    let mut fb = buffer(total);
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze_with(a, ordering, &mut arena).expect("analyze");
    assert!(arena.high_water().bytes() <= total.bytes());
    assert_eq!(
        arena.in_use(),
        SymbolicCholesky::persistent_req(n, ri.len()).and(Req::idx(sym.l_rows().stored()))
    );
    let nreq = NumericCholesky::req(&sym);
    let mut fb2 = buffer(nreq);
    let mut arena2 = Arena::new(&mut fb2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).expect("numeric");
    assert_eq!(arena2.in_use(), nreq, "req is exact");
    num.factor(&sym, &v, &mut scratch(sym.n())).expect("factor");
    // The supernodal kernel agrees with the up-looking one (same pivots, other rounding).
    let mut fb3 = buffer(nreq);
    let mut arena3 = Arena::new(&mut fb3);
    let mut rows = NumericCholesky::new(&sym, &mut arena3).expect("numeric");
    rows.factor_by_rows(&sym, &v, &mut scratch(sym.n()))
        .expect("factor by rows");
    let scale = rows.d().iter().fold(1.0f64, |m, x| m.max(x.abs()));
    for (p, q) in num.d().iter().zip(rows.d()) {
        assert!((p - q).abs() <= 1e-12 * scale, "pivot {p} vs {q}");
    }
    for (p, q) in num.l_values().iter().zip(rows.l_values()) {
        assert!((p - q).abs() <= 1e-10 * (1.0 + q.abs()), "L {p} vs {q}");
    }

    // Permutation is valid.
    let mut seen = vec![false; n];
    for &p in sym.perm() {
        assert!(!seen[p as usize]);
        seen[p as usize] = true;
    }
    for (i, &q) in sym.iperm().iter().enumerate() {
        assert_eq!(sym.perm()[q as usize] as usize, i);
    }

    // L D L^T = P A P^T and L sqrt(D) equals the dense Cholesky factor.
    let pa = permuted(&m.a, sym.perm());
    let l = dense_l(&sym, &num);
    let d = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(num.d()));
    let recon = &l * &d * l.transpose();
    assert!(
        rel(&recon, &pa) < 1e-10,
        "reconstruction {}",
        rel(&recon, &pa)
    );
    let chol = pa.clone().cholesky().expect("dense SPD");
    let sqrt_d = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        n,
        num.d().iter().map(|x| x.sqrt()),
    ));
    let ls = &l * sqrt_d;
    assert!(
        rel(&ls, &chol.l()) < 1e-10,
        "factor {}",
        rel(&ls, &chol.l())
    );
    let min = num.d().iter().cloned().fold(f64::INFINITY, f64::min);
    assert_eq!(num.min_pivot(), min);

    // Multi-RHS solves, row-major, against the dense solve.
    for nrhs in [1usize, 3, 5, 11] {
        let b = DMatrix::from_fn(n, nrhs, |_, _| rng.sym());
        let mut x: Vec<f64> = (0..n * nrhs).map(|t| b[(t / nrhs, t % nrhs)]).collect();
        let mut work = vec![0.0; solve_req(n, nrhs).f64s];
        num.solve_in_place(&sym, &mut x, nrhs, &mut work)
            .expect("solve");
        let xd = m.a.clone().cholesky().expect("spd").solve(&b);
        let xs = DMatrix::from_fn(n, nrhs, |r, c| x[r * nrhs + c]);
        assert!(rel(&xs, &xd) < 1e-10, "solve {}", rel(&xs, &xd));
        // Pieces compose to the same thing, bit for bit (the whole solve folds D^{-1} into the
        // backward pass, with the same products).
        let mut y = vec![0.0; n * nrhs];
        let b_rm: Vec<f64> = (0..n * nrhs).map(|t| b[(t / nrhs, t % nrhs)]).collect();
        permute_rows(&sym, &b_rm, &mut y, nrhs).unwrap();
        num.solve_l_in_place(&sym, &mut y, nrhs).unwrap();
        num.solve_d_in_place(&sym, &mut y, nrhs).unwrap();
        num.solve_lt_in_place(&sym, &mut y, nrhs).unwrap();
        let mut z = vec![0.0; n * nrhs];
        unpermute_rows(&sym, &y, &mut z, nrhs).unwrap();
        for (p, q) in z.iter().zip(&x) {
            assert_eq!(p.to_bits(), q.to_bits(), "nrhs {nrhs}: {p} vs {q}");
        }
        // Every width (the fixed-width kernels for 1 to 10, the general loop beyond) solves each
        // column exactly as the one-column solve does: the same operations in the same order.
        for (c, xc) in (0..nrhs).map(|c| (c, x.iter().skip(c).step_by(nrhs))) {
            let mut one: Vec<f64> = (0..n).map(|r| b[(r, c)]).collect();
            let mut w1 = vec![0.0; n];
            num.solve_in_place(&sym, &mut one, 1, &mut w1).unwrap();
            for (p, q) in one.iter().zip(xc) {
                assert_eq!(p.to_bits(), q.to_bits(), "column {c} of {nrhs}");
            }
        }
        // A x = b through the sparse product.
        let mut ax = vec![0.0; n * nrhs];
        a.sym_upper_matmul(&x, &mut ax, nrhs).unwrap();
        for (p, q) in ax.iter().zip(&b_rm) {
            assert!((p - q).abs() <= 1e-9 * (1.0 + q.abs()));
        }
    }
}

#[test]
fn random_spd_matches_dense() {
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for n in 1..60 {
        for &p in &[0.02, 0.1, 0.3] {
            let m = random_spd(&mut rng, n, p);
            check_matrix(&m, Ordering::Amd, &mut rng);
        }
    }
}

#[test]
fn block_spd_matches_dense() {
    let mut rng = Rng(12345);
    for nb in 1..20 {
        for b in [2usize, 3] {
            let m = random_block_spd(&mut rng, nb, b, 0.2);
            check_matrix(&m, Ordering::Amd, &mut rng);
        }
    }
}

#[test]
fn natural_and_given_orders() {
    let mut rng = Rng(777);
    for n in [1usize, 2, 5, 17, 40] {
        let m = random_spd(&mut rng, n, 0.15);
        check_matrix(&m, Ordering::Natural, &mut rng);
        let mut perm: Vec<u32> = (0..n as u32).collect();
        for i in (1..n).rev() {
            perm.swap(i, rng.below(i + 1));
        }
        check_matrix(&m, Ordering::Given(&perm), &mut rng);
    }
}

/// Scratch for any factorization or residual of order n.
fn scratch(n: usize) -> Vec<f64> {
    vec![0.0; NumericCholesky::residual_scratch_len(n)]
}

/// Symbolic + numeric storage for one matrix, kept in owned buffers.
fn with_factor<R>(
    m: &Sym,
    ordering: Ordering<'_>,
    f: impl FnOnce(&SymbolicCholesky<'_>, &mut NumericCholesky<'_>, &[f64]) -> R,
) -> R {
    let n = m.n;
    let (cp, ri, v) = m.upper();
    let a = CscRef::new(n, n, &cp, &ri, &v);
    let mut fb = buffer(analysis_req(a, ordering));
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze_with(a, ordering, &mut arena).unwrap();
    // With the copy of A that the a posteriori residual needs.
    let mut fb2 = buffer(NumericCholesky::req_of(
        n,
        sym.nnz_a(),
        sym.nnz_l(),
        true,
        true,
    ));
    let mut arena2 = Arena::new(&mut fb2);
    let mut num = NumericCholesky::new_keeping_a(&sym, &mut arena2).unwrap();
    f(&sym, &mut num, &v)
}

#[test]
fn a_factor_without_solves_factors_the_same_and_refuses_to_solve() {
    let mut rng = Rng(4343);
    for (n, block) in [(12, 3), (30, 4), (41, 1)] {
        let m = random_block_spd(&mut rng, n, block, 0.25);
        with_factor(&m, Ordering::Amd, |sym, num, v| {
            let n = sym.n();
            let (nnz_a, nnz_l) = (sym.nnz_a(), sym.nnz_l());
            let bare_req = NumericCholesky::req_of(n, nnz_a, nnz_l, false, false);
            assert_eq!(
                bare_req.f64s + n,
                NumericCholesky::req(sym).f64s,
                "n words fewer than a factor that solves"
            );
            let mut fb = buffer(bare_req);
            let mut arena = Arena::new(&mut fb);
            let mut bare = NumericCholesky::new_with(sym, false, false, &mut arena).unwrap();
            for up_looking in [false, true] {
                if up_looking {
                    num.factor_by_rows(sym, v, &mut scratch(n)).unwrap();
                    bare.factor_by_rows(sym, v, &mut scratch(n)).unwrap();
                } else {
                    num.factor(sym, v, &mut scratch(n)).unwrap();
                    bare.factor(sym, v, &mut scratch(n)).unwrap();
                }
                // Bit for bit the same L and D (the up-looking kernel recomputes 1 / D_j).
                assert_eq!(bare.d(), num.d());
                assert_eq!(bare.l_values(), num.l_values());
                let (mut x, mut w) = (vec![1.0; n], vec![0.0; n]);
                assert_eq!(
                    bare.solve_in_place(sym, &mut x, 1, &mut w),
                    Err(SparseError::FactorOnly)
                );
                num.solve_in_place(sym, &mut x, 1, &mut w).unwrap();
            }
        });
    }
}

#[test]
fn refactor_with_new_values() {
    let mut rng = Rng(4242);
    let m = random_block_spd(&mut rng, 12, 3, 0.25);
    with_factor(&m, Ordering::Amd, |sym, num, v| {
        num.factor(sym, v, &mut scratch(sym.n())).unwrap();
        let d1: Vec<f64> = num.d().to_vec();
        // Same pattern, new values: scale off-diagonals and shift the diagonal.
        let (cp, ri, _) = m.upper();
        let mut m2 = Sym::new(m.n);
        let mut v2 = Vec::new();
        for j in 0..m.n {
            for &i in &ri[cp[j] as usize..cp[j + 1] as usize] {
                let i = i as usize;
                let x = if i == j {
                    2.0 * m.a[(i, j)] + 1.0
                } else {
                    -0.7 * m.a[(i, j)]
                };
                m2.set(i, j, x);
                v2.push(x);
            }
        }
        num.factor(sym, &v2, &mut scratch(sym.n())).unwrap();
        assert_ne!(d1, num.d());
        let pa = permuted(&m2.a, sym.perm());
        let l = dense_l(sym, num);
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(num.d()));
        assert!(rel(&(&l * d * l.transpose()), &pa) < 1e-10);
        // And back to the first values.
        num.factor(sym, v, &mut scratch(sym.n())).unwrap();
        assert_eq!(d1, num.d());
    });
}

/// A compact analysis (neither C's pattern nor the map kept; slots carved first, A built in
/// scopes that are released): filling L's storage through its positions gives the same factor,
/// bit for bit, as scattering A into a full analysis' factor.
#[test]
fn compact_analysis_fills_in_place() {
    let mut rng = Rng(77);
    let m = random_block_spd(&mut rng, 15, 4, 0.2);
    let n = m.n;
    let (cp, ri, v) = m.upper();
    let reference = with_factor(&m, Ordering::Amd, |sym, num, v| {
        num.factor(sym, v, &mut scratch(sym.n())).unwrap();
        (num.d().to_vec(), num.l_values().to_vec())
    });
    let nnz_l = reference.1.len();
    let rows_len = {
        let mut fb = buffer(SymbolicCholesky::total_req(n, ri.len()));
        let a = CscRef::new(n, n, &cp, &ri, &v);
        SymbolicCholesky::rows_len_of(a, Ordering::Amd, &mut Arena::new(&mut fb)).unwrap()
    };
    assert!(rows_len < nnz_l, "supernodes share their rows");
    let req = SymbolicCholesky::persistent_req_of(n, ri.len(), Kept::Compact)
        .and(Req::idx(rows_len))
        .and(SymbolicCholesky::analyze_req_of(n, ri.len(), Kept::Compact));
    assert!(req.idx < SymbolicCholesky::total_req(n, ri.len()).idx + nnz_l);
    let mut fb = buffer(req);
    let mut arena = Arena::new(&mut fb);
    let slots = SymbolicSlots::carve(n, ri.len(), Kept::Compact, &mut arena).unwrap();
    let a = CscRef::new(n, n, &cp, &ri, &v);
    let tree = {
        let mut scope = arena.scope();
        slots.analyze(a, Ordering::Amd, &mut scope).unwrap()
    };
    assert_eq!((tree.nnz_l(), tree.rows_len()), (nnz_l, rows_len));
    let rows = arena.idx(rows_len).unwrap();
    let kept = arena.in_use();
    let sym = {
        let mut scope = arena.scope();
        tree.finish(a, rows, &mut scope).unwrap()
    };
    // Nothing of the analysis' scratch stays behind, and neither C nor the map is there.
    assert_eq!(arena.in_use(), kept);
    assert_eq!(
        kept,
        SymbolicCholesky::persistent_req_of(n, ri.len(), Kept::Compact).and(Req::idx(rows_len))
    );
    assert!(!sym.has_map() && !sym.has_pattern() && sym.permuted_pattern().is_none());
    assert_eq!(sym.nnz_a(), ri.len());
    let mut fb2 = buffer(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    // Scattering needs the map.
    assert_eq!(
        num.factor(&sym, &v, &mut scratch(sym.n())),
        Err(SparseError::SymbolicMismatch)
    );
    // Filled in place into L's storage (the fill slots of L stay zero).
    let (pos, c) = num.fill_target(&sym);
    for j in 0..n {
        for p in cp[j] as usize..cp[j + 1] as usize {
            let q = pos.position(ri[p] as usize, j).unwrap();
            assert_eq!(pos.position(j, ri[p] as usize), Some(q), "either triangle");
            assert_eq!(sym.position(ri[p] as usize, j), None, "no C to find it in");
            c[q] = v[p];
        }
    }
    assert_eq!(pos.position(n, 0), None);
    // Entries outside A's pattern and out of range have no position in C.
    let missing = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .find(|&(i, j)| !m.has(i, j))
        .unwrap();
    assert_eq!(sym.position(missing.0, missing.1), None);
    assert_eq!(sym.position(n, 0), None);
    num.factor_filled(&sym, &mut scratch(sym.n())).unwrap();
    assert_eq!(reference, (num.d().to_vec(), num.l_values().to_vec()));
    // Every later fill starts from zeros again (only the first one, on the arena's zeros, skips
    // zeroing), after a factorization or after another fill: filled the same, the factor is the
    // same, bit for bit.
    for _ in 0..2 {
        let (pos, c) = num.fill_target(&sym);
        assert!(c.iter().all(|&x| x == 0.0), "a refill starts from zeros");
        for j in 0..n {
            for p in cp[j] as usize..cp[j + 1] as usize {
                c[pos.position(ri[p] as usize, j).unwrap()] = v[p];
            }
        }
    }
    num.factor_filled(&sym, &mut scratch(sym.n())).unwrap();
    assert_eq!(reference, (num.d().to_vec(), num.l_values().to_vec()));
}

/// The original column the dense LDL^T of P A P^T first fails at.
fn dense_fail_column(m: &Sym, perm: &[u32]) -> Option<usize> {
    dense_ldl(&permuted(&m.a, perm))
        .err()
        .map(|k| perm[k] as usize)
}

#[test]
fn indefinite_reports_column() {
    let mut rng = Rng(99);
    let mut tested = 0;
    for trial in 0..60 {
        let n = 3 + trial % 40;
        let mut m = random_spd(&mut rng, n, 0.2);
        let bad = rng.below(n);
        m.set(bad, bad, -1.0 - rng.unit());
        with_factor(&m, Ordering::Amd, |sym, num, v| {
            let want = dense_fail_column(&m, sym.perm()).expect("indefinite");
            assert_eq!(
                num.factor(sym, v, &mut scratch(sym.n())),
                Err(SparseError::NotPositiveDefinite { column: want })
            );
            assert!(!num.is_factored());
            let mut x = vec![0.0; n];
            let mut w = vec![0.0; n];
            assert_eq!(
                num.solve_in_place(sym, &mut x, 1, &mut w),
                Err(SparseError::NotFactored)
            );
            tested += 1;
        });
    }
    assert_eq!(tested, 60);
}

#[test]
fn singular_laplacian_reports_column() {
    // Laplacian of a random tree with integer weights, parents after children: eliminating leaves
    // first keeps the arithmetic exact, so the last pivot is exactly 0.
    let mut rng = Rng(2024);
    for n in 2..40 {
        let mut m = Sym::new(n);
        let mut deg = vec![0.0; n];
        for i in 0..n - 1 {
            let j = i + 1 + rng.below(n - 1 - i);
            let w = (1 + rng.below(4)) as f64;
            m.set(j, i, -w);
            deg[i] += w;
            deg[j] += w;
        }
        for (i, &di) in deg.iter().enumerate() {
            m.set(i, i, di);
        }
        for ordering in [Ordering::Amd, Ordering::Natural] {
            with_factor(&m, ordering, |sym, num, v| {
                let want = dense_fail_column(&m, sym.perm()).expect("singular");
                assert_eq!(
                    num.factor(sym, v, &mut scratch(sym.n())),
                    Err(SparseError::NotPositiveDefinite { column: want })
                );
            });
        }
    }
    // Two identical columns: [[2, 2], [2, 2]] fails at the second pivot.
    let mut m = Sym::new(2);
    m.set(0, 0, 2.0);
    m.set(0, 1, 2.0);
    m.set(1, 1, 2.0);
    with_factor(&m, Ordering::Natural, |sym, num, v| {
        assert_eq!(
            num.factor(sym, v, &mut scratch(sym.n())),
            Err(SparseError::NotPositiveDefinite { column: 1 })
        );
    });
}

#[test]
fn non_finite_values_are_errors() {
    let mut rng = Rng(5);
    let m = random_spd(&mut rng, 20, 0.2);
    with_factor(&m, Ordering::Amd, |sym, num, v| {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for p in 0..v.len() {
                let mut w = v.to_vec();
                w[p] = bad;
                assert!(matches!(
                    num.factor(sym, &w, &mut scratch(sym.n())),
                    Err(SparseError::NotPositiveDefinite { .. })
                ));
            }
        }
        num.factor(sym, v, &mut scratch(sym.n())).unwrap();
    });
}

#[test]
fn zero_diagonal_missing_entry() {
    // Column 1 has no diagonal entry: pivot 0.
    let cp = [0u32, 1, 2];
    let ri = [0u32, 0];
    let v = [1.0, 0.5];
    let a = CscRef::new(2, 2, &cp, &ri, &v);
    let mut fb = buffer(analysis_req(a, Ordering::Natural));
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze_natural(a, &mut arena).unwrap();
    let mut fb2 = buffer(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    assert_eq!(
        num.factor(&sym, &v, &mut scratch(sym.n())),
        Err(SparseError::NotPositiveDefinite { column: 1 })
    );
}

#[test]
fn empty_matrix() {
    let cp = [0u32];
    let a = CscRef::new(0, 0, &cp, &[], &[]);
    let mut fb = buffer(SymbolicCholesky::total_req(0, 0));
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze(a, &mut arena).unwrap();
    assert_eq!(sym.nnz_l(), 0);
    let mut fb2 = buffer(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    num.factor(&sym, &[], &mut scratch(sym.n())).unwrap();
    let mut x: [f64; 0] = [];
    num.solve_in_place(&sym, &mut x, 2, &mut []).unwrap();
}

#[test]
fn arena_too_small_is_typed() {
    let mut rng = Rng(8);
    let m = random_spd(&mut rng, 30, 0.2);
    let (cp, ri, v) = m.upper();
    let a = CscRef::new(30, 30, &cp, &ri, &v);
    let total = SymbolicCholesky::total_req(30, ri.len());
    let full = analysis_req(a, Ordering::Amd);
    // One f64 (two indices) short of what the analysis needs.
    let mut fb = vec![0.0; total.buffer_len() - 1];
    let mut arena = Arena::new(&mut fb);
    assert!(matches!(
        SymbolicCholesky::analyze(a, &mut arena),
        Err(SparseError::OutOfMemory {
            buffer: Buffer::Index,
            ..
        })
    ));
    // Nothing was carved by the failed call.
    assert_eq!(arena.in_use(), Req::EMPTY);
    let mut fb = vec![0.0; full.buffer_len()];
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze(a, &mut arena).unwrap();
    let req = NumericCholesky::req(&sym);
    let mut f2 = vec![0.0; req.buffer_len() - 1];
    let mut arena2 = Arena::new(&mut f2);
    assert!(matches!(
        NumericCholesky::new(&sym, &mut arena2),
        Err(SparseError::OutOfMemory { .. })
    ));
    assert_eq!(arena2.in_use(), Req::EMPTY);
    // Solve workspace too small.
    let mut f2 = vec![0.0f64; req.buffer_len()];
    let mut arena2 = Arena::new(&mut f2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    num.factor(&sym, &v, &mut scratch(sym.n())).unwrap();
    let mut x = vec![1.0; 60];
    let mut w = vec![0.0; 59];
    assert_eq!(
        num.solve_in_place(&sym, &mut x, 2, &mut w),
        Err(SparseError::DimensionMismatch {
            expected: 60,
            found: 59
        })
    );
    assert!(num.solve_in_place(&sym, &mut x[..59], 2, &mut w).is_err());
    assert_eq!(
        num.factor(&sym, &v[1..], &mut scratch(sym.n())),
        Err(SparseError::ValuesLength {
            expected: v.len(),
            found: v.len() - 1
        })
    );
}

#[test]
fn mismatched_symbolic_is_typed() {
    let mut rng = Rng(31);
    let m1 = random_spd(&mut rng, 10, 0.3);
    let m2 = random_spd(&mut rng, 11, 0.3);
    with_factor(&m1, Ordering::Amd, |_, num1, v1| {
        with_factor(&m2, Ordering::Amd, |sym2, _, _| {
            assert_eq!(
                num1.factor(sym2, v1, &mut scratch(sym2.n())),
                Err(SparseError::SymbolicMismatch)
            );
        });
    });
}

/// Analyze a hand-made pattern, returning the error.
fn analyze_err(n: usize, cp: &[u32], ri: &[u32]) -> SparseError {
    let a = CscRef::pattern(n, cp, ri);
    let mut fb = buffer(SymbolicCholesky::total_req(n + 4, ri.len() + 4));
    let mut arena = Arena::new(&mut fb);
    SymbolicCholesky::analyze(a, &mut arena).unwrap_err()
}

#[test]
fn malformed_patterns_are_typed() {
    assert_eq!(
        analyze_err(2, &[0, 1], &[0]),
        SparseError::ColPtrLength {
            expected: 3,
            found: 2
        }
    );
    assert_eq!(analyze_err(2, &[1, 1, 2], &[0, 1]), SparseError::ColPtrEnds);
    assert_eq!(analyze_err(2, &[0, 1, 3], &[0, 1]), SparseError::ColPtrEnds);
    assert_eq!(
        analyze_err(3, &[0, 2, 1, 3], &[0, 1, 2]),
        SparseError::ColPtrDecreasing { col: 1 }
    );
    assert_eq!(
        analyze_err(2, &[0, 1, 2], &[0, 5]),
        SparseError::RowOutOfRange { col: 1, row: 5 }
    );
    assert_eq!(
        analyze_err(2, &[0, 2, 3], &[0, 1, 1]),
        SparseError::BelowDiagonal { col: 0, row: 1 }
    );
    assert_eq!(
        analyze_err(2, &[0, 1, 3], &[0, 1, 0]),
        SparseError::UnsortedRows { col: 1, row: 0 }
    );
    assert_eq!(
        analyze_err(2, &[0, 1, 3], &[0, 1, 1]),
        SparseError::UnsortedRows { col: 1, row: 1 }
    );
    let cp = [0u32, 1];
    let a = CscRef::new(2, 1, &cp, &[0], &[1.0]);
    assert_eq!(
        a.validate_upper(),
        Err(SparseError::NotSquare { nrows: 2, ncols: 1 })
    );
    let cp = [0u32, 1, 2];
    let a = CscRef::new(2, 2, &cp, &[0, 1], &[1.0]);
    assert_eq!(
        a.validate_values(),
        Err(SparseError::ValuesLength {
            expected: 2,
            found: 1
        })
    );
}

#[test]
fn invalid_permutations_are_typed() {
    let mut rng = Rng(3);
    let m = random_spd(&mut rng, 6, 0.5);
    let (cp, ri, _) = m.upper();
    let a = CscRef::pattern(6, &cp, &ri);
    let mut fb = buffer(SymbolicCholesky::total_req(6, ri.len()));
    for perm in [
        vec![0u32, 1, 2, 3, 4],
        vec![0, 1, 2, 3, 4, 6],
        vec![0, 1, 2, 3, 4, 4],
    ] {
        let mut arena = Arena::new(&mut fb);
        assert!(matches!(
            SymbolicCholesky::analyze_with_perm(a, &perm, &mut arena),
            Err(SparseError::InvalidPermutation { .. })
        ));
        assert_eq!(arena.in_use(), Req::EMPTY);
    }
}

/// Brute-force symbolic elimination of P A P^T: the pattern of L, column by column.
fn brute_l_pattern(m: &Sym, perm: &[u32]) -> Vec<Vec<bool>> {
    let n = m.n;
    let mut pat = vec![vec![false; n]; n];
    for r in 0..n {
        for c in 0..n {
            pat[r][c] = m.has(perm[r] as usize, perm[c] as usize);
        }
    }
    for k in 0..n {
        let below: Vec<usize> = (k + 1..n).filter(|&i| pat[i][k]).collect();
        for &i in &below {
            for &j in &below {
                pat[i][j] = true;
            }
        }
    }
    pat
}

#[test]
fn etree_and_counts_match_brute_force() {
    let mut rng = Rng(1);
    for n in 1..50 {
        let m = if n % 3 == 0 {
            random_block_spd(&mut rng, n / 3, 3, 0.2)
        } else {
            random_spd(&mut rng, n, 0.12)
        };
        let n = m.n;
        for ordering in [Ordering::Amd, Ordering::Natural] {
            with_factor(&m, ordering, |sym, _, _| {
                let pat = brute_l_pattern(&m, sym.perm());
                let lp = sym.l_col_ptr();
                for j in 0..n {
                    let parent = (j + 1..n).find(|&i| pat[i][j]);
                    let got = sym.parent()[j];
                    assert_eq!(parent.map(|p| p as u32).unwrap_or(NONE), got);
                    let count = (j + 1..n).filter(|&i| pat[i][j]).count();
                    assert_eq!((lp[j + 1] - lp[j]) as usize, count);
                }
                // The permuted pattern is a valid upper pattern and the entry map is a bijection.
                let c = sym.permuted_pattern().unwrap();
                c.validate_upper().unwrap();
                let mut hit = vec![false; sym.nnz_a()];
                for &q in sym.a_to_c() {
                    assert!(!hit[q as usize]);
                    hit[q as usize] = true;
                }
            });
        }
    }
}

#[test]
fn etree_functions_direct() {
    // Arrow matrix: every column touches the last one.
    let n = 6;
    let mut cp = vec![0u32];
    let mut ri = vec![];
    for j in 0..n {
        ri.push(j as u32);
        if j == n - 1 {
            for i in 0..n - 1 {
                ri.insert(ri.len() - 1, i as u32);
            }
        }
        cp.push(ri.len() as u32);
    }
    let c = CscRef::pattern(n, &cp, &ri);
    c.validate_upper().unwrap();
    let mut parent = vec![0; n];
    let mut anc = vec![0; n];
    etree::etree(&c, &mut parent, &mut anc).unwrap();
    assert_eq!(parent, vec![5, 5, 5, 5, 5, NONE]);
    let mut counts = vec![0; n];
    let total = etree::col_counts(&c, &parent, &mut counts, &mut anc).unwrap();
    assert_eq!(counts, vec![1, 1, 1, 1, 1, 0]);
    assert_eq!(total, 5);
}

#[test]
fn amd_is_a_permutation_and_reduces_arrow_fill() {
    // Arrow with the hub first: natural order fills completely, AMD puts the hub last.
    let n = 30;
    let mut cp = vec![0u32];
    let mut ri = vec![];
    for j in 0..n {
        if j > 0 {
            ri.push(0);
        }
        ri.push(j as u32);
        cp.push(ri.len() as u32);
    }
    let a = CscRef::pattern(n, &cp, &ri);
    let req = amd::order_req(n, ri.len());
    let mut fb = buffer(req);
    let mut arena = Arena::new(&mut fb);
    let mut perm = vec![0u32; n];
    amd::order(&a, &mut perm, &mut arena).unwrap();
    assert!(arena.high_water().bytes() <= req.bytes());
    assert_eq!(arena.in_use(), Req::EMPTY);
    let mut sorted = perm.clone();
    sorted.sort();
    assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>());
    assert_eq!(perm[n - 1], 0, "hub last");
    let mut fb = buffer(analysis_req(a, Ordering::Amd));
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze(a, &mut arena).unwrap();
    assert_eq!(sym.nnz_l(), n - 1);
}

#[test]
fn amd_on_grids_is_sane() {
    // 2D grid Laplacian: AMD fill should be far below the natural (banded) fill.
    for k in [5usize, 12, 30] {
        let n = k * k;
        let mut cp = vec![0u32];
        let mut ri = vec![];
        for j in 0..n {
            let (x, y) = (j % k, j / k);
            if y > 0 {
                ri.push((j - k) as u32);
            }
            if x > 0 {
                ri.push((j - 1) as u32);
            }
            ri.push(j as u32);
            cp.push(ri.len() as u32);
        }
        let a = CscRef::pattern(n, &cp, &ri);
        let mut fb = buffer(analysis_req(a, Ordering::Amd));
        let mut arena = Arena::new(&mut fb);
        let amd = SymbolicCholesky::analyze(a, &mut arena).unwrap();
        let mut fb2 = buffer(analysis_req(a, Ordering::Natural));
        let mut arena = Arena::new(&mut fb2);
        let nat = SymbolicCholesky::analyze_natural(a, &mut arena).unwrap();
        let (fa, fnat) = (amd.nnz_l(), nat.nnz_l());
        assert!(fa <= fnat, "k={k}: amd {fa} natural {fnat}");
        if k == 30 {
            assert!((fa as f64) < 0.6 * fnat as f64, "amd {fa} natural {fnat}");
        }
    }
}

#[test]
fn sym_matvec_matches_dense() {
    let mut rng = Rng(77);
    let m = random_spd(&mut rng, 25, 0.2);
    let (cp, ri, v) = m.upper();
    let a = CscRef::new(25, 25, &cp, &ri, &v);
    let x: Vec<f64> = (0..25).map(|_| rng.sym()).collect();
    let mut y = vec![0.0; 25];
    a.sym_upper_matvec(&x, &mut y).unwrap();
    let yd = &m.a * nalgebra::DVector::from_column_slice(&x);
    for i in 0..25 {
        assert!((y[i] - yd[i]).abs() < 1e-12);
    }
    assert!(a.sym_upper_matvec(&x[..24], &mut y).is_err());
}

#[test]
fn larger_random_graphs_exercise_compaction() {
    // Big enough for the quotient graph to run out of elbow room and compact.
    let mut rng = Rng(11);
    let mut compactions = 0;
    for &(n, p) in &[(200usize, 0.05), (1000, 0.005), (2000, 0.002), (600, 0.02)] {
        let m = random_spd(&mut rng, n, p);
        let (cp, ri, v) = m.upper();
        let a = CscRef::new(n, n, &cp, &ri, &v);
        let req = amd::order_req(n, ri.len());
        let mut fb = buffer(req);
        let mut arena = Arena::new(&mut fb);
        let mut perm = vec![0u32; n];
        let info = amd::order(&a, &mut perm, &mut arena).unwrap();
        compactions += info.compactions;
        with_factor(&m, Ordering::Given(&perm), |sym, num, v2| {
            num.factor(sym, v2, &mut scratch(sym.n())).unwrap();
            let b: Vec<f64> = (0..2 * n).map(|_| rng.sym()).collect();
            let mut x = b.clone();
            let mut w = vec![0.0; 2 * n];
            num.solve_in_place(sym, &mut x, 2, &mut w).unwrap();
            let mut ax = vec![0.0; 2 * n];
            a.sym_upper_matmul(&x, &mut ax, 2).unwrap();
            let err = ax
                .iter()
                .zip(&b)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-10, "residual {err}");
            // The analysis' own AMD run gives the same order (deterministic).
            let mut fb2 = buffer(analysis_req(a, Ordering::Amd));
            let mut arena2 = Arena::new(&mut fb2);
            let s2 = SymbolicCholesky::analyze(a, &mut arena2).unwrap();
            assert_eq!(s2.perm(), &perm[..]);
            assert_eq!(s2.nnz_l(), sym.nnz_l());
        });
    }
    assert!(compactions > 0, "no compaction exercised");
}

/// Exact sums of products of f64s, independent of the double-double arithmetic under test: a
/// fixed-point integer in 32-bit digits (each held in an i128, carries resolved only at the end),
/// digit k weighing 2^(32 k + EXACT_BASE). Covers every product of up to three finite f64s.
struct Exact {
    digits: Vec<i128>,
}

/// Weight of digit 0: a multiple of 32 below the smallest exponent of a triple product (3 x -1074).
const EXACT_BASE: i64 = -3328;
/// Digits up to 2^3328, above the largest triple product (3 x 1024).
const EXACT_DIGITS: usize = 210;

/// x = (-1)^neg m 2^e exactly, m < 2^53.
fn split_f64(x: f64) -> (bool, u64, i64) {
    assert!(x.is_finite());
    let bits = x.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let neg = bits >> 63 == 1;
    if exp == 0 {
        (neg, frac, -1074)
    } else {
        (neg, frac | (1u64 << 52), exp - 1075)
    }
}

/// 2^e as an f64 (0 below the subnormals).
fn pow2(e: i64) -> f64 {
    if e < -1074 {
        0.0
    } else if e < -1022 {
        f64::from_bits(1u64 << (e + 1074))
    } else {
        f64::from_bits(((e + 1023) as u64) << 52)
    }
}

impl Exact {
    fn new() -> Self {
        Exact {
            digits: vec![0; EXACT_DIGITS],
        }
    }

    /// += the product of `factors` (up to three), exactly.
    fn add_product(&mut self, factors: &[f64]) {
        assert!(factors.len() <= 3);
        let (mut neg, mut e) = (false, 0i64);
        // The product of the mantissas in 32-bit limbs (at most 159 bits).
        let mut limbs = [0u64; 6];
        limbs[0] = 1;
        for &f in factors {
            let (s, m, ex) = split_f64(f);
            if m == 0 {
                return;
            }
            neg ^= s;
            e += ex;
            let mut carry: u128 = 0;
            for l in limbs.iter_mut() {
                let v = *l as u128 * m as u128 + carry;
                *l = (v & 0xffff_ffff) as u64;
                carry = v >> 32;
            }
            assert_eq!(carry, 0);
        }
        let pos = (e - EXACT_BASE) as usize;
        let (k0, off) = (pos / 32, pos % 32);
        for (t, &l) in limbs.iter().enumerate() {
            let v = (l as i128) << off;
            let (lo, hi) = (v & 0xffff_ffff, v >> 32);
            let sign = if neg { -1 } else { 1 };
            self.digits[k0 + t] += sign * lo;
            self.digits[k0 + t + 1] += sign * hi;
        }
    }

    /// Digits in [0, 2^32) and the carry out of the top (-1 for a negative value, else 0).
    fn resolve(digits: &[i128]) -> (Vec<i128>, i128) {
        let mut out = digits.to_vec();
        let mut carry = 0i128;
        for d in out.iter_mut() {
            let v = *d + carry;
            carry = v.div_euclid(1 << 32);
            *d = v.rem_euclid(1 << 32);
        }
        (out, carry)
    }

    /// The exact value, rounded to f64 (relative error below 2 u).
    fn value(&self) -> f64 {
        let (mut digits, carry) = Self::resolve(&self.digits);
        let mut sign = 1.0;
        if carry < 0 {
            let negated: Vec<i128> = self.digits.iter().map(|d| -d).collect();
            let (d, c) = Self::resolve(&negated);
            assert_eq!(c, 0);
            digits = d;
            sign = -1.0;
        } else {
            assert_eq!(carry, 0);
        }
        let mut v = 0.0;
        for (k, &d) in digits.iter().enumerate().rev() {
            if d != 0 {
                v += d as f64 * pow2(32 * k as i64 + EXACT_BASE);
            }
        }
        sign * v
    }
}

#[test]
fn exact_arithmetic_is_exact() {
    // (1 + 2^-60) - 1 and a product far below the double-double range both survive.
    let mut e = Exact::new();
    e.add_product(&[1.0]);
    e.add_product(&[pow2(-60)]);
    e.add_product(&[-1.0]);
    assert_eq!(e.value(), pow2(-60));
    let mut e = Exact::new();
    let x = 1.0 + f64::EPSILON;
    e.add_product(&[x, x, x]);
    e.add_product(&[-1.0]);
    // (1 + eps)^3 - 1 = 3 eps + 3 eps^2 + eps^3 (f64 has no room for all three terms).
    let want = 3.0 * f64::EPSILON + 3.0 * f64::EPSILON * f64::EPSILON;
    assert!((e.value() - want).abs() <= f64::EPSILON * want);
    assert!(e.value() > 3.0 * f64::EPSILON);
    // Products far outside the double range cancel exactly.
    let mut e = Exact::new();
    e.add_product(&[pow2(-1000), pow2(-1000), pow2(1000)]);
    e.add_product(&[-pow2(-1000)]);
    e.add_product(&[pow2(-1074), pow2(-1074), -pow2(-1074)]);
    e.add_product(&[pow2(-1074), pow2(-1074), pow2(-1074)]);
    assert_eq!(e.value(), 0.0);
    let mut e = Exact::new();
    e.add_product(&[-1e300, 1e-300, 2.5]);
    e.add_product(&[pow2(-1000), pow2(500), pow2(501)]);
    let want = 2.0 - 2.5 * (1e300 * 1e-300);
    assert!((e.value() - want).abs() <= 1e-15, "{} vs {want}", e.value());
}

/// R = C - L D L^T (L unit lower, dense) entry by entry in exact arithmetic, then rounded.
fn exact_residual(c: &DMatrix<f64>, l: &DMatrix<f64>, d: &[f64]) -> DMatrix<f64> {
    let n = c.nrows();
    DMatrix::from_fn(n, n, |i, j| {
        let mut e = Exact::new();
        e.add_product(&[c[(i, j)]]);
        for k in 0..=i.min(j) {
            if l[(i, k)] != 0.0 && l[(j, k)] != 0.0 {
                e.add_product(&[-l[(i, k)], d[k], l[(j, k)]]);
            }
        }
        e.value()
    })
}

/// Row sums of |M|.
fn abs_row_sums(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().map(|x| x.abs()).sum())
        .collect()
}

/// Row sums of |L||D||L^T|: the scale of the double-double error (8 u^2 per entry).
fn ldl_abs_row_sums(l: &DMatrix<f64>, d: &[f64]) -> Vec<f64> {
    let la = l.abs();
    let dd = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        d.len(),
        d.iter().map(|x| x.abs()),
    ));
    abs_row_sums(&(&la * dd * la.transpose()))
}

const U: f64 = f64::EPSILON * 0.5;

/// Checks the factor's `residual_row_sums` against the exact residual of its own L and D against
/// `pap` (= C = P A P^T as factored), row by row; returns how many rows have a nonzero residual.
fn check_residual_rows(
    sym: &SymbolicCholesky<'_>,
    num: &mut NumericCholesky<'_>,
    pap: &DMatrix<f64>,
    what: &str,
) -> usize {
    let dim = sym.n();
    let mut rs = vec![0.0; dim];
    num.residual_row_sums(sym, &mut rs, &mut scratch(dim))
        .unwrap();
    let l = dense_l(sym, num);
    let exact = abs_row_sums(&exact_residual(pap, &l, num.d()));
    let b1 = ldl_abs_row_sums(&l, num.d());
    let mut nonzero = 0;
    for i in 0..dim {
        // Ours: each entry exact up to 8 u^2 (|L||D||L^T|)_ij and one rounding, then a sum of at
        // most 2 dim terms; the exact one: rounded entries and a sum of dim terms.
        let tol = 16.0 * U * U * b1[i] + 4.0 * (dim as f64 + 2.0) * U * exact[i];
        assert!(
            rs[i] >= exact[i] - tol,
            "{what}, row {i}: residual {:e} underestimates the exact {:e}",
            rs[i],
            exact[i]
        );
        assert!(
            rs[i] <= exact[i] + tol,
            "{what}, row {i}: residual {:e} above the exact {:e}",
            rs[i],
            exact[i]
        );
        if exact[i] > 1e3 * tol {
            nonzero += 1;
        }
    }
    nonzero
}

/// P S A S P^T for S = diag(2^k_i), k_i in [-range, range]: exact scaling, a wide dynamic range.
fn scaled(m: &Sym, rng: &mut Rng, range: usize) -> Sym {
    let s: Vec<f64> = (0..m.n)
        .map(|_| pow2(rng.below(2 * range + 1) as i64 - range as i64))
        .collect();
    let mut out = Sym::new(m.n);
    for j in 0..m.n {
        for i in 0..=j {
            if m.has(i, j) {
                out.set(i, j, s[i] * m.a[(i, j)] * s[j]);
            }
        }
    }
    out
}

/// The a posteriori residual of a factorization equals the exact residual |P A P^T - L D L^T| row
/// sums (computed independently, in exact integer arithmetic) to within its documented error:
/// a residual that underestimates (all zeros, a dropped term, a factor of 1/2) fails.
#[test]
fn residual_row_sums_match_exact_residual() {
    let mut rng = Rng(77);
    let (mut rows, mut nonzero) = (0, 0);
    for (nb, p, range) in [
        (1usize, 0.5, 0usize),
        (8, 0.4, 0),
        (20, 0.2, 0),
        (12, 0.3, 20),
        (30, 0.1, 3),
    ] {
        let m = random_block_spd(&mut rng, nb, 3, p);
        let m = if range > 0 {
            scaled(&m, &mut rng, range)
        } else {
            m
        };
        with_factor(&m, Ordering::Amd, |sym, num, v| {
            num.factor(sym, v, &mut scratch(sym.n())).unwrap();
            let pap = permuted(&m.a, sym.perm());
            nonzero += check_residual_rows(sym, num, &pap, &format!("{nb} blocks"));
            rows += m.n;
        });
    }
    // The test has teeth: roundoff leaves a residual far above the tolerance in most rows.
    assert!(
        2 * nonzero > rows,
        "{nonzero} of {rows} rows with a residual"
    );
}

/// A factor that keeps no copy of A (the firmware default) cannot form the a posteriori residual:
/// a typed error, and the backward-error bound falls back to the a priori one.
#[test]
fn without_a_copy_of_a_the_residual_is_a_typed_error_and_the_bound_a_priori() {
    let mut rng = Rng(5);
    let m = random_block_spd(&mut rng, 6, 3, 0.4);
    let (cp, ri, v) = m.upper();
    let a = CscRef::new(m.n, m.n, &cp, &ri, &v);
    let mut fb = buffer(analysis_req(a, Ordering::Amd));
    let mut arena = Arena::new(&mut fb);
    let sym = SymbolicCholesky::analyze(a, &mut arena).unwrap();
    let mut fb2 = buffer(NumericCholesky::req(&sym));
    assert!(
        NumericCholesky::req(&sym).bytes()
            < NumericCholesky::req_of(m.n, sym.nnz_a(), sym.nnz_l(), true, true).bytes()
    );
    let mut arena2 = Arena::new(&mut fb2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    num.factor(&sym, &v, &mut scratch(sym.n())).unwrap();
    let dim = m.n;
    let mut rs = vec![0.0; dim];
    assert_eq!(
        num.residual_row_sums(&sym, &mut rs, &mut scratch(dim)),
        Err(SparseError::NoCopyOfA)
    );
    let edges = ring_edges(9, &mut rng);
    let mut fb3 = vec![0.0; 3 << 15];
    let mut arena3 = Arena::new(&mut fb3);
    let analysis = sesync_core::matrices::Analysis::new(
        sesync_core::matrices::Kind::Certificate,
        2,
        9,
        &edges,
        true,
        &mut arena3,
    )
    .unwrap();
    let lambda = vec![0.0; 9 * 4];
    let mut with = analysis.factor_with(1, 9, true, &mut arena3).unwrap();
    fill_and_factor(&mut with, (2, 9), &edges, &lambda, 0.1);
    let mut without = analysis.factor_with(1, 9, false, &mut arena3).unwrap();
    fill_and_factor(&mut without, (2, 9), &edges, &lambda, 0.1);
    let a_priori = with.backward_error_bound(9, f64::INFINITY);
    let a_posteriori = with.backward_error_bound(9, 0.0);
    assert!(a_posteriori[0] < a_priori[0] && a_posteriori[1] < a_priori[1]);
    assert_eq!(without.backward_error_bound(9, 0.0), a_priori);
}

/// On factors perturbed on purpose (L and D changed after the factorization), the residual is
/// large and must still be the exact one: an underestimate of a wrong factor fails here.
#[test]
fn residual_row_sums_see_perturbed_factors() {
    let mut rng = Rng(91);
    for (nb, p, scale) in [(6usize, 0.4, 1e-3), (15, 0.2, 1e-8), (25, 0.15, 1e-1)] {
        let m = random_block_spd(&mut rng, nb, 3, p);
        with_factor(&m, Ordering::Amd, |sym, num, v| {
            num.factor(sym, v, &mut scratch(sym.n())).unwrap();
            let (l, d) = num.factor_values_mut();
            for x in l.iter_mut() {
                *x *= 1.0 + scale * rng.sym();
            }
            for x in d.iter_mut() {
                *x *= 1.0 + scale * rng.sym();
            }
            let pap = permuted(&m.a, sym.perm());
            let what = format!("{nb} blocks perturbed by {scale:e}");
            let nonzero = check_residual_rows(sym, num, &pap, &what);
            assert!(2 * nonzero > m.n, "{what}: {nonzero} of {} rows", m.n);
        });
    }
}

/// A 2D pose graph: a ring of `n` poses with chords, random rotations and weights.
fn ring_edges(n: usize, rng: &mut Rng) -> Vec<sesync_core::Edge> {
    let mut edges = vec![];
    let mut push = |i: usize, j: usize, rng: &mut Rng| {
        let a = 3.0 * rng.sym();
        let (c, s) = (a.cos(), a.sin());
        edges.push(sesync_core::Edge {
            i: i as u32,
            j: j as u32,
            q: [c, s, 0.0, 0.0],
            t: [5.0 * rng.sym(), 5.0 * rng.sym(), 0.0],
            kappa: 0.5 + 50.0 * rng.unit(),
            tau: 0.5 + 50.0 * rng.unit(),
        });
    };
    for i in 0..n {
        push(i, (i + 1) % n, rng);
    }
    for _ in 0..n / 2 {
        let i = rng.below(n);
        let j = (i + 2 + rng.below(n - 3)) % n;
        push(i.min(j), i.max(j), rng);
    }
    edges
}

/// The analysis and an empty numeric factor of the certificate matrix of `edges`.
fn certificate_factor<'a>(
    (d, n): (usize, usize),
    edges: &[sesync_core::Edge],
    arena: &mut Arena<'a>,
) -> sesync_core::matrices::Factor<'a> {
    use sesync_core::matrices::{Analysis, Kind};
    let analysis =
        Analysis::new(Kind::Certificate, d, n, edges, true, arena).expect("arena large enough");
    analysis
        .factor_with(1, n, true, arena)
        .expect("arena large enough")
}

/// The certificate matrix of a ring (Lambda = 0, shift eta) filled into `f`; returns C = P A P^T
/// dense (as factored) before factoring it.
fn fill_and_factor(
    f: &mut sesync_core::matrices::Factor<'_>,
    (d, n): (usize, usize),
    edges: &[sesync_core::Edge],
    lambda: &[f64],
    eta: f64,
) -> DMatrix<f64> {
    let perm = f.symbolic.perm();
    let dim = perm.len();
    let (pos, values) = f.fill_target();
    sesync_core::matrices::fill_certificate(
        &pos,
        &CertificateData {
            d,
            n,
            edges,
            lambda,
        },
        eta,
        values,
    );
    let dense = DMatrix::from_fn(dim, dim, |r, c| {
        pos.position(perm[r] as usize, perm[c] as usize)
            .map_or(0.0, |k| values[k])
    });
    f.factor()
        .expect("the shifted certificate matrix is positive definite");
    dense
}

/// `Factor::backward_error_bound` bounds the exact residual's row sums in each block of rows
/// (translation rows, rotation rows), a posteriori (forced with `enough = 0`) and a priori alone
/// (`enough = inf`); the a posteriori one is tight.
#[test]
fn backward_error_bound_covers_the_exact_residual() {
    let mut rng = Rng(2024);
    let mut fb = vec![0.0; 3 << 17];
    for n in [4usize, 9, 16] {
        let d = 2;
        let edges = ring_edges(n, &mut rng);
        let mut arena = Arena::new(&mut fb);
        let mut f = certificate_factor((d, n), &edges, &mut arena);
        let lambda = vec![0.0; n * d * d];
        let c = fill_and_factor(&mut f, (d, n), &edges, &lambda, 0.1);
        let sym = f.symbolic;
        let l = dense_l(&sym, &f.numeric);
        let exact = abs_row_sums(&exact_residual(&c, &l, f.numeric.d()));
        let b1 = ldl_abs_row_sums(&l, f.numeric.d());
        let block = |k: usize| usize::from(sym.perm()[k] as usize >= n);
        let (mut want, mut b1_max) = ([0.0f64; 2], [0.0f64; 2]);
        for k in 0..sym.n() {
            want[block(k)] = want[block(k)].max(exact[k]);
            b1_max[block(k)] = b1_max[block(k)].max(b1[k]);
        }
        assert!(want[0] > 0.0 && want[1] > 0.0, "roundoff in both blocks");
        let post = f.backward_error_bound(n, 0.0);
        let prio = f.backward_error_bound(n, f64::INFINITY);
        let slack = 4.0 * (sym.n() as f64 + 2.0) * U;
        for b in 0..2 {
            assert!(
                post[b] >= want[b] * (1.0 - slack),
                "n {n}, block {b}: bound {:e} below the exact residual {:e}",
                post[b],
                want[b]
            );
            assert!(
                prio[b] >= want[b],
                "n {n}, block {b}: a priori {:e} below the exact residual {:e}",
                prio[b],
                want[b]
            );
            assert!(post[b] <= prio[b]);
            assert!(
                post[b] <= want[b] * (1.0 + slack) + 24.0 * U * U * b1_max[b],
                "n {n}, block {b}: a posteriori {:e} not tight (exact {:e})",
                post[b],
                want[b]
            );
        }
    }
}

/// A bound that cannot be computed (NaN) makes the floor infinite; it must not vanish into
/// `f64::max`. Reached through a NaN Lambda entry and a NaN edge weight in the assembly bound.
#[test]
fn nan_row_bounds_make_the_floor_infinite() {
    let mut rng = Rng(5);
    let (d, n) = (2, 8);
    let edges = ring_edges(n, &mut rng);
    let mut fb = vec![0.0; 3 << 15];
    let mut arena = Arena::new(&mut fb);
    let mut f = certificate_factor((d, n), &edges, &mut arena);
    let lambda = vec![0.0; n * d * d];
    fill_and_factor(&mut f, (d, n), &edges, &lambda, 0.1);
    let finite = f.assembly_error_bound(
        &CertificateData {
            d,
            n,
            edges: &edges,
            lambda: &lambda,
        },
        0.1,
    );
    assert!(finite.iter().all(|b| b.is_finite() && *b > 0.0));
    // A NaN in one rotation block of Lambda: the rotation rows' bound.
    let mut bad = lambda.clone();
    bad[3 * d * d] = f64::NAN;
    let asm = f.assembly_error_bound(
        &CertificateData {
            d,
            n,
            edges: &edges,
            lambda: &bad,
        },
        0.1,
    );
    assert_eq!(asm[1], f64::INFINITY, "rotation rows: {asm:?}");
    // A NaN translational weight: the translation rows' bound.
    let mut nan_edges = edges.clone();
    nan_edges[2].tau = f64::NAN;
    let asm = f.assembly_error_bound(
        &CertificateData {
            d,
            n,
            edges: &nan_edges,
            lambda: &lambda,
        },
        0.1,
    );
    assert_eq!(asm[0], f64::INFINITY, "translation rows: {asm:?}");
    // Through the certificate's floor: both the explicit floor and the Schur one are infinite.
    fill_and_factor(&mut f, (d, n), &edges, &lambda, 0.1);
    let (floor, schur, _) = sesync_core::certificate::rounding_floor(
        &mut f,
        &CertificateData {
            d,
            n,
            edges: &edges,
            lambda: &bad,
        },
        0.1,
        1.0,
        0.0,
    );
    assert_eq!((floor, schur), (f64::INFINITY, f64::INFINITY));
}

/// `Factor::assembly_error_bound` covers the exact assembly error of the certificate matrix: the
/// floating-point matrix the factorization saw against the same formula in exact arithmetic
/// (every term an exact product of the f64 inputs), row sums per block of rows; on rings with
/// chords and random Lambda, in 2D and 3D.
#[test]
fn assembly_error_bound_covers_the_exact_assembly_error() {
    let mut rng = Rng(77);
    let mut fb = vec![0.0; 3 << 17];
    for (d, n) in [(2usize, 6usize), (2, 13), (3, 7), (3, 12)] {
        let mut edges = ring_edges(n, &mut rng);
        if d == 3 {
            for e in &mut edges {
                // A rotation about a random axis (entries with full mantissas).
                let (a, b) = (3.0 * rng.sym(), 1.5 * rng.sym());
                let (ca, sa, cb, sb) = (a.cos(), a.sin(), b.cos(), b.sin());
                let r = [ca * cb, sa * cb, -sb, -sa, ca, 0.0, ca * sb, sa * sb, cb];
                e.q = sesync_core::graph::pack_rotation(3, &r);
                e.t[2] = 5.0 * rng.sym();
            }
        }
        // Symmetric Lambda blocks at the scale of the diagonal.
        let mut lambda = vec![0.0; n * d * d];
        for k in 0..n {
            for a in 0..d {
                for b in 0..=a {
                    let v = 40.0 * rng.sym();
                    lambda[k * d * d + a * d + b] = v;
                    lambda[k * d * d + b * d + a] = v;
                }
            }
        }
        let eta = 0.3;
        let mut arena = Arena::new(&mut fb);
        let mut f = certificate_factor((d, n), &edges, &mut arena);
        let dim = f.symbolic.perm().len();
        // The floating-point matrix as assembled (original order).
        let fp = {
            let (pos, values) = f.fill_target();
            sesync_core::matrices::fill_certificate(
                &pos,
                &CertificateData {
                    d,
                    n,
                    edges: &edges,
                    lambda: &lambda,
                },
                eta,
                values,
            );
            DMatrix::from_fn(dim, dim, |r, c| {
                pos.position(r, c).map_or(0.0, |k| values[k])
            })
        };
        // The exact matrix minus fp, entry by entry (upper triangle; pinned translation 0).
        let mut err: Vec<Exact> = (0..dim * dim).map(|_| Exact::new()).collect();
        let mut term = |r: usize, c: usize, factors: &[f64]| {
            let (r, c) = (r.min(c), r.max(c));
            err[r * dim + c].add_product(factors);
        };
        let rot = |k: usize, a: usize| n + d * k + a;
        for e in &edges {
            let (i, j) = (e.i as usize, e.j as usize);
            for k in [i, j] {
                if k != 0 {
                    term(k, k, &[e.tau]);
                }
            }
            if i != 0 && j != 0 {
                term(i, j, &[-e.tau]);
            }
            for a in 0..d {
                term(rot(i, a), rot(i, a), &[e.kappa]);
                term(rot(j, a), rot(j, a), &[e.kappa]);
                for b in 0..d {
                    term(rot(i, a), rot(j, b), &[-e.kappa, e.rotation(d)[b * d + a]]);
                }
                if i != 0 {
                    term(i, rot(i, a), &[e.tau, e.t[a]]);
                }
                if j != 0 {
                    term(j, rot(i, a), &[-e.tau, e.t[a]]);
                }
                for b in a..d {
                    term(rot(i, a), rot(i, b), &[e.tau, e.t[a], e.t[b]]);
                }
            }
        }
        term(0, 0, &[1.0]);
        for k in 0..n {
            for a in 0..d {
                term(rot(k, a), rot(k, a), &[eta]);
                for b in a..d {
                    term(rot(k, a), rot(k, b), &[-lambda[k * d * d + b * d + a]]);
                }
            }
        }
        let mut rows = vec![0.0f64; dim];
        for r in 0..dim {
            for c in r..dim {
                let x = &mut err[r * dim + c];
                x.add_product(&[-fp[(r, c)]]);
                let v = x.value().abs();
                rows[r] += v;
                if c != r {
                    rows[c] += v;
                }
            }
        }
        let want = [
            rows[..n].iter().cloned().fold(0.0, f64::max),
            rows[n..].iter().cloned().fold(0.0, f64::max),
        ];
        assert!(want[1] > 0.0, "d {d} n {n}: the assembly rounds");
        let bound = f.assembly_error_bound(
            &CertificateData {
                d,
                n,
                edges: &edges,
                lambda: &lambda,
            },
            eta,
        );
        for b in 0..2 {
            assert!(
                bound[b] >= want[b],
                "d {d} n {n}, block {b}: bound {:e} below the exact error {:e}",
                bound[b],
                want[b]
            );
        }
        // A posteriori: the same values bit for bit, and per row at least the exact error (with
        // the 1e-8 margin `Factor::row_floors` adds for the rounding of the sums), at most the a
        // priori bound.
        let mut post = vec![0.0f64; dim];
        let (pos, values) = f.fill_target();
        sesync_core::matrices::fill_certificate_with_errors(
            &pos,
            &CertificateData {
                d,
                n,
                edges: &edges,
                lambda: &lambda,
            },
            eta,
            0.0,
            values,
            &mut post,
        );
        for r in 0..dim {
            for c in 0..dim {
                let v = pos.position(r, c).map_or(0.0, |k| values[k]);
                assert_eq!(
                    v.to_bits(),
                    fp[(r, c)].to_bits(),
                    "d {d} n {n}: entry ({r}, {c})"
                );
            }
            assert!(
                post[r] * (1.0 + 1e-8) >= rows[r],
                "d {d} n {n}, row {r}: a posteriori {:e} below the exact error {:e}",
                post[r],
                rows[r]
            );
            let b = usize::from(r >= n);
            assert!(
                post[r] <= bound[b],
                "d {d} n {n}, row {r}: above the a priori bound"
            );
        }
        assert!(
            post[n..].iter().any(|&e| e > 0.0),
            "d {d} n {n}: errors found"
        );
    }
}
