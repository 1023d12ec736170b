//! Dispatch on sizes known at compile time: the staircase's ranks (2 to 10), single vectors (1)
//! and d (2, 3).
//!
//! A kernel written for `const` widths turns each row or block update into straight-line code; the
//! same operations run in the same order as in its general form, so results are bit-identical.
//! Sizes outside the table give `None`, and the caller runs the general loop.

/// `Some($f::<W>(args))` for W in 1..=10, `None` otherwise.
macro_rules! with_width {
    ($w:expr, $f:ident, $($a:expr),*) => {
        match $w {
            1 => Some($f::<1>($($a),*)),
            2 => Some($f::<2>($($a),*)),
            3 => Some($f::<3>($($a),*)),
            4 => Some($f::<4>($($a),*)),
            5 => Some($f::<5>($($a),*)),
            6 => Some($f::<6>($($a),*)),
            7 => Some($f::<7>($($a),*)),
            8 => Some($f::<8>($($a),*)),
            9 => Some($f::<9>($($a),*)),
            10 => Some($f::<10>($($a),*)),
            _ => None,
        }
    };
}

/// `Some($f::<D, R>(args))` for d in {2, 3} and r in 2..=10, `None` otherwise.
macro_rules! with_dim_rank {
    ($d:expr, $r:expr, $f:ident, $($a:expr),*) => {
        match $d {
            2 => with_dim_rank!(@rank 2, $r, $f, $($a),*),
            3 => with_dim_rank!(@rank 3, $r, $f, $($a),*),
            _ => None,
        }
    };
    (@rank $d:literal, $r:expr, $f:ident, $($a:expr),*) => {
        match $r {
            2 => Some($f::<$d, 2>($($a),*)),
            3 => Some($f::<$d, 3>($($a),*)),
            4 => Some($f::<$d, 4>($($a),*)),
            5 => Some($f::<$d, 5>($($a),*)),
            6 => Some($f::<$d, 6>($($a),*)),
            7 => Some($f::<$d, 7>($($a),*)),
            8 => Some($f::<$d, 8>($($a),*)),
            9 => Some($f::<$d, 9>($($a),*)),
            10 => Some($f::<$d, 10>($($a),*)),
            _ => None,
        }
    };
}

/// [`with_dim_rank!`] with rank 1 too: the products the saddle escape's eigen-solver and the
/// preconditioner's power iteration take on single vectors.
macro_rules! with_dim_rank_or_vector {
    ($d:expr, $r:expr, $f:ident, $($a:expr),*) => {
        match ($d, $r) {
            (2, 1) => Some($f::<2, 1>($($a),*)),
            (3, 1) => Some($f::<3, 1>($($a),*)),
            _ => with_dim_rank!($d, $r, $f, $($a),*),
        }
    };
}
