//! The memory of one connected solve, phase by phase: what is held for the whole solve, and what
//! each phase carves in a scope and returns. The solve and [`crate::plan`] both use this
//! arithmetic, so the plan is the high-water mark.
//!
//! Held for the whole solve (in this order): the symbolic analyses (indices only) of the
//! translational matrix, of the rotational one when the Cholesky preconditioner needs it, and of
//! the certificate matrix, or only its order when each verification makes the analysis in it;
//! the point Y (r_top d n), Lambda (n d^2) and, with the Jacobi preconditioner, its diagonal (n).
//! Then, one at a time, each phase that makes Q~ products first carves the data matrices for its
//! rank ([`Footprint::data`]: the translational factor, refactored in the phase, with its solve
//! scratch), so that no translational factor is held beside the certificate factor:
//! - init: the data matrices, the amplification bound's and the regularization's scratch; then
//!   the rotational factor (and its analysis, when it is not held) and the chordal rotations;
//! - optimize(r): data, the preconditioner factor (Cholesky only) and the trust region's 5 r d n
//!   vectors;
//! - verify(r): Y Q~ (r d n) with data, then (both released) the certificate factor (and its
//!   analysis in the held order, when the analysis is not held);
//! - escape(r): data at r + 1, the preconditioner factor, the eigenvector (d n), then the
//!   eigen-solver's blocks or, after them, two (r + 1) d n points;
//! - round: data at d, rotations and translations (the cost is summed edge by edge).

use super::{Initialization, Options, Preconditioner};
use crate::certificate::eig_req;
use crate::matrices::{Factor, FactorSizes};
use crate::sparse::NumericCholesky;
use crate::trust_region::RtrScratch;
use crate::workspace::Req;

/// A phase of the solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Phase {
    /// Symbolic analyses of the three matrices (pattern and ordering scratch).
    #[default]
    Analysis,
    /// Chordal initialization and preconditioner regularization.
    Init,
    /// The trust region at one rank.
    Optimize,
    /// Verification: F(Y), Lambda and the certificate factor (also the bounds after the staircase).
    Verify,
    /// Saddle escape: eigen-solver and the lift to the next rank.
    Escape,
    /// Rounding, translations and the rounded cost.
    Round,
}

impl Phase {
    /// Every phase, in solve order.
    pub const ALL: [Phase; 6] = [
        Phase::Analysis,
        Phase::Init,
        Phase::Optimize,
        Phase::Verify,
        Phase::Escape,
        Phase::Round,
    ];

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Analysis => "analysis",
            Phase::Init => "init",
            Phase::Optimize => "optimize",
            Phase::Verify => "verify",
            Phase::Escape => "escape",
            Phase::Round => "round",
        }
    }
}

/// Indices of the three factors in [`Footprint::factors`].
const TRANSLATIONAL: usize = 0;
const ROTATIONAL: usize = 1;
const CERTIFICATE: usize = 2;

/// Everything that decides the memory of one connected solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Footprint {
    /// Dimension.
    pub d: usize,
    /// Poses.
    pub n: usize,
    /// First staircase rank.
    pub r0: usize,
    /// Sizes of the translational, rotational and certificate matrices and factors.
    pub factors: [FactorSizes; 3],
    /// What each analysis keeps (translational, rotational, certificate).
    pub kept: [Req; 3],
    /// The high-water mark of each analysis while it runs, above what was in use before it.
    pub peaks: [Req; 3],
    /// Chordal initialization (else random: no factor at init).
    pub chordal: bool,
    /// The Cholesky preconditioner (a rotational factor while optimizing and escaping).
    pub cholesky: bool,
    /// The Jacobi preconditioner (its diagonal, n entries, is held for the whole solve).
    pub jacobi: bool,
    /// LOBPCG block size.
    pub eig_block: usize,
    /// The certificate factor keeps a copy of its matrix ([`Options::residual_copy`]).
    pub residual_copy: bool,
    /// The certificate analysis is held for the whole solve
    /// ([`Options::hold_certificate_analysis`]); otherwise only its order is held, and each
    /// verification makes the analysis in it (`kept[2]` and `peaks[2]` are then that analysis',
    /// which borrows the order).
    pub holds_certificate: bool,
    /// The high-water mark while the certificate's order is made (the order itself included),
    /// above what was in use: when the analysis is not held.
    pub order: Req,
    /// The held analyses and the orders are borrowed from outside the arena
    /// ([`crate::plan::Plan::compute_lent`]): the held analyses' `kept` and `peaks` are empty,
    /// and the certificate's order is not held in the arena either.
    pub lent: bool,
}

