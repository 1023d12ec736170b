//! Lower bounds that are true: the smallest shift eta for which lambda_min(S) >= -eta is proven, and
//! the bound F(Y) - (eta + floor) d n it gives (notes-certificate.md).

use super::{Options, SolveError};
use crate::certificate::{rigorous_shift_test, rounding_floor, test_shift, ShiftTest};
use crate::matrices::{CertificateData, Factor, RowFloors};

/// The certificate factor of a bound phase and the Lambda blocks it is assembled with.
pub(super) struct Certificate<'s, 'f> {
    pub factor: &'s mut Factor<'f>,
    /// The graph and Lambda the matrix is assembled from.
    pub data: CertificateData<'s>,
}

/// A proven bound and the shift behind it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Bound {
    pub lower_bound: f64,
    pub proven_eta: f64,
    pub floor: f64,
    pub rigorous_lower_bound: f64,
    /// The rigorous bound is within the allowed gap of the cost.
    pub rigorous_certified: bool,
    /// S + target I failed to factor (target: the shift the gap tolerance needs): the bound is
    /// limited by lambda_min(S) < -target at this point, not by the floor.
    pub shift_limited: bool,
    /// The shift the gap tolerance asks for was proven: polishing cannot prove a smaller one.
    pub at_target: bool,
    /// The target failed and the search between it and the proven shift was left to the polished
    /// point (see [`best_bound`]'s `defer`): `proven_eta` is the shift proven first, not the
    /// smallest provable here.
    pub deferred: bool,
}

impl Bound {
    /// No bound proven.
    pub(super) const NONE: Bound = Bound {
        lower_bound: f64::NEG_INFINITY,
        proven_eta: f64::INFINITY,
        floor: 0.0,
        rigorous_lower_bound: f64::NEG_INFINITY,
        rigorous_certified: false,
        shift_limited: false,
        at_target: false,
        deferred: false,
    };
}

/// A shift the staircase's verification proved at its final point, with the rounding floor of
/// that very factorization: the bound needs no second factorization at the same point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Proof {
    pub eta: f64,
    pub floor: f64,
    pub floor_schur: f64,
    pub rows: RowFloors,
}

/// The gap budget's room beside the rounding gap: eta d n + floor d n + (cost - F(Y)) <= allowed,
/// with 10% of it left for the rounding gap (at roundoff level when the relaxation is exact).
fn room(allowed: f64, sdp_value: f64, cost: f64) -> f64 {
    0.9 * allowed - (cost - sdp_value).max(0.0)
}

/// The shift the gap tolerance asks for, at most opts.eta: 80% of the room, so that a small a
/// priori floor fits beside it. When the rounding gap alone exceeds the budget (inexact
/// relaxation), the bound on p*_SDP is still sharpened to the gap tolerance relative to F(Y).
pub(super) fn aimed_shift(opts: &Options, sdp_value: f64, cost: f64, dn: f64) -> f64 {
    let room = room(opts.allowed_gap(cost), sdp_value, cost);
    let want = if room > 0.0 {
        0.8 * room
    } else {
        0.9 * opts.gap_tol * libm::fabs(sdp_value)
    };
    (want / dn).min(opts.eta).max(opts.eta * 1e-14)
}

/// The floor that needs no a posteriori residual: half of what the room leaves beside `eta`.
pub(super) fn enough_floor(allowed: f64, sdp_value: f64, cost: f64, dn: f64, eta: f64) -> f64 {
    0.5 * (room(allowed, sdp_value, cost) / dn - eta).max(0.0)
}

/// Shift tests on the certificate factor, remembering which shift the factor now holds.
struct ShiftSearch<'t> {
    /// Numeric factorizations done (the solve's counter).
    tests: &'t mut u64,
    /// The shift of the factorization now held by the certificate factor, if it succeeded.
    last: Option<f64>,
    /// Whether a shift test at the target failed.
    target_failed: bool,
    /// Whether the search below a failed target was skipped (`defer`).
    deferred: bool,
}

