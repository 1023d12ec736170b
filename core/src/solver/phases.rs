//! The solve's phases, each in its own arena scope (see [`super::memory`]): what a phase does not
//! need is not held while it runs. No trust-region scratch while the certificate factor exists,
//! no preconditioner factor while certifying.

use super::bounds::{aimed_shift, enough_floor, Certificate, Proof};
use super::setup::{data_matrices, CertificateAnalysis};
use super::{Options, Preconditioner, SolveError};
use crate::certificate::{min_eigenpair, test_shift, EigScratch, EigStop, ShiftTest};
use crate::graph::Edge;
use crate::matrices::{objective, Analysis, CertificateData, Factor, Kind};
use crate::problem::{factor_preconditioner, Clock, SeSync, SolveEvent};
use crate::rounding::round_solution;
use crate::staircase::{escape_saddle, evaluate, usable_curvature, Escape, Levels, StairOptions};
use crate::stiefel::Shape;
use crate::translations::recover_translations;
use crate::trust_region::{rtr, Counters, OptError, RtrOptions, RtrResult, RtrScratch, WorkLimits};
use crate::workspace::Arena;

/// Everything the phases share: the persistent part of the solve and the free arena.
pub(super) struct Phases<'s, 'a, 'g> {
    /// Free memory, for the phases' scopes.
    pub arena: &'s mut Arena<'a>,
    /// Dimension and poses.
    pub d: usize,
    pub n: usize,
    /// The measurements.
    pub edges: &'g [Edge],
    /// Analysis of the translational Laplacian: every phase that makes Q~ products carves and
    /// factors its data matrices from it ([`data_matrices`]).
    pub trans: Analysis<'a>,
    /// Analysis of L(G~rho), when the Cholesky preconditioner holds one.
    pub rot: Option<Analysis<'a>>,
    /// Analysis of the certificate matrix, or only its order (each verification then makes one).
    pub cert: CertificateAnalysis<'a>,
    /// Lambda blocks at the last evaluated point (n d^2).
    pub lambda: &'s mut [f64],
    /// The Jacobi diagonal (n; empty unless the preconditioner is Jacobi).
    pub jacobi: &'s [f64],
    /// Which preconditioner.
    pub kind: Preconditioner,
    /// The Cholesky preconditioner's regularization.
    pub shift: f64,
    /// The caller's clock and the wall-time budget's end on it.
    pub clock: &'s mut dyn Clock,
    pub deadline_us: u64,
    /// Hard limits.
    pub limits: WorkLimits,
    /// LOBPCG block size.
    pub eig_block: usize,
    /// The certificate factor keeps a copy of its matrix.
    pub residual_copy: bool,
    /// Microseconds in the trust region and in verification (certificate, eigen-solver).
    pub optimize_us: u64,
    pub verify_us: u64,
    /// Receives each estimate better than the best so far: rotations (d x dn), translations (n x d).
    pub write: &'s mut dyn FnMut(&[f64], &[f64]),
    /// Cost of the best estimate written so far (+inf before the first).
    pub best: f64,
    /// The options (gap tolerances: the shift a verification aims at first).
    pub opts: Options,
    /// The bound on ||L_r^-1 V_r|| the rounding floor carries through the Schur complement.
    pub amplification: f64,
    /// What the last verification proved at its point, when it proved the aimed shift.
    pub proof: Option<Proof>,
    /// Numerical rank of the last candidate's Y ([`Levels::candidate`]).
    pub candidate_rank: usize,
}

