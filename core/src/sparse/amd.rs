//! Approximate minimum degree ordering (Amestoy, Davis and Duff, 1996), written from the paper's
//! description: a quotient graph of variables and elements in one index array, approximate
//! external degrees, element absorption (including aggressive absorption), mass elimination,
//! supervariable detection by hashing, and dense-row postponement.
//!
//! Every node of the graph is a *variable* (a principal supervariable still to be eliminated), an
//! *element* (a pivot already eliminated, standing for the clique of its remaining neighbours), or
//! dead (absorbed into another supervariable or element). A variable's list in `iw` holds its
//! elements first (`elen` of them) and then its variable neighbours; an element's list holds its
//! variables. Lists may hold stale entries, which are pruned when the list is next scanned.

use super::csc::CscRef;
use super::{SparseError, NONE};
use crate::workspace::{Arena, Req};

/// A principal variable, still to be eliminated.
const VAR: u32 = 0;
/// A principal variable in the pivot's new element during the current step.
const LME: u32 = 1;
/// A live element (an eliminated pivot).
const ELEM: u32 = 2;
/// A non-principal variable: merged into a supervariable or mass-eliminated.
const MERGED: u32 = 3;
/// An element absorbed into a newer one.
const DEAD: u32 = 4;
/// A dense variable, taken out of the graph and ordered last.
const DENSE: u32 = 5;

/// Number of n-length index arrays (plus one extra slot for the degree-list heads).
const N_ARRAYS: usize = 15;

/// Size of the quotient-graph array: both triangles' off-diagonals with elbow room for new elements.
const fn iw_len(n: usize, nnz_upper: usize) -> usize {
    let both = nnz_upper.saturating_mul(2);
    both.saturating_add(both / 5)
        .saturating_add(n.saturating_mul(2))
}

/// Index scratch for [`order`] on an n x n upper pattern with `nnz_upper` entries.
pub const fn order_req(n: usize, nnz_upper: usize) -> Req {
    Req::idx(
        iw_len(n, nnz_upper)
            .saturating_add(N_ARRAYS.saturating_mul(n))
            .saturating_add(1),
    )
}

/// What the ordering run did, for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Info {
    /// Garbage collections of the quotient graph.
    pub compactions: usize,
    /// Variables set aside as dense (ordered last).
    pub dense: usize,
}

/// Fill-reducing order of the matrix with upper triangle `a`; `perm[k]` is pivot k's original index.
pub fn order(a: &CscRef<'_>, perm: &mut [u32], arena: &mut Arena<'_>) -> Result<Info, SparseError> {
    a.validate_upper()?;
    let n = a.ncols;
    super::csc::check_len(perm.len(), n)?;
    if n == 0 {
        return Ok(Info::default());
    }
    let iwlen = iw_len(n, a.nnz());
    if iwlen > u32::MAX as usize {
        return Err(SparseError::TooLarge { n, nnz: a.nnz() });
    }
    arena.check(order_req(n, a.nnz()))?;
    super::scoped(arena, |s| run(a, perm, iwlen, s))
}

/// Allocates the quotient graph, eliminates every node, and writes the order.
fn run(
    a: &CscRef<'_>,
    perm: &mut [u32],
    iwlen: usize,
    s: &mut Arena<'_>,
) -> Result<Info, SparseError> {
    let n = a.ncols;
    let mut g = Graph {
        n,
        iw: s.idx(iwlen)?,
        pfree: 0,
        pe: s.idx(n)?,
        len: s.idx(n)?,
        elen: s.idx(n)?,
        nv: s.idx(n)?,
        degree: s.idx(n)?,
        w: s.idx(n)?,
        kind: s.idx(n)?,
        head: s.idx(n + 1)?,
        next: s.idx(n)?,
        last: s.idx(n)?,
        hhead: s.idx(n)?,
        hnext: s.idx(n)?,
        hval: s.idx(n)?,
        mnext: s.idx(n)?,
        mtail: s.idx(n)?,
        wflg: 1,
        lemax: 0,
        nel: 0,
        mindeg: 0,
        out: perm,
        nout: 0,
        compactions: 0,
        dense: 0,
    };
    g.build(a);
    g.init();
    while g.nel < n {
        let k = g.select_pivot()?;
        g.eliminate(k)?;
    }
    g.emit_dense();
    if g.nout != n {
        return Err(SparseError::Internal);
    }
    Ok(Info {
        compactions: g.compactions,
        dense: g.dense,
    })
}