impl ShiftSearch<'_> {
    /// Whether lambda_min(S) >= -eta is proven (one numeric factorization).
    fn test(&mut self, eta: f64, cert: &mut Certificate<'_, '_>) -> Result<bool, SolveError> {
        *self.tests += 1;
        let r = test_shift(cert.factor, &cert.data, eta, None).map_err(SolveError::Sparse)?;
        let ok = matches!(r, ShiftTest::Proven { .. });
        self.last = ok.then_some(eta);
        Ok(ok)
    }

    /// The certificate held at opts.eta: shifts down to `target` (what the gap tolerance needs) are
    /// tried by log-bisection, each a numeric refactorization of the same symbolic analysis (not
    /// with `defer`: then only the target).
    fn smallest(
        &mut self,
        cert: &mut Certificate<'_, '_>,
        opts: &Options,
        target: f64,
        fresh: bool,
        proof: Option<(Proof, bool)>,
        defer: bool,
    ) -> Result<Option<f64>, SolveError> {
        let mut best = None;
        let mut hi = opts.eta;
        if let Some((p, fits)) = proof.filter(|_| fresh) {
            // The staircase proved p.eta here: enough when it is the shift now aimed at, or when
            // its bound fits the gap budget beside the rounded cost.
            if p.eta <= target || fits {
                return Ok(Some(p.eta));
            }
            hi = p.eta;
        }
        // The staircase proved eta at this very point unless polishing has moved it since.
        if fresh || self.test(hi, cert)? {
            best = Some(hi);
            if target < hi {
                if self.test(target, cert)? {
                    best = Some(target);
                } else if defer {
                    self.target_failed = true;
                    self.deferred = true;
                } else {
                    self.target_failed = true;
                    let mut lo = target; // failed
                    for _ in 0..6 {
                        let mid = libm::sqrt(lo * hi);
                        if self.test(mid, cert)? {
                            hi = mid;
                            best = Some(mid);
                        } else {
                            lo = mid;
                        }
                    }
                }
            }
        }
        Ok(best)
    }

    /// No certificate at opts.eta: larger shifts still give a true (loose) bound.
    fn loose(
        &mut self,
        cert: &mut Certificate<'_, '_>,
        opts: &Options,
        sdp_value: f64,
    ) -> Result<Option<f64>, SolveError> {
        let mut eta = opts.eta.max(1e-6) * 10.0;
        let scale = libm::fabs(sdp_value).max(1.0);
        for _ in 0..12 {
            if self.test(eta, cert)? {
                return Ok(Some(eta));
            }
            eta *= 10.0;
            if eta > 1e12 * scale {
                break;
            }
        }
        Ok(None)
    }
}

