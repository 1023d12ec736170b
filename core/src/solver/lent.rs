//! The analyses a connected solve holds, made once outside its arena and lent to it: a host's plan
//! makes them ([`crate::plan::Plan::compute_lent`]) where core's plan only measures them, so the
//! solve makes no symbolic analysis of its own ([`super::solve_lent`]).
//!
//! Made in two steps, because L's size is known only once its tree is: the orders (AMD), trees
//! and L's column pointers first ([`PendingAnalyses::begin`], in storage the caller sizes with
//! [`PendingAnalyses::slots_req`]), then L's rows ([`PendingAnalyses::finish`], in
//! [`PendingAnalyses::rows_len`] entries). A solve takes them only for the graph they were made
//! from (the same edge slice, which they borrow) and the options that decide what is held.

use super::setup::CertificateAnalysis;
use super::{Options, Preconditioner, SolveError};
use crate::graph::{Edge, Graph};
use crate::matrices::{kind_dim, pattern_bound, Analysis, Kind, PendingAnalysis};
use crate::workspace::{Arena, Req};

/// What decides which analyses a solve holds, and how.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
struct Held {
    rotational: bool,
    certificate: bool,
    certificate_pattern: bool,
}

impl Held {
    fn of(opts: &Options) -> Held {
        Held {
            rotational: opts.preconditioner == Preconditioner::RegularizedCholesky,
            certificate: opts.hold_certificate_analysis,
            certificate_pattern: opts.keeps_pattern(Kind::Certificate),
        }
    }

    /// The kinds whose analyses are held (and lent), in the order a solve makes them.
    fn kinds(self) -> impl Iterator<Item = Kind> {
        [
            (Kind::Translational, true),
            (Kind::Rotational, self.rotational),
            (Kind::Certificate, self.certificate),
        ]
        .into_iter()
        .filter_map(|(k, held)| held.then_some(k))
    }

    fn keeps_pattern(self, kind: Kind) -> bool {
        kind == Kind::Certificate && self.certificate_pattern
    }
}

/// The orders, trees and L's column pointers of the held analyses, before L's rows.
pub struct PendingAnalyses<'h> {
    d: usize,
    n: usize,
    edges: &'h [Edge],
    held: Held,
    pending: [Option<PendingAnalysis<'h>>; 3],
    /// The certificate's order (held alone when its analysis is not).
    cert_order: &'h [u32],
}

/// The held analyses of one connected graph, made outside the arena of its solve and lent to it.
pub struct HeldAnalyses<'h> {
    d: usize,
    n: usize,
    edges: &'h [Edge],
    held: Held,
    pub(super) trans: Analysis<'h>,
    pub(super) rot: Option<Analysis<'h>>,
    pub(super) cert: CertificateAnalysis<'h>,
    /// What each held analysis keeps (slots and L's rows), for reports.
    kept: Req,
}

impl<'h> PendingAnalyses<'h> {
    /// The storage [`Self::begin`] needs for the trees of `graph`'s held analyses with `opts` (at
    /// most: a kept pattern is sized by a bound on A's entries).
    pub fn slots_req(graph: &Graph<'_>, opts: &Options) -> Req {
        let (d, n, m) = (graph.d(), graph.n(), graph.m());
        let held = Held::of(opts);
        held.kinds().fold(Req::EMPTY, |r, k| {
            let dim = kind_dim(k, d, n);
            r.and(Analysis::slots_req(
                dim,
                pattern_bound(k, d, n, m),
                held.keeps_pattern(k),
            ))
        })
    }

    /// The AMD orders of `graph`'s three matrices into `orders` ([`super::orders_len`] entries),
    /// then the trees of the analyses `opts` holds, in those orders, into `slots`; the patterns
    /// and the orderings' scratch in `scratch`. The rotational order is made only when its
    /// analysis is held (its entries are left as they are otherwise).
    pub fn begin(
        graph: &Graph<'h>,
        opts: &Options,
        orders: &'h mut [u32],
        slots: &mut Arena<'h>,
        scratch: &mut Arena<'_>,
    ) -> Result<Self, SolveError> {
        let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
        let want = super::orders_len(d, n);
        if orders.len() != want {
            return Err(SolveError::Output {
                needed: want,
                found: orders.len(),
            });
        }
        let held = Held::of(opts);
        let (t, rest) = orders.split_at_mut(kind_dim(Kind::Translational, d, n));
        let (r, c) = rest.split_at_mut(kind_dim(Kind::Rotational, d, n));
        let mut pending = [None, None, None];
        let mut cert_order: &'h [u32] = &[];
        for (k, (kind, perm)) in [Kind::Translational, Kind::Rotational, Kind::Certificate]
            .into_iter()
            .zip([t, r, c])
            .enumerate()
        {
            let lent = held.kinds().any(|h| h == kind);
            if !lent && kind != Kind::Certificate {
                continue;
            }
            Analysis::order(kind, d, n, edges, perm, scratch)?;
            let perm: &'h [u32] = perm;
            if kind == Kind::Certificate {
                cert_order = perm;
            }
            if lent {
                let keep = held.keeps_pattern(kind);
                pending[k] = Some(Analysis::begin_ordered(
                    kind, d, n, edges, keep, perm, slots, scratch,
                )?);
            }
        }
        Ok(PendingAnalyses {
            d,
            n,
            edges,
            held,
            pending,
            cert_order,
        })
    }