/// The quotient graph and the bookkeeping of the elimination.
struct Graph<'s, 'p> {
    /// Order of the matrix.
    n: usize,
    /// All adjacency lists, back to back, with free space after `pfree`.
    iw: &'s mut [u32],
    /// First free slot of `iw`.
    pfree: usize,
    /// Start of each node's list in `iw`.
    pe: &'s mut [u32],
    /// Length of each node's list (0 once the node is dead).
    len: &'s mut [u32],
    /// Number of elements at the front of a variable's list.
    elen: &'s mut [u32],
    /// Size of each supervariable (number of original variables it stands for).
    nv: &'s mut [u32],
    /// Approximate external degree of a variable; weighted size of an element.
    degree: &'s mut [u32],
    /// Marks: `w[e] - wflg` is |Le \ Lme| during a step; equal to a mark for list comparisons.
    w: &'s mut [u32],
    /// VAR, LME, ELEM, MERGED, DEAD or DENSE.
    kind: &'s mut [u32],
    /// First variable of each degree list.
    head: &'s mut [u32],
    /// Next variable in its degree list.
    next: &'s mut [u32],
    /// Previous variable in its degree list.
    last: &'s mut [u32],
    /// First variable of each hash bucket (supervariable detection).
    hhead: &'s mut [u32],
    /// Next variable in its hash bucket.
    hnext: &'s mut [u32],
    /// Hash of each variable's list.
    hval: &'s mut [u32],
    /// Next original variable in a supervariable's member chain.
    mnext: &'s mut [u32],
    /// Last member of each supervariable's chain.
    mtail: &'s mut [u32],
    /// Current mark floor: every `w` entry is below it between steps.
    wflg: u32,
    /// Largest element size seen, bounding `w[e] - wflg`.
    lemax: usize,
    /// Original variables eliminated (or set aside as dense) so far.
    nel: usize,
    /// Lower bound of the smallest non-empty degree list.
    mindeg: usize,
    /// The order being written.
    out: &'p mut [u32],
    /// Entries of `out` written.
    nout: usize,
    /// Garbage collections so far.
    compactions: usize,
    /// Dense variables set aside.
    dense: usize,
}

impl Graph<'_, '_> {
    /// Fills `iw` with the off-diagonal pattern of both triangles of A.
    fn build(&mut self, a: &CscRef<'_>) {
        let n = self.n;
        for j in 0..n {
            for &i in &a.row_idx[a.col_range(j)] {
                let i = i as usize;
                if i != j {
                    self.len[i] += 1;
                    self.len[j] += 1;
                }
            }
        }
        let mut p = 0u32;
        for x in 0..n {
            self.pe[x] = p;
            p += self.len[x];
        }
        self.pfree = p as usize;
        // `next` is free until the degree lists exist: use it as the fill cursor.
        self.next.copy_from_slice(self.pe);
        for j in 0..n {
            for &i in &a.row_idx[a.col_range(j)] {
                let iu = i as usize;
                if iu != j {
                    self.iw[self.next[iu] as usize] = j as u32;
                    self.next[iu] += 1;
                    self.iw[self.next[j] as usize] = i;
                    self.next[j] += 1;
                }
            }
        }
    }

    /// Initial degrees, dense and isolated nodes, degree lists.
    fn init(&mut self) {
        let n = self.n;
        let dense = dense_threshold(n);
        self.head.fill(NONE);
        self.hhead.fill(NONE);
        self.mnext.fill(NONE);
        for x in 0..n {
            self.nv[x] = 1;
            self.elen[x] = 0;
            self.degree[x] = self.len[x];
            self.mtail[x] = x as u32;
            self.kind[x] = VAR;
        }
        for x in 0..n {
            let d = self.degree[x] as usize;
            if d == 0 {
                // Isolated: eliminated at once, no fill.
                self.kind[x] = ELEM;
                self.nel += 1;
                self.emit_chain(x);
            } else if d > dense {
                self.kind[x] = DENSE;
                self.len[x] = 0;
                self.nel += 1;
                self.dense += 1;
            } else {
                self.dlist_insert(x, d);
            }
        }
    }

