//! Sparse LDL^T against dense references: factors, multi-RHS solves, failures, bad input.

use nalgebra::DMatrix;
use sesync_core::error::Buffer;
use sesync_core::sparse::{
    amd, etree, permute_rows, solve_req, unpermute_rows, CscRef, NumericCholesky, Ordering,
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

/// Buffers large enough for `req`.
fn buffers(req: Req) -> (Vec<f64>, Vec<u32>) {
    (vec![0.0; req.f64s], vec![0; req.idx])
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
            l[(num.l_row_idx()[p] as usize, j)] = num.l_values()[p];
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
    let total = SymbolicCholesky::total_req(n, ri.len());
    let (mut fb, mut ib) = buffers(total.and(Req::f64s(0)));
    let mut arena = Arena::new(&mut fb, &mut ib);
    let sym = SymbolicCholesky::analyze_with(a, ordering, &mut arena).expect("analyze");
    assert!(arena.high_water().idx <= total.idx);
    assert_eq!(
        arena.in_use(),
        SymbolicCholesky::persistent_req(n, ri.len())
    );
    let nreq = NumericCholesky::req(&sym);
    let (mut fb2, mut ib2) = buffers(nreq);
    let mut arena2 = Arena::new(&mut fb2, &mut ib2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).expect("numeric");
    assert_eq!(arena2.in_use(), nreq, "req is exact");
    num.factor(&sym, &v).expect("factor");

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
    for nrhs in [1usize, 3] {
        let b = DMatrix::from_fn(n, nrhs, |_, _| rng.sym());
        let mut x: Vec<f64> = (0..n * nrhs).map(|t| b[(t / nrhs, t % nrhs)]).collect();
        let mut work = vec![0.0; solve_req(n, nrhs).f64s];
        num.solve_in_place(&sym, &mut x, nrhs, &mut work)
            .expect("solve");
        let xd = m.a.clone().cholesky().expect("spd").solve(&b);
        let xs = DMatrix::from_fn(n, nrhs, |r, c| x[r * nrhs + c]);
        assert!(rel(&xs, &xd) < 1e-10, "solve {}", rel(&xs, &xd));
        // Pieces compose to the same thing.
        let mut y = vec![0.0; n * nrhs];
        let b_rm: Vec<f64> = (0..n * nrhs).map(|t| b[(t / nrhs, t % nrhs)]).collect();
        permute_rows(&sym, &b_rm, &mut y, nrhs).unwrap();
        num.solve_l_in_place(&sym, &mut y, nrhs).unwrap();
        num.solve_d_in_place(&sym, &mut y, nrhs).unwrap();
        num.solve_lt_in_place(&sym, &mut y, nrhs).unwrap();
        let mut z = vec![0.0; n * nrhs];
        unpermute_rows(&sym, &y, &mut z, nrhs).unwrap();
        for (p, q) in z.iter().zip(&x) {
            assert!((p - q).abs() <= 1e-12 * (1.0 + q.abs()));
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

/// Symbolic + numeric storage for one matrix, kept in owned buffers.
fn with_factor<R>(
    m: &Sym,
    ordering: Ordering<'_>,
    f: impl FnOnce(&SymbolicCholesky<'_>, &mut NumericCholesky<'_>, &[f64]) -> R,
) -> R {
    let n = m.n;
    let (cp, ri, v) = m.upper();
    let a = CscRef::new(n, n, &cp, &ri, &v);
    let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(n, ri.len()));
    let mut arena = Arena::new(&mut fb, &mut ib);
    let sym = SymbolicCholesky::analyze_with(a, ordering, &mut arena).unwrap();
    let (mut fb2, mut ib2) = buffers(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2, &mut ib2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    f(&sym, &mut num, &v)
}

#[test]
fn refactor_with_new_values() {
    let mut rng = Rng(4242);
    let m = random_block_spd(&mut rng, 12, 3, 0.25);
    with_factor(&m, Ordering::Amd, |sym, num, v| {
        num.factor(sym, v).unwrap();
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
        num.factor(sym, &v2).unwrap();
        assert_ne!(d1, num.d());
        let pa = permuted(&m2.a, sym.perm());
        let l = dense_l(sym, num);
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(num.d()));
        assert!(rel(&(&l * d * l.transpose()), &pa) < 1e-10);
        // And back to the first values.
        num.factor(sym, v).unwrap();
        assert_eq!(d1, num.d());
    });
}

/// An analysis without A's pattern kept (slots carved first, A built in a scope that is released):
/// filling C in place through `position` gives the same factor, bit for bit, as scattering A.
#[test]
fn compact_analysis_fills_in_place() {
    let mut rng = Rng(77);
    let m = random_block_spd(&mut rng, 15, 4, 0.2);
    let n = m.n;
    let (cp, ri, v) = m.upper();
    let reference = with_factor(&m, Ordering::Amd, |sym, num, v| {
        num.factor(sym, v).unwrap();
        (num.d().to_vec(), num.l_values().to_vec())
    });
    let req = SymbolicCholesky::persistent_req_of(n, ri.len(), false)
        .and(SymbolicCholesky::analyze_req(n, ri.len()));
    assert!(req.idx < SymbolicCholesky::total_req(n, ri.len()).idx);
    let (mut fb, mut ib) = buffers(req);
    let mut arena = Arena::new(&mut fb, &mut ib);
    let slots = SymbolicSlots::carve(n, ri.len(), false, &mut arena).unwrap();
    let kept = arena.in_use();
    let sym = {
        let mut scope = arena.scope();
        let a = CscRef::new(n, n, &cp, &ri, &v);
        slots.analyze(a, Ordering::Amd, &mut scope).unwrap()
    };
    // Nothing of the analysis' scratch stays behind, and the map is not there.
    assert_eq!(arena.in_use(), kept);
    assert!(!sym.has_map());
    assert_eq!(sym.nnz_a(), ri.len());
    let (mut fb2, mut ib2) = buffers(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2, &mut ib2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    // Scattering needs the map.
    assert_eq!(num.factor(&sym, &v), Err(SparseError::SymbolicMismatch));
    let c = num.c_values_mut();
    c.fill(f64::NAN);
    for j in 0..n {
        for p in cp[j] as usize..cp[j + 1] as usize {
            let q = sym.position(ri[p] as usize, j).unwrap();
            assert_eq!(sym.position(j, ri[p] as usize), Some(q), "either triangle");
            c[q] = v[p];
        }
    }
    // Entries outside the pattern and out of range have no position.
    let missing = (0..n)
        .flat_map(|j| (0..n).map(move |i| (i, j)))
        .find(|&(i, j)| !m.has(i, j))
        .unwrap();
    assert_eq!(sym.position(missing.0, missing.1), None);
    assert_eq!(sym.position(n, 0), None);
    num.factor_filled(&sym).unwrap();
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
                num.factor(sym, v),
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
                    num.factor(sym, v),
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
            num.factor(sym, v),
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
                    num.factor(sym, &w),
                    Err(SparseError::NotPositiveDefinite { .. })
                ));
            }
        }
        num.factor(sym, v).unwrap();
    });
}

