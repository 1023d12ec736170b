//! The rounding floors a certificate factorization reports ([`RowFloors`]) and the arithmetic of
//! error bounds, where NaN (a bound that could not be computed) counts as infinite.

/// The rounding floors of one factorization of the certificate matrix, from its rows (see
/// [`Factor::row_floors`](super::Factor::row_floors)): rho_i bounds row i's absolute sum of the error between the exact
/// matrix and L D L^T.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowFloors {
    /// The largest rho_i over the translation rows.
    pub trans_max: f64,
    /// Sum of rho_i over the translation rows.
    pub trans_sum: f64,
    /// The largest rho_i over the rotation rows.
    pub rot_max: f64,
    /// Sum of rho_i over the rotation rows.
    pub rot_sum: f64,
    /// The factorization residual's part, summed over all rows.
    pub factorization: f64,
    /// The assembly error's part, summed over all rows.
    pub assembly: f64,
    /// Whether the residual's part is the computed residual (else the a priori bound).
    pub a_posteriori: bool,
}

/// Sum of non-negative bounds where NaN (a bound that could not be computed) is infinite.
pub(super) fn add_bound(sum: f64, x: f64) -> f64 {
    if x.is_nan() || sum.is_nan() {
        f64::INFINITY
    } else {
        sum + x
    }
}

pub(super) fn sum_finite(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |s, &x| add_bound(s, x))
}

/// The larger of two error bounds, where NaN (a bound that could not be computed) is infinite:
/// `f64::max` would drop it and let a floor vanish.
pub fn worse(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::INFINITY
    } else {
        a.max(b)
    }
}