    /// Puts variable `i` at the head of degree list `d`.
    fn dlist_insert(&mut self, i: usize, d: usize) {
        let h = self.head[d];
        self.next[i] = h;
        self.last[i] = NONE;
        if h != NONE {
            self.last[h as usize] = i as u32;
        }
        self.head[d] = i as u32;
        if d < self.mindeg {
            self.mindeg = d;
        }
    }

    /// Unlinks variable `i` from its degree list.
    fn dlist_remove(&mut self, i: usize) {
        let nx = self.next[i];
        let pv = self.last[i];
        if nx != NONE {
            self.last[nx as usize] = pv;
        }
        if pv != NONE {
            self.next[pv as usize] = nx;
        } else {
            let d = self.degree[i] as usize;
            self.head[d] = nx;
        }
    }

    /// Removes and returns a variable of minimum approximate degree.
    fn select_pivot(&mut self) -> Result<usize, SparseError> {
        while self.mindeg < self.n && self.head[self.mindeg] == NONE {
            self.mindeg += 1;
        }
        if self.mindeg >= self.n {
            return Err(SparseError::Internal);
        }
        let k = self.head[self.mindeg] as usize;
        self.dlist_remove(k);
        Ok(k)
    }

    /// A mark above every `w` entry, reserving `span` more values above it; resets on overflow.
    fn fresh_mark(&mut self, span: usize) -> u32 {
        if self.wflg as usize + span + 2 >= u32::MAX as usize {
            self.w.fill(0);
            self.wflg = 1;
        }
        let m = self.wflg;
        self.wflg += span as u32 + 1;
        m
    }

    /// Appends supervariable `src`'s member chain to `dst`'s.
    fn merge_members(&mut self, dst: usize, src: usize) {
        let t = self.mtail[dst] as usize;
        self.mnext[t] = src as u32;
        self.mtail[dst] = self.mtail[src];
    }

    /// Writes the member chain of supervariable `x` to the order.
    fn emit_chain(&mut self, x: usize) {
        let mut y = x as u32;
        while y != NONE && self.nout < self.out.len() {
            self.out[self.nout] = y;
            self.nout += 1;
            y = self.mnext[y as usize];
        }
    }

    /// Dense variables go last, in index order.
    fn emit_dense(&mut self) {
        for x in 0..self.n {
            if self.kind[x] == DENSE && self.nout < self.out.len() {
                self.out[self.nout] = x as u32;
                self.nout += 1;
            }
        }
    }

    /// One pivot step: form element k, update its variables, detect supervariables.
    fn eliminate(&mut self, k: usize) -> Result<(), SparseError> {
        let elenk = self.elen[k] as usize;
        let mut nvk = self.nv[k] as usize;
        self.nel += nvk;
        self.kind[k] = ELEM;
        let (start, lme_len, dk) = if elenk == 0 {
            self.form_element_in_place(k)
        } else {
            self.form_element_at_end(k, elenk)?
        };
        self.pe[k] = start as u32;
        self.len[k] = lme_len as u32;
        self.elen[k] = 0;
        self.degree[k] = dk as u32;
        if dk > self.lemax {
            self.lemax = dk;
        }
        let lme = start..start + lme_len;
        let wflg = self.fresh_mark(self.lemax);
        self.outside_sizes(lme.clone(), wflg);
        let mass = self.update_variables(k, lme.clone(), wflg)?;
        nvk += mass;
        self.detect_supervariables(lme.clone());
        let dk = dk - mass;
        let kept = self.finalize_degrees(lme, dk);
        self.len[k] = kept as u32;
        if elenk != 0 {
            self.pfree = start + kept;
        }
        self.nv[k] = nvk as u32;
        self.degree[k] = dk as u32;
        self.emit_chain(k);
        Ok(())
    }

    /// Takes a principal variable into the new element: mark it and leave its degree list.
    fn take_into_element(&mut self, i: usize) -> usize {
        self.kind[i] = LME;
        self.dlist_remove(i);
        self.nv[i] as usize
    }

    /// Element k from k's own variable list (k touches no element): rewritten in place.
    fn form_element_in_place(&mut self, k: usize) -> (usize, usize, usize) {
        let p0 = self.pe[k] as usize;
        let l = self.len[k] as usize;
        let mut q = p0;
        let mut dk = 0;
        for p in p0..p0 + l {
            let i = self.iw[p] as usize;
            if self.kind[i] == VAR {
                dk += self.take_into_element(i);
                self.iw[q] = i as u32;
                q += 1;
            }
        }
        (p0, q - p0, dk)
    }