/// The smallest provable shift and its lower bound F(Y) - eta_proven d n (notes-certificate.md).
///
/// When the certificate at opts.eta held, shifts down to the one the gap tolerance needs are tried
/// (log-bisection, each a numeric refactorization of the same symbolic analysis). When it did not,
/// larger shifts are tried so that even an uncertified result carries a true (loose) bound.
/// `defer` (a point about to be polished): a failed target skips the bisection, and the bound is
/// the shift proven first ([`Bound::deferred`]); the polished point's search supersedes it.
#[allow(clippy::too_many_arguments)]
pub(super) fn best_bound(
    cert: &mut Certificate<'_, '_>,
    sdp_value: f64,
    cost: f64,
    opts: &Options,
    verified: bool,
    fresh: bool,
    allowed: f64,
    amplification: f64,
    proof: Option<Proof>,
    factorizations: &mut u64,
    rigorous_tests: &mut u64,
    defer: bool,
) -> Result<Bound, SolveError> {
    let (d, n) = (cert.data.d, cert.data.n);
    let dn = (d * n) as f64;
    let room = room(allowed, sdp_value, cost);
    let proof = proof.filter(|_| fresh && verified);
    let mut search = ShiftSearch {
        tests: factorizations,
        last: None,
        target_failed: false,
        deferred: false,
    };
    let target = aimed_shift(opts, sdp_value, cost, dn);
    let best = if verified {
        let fits = proof.map(|p| (p, (p.eta + p.floor) * dn <= room));
        search.smallest(cert, opts, target, fresh, fits, defer)?
    } else {
        search.loose(cert, opts, sdp_value)?
    };
    let Some(eta) = best else {
        return Ok(Bound::NONE);
    };
    // The floor of the explicit matrix is what the bound uses; the floor carried through the Schur
    // complement by norm bounds (floor_schur) is fully rigorous but far looser, reported apart.
    let (floor, floor_schur, rows) = match proof.filter(|p| p.eta == eta && search.last.is_none()) {
        // The staircase's own factorization at this shift and point gave its floor.
        Some(p) => (p.floor, p.floor_schur, p.rows),
        None => {
            // The floor belongs to the factorization at `eta`: refactor only if another one
            // came after (deterministic: it succeeds again).
            if search.last != Some(eta) && !search.test(eta, cert)? {
                return Ok(Bound::NONE);
            }
            // A floor below half of what the budget leaves beside eta needs no a posteriori
            // residual.
            let enough = enough_floor(allowed, sdp_value, cost, dn, eta);
            rounding_floor(cert.factor, &cert.data, eta, amplification, enough)
        }
    };
    let mut bound = (eta + floor, floor, floor_schur, eta, rows);
    // If the floor pushed the bound past the budget, try once more with the floor taken off the
    // shift (the floor hardly depends on the shift).
    let eta2 = room / dn - 1.1 * floor;
    if verified && bound.0 * dn > room && eta2 > 0.0 && eta2 < eta {
        *search.tests += 1;
        if let ShiftTest::Proven {
            eta,
            floor,
            floor_schur,
            rows,
        } = test_shift(cert.factor, &cert.data, eta2, Some((amplification, 0.0)))
            .map_err(SolveError::Sparse)?
        {
            if eta + floor < bound.0 {
                bound = (eta + floor, floor, floor_schur, eta, rows);
            }
        }
    }
    // From tr(Lambda), summed with its error bounded, not from F(Y): they are equal in exact
    // arithmetic, but the certificate proves the dual bound for the Lambda it was assembled
    // with, and F(Y) evaluated in floating point can be off by far more than the floor when the
    // data's magnitudes cancel (a fuzzed graph gave F(Y) = 4.7e17 above a cost of 72.8).
    let lower_bound = dual_value_below(&cert.data, bound.1 * dn, bound.3);
    // The rigorous bound by norms, and, once the bound closes the gap (the verification ends
    // there), by the factorization with the translational floor subtracted: the larger is kept.
    let mut rigorous = dual_value_below(&cert.data, bound.2 * dn, bound.3);
    if cost - lower_bound <= allowed && opts.rigorous_tries > 0 {
        if let Some((eta_r, rows)) = rigorous_shift(cert, opts, bound.3, bound.4, rigorous_tests)? {
            rigorous = rigorous.max(dual_value_below(&cert.data, rows.rot_sum, eta_r));
        }
    }
    // No true lower bound exceeds the cost of a feasible estimate. One that does shows that an
    // assumption of the floating-point argument failed on this input: for `lower_bound`, the
    // translation rows' floor taken without the Schur complement's amplification (see
    // `rounding_floor`); for both, magnitudes near the ends of the f64 range, as in fuzzed
    // graphs (bounds of 8e123 above a cost of 4e108). Such a bound is dropped: the rigorous one
    // replaces `lower_bound`, and -inf (no bound) replaces a rigorous one that fails the test.
    if rigorous > cost {
        rigorous = f64::NEG_INFINITY;
    }
    let lower_bound = if lower_bound > cost {
        rigorous
    } else {
        lower_bound
    };
    Ok(Bound {
        lower_bound,
        proven_eta: bound.0,
        floor: bound.1,
        rigorous_lower_bound: rigorous,
        rigorous_certified: verified && cost - rigorous <= allowed,
        shift_limited: search.target_failed,
        at_target: verified && bound.3 <= target,
        deferred: search.deferred,
    })
}

