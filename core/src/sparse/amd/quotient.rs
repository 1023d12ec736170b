//! The quotient graph's upkeep: building it from A, initial degrees, degree lists, marks, member
//! chains, writing the order, and garbage collection.

use super::{Graph, DENSE, ELEM, VAR};
use crate::sparse::csc::CscRef;
use crate::sparse::{SparseError, NONE};

impl Graph<'_, '_> {
    /// Fills `iw` with the off-diagonal pattern of both triangles of A.
    pub(super) fn build(&mut self, a: &CscRef<'_>) {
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
    pub(super) fn init(&mut self) {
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
    pub(super) fn dlist_insert(&mut self, i: usize, d: usize) {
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
    pub(super) fn dlist_remove(&mut self, i: usize) {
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
    pub(super) fn select_pivot(&mut self) -> Result<usize, SparseError> {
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
    pub(super) fn fresh_mark(&mut self, span: usize) -> u32 {
        if self.wflg as usize + span + 2 >= u32::MAX as usize {
            self.w.fill(0);
            self.wflg = 1;
        }
        let m = self.wflg;
        self.wflg += span as u32 + 1;
        m
    }

    /// Appends supervariable `src`'s member chain to `dst`'s.
    pub(super) fn merge_members(&mut self, dst: usize, src: usize) {
        let t = self.mtail[dst] as usize;
        self.mnext[t] = src as u32;
        self.mtail[dst] = self.mtail[src];
    }

    /// Writes the member chain of supervariable `x` to the order.
    pub(super) fn emit_chain(&mut self, x: usize) {
        let mut y = x as u32;
        while y != NONE && self.nout < self.out.len() {
            self.out[self.nout] = y;
            self.nout += 1;
            y = self.mnext[y as usize];
        }
    }

    /// Dense variables go last, in index order.
    pub(super) fn emit_dense(&mut self) {
        for x in 0..self.n {
            if self.kind[x] == DENSE && self.nout < self.out.len() {
                self.out[self.nout] = x as u32;
                self.nout += 1;
            }
        }
    }

    /// Garbage collection: slides every live list to the front of `iw`, in storage order.
    pub(super) fn compact(&mut self) {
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
}

/// Degree above which a variable is set aside and ordered last (10 sqrt(n), at least 16).
fn dense_threshold(n: usize) -> usize {
    let t = (10.0 * libm::sqrt(n as f64)) as usize;
    t.max(16).min(n.saturating_sub(2))
}