    /// Element k as the union of k's elements and variables, written after `pfree`.
    fn form_element_at_end(
        &mut self,
        k: usize,
        elenk: usize,
    ) -> Result<(usize, usize, usize), SparseError> {
        let p0 = self.pe[k] as usize;
        let lk = self.len[k] as usize;
        let mut need = lk - elenk;
        for p in p0..p0 + elenk {
            need += self.len[self.iw[p] as usize] as usize;
        }
        let need = need.min(self.n);
        if self.iw.len() - self.pfree < need {
            self.compact();
            if self.iw.len() - self.pfree < need {
                return Err(SparseError::Internal);
            }
        }
        // Compaction may have moved k's list.
        let p0 = self.pe[k] as usize;
        let start = self.pfree;
        let mut q = start;
        let mut dk = 0;
        for p in p0..p0 + lk {
            let x = self.iw[p] as usize;
            if p < p0 + elenk {
                if self.kind[x] != ELEM {
                    continue;
                }
                // Absorb element x into k: its variables join k's element.
                let xs = self.pe[x] as usize;
                let xl = self.len[x] as usize;
                for r in xs..xs + xl {
                    let i = self.iw[r] as usize;
                    if self.kind[i] == VAR {
                        if q >= self.iw.len() {
                            return Err(SparseError::Internal);
                        }
                        dk += self.take_into_element(i);
                        self.iw[q] = i as u32;
                        q += 1;
                    }
                }
                self.kind[x] = DEAD;
                self.len[x] = 0;
            } else if self.kind[x] == VAR {
                if q >= self.iw.len() {
                    return Err(SparseError::Internal);
                }
                dk += self.take_into_element(x);
                self.iw[q] = x as u32;
                q += 1;
            }
        }
        self.pfree = q;
        Ok((start, q - start, dk))
    }

    /// Garbage collection: slides every live list to the front of `iw`, in storage order.
    fn compact(&mut self) {
        self.compactions += 1;
        let n = self.n;
        for x in 0..n {
            let l = self.len[x];
            if l > 0 {
                let p = self.pe[x] as usize;
                // Stash the first entry in `pe` and leave a marker naming the owner.
                self.pe[x] = self.iw[p];
                self.iw[p] = (n + x) as u32;
            }
        }
        let mut q = 0;
        let mut p = 0;
        while p < self.pfree {
            let v = self.iw[p] as usize;
            if v >= n {
                let x = v - n;
                let l = self.len[x] as usize;
                self.iw[q] = self.pe[x];
                self.pe[x] = q as u32;
                self.iw.copy_within(p + 1..p + l, q + 1);
                q += l;
                p += l;
            } else {
                p += 1;
            }
        }
        self.pfree = q;
    }

    /// For every element e next to the new element: `w[e] = wflg + |Le \ Lme|` (weighted).
    fn outside_sizes(&mut self, lme: core::ops::Range<usize>, wflg: u32) {
        for p in lme {
            let i = self.iw[p] as usize;
            let nvi = self.nv[i];
            let s = self.pe[i] as usize;
            for r in s..s + self.elen[i] as usize {
                let e = self.iw[r] as usize;
                if self.kind[e] != ELEM {
                    continue;
                }
                if self.w[e] >= wflg {
                    self.w[e] = self.w[e].saturating_sub(nvi);
                } else {
                    self.w[e] = (self.degree[e] + wflg).saturating_sub(nvi);
                }
            }
        }
    }