/// The rigorous shift test ([`rigorous_shift_test`]) at eta, then at 4 eta, 16 eta, ... (at most
/// `opts.rigorous_tries` tests), with eps twice the translation rows' largest floor. The floor is
/// first the bound's own (`base`, free); when that fails and `base` was the a priori bound, the
/// factorization at eta is redone once for its a posteriori floor (needs the copy of A: on large
/// 3D graphs this residual costs several factorizations, so it is not the first try), which is
/// usually far smaller, and the tests start again at eta. A test fails when the Schur complement
/// amplifies eps beyond the shift, which grows with the translations' extent.
fn rigorous_shift(
    cert: &mut Certificate<'_, '_>,
    opts: &Options,
    eta: f64,
    base: RowFloors,
    tests: &mut u64,
) -> Result<Option<(f64, RowFloors)>, SolveError> {
    let mut base = base;
    let mut eta_r = eta;
    let mut escalated = base.a_posteriori;
    let mut left = opts.rigorous_tries;
    while left > 0 {
        left -= 1;
        *tests += 1;
        // The test's residual a posteriori exactly when the base's was, so the floors compare.
        let enough = if base.a_posteriori {
            0.0
        } else {
            f64::INFINITY
        };
        let eps = 2.0 * base.trans_max;
        if let Some(rows) = rigorous_shift_test(cert.factor, &cert.data, eta_r, eps, enough)
            .map_err(SolveError::Sparse)?
        {
            return Ok(Some((eta_r, rows)));
        }
        if !escalated && left > 0 {
            escalated = true;
            left -= 1;
            *tests += 1;
            let plain =
                test_shift(cert.factor, &cert.data, eta, None).map_err(SolveError::Sparse)?;
            if !matches!(plain, ShiftTest::Proven { .. }) {
                return Ok(None);
            }
            let post = cert.factor.row_floors(&cert.data, eta, 0.0, 0.0);
            if post.a_posteriori {
                base = post;
                eta_r = eta;
                continue;
            }
        }
        eta_r *= 4.0;
    }
    Ok(None)
}

/// A number at most tr(Lambda) - (eta d n + floor) exactly, Lambda's f64 blocks as given: the
/// dual bound's value (tr(Lambda) equals F(Y) in exact arithmetic, but the certificate proves a
/// bound on the trace of the Lambda it was assembled with). The trace is summed in double-double
/// (error below (dn u)^2 sum |Lambda_ii|); the margin of 4u on the magnitudes covers the shift's
/// product and the three roundings after it.
fn dual_value_below(data: &CertificateData<'_>, floor: f64, eta: f64) -> f64 {
    let CertificateData { d, n, lambda, .. } = *data;
    let dn = (d * n) as f64;
    let (mut hi, mut lo, mut abs) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..n {
        for a in 0..d {
            let x = lambda
                .get(k * d * d + a * d + a)
                .copied()
                .unwrap_or(f64::NAN);
            let s = hi + x;
            let bv = s - hi;
            lo += (hi - (s - bv)) + (x - bv);
            hi = s;
            abs += libm::fabs(x);
        }
    }
    let u = f64::EPSILON * 0.5;
    let g = dn * u / (1.0 - dn * u);
    let shift = eta * dn + floor;
    let v = (hi - shift) + lo;
    let margin = 4.0 * u * (libm::fabs(hi) + shift + libm::fabs(lo)) + 2.0 * g * g * abs;
    let out = v - margin;
    if out.is_nan() {
        f64::NEG_INFINITY
    } else {
        out
    }
}