    /// Entries of L's rows that [`Self::finish`] needs, all held analyses together.
    pub fn rows_len(&self) -> usize {
        self.pending.iter().flatten().map(|p| p.rows_len()).sum()
    }

    /// L's rows into `rows` ([`Self::rows_len`] entries; A's patterns built in `scratch`): the
    /// analyses, ready to lend.
    pub fn finish(
        self,
        rows: &'h mut [u32],
        scratch: &mut Arena<'_>,
    ) -> Result<HeldAnalyses<'h>, SolveError> {
        if rows.len() != self.rows_len() {
            return Err(SolveError::Output {
                needed: self.rows_len(),
                found: rows.len(),
            });
        }
        let (d, n, edges) = (self.d, self.n, self.edges);
        let mut made: [Option<Analysis<'h>>; 3] = [None, None, None];
        let mut rest = rows;
        for (k, p) in self.pending.into_iter().enumerate() {
            if let Some(p) = p {
                let (mine, tail) = rest.split_at_mut(p.rows_len());
                rest = tail;
                made[k] = Some(p.finish(d, n, edges, mine, scratch)?);
            }
        }
        let [trans, rot, cert] = made;
        let trans = trans.ok_or(SolveError::Sparse(crate::sparse::SparseError::Internal))?;
        let cert = match cert {
            Some(c) => CertificateAnalysis::Held(c),
            None => CertificateAnalysis::Order(self.cert_order),
        };
        let mut lent = HeldAnalyses {
            d,
            n,
            edges,
            held: self.held,
            trans,
            rot,
            cert,
            kept: Req::EMPTY,
        };
        lent.kept = lent.analyses().fold(Req::EMPTY, |r, a| {
            let s = a.symbolic;
            let keep = self.held.keeps_pattern(a.kind);
            let slots = Analysis::slots_req(s.n(), s.nnz_a(), keep);
            r.and(slots).and(Req::idx(s.l_rows().stored()))
        });
        Ok(lent)
    }
}

impl<'h> HeldAnalyses<'h> {
    /// Errors unless these were made for `graph` (the same edges, not a copy) and for options
    /// that hold the same analyses as `opts`.
    pub fn check(&self, graph: &Graph<'_>, opts: &Options) -> Result<(), SolveError> {
        let same = graph.d() == self.d
            && graph.n() == self.n
            && core::ptr::eq(graph.edges(), self.edges)
            && Held::of(opts) == self.held;
        if same {
            Ok(())
        } else {
            Err(SolveError::BadOptions(
                "lent analyses: made for another graph or other options",
            ))
        }
    }

    /// The held analyses, in the order a solve makes them.
    fn analyses(&self) -> impl Iterator<Item = &Analysis<'h>> {
        let cert = match &self.cert {
            CertificateAnalysis::Held(c) => Some(c),
            CertificateAnalysis::Order(_) => None,
        };
        [Some(&self.trans), self.rot.as_ref(), cert]
            .into_iter()
            .flatten()
    }

    /// What the lent analyses keep outside the arena (their trees and L's rows; the orders are
    /// the caller's buffer).
    pub fn kept(&self) -> Req {
        self.kept
    }

    /// The certificate's order.
    pub fn cert_order(&self) -> &'h [u32] {
        match self.cert {
            CertificateAnalysis::Held(c) => c.symbolic.perm(),
            CertificateAnalysis::Order(p) => p,
        }
    }

    /// Sizes of the held analyses: translational, rotational (when held), certificate (when held).
    pub fn sizes(&self) -> [Option<crate::matrices::FactorSizes>; 3] {
        let cert = match self.cert {
            CertificateAnalysis::Held(c) => Some(c.sizes()),
            CertificateAnalysis::Order(_) => None,
        };
        [Some(self.trans.sizes()), self.rot.map(|r| r.sizes()), cert]
    }
}