impl<'a, 'g> Phases<'_, 'a, 'g> {
    fn edges(&self) -> &'g [Edge] {
        self.edges
    }

    /// F(Y) and Lambda at `y` (Y Q~ in a scope).
    pub fn evaluate(
        &mut self,
        y: &[f64],
        shape: Shape,
        counters: &mut Counters,
    ) -> Result<f64, SolveError> {
        let Phases {
            arena,
            trans,
            edges,
            lambda,
            jacobi,
            kind,
            clock,
            deadline_us,
            ..
        } = self;
        in_scope!(arena, |s| {
            let yq = s.f64s(shape.len())?;
            let mut dm = data_matrices(trans, shape.d, shape.n, edges, shape.r, &mut s)?;
            let mut problem = SeSync {
                dm: &mut dm,
                precond: None,
                kind: *kind,
                jacobi,
                clock: &mut **clock,
                deadline_us: *deadline_us,
            };
            Ok(evaluate(&mut problem, y, shape, yq, lambda, counters)?)
        })
    }

    /// Round Y to rotations (Algorithm 2), recover their translations (20), and evaluate Problem 1
    /// on that estimate, edge by edge (the cost reported is the returned estimate's, not a trace
    /// identity). The estimate is kept (written) when it is the best so far.
    /// Returns (numerical rank of Y, cost of this rounding).
    pub fn round(&mut self, y: &[f64], shape: Shape) -> Result<(usize, f64), SolveError> {
        let (d, n) = (shape.d, shape.n);
        let Phases {
            arena,
            trans: analysis,
            edges,
            write,
            best,
            ..
        } = self;
        in_scope!(arena, |s| {
            let mut dm = data_matrices(analysis, d, n, edges, d, &mut s)?;
            let rot = s.f64s(n * d * d)?;
            let trans = s.f64s(n * d)?;
            let spectrum =
                round_solution(&y[..shape.len()], shape, rot).map_err(OptError::Dense)?;
            recover_translations(&mut dm, rot, trans)?;
            let cost = objective(d, edges, rot, trans);
            if !cost.is_finite() {
                return Err(OptError::NonFinite.into());
            }
            if cost < *best {
                write(rot, trans);
                *best = cost;
            }
            Ok((spectrum.rank(1e-6), cost))
        })
    }

    /// Local refinement on SE(d)^n: the trust region at rank d from the rounding of `y` (the
    /// final staircase point, overwritten), then rounding and translations; kept if better.
    pub fn refine(
        &mut self,
        y: &mut [f64],
        shape: Shape,
        opts: &RtrOptions,
        counters: &mut Counters,
    ) -> Result<(), SolveError> {
        let (d, n) = (shape.d, shape.n);
        let rank_d = Shape { r: d, d, n };
        let arena = &mut *self.arena;
        in_scope!(arena, |s| {
            let rot = s.f64s(n * d * d)?;
            round_solution(&y[..shape.len()], shape, rot).map_err(OptError::Dense)?;
            // R (d x dn, column-major) is the rank-d point of shape (d, d, n) as it is.
            y[..rank_d.len()].copy_from_slice(rot);
            Ok(())
        })?;
        self.optimize(y, rank_d, opts, counters)?;
        self.round(y, rank_d).map(|_| ())
    }

    /// Run `f` with a certificate factor (and Lambda) in a scope.
    pub fn with_certificate<T>(
        &mut self,
        f: impl FnOnce(&mut Certificate<'_, '_>) -> Result<T, SolveError>,
    ) -> Result<T, SolveError> {
        let (d, n, edges, keep_a) = (self.d, self.n, self.edges, self.residual_copy);
        let t0 = self.clock.micros();
        let Phases {
            arena,
            cert,
            lambda,
            ..
        } = self;
        let out = in_scope!(arena, |s| {
            let here;
            let analysis = match *cert {
                CertificateAnalysis::Held(ref a) => a,
                CertificateAnalysis::Order(perm) => {
                    here = Analysis::new_ordered(
                        Kind::Certificate,
                        d,
                        n,
                        edges,
                        keep_a,
                        perm,
                        &mut s,
                    )?;
                    &here
                }
            };
            // Its success is the proof: no solves, so no 1 / D (max_rhs 0).
            let mut factor = analysis.factor_with(0, n, keep_a, &mut s)?;
            f(&mut Certificate {
                factor: &mut factor,
                data: CertificateData {
                    d,
                    n,
                    edges,
                    lambda,
                },
            })
        });
        self.verify_us += self.clock.micros().saturating_sub(t0);
        out
    }
}