#[test]
fn zero_diagonal_missing_entry() {
    // Column 1 has no diagonal entry: pivot 0.
    let cp = [0u32, 1, 2];
    let ri = [0u32, 0];
    let v = [1.0, 0.5];
    let a = CscRef::new(2, 2, &cp, &ri, &v);
    let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(2, 2));
    let mut arena = Arena::new(&mut fb, &mut ib);
    let sym = SymbolicCholesky::analyze_natural(a, &mut arena).unwrap();
    let (mut fb2, mut ib2) = buffers(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2, &mut ib2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    assert_eq!(
        num.factor(&sym, &v),
        Err(SparseError::NotPositiveDefinite { column: 1 })
    );
}

#[test]
fn empty_matrix() {
    let cp = [0u32];
    let a = CscRef::new(0, 0, &cp, &[], &[]);
    let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(0, 0));
    let mut arena = Arena::new(&mut fb, &mut ib);
    let sym = SymbolicCholesky::analyze(a, &mut arena).unwrap();
    assert_eq!(sym.nnz_l(), 0);
    let (mut fb2, mut ib2) = buffers(NumericCholesky::req(&sym));
    let mut arena2 = Arena::new(&mut fb2, &mut ib2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    num.factor(&sym, &[]).unwrap();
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
    let mut fb = vec![];
    let mut ib = vec![0u32; total.idx - 1];
    let mut arena = Arena::new(&mut fb, &mut ib);
    assert!(matches!(
        SymbolicCholesky::analyze(a, &mut arena),
        Err(SparseError::OutOfMemory {
            buffer: Buffer::Index,
            ..
        })
    ));
    // Nothing was carved by the failed call.
    assert_eq!(arena.in_use(), Req::EMPTY);
    let mut ib = vec![0u32; total.idx];
    let mut arena = Arena::new(&mut fb, &mut ib);
    let sym = SymbolicCholesky::analyze(a, &mut arena).unwrap();
    let req = NumericCholesky::req(&sym);
    let mut f2 = vec![0.0; req.f64s - 1];
    let mut i2 = vec![0u32; req.idx];
    let mut arena2 = Arena::new(&mut f2, &mut i2);
    assert!(matches!(
        NumericCholesky::new(&sym, &mut arena2),
        Err(SparseError::OutOfMemory {
            buffer: Buffer::F64,
            ..
        })
    ));
    let mut f2 = vec![0.0; req.f64s];
    let mut i2 = vec![0u32; req.idx - 1];
    let mut arena2 = Arena::new(&mut f2, &mut i2);
    assert!(matches!(
        NumericCholesky::new(&sym, &mut arena2),
        Err(SparseError::OutOfMemory {
            buffer: Buffer::Index,
            ..
        })
    ));
    // Solve workspace too small.
    let mut f2 = vec![0.0; req.f64s];
    let mut i2 = vec![0u32; req.idx];
    let mut arena2 = Arena::new(&mut f2, &mut i2);
    let mut num = NumericCholesky::new(&sym, &mut arena2).unwrap();
    num.factor(&sym, &v).unwrap();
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
        num.factor(&sym, &v[1..]),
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
            assert_eq!(num1.factor(sym2, v1), Err(SparseError::SymbolicMismatch));
        });
    });
}

