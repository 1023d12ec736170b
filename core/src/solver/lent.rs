//! The analyses a connected solve holds, made once outside its arena and lent to it: a host's plan
//! makes them ([`HeldAnalyses::make`], then [`crate::plan::Plan::compute_lent`]) where core's plan
//! only measures them, so the solve makes no symbolic analysis of its own
//! ([`super::solve_lent`]). Each is made in one pass ([`Analysis::make_lent`]): the orders go to
//! the caller's buffer, the trees to storage it sizes with [`HeldAnalyses::slots_req`], and L's
//! rows to slices it hands out once their lengths are known. A solve takes them only for the
//! graph they were made from (the same edge slice, which they borrow) and for options that hold
//! the same analyses.

use super::setup::CertificateAnalysis;
use super::{Options, Preconditioner, SolveError};
use crate::graph::{Edge, Graph};
use crate::matrices::{kind_dim, pattern_bound, Analysis, Kind};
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
    /// Entries of the orders ([`Self::orders_len`]).
    orders: usize,
}

impl<'h> HeldAnalyses<'h> {
    /// The storage [`Self::make`] needs for the trees of `graph`'s held analyses with `opts` (at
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

    /// Entries of the orders [`Self::make`] writes for `graph` with `opts`: translational (n),
    /// rotational (d n, only when its analysis is held) and certificate ((d + 1) n, also when
    /// only its order is held), in that order.
    pub fn orders_len(graph: &Graph<'_>, opts: &Options) -> usize {
        let (d, n) = (graph.d(), graph.n());
        let rot = if Held::of(opts).rotational {
            kind_dim(Kind::Rotational, d, n)
        } else {
            0
        };
        kind_dim(Kind::Translational, d, n) + rot + kind_dim(Kind::Certificate, d, n)
    }

    /// The analyses `opts` holds for `graph`, each in its order ([`Analysis::order`]; one AMD
    /// run, the pose graph's, which the others expand): the orders into `orders`
    /// ([`Self::orders_len`] entries), the trees into `slots`, L's rows into the slices
    /// `rows_for` returns (one call per held analysis, with its length); patterns and the
    /// ordering's scratch in `scratch`.
    pub fn make(
        graph: &Graph<'h>,
        opts: &Options,
        orders: &'h mut [u32],
        slots: &mut Arena<'h>,
        scratch: &mut Arena<'_>,
        rows_for: &mut dyn FnMut(usize) -> Option<&'h mut [u32]>,
    ) -> Result<Self, SolveError> {
        let (d, n, edges) = (graph.d(), graph.n(), graph.edges());
        let want = Self::orders_len(graph, opts);
        if orders.len() != want {
            return Err(SolveError::Output {
                needed: want,
                found: orders.len(),
            });
        }
        let held = Held::of(opts);
        let (t, rest) = orders.split_at_mut(kind_dim(Kind::Translational, d, n));
        let (r, c) = rest.split_at_mut(
            want - kind_dim(Kind::Translational, d, n) - kind_dim(Kind::Certificate, d, n),
        );
        // One AMD run, the pose graph's (the translational order); the others expand it.
        Analysis::order(Kind::Translational, d, n, edges, t, scratch)?;
        let t: &'h [u32] = t;
        let mut make = |kind, perm: &'h [u32]| {
            let keep = held.keeps_pattern(kind);
            // Each analysis' pattern and C live in a scope of their own.
            let mut s = scratch.scope();
            let made = Analysis::make_lent(kind, d, n, edges, keep, perm, slots, &mut s, rows_for);
            let peak = s.high_water();
            scratch.absorb(peak);
            made
        };
        let trans = make(Kind::Translational, t)?;
        let rot = match held.rotational {
            true => {
                Analysis::order_from(Kind::Rotational, d, n, t, r)?;
                Some(make(Kind::Rotational, r)?)
            }
            false => None,
        };
        Analysis::order_from(Kind::Certificate, d, n, t, c)?;
        let c: &'h [u32] = c;
        let cert = if held.certificate {
            CertificateAnalysis::Held(make(Kind::Certificate, c)?)
        } else {
            CertificateAnalysis::Order(c)
        };
        let mut lent = HeldAnalyses {
            d,
            n,
            edges,
            held,
            trans,
            rot,
            cert,
            kept: Req::EMPTY,
            orders: want,
        };
        lent.kept = lent.analyses().fold(Req::EMPTY, |r, a| {
            let s = a.symbolic;
            let slots = Analysis::slots_req(s.n(), s.nnz_a(), held.keeps_pattern(a.kind));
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

    /// What the lent analyses keep outside the arena: their trees and L's rows, and the orders
    /// (the caller's buffer).
    pub fn kept(&self) -> Req {
        self.kept.and(Req::idx(self.orders))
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