    /// Prunes the new element's variables, bounds their degrees, mass-eliminates; returns that size.
    fn update_variables(
        &mut self,
        k: usize,
        lme: core::ops::Range<usize>,
        wflg: u32,
    ) -> Result<usize, SparseError> {
        let mut mass = 0;
        for p in lme {
            let i = self.iw[p] as usize;
            let p1 = self.pe[i] as usize;
            let p2 = p1 + self.elen[i] as usize;
            let p3 = p1 + self.len[i] as usize;
            let mut q = p1;
            let mut deg = 0usize;
            let mut hash = 0usize;
            for r in p1..p2 {
                let e = self.iw[r] as usize;
                if self.kind[e] != ELEM {
                    continue;
                }
                let ext = self.w[e].saturating_sub(wflg) as usize;
                if ext > 0 {
                    deg += ext;
                    hash = hash.wrapping_add(e);
                    self.iw[q] = e as u32;
                    q += 1;
                } else {
                    // Aggressive absorption: Le lies inside the new element.
                    self.kind[e] = DEAD;
                    self.len[e] = 0;
                }
            }
            let ne = q - p1;
            for r in p2..p3 {
                let j = self.iw[r] as usize;
                if self.kind[j] == VAR {
                    deg += self.nv[j] as usize;
                    hash = hash.wrapping_add(j);
                    self.iw[q] = j as u32;
                    q += 1;
                }
            }
            let nvar = q - p1 - ne;
            if ne == 0 && nvar == 0 {
                // Mass elimination: i is adjacent to the new element only.
                self.kind[i] = MERGED;
                self.len[i] = 0;
                self.elen[i] = 0;
                let nvi = self.nv[i] as usize;
                mass += nvi;
                self.nel += nvi;
                self.merge_members(k, i);
                continue;
            }
            if q >= p3 {
                return Err(SparseError::Internal);
            }
            if deg < self.degree[i] as usize {
                self.degree[i] = deg as u32;
            }
            // Put k first among the elements; the displaced entries move to the ends.
            if nvar > 0 {
                self.iw[q] = self.iw[p1 + ne];
            }
            if ne > 0 {
                self.iw[p1 + ne] = self.iw[p1];
            }
            self.iw[p1] = k as u32;
            self.elen[i] = (ne + 1) as u32;
            self.len[i] = (ne + nvar + 1) as u32;
            let h = hash % self.n;
            self.hval[i] = h as u32;
            self.hnext[i] = self.hhead[h];
            self.hhead[h] = i as u32;
        }
        Ok(mass)
    }

    /// Merges variables of the new element whose lists are identical (indistinguishable nodes).
    fn detect_supervariables(&mut self, lme: core::ops::Range<usize>) {
        for p in lme {
            let i = self.iw[p] as usize;
            if self.kind[i] != LME {
                continue;
            }
            let h = self.hval[i] as usize;
            let mut a = self.hhead[h];
            self.hhead[h] = NONE;
            while a != NONE {
                let au = a as usize;
                let mut b = self.hnext[au];
                if b != NONE && self.kind[au] == LME {
                    let mark = self.fresh_mark(0);
                    let s = self.pe[au] as usize;
                    for r in s..s + self.len[au] as usize {
                        let x = self.iw[r] as usize;
                        self.w[x] = mark;
                    }
                    while b != NONE {
                        let bu = b as usize;
                        b = self.hnext[bu];
                        if self.kind[bu] == LME && self.same_list(au, bu, mark) {
                            self.nv[au] += self.nv[bu];
                            self.kind[bu] = MERGED;
                            self.len[bu] = 0;
                            self.elen[bu] = 0;
                            self.merge_members(au, bu);
                        }
                    }
                }
                a = self.hnext[au];
            }
        }
    }

    /// Whether b's list equals a's (a's entries carry `mark`; lists have no repeats).
    fn same_list(&self, a: usize, b: usize, mark: u32) -> bool {
        if self.len[a] != self.len[b] || self.elen[a] != self.elen[b] {
            return false;
        }
        let s = self.pe[b] as usize;
        self.iw[s..s + self.len[b] as usize]
            .iter()
            .all(|&x| self.w[x as usize] == mark)
    }

    /// Final degrees of the element's surviving variables, back into the lists; returns their count.
    fn finalize_degrees(&mut self, lme: core::ops::Range<usize>, dk: usize) -> usize {
        let start = lme.start;
        let mut q = start;
        for p in lme {
            let i = self.iw[p] as usize;
            if self.kind[i] != LME {
                continue;
            }
            let nvi = self.nv[i] as usize;
            let bound = (self.n - self.nel).saturating_sub(nvi);
            let d = (self.degree[i] as usize + dk.saturating_sub(nvi)).min(bound);
            self.kind[i] = VAR;
            self.degree[i] = d as u32;
            self.dlist_insert(i, d);
            self.iw[q] = i as u32;
            q += 1;
        }
        q - start
    }
}

/// Degree above which a variable is set aside and ordered last (10 sqrt(n), at least 16).
fn dense_threshold(n: usize) -> usize {
    let t = (10.0 * libm::sqrt(n as f64)) as usize;
    t.max(16).min(n.saturating_sub(2))
}