impl Levels for Phases<'_, '_, '_> {
    type Error = SolveError;

    fn optimize(
        &mut self,
        y: &mut [f64],
        shape: Shape,
        opts: &RtrOptions,
        counters: &mut Counters,
    ) -> Result<RtrResult, SolveError> {
        let t0 = self.clock.micros();
        self.clock.event(SolveEvent::Level { rank: shape.r });
        let edges = self.edges();
        let Phases {
            arena,
            trans,
            rot,
            lambda,
            jacobi,
            kind,
            shift,
            clock,
            deadline_us,
            limits,
            ..
        } = self;
        let (d, n) = (shape.d, shape.n);
        let res = in_scope!(arena, |s| {
            let mut dm = data_matrices(trans, d, n, edges, shape.r, &mut s)?;
            let mut pre = precond_factor(*kind, rot, d, n, edges, *shift, shape.r, &mut s)?;
            let mut scratch = RtrScratch::with_lambda(shape.r, d, n, lambda, &mut s)?;
            let mut problem = SeSync {
                dm: &mut dm,
                precond: pre.as_mut(),
                kind: *kind,
                jacobi,
                clock: &mut **clock,
                deadline_us: *deadline_us,
            };
            Ok(rtr(
                &mut problem,
                y,
                shape,
                opts,
                *limits,
                counters,
                &mut scratch,
            )?)
        });
        self.optimize_us += self.clock.micros().saturating_sub(t0);
        res
    }

    fn verify(
        &mut self,
        _y: &[f64],
        shape: Shape,
        eta: f64,
        f: f64,
        counters: &mut Counters,
    ) -> Result<bool, SolveError> {
        self.clock.event(SolveEvent::Verification { rank: shape.r });
        let (d, n) = (shape.d, shape.n);
        // The shift the gap tolerance needs, with F(Y) for the cost (the rounding comes later; the
        // bound tests again if the rounded cost asks for less).
        let dn = (d * n) as f64;
        let aim = aimed_shift(&self.opts, f, f, dn).min(eta);
        let enough = enough_floor(self.opts.allowed_gap(f), f, f, dn, aim);
        let amplification = self.amplification;
        let tests = &mut counters.certificate_factorizations;
        let (proven, proof) = self.with_certificate(|c| {
            // The aimed shift first: proving it proves eta too (aim <= eta), and with its floor
            // the bound needs no second factorization at this point.
            let floor = Some((amplification, enough));
            *tests += 1;
            if let ShiftTest::Proven {
                eta,
                floor,
                floor_schur,
                rows,
            } = test_shift(c.factor, &c.data, aim, floor)?
            {
                return Ok((
                    true,
                    Some(Proof {
                        eta,
                        floor,
                        floor_schur,
                        rows,
                    }),
                ));
            }
            if aim >= eta {
                return Ok((false, None));
            }
            *tests += 1;
            let r = test_shift(c.factor, &c.data, eta, None)?;
            Ok((matches!(r, ShiftTest::Proven { .. }), None))
        })?;
        self.proof = proof;
        Ok(proven)
    }

    fn escape(
        &mut self,
        y: &mut [f64],
        shape: Shape,
        f0: f64,
        opts: &StairOptions,
        eig_budget: u64,
        counters: &mut Counters,
    ) -> Result<Escape, SolveError> {
        let t0 = self.clock.micros();
        let edges = self.edges();
        let Phases {
            arena,
            trans,
            rot,
            lambda,
            jacobi,
            kind,
            shift,
            clock,
            deadline_us,
            eig_block,
            ..
        } = self;
        let (r, d, n) = (shape.r, shape.d, shape.n);
        let out = in_scope!(arena, |s| {
            let mut dm = data_matrices(trans, d, n, edges, r + 1, &mut s)?;
            let mut pre = precond_factor(*kind, rot, d, n, edges, *shift, 1, &mut s)?;
            // The eigenvector outlives the eigen-solver's blocks, whose scope the two lifted
            // points then reuse.
            let v = s.f64s(d * n)?;
            let mut problem = SeSync {
                dm: &mut dm,
                precond: pre.as_mut(),
                kind: *kind,
                jacobi,
                clock: &mut **clock,
                deadline_us: *deadline_us,
            };
            let res = in_scope!(s, |e| {
                let mut eig = EigScratch::new(d, n, *eig_block, &mut e)?;
                // The verification proved S + eta I indefinite, so a Ritz value too small to escape
                // along is a smallest eigenpair LOBPCG missed: start once more from another block,
                // within the same budget and scratch.
                let stop = EigStop::escape(opts.eta, opts.eig_tol, opts.eig_stall);
                let mut run = |budget: u64, seed: u64, counters: &mut Counters| {
                    let e = &mut eig;
                    min_eigenpair(&mut problem, lambda, d, n, budget, stop, seed, counters, e)
                };
                let seed = opts.seed ^ r as u64;
                let mut res = run(eig_budget, seed, counters)?;
                let left = eig_budget.saturating_sub(res.iterations);
                if !usable_curvature(res.theta, opts.eta) && left > 0 {
                    let other = seed.wrapping_mul(0x5851_f42d_4c95_7f2d).wrapping_add(1);
                    res = run(left, other, counters)?;
                }
                v.copy_from_slice(eig.vector());
                Ok(res)
            })?;
            if !usable_curvature(res.theta, opts.eta) {
                return Ok(Escape::Failed {
                    theta: Some(res.theta),
                });
            }
            let up = Shape { r: r + 1, d, n }.len();
            let y2 = s.f64s(up)?;
            let dir = s.f64s(up)?;
            let lifted = escape_saddle(
                &mut problem,
                y,
                shape,
                f0,
                res.theta,
                v,
                opts.rtr.grad_tol,
                y2,
                dir,
                counters,
            )?;
            Ok(match lifted {
                Some(grad_norm) => Escape::Lifted {
                    theta: res.theta,
                    grad_norm,
                },
                None => Escape::Failed {
                    theta: Some(res.theta),
                },
            })
        });
        self.verify_us += self.clock.micros().saturating_sub(t0);
        out
    }

    fn candidate(
        &mut self,
        y: &[f64],
        shape: Shape,
        _counters: &mut Counters,
    ) -> Result<(), SolveError> {
        self.candidate_rank = self.round(y, shape)?.0;
        Ok(())
    }

    fn out_of_time(&mut self) -> bool {
        self.deadline_us != u64::MAX && self.clock.micros() >= self.deadline_us
    }
}

/// The preconditioner factor for `r` right-hand sides, filled and factored (Cholesky only).
#[allow(clippy::too_many_arguments)]
fn precond_factor<'b>(
    kind: Preconditioner,
    rot: &Option<Analysis<'b>>,
    d: usize,
    n: usize,
    edges: &[Edge],
    shift: f64,
    r: usize,
    arena: &mut Arena<'b>,
) -> Result<Option<Factor<'b>>, SolveError> {
    let (Preconditioner::RegularizedCholesky, Some(rot)) = (kind, rot) else {
        return Ok(None);
    };
    let mut f = rot.factor(r, n, arena)?;
    factor_preconditioner(d, n, edges, shift, &mut f)?;
    Ok(Some(f))
}