impl Footprint {
    /// The footprint of a graph whose analyses measured `factors`, `kept`, `peaks`.
    pub fn new(
        d: usize,
        n: usize,
        opts: &Options,
        factors: [FactorSizes; 3],
        kept: [Req; 3],
        peaks: [Req; 3],
        order: Req,
    ) -> Footprint {
        Footprint {
            d,
            n,
            r0: opts.first_rank(d),
            factors,
            kept,
            peaks,
            chordal: opts.init == Initialization::Chordal,
            cholesky: opts.preconditioner == Preconditioner::RegularizedCholesky,
            jacobi: opts.preconditioner == Preconditioner::Jacobi,
            eig_block: opts.eig_block_size,
            residual_copy: opts.residual_copy,
            holds_certificate: opts.hold_certificate_analysis,
            order: if opts.hold_certificate_analysis {
                Req::EMPTY
            } else {
                order
            },
            lent: false,
        }
    }

    /// This footprint, with the analyses and orders lent from outside the arena when `lent`
    /// ([`Footprint::lent`]).
    pub fn lending(self, lent: bool) -> Footprint {
        Footprint {
            lent,
            order: if lent { Req::EMPTY } else { self.order },
            ..self
        }
    }

    /// A numeric factor of matrix `k` (0 translational, 1 rotational, 2 certificate) with solve
    /// scratch for `max_rhs` right-hand sides (0: a factor that never solves, without 1 / D).
    pub fn factor_req(&self, k: usize, max_rhs: usize) -> Req {
        let f = self.factors[k];
        let keep_a = k == CERTIFICATE && self.residual_copy;
        NumericCholesky::req_of(f.dim, f.nnz_a, f.nnz_l, keep_a, max_rhs > 0)
            .and(Req::f64s(Factor::work_len(f.dim, max_rhs, self.n, keep_a)))
    }

    /// Whether the rotational analysis is held for the whole solve (the preconditioner needs it in
    /// every optimize and escape phase); otherwise only the chordal initialization analyses it.
    pub fn holds_rotational(&self) -> bool {
        self.cholesky
    }

