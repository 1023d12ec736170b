//! One pivot step of the elimination: forming the new element, approximate degrees, absorption,
//! mass elimination and supervariable detection.

use super::{Graph, DEAD, ELEM, LME, MERGED, VAR};
use crate::sparse::{SparseError, NONE};

impl Graph<'_, '_> {
    /// One pivot step: form element k, update its variables, detect supervariables.
    pub(super) fn eliminate(&mut self, k: usize) -> Result<(), SparseError> {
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