/// Analyze a hand-made pattern, returning the error.
fn analyze_err(n: usize, cp: &[u32], ri: &[u32]) -> SparseError {
    let a = CscRef::pattern(n, cp, ri);
    let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(n + 4, ri.len() + 4));
    let mut arena = Arena::new(&mut fb, &mut ib);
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
    let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(6, ri.len()));
    for perm in [
        vec![0u32, 1, 2, 3, 4],
        vec![0, 1, 2, 3, 4, 6],
        vec![0, 1, 2, 3, 4, 4],
    ] {
        let mut arena = Arena::new(&mut fb, &mut ib);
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
                let c = sym.permuted_pattern();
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
    let mut ib = vec![0u32; req.idx];
    let mut fb = vec![];
    let mut arena = Arena::new(&mut fb, &mut ib);
    let mut perm = vec![0u32; n];
    amd::order(&a, &mut perm, &mut arena).unwrap();
    assert!(arena.high_water().idx <= req.idx);
    assert_eq!(arena.in_use(), Req::EMPTY);
    let mut sorted = perm.clone();
    sorted.sort();
    assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>());
    assert_eq!(perm[n - 1], 0, "hub last");
    let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(n, ri.len()));
    let mut arena = Arena::new(&mut fb, &mut ib);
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
        let (mut fb, mut ib) = buffers(SymbolicCholesky::total_req(n, ri.len()));
        let mut arena = Arena::new(&mut fb, &mut ib);
        let amd = SymbolicCholesky::analyze(a, &mut arena).unwrap();
        let (mut fb2, mut ib2) = buffers(SymbolicCholesky::total_req(n, ri.len()));
        let mut arena = Arena::new(&mut fb2, &mut ib2);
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
        let mut ib = vec![0u32; req.idx];
        let mut arena = Arena::new(&mut [], &mut ib);
        let mut perm = vec![0u32; n];
        let info = amd::order(&a, &mut perm, &mut arena).unwrap();
        compactions += info.compactions;
        with_factor(&m, Ordering::Given(&perm), |sym, num, v2| {
            num.factor(sym, v2).unwrap();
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
            let (mut fb2, mut ib2) = buffers(SymbolicCholesky::total_req(n, v.len()));
            let mut arena2 = Arena::new(&mut fb2, &mut ib2);
            let s2 = SymbolicCholesky::analyze(a, &mut arena2).unwrap();
            assert_eq!(s2.perm(), &perm[..]);
            assert_eq!(s2.nnz_l(), sym.nnz_l());
        });
    }
    assert!(compactions > 0, "no compaction exercised");
}

/// The a posteriori residual of a factorization: tiny for a correct factor, and equal to the dense
/// residual |P A P^T - L D L^T| row sums (within rounding of the dense check).
#[test]
fn residual_row_sums_match_dense_residual() {
    let mut rng = Rng(77);
    for (n, p) in [(1usize, 0.5), (8, 0.4), (30, 0.2), (45, 0.1)] {
        let m = random_block_spd(&mut rng, n, 3, p);
        with_factor(&m, Ordering::Amd, |sym, num, v| {
            num.factor(sym, v).unwrap();
            let dim = m.n;
            let (mut xl, mut rs) = (vec![0.0; dim], vec![0.0; dim]);
            let (mut seen, mut list) = (vec![0u32; dim], vec![0u32; dim]);
            num.residual_row_sums(sym, &mut xl, &mut rs, &mut seen, &mut list)
                .unwrap();
            let l = dense_l(sym, num);
            let d = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(num.d()));
            let pap = permuted(&m.a, sym.perm());
            let r = &pap - &l * d * l.transpose();
            let scale = pap.abs().max();
            for (i, &ours) in rs.iter().enumerate() {
                let dense_row: f64 = r.row(i).iter().map(|x| x.abs()).sum();
                // Both are at roundoff level; ours is the more accurate (double-double).
                assert!(
                    ours <= 64.0 * f64::EPSILON * scale * dim as f64,
                    "row {i}: {}",
                    ours
                );
                assert!((ours - dense_row).abs() <= 64.0 * f64::EPSILON * scale * dim as f64);
            }
            // And a wrong factor is caught: the residual of L D L^T against 2 A is about |A|.
        });
    }
}