    /// The analyses held for the whole solve, in the order they are made.
    fn held(&self) -> impl Iterator<Item = usize> + '_ {
        [TRANSLATIONAL, ROTATIONAL, CERTIFICATE]
            .into_iter()
            .filter(|&k| k != ROTATIONAL || self.holds_rotational())
            .filter(|&k| k != CERTIFICATE || self.holds_certificate)
    }

    /// The certificate's order, when it is held instead of its analysis.
    fn held_order(&self) -> Req {
        if self.holds_certificate || self.lent {
            Req::EMPTY
        } else {
            Req::idx(self.factors[CERTIFICATE].dim)
        }
    }

    /// What the held analyses keep (and the certificate's order, when only it is held).
    pub fn analyses(&self) -> Req {
        self.held()
            .fold(Req::EMPTY, |a, k| a.and(self.kept[k]))
            .and(self.held_order())
    }

    /// The high-water mark while the held analyses are made, one after the other, then the
    /// certificate's order when only it is held.
    pub fn analysis_peak(&self) -> Req {
        let (mut below, mut peak) = (Req::EMPTY, Req::EMPTY);
        for k in self.held() {
            peak = peak.or(below.and(self.peaks[k]));
            below = below.and(self.kept[k]);
        }
        if !self.holds_certificate && !self.lent {
            peak = peak.or(below.and(self.order));
        }
        peak
    }

    /// One point of St(d, r)^n.
    fn point(&self, r: usize) -> Req {
        Req::f64s(r * self.d * self.n)
    }

    /// The data matrices of a phase whose products have rank up to `r`
    /// ([`crate::matrices::DataMatrices::with_analysis`]): the translational factor with solve
    /// scratch for max(r, d) right-hand sides, and their buffer.
    pub fn data(&self, r: usize) -> Req {
        let w = r.max(self.d);
        self.factor_req(TRANSLATIONAL, w).and(Req::f64s(self.n * w))
    }

    /// Entries of the Jacobi diagonal: n with the Jacobi preconditioner, else none.
    pub fn jacobi_len(&self) -> usize {
        if self.jacobi {
            self.n
        } else {
            0
        }
    }

    /// Held for the whole solve at largest rank `r_top`.
    pub fn persistent(&self, r_top: usize) -> Req {
        let (d, n) = (self.d, self.n);
        self.analyses()
            .and(self.point(r_top))
            .and(Req::f64s(n * d * d + self.jacobi_len()))
    }

    /// Initialization (beyond the persistent part).
    pub fn init(&self) -> Req {
        let (d, n) = (self.d, self.n);
        let chordal = if !self.chordal {
            Req::EMPTY
        } else if self.holds_rotational() {
            self.factor_req(ROTATIONAL, d).and(Req::f64s(n * d * d))
        } else {
            // The analysis (its own peak, then what it keeps) in the same scope as the factor.
            let numeric = self.factor_req(ROTATIONAL, d).and(Req::f64s(n * d * d));
            self.peaks[ROTATIONAL].or(self.kept[ROTATIONAL].and(numeric))
        };
        self.data(d).and(Req::f64s(2 * d * n)).or(chordal)
    }

    /// The trust region at rank r.
    pub fn optimize(&self, r: usize) -> Req {
        let pre = if self.cholesky {
            self.factor_req(ROTATIONAL, r)
        } else {
            Req::EMPTY
        };
        self.data(r)
            .and(pre)
            .and(RtrScratch::vectors_req(r, self.d, self.n))
    }

    /// Verification at rank r (and the bounds).
    pub fn verify(&self, r: usize) -> Req {
        // The certificate factor only has to exist: no solves (max_rhs 0).
        let factor = self.factor_req(CERTIFICATE, 0);
        let cert = if self.holds_certificate {
            factor
        } else {
            // The analysis (its own peak, then what it keeps) in the same scope as the factor.
            self.peaks[CERTIFICATE].or(self.kept[CERTIFICATE].and(factor))
        };
        self.point(r).and(self.data(r)).or(cert)
    }

    /// Escape from rank r to r + 1.
    pub fn escape(&self, r: usize) -> Req {
        let pre = if self.cholesky {
            self.factor_req(ROTATIONAL, 1)
        } else {
            Req::EMPTY
        };
        // The eigenvector (d n) outlives the eigen-solver's blocks; the two lifted points come
        // after them, in the same place.
        let lifted = self.point(r + 1).and(self.point(r + 1));
        self.data(r + 1)
            .and(pre)
            .and(Req::f64s(self.d * self.n))
            .and(eig_req(self.d, self.n, self.eig_block).or(lifted))
    }

    /// Rounding and translations.
    pub fn round(&self) -> Req {
        let (d, n) = (self.d, self.n);
        self.data(d).and(Req::f64s(n * d * d + n * d))
    }

    /// The peak of each phase (persistent part included; Analysis as measured) for a solve that
    /// ends at rank `r_final` of a staircase planned up to `r_top`, with an escape attempted at
    /// `r_final` itself when `escape_at_final`.
    pub fn phases(&self, r_top: usize, r_final: usize, escape_at_final: bool) -> [(Phase, Req); 6] {
        let base = self.persistent(r_top);
        let last_escape = if escape_at_final {
            Some(r_final)
        } else if r_final > self.r0 {
            Some(r_final - 1)
        } else {
            None
        };
        let escape = last_escape.map_or(Req::EMPTY, |r| base.and(self.escape(r)));
        [
            (Phase::Analysis, self.analysis_peak()),
            (Phase::Init, base.and(self.init())),
            (Phase::Optimize, base.and(self.optimize(r_final))),
            (Phase::Verify, base.and(self.verify(r_final))),
            (Phase::Escape, escape),
            (Phase::Round, base.and(self.round())),
        ]
    }

    /// The high-water mark of such a solve: the largest phase (f64s and indices share one buffer).
    pub fn peak(&self, r_top: usize, r_final: usize, escape_at_final: bool) -> Req {
        self.phases(r_top, r_final, escape_at_final)
            .iter()
            .fold(Req::EMPTY, |m, (_, r)| m.or(*r))
    }

    /// The most a solve planned up to `r_top` can hold: the staircase never escapes from r_top.
    pub fn total(&self, r_top: usize) -> Req {
        self.peak(r_top, r_top, false)
    }

    /// The phase that holds the most in [`Self::total`] (the first of equals).
    pub fn peak_phase(&self, r_top: usize) -> Phase {
        let phases = self.phases(r_top, r_top, false);
        let mut best = phases[0];
        for p in phases {
            if p.1.bytes() > best.1.bytes() {
                best = p;
            }
        }
        best.0
    }

    /// The largest r_top in [r0, r_max] whose total fits `avail_bytes` and `limit_bytes`.
    pub fn fit(&self, r_max: usize, avail_bytes: usize, limit_bytes: usize) -> Option<usize> {
        (self.r0..=r_max)
            .rev()
            .find(|&r| self.total(r).bytes() <= avail_bytes.min(limit_bytes))
    }
}
