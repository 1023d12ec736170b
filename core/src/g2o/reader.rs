//! The streaming g2o reader: lines from an [`embedded_io::Read`] into a caller buffer, each
//! measurement into a [`GraphStorage`], with the SE-Sync weights of the information matrices.

use core::str::SplitAsciiWhitespace;

use embedded_io::Read;

use super::{IGNORED_TAGS, TAG_EDGE_SE2, TAG_EDGE_SE3, TAG_FIX, TAG_VERTEX_SE2, TAG_VERTEX_SE3};
use crate::error::{ParseError, ParseErrorKind, Weight};
use crate::graph::rotation::{planar_rotation, unit_quaternion};
use crate::graph::{GraphStorage, Pose};

/// How tolerant the reader is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ReadOptions {
    /// Skip lines with unknown tags (counted in [`ReadSummary::skipped`]) instead of failing.
    pub skip_unknown: bool,
}

/// How many lines raised one kind of warning, and the first of them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LineWarnings {
    /// Lines that raised it.
    pub count: usize,
    /// 1-based number of the first such line (0 while `count` is 0).
    pub first_line: usize,
}

impl LineWarnings {
    /// Count line `line`.
    pub fn record(&mut self, line: usize) {
        if self.count == 0 {
            self.first_line = line;
        }
        self.count += 1;
    }
}

/// What the reader saw, line by line; lets a host report what was ignored.
///
/// Warnings are inputs that were accepted although they carry something the model does not use:
/// [`ReadSummary::indefinite_coupling`] and [`ReadSummary::ignored_tags`] (see
/// [`ReadSummary::warnings`]). Lines skipped on request ([`ReadOptions::skip_unknown`]) are counted
/// in `skipped`, not as warnings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ReadSummary {
    /// Lines read (the last line number).
    pub lines: usize,
    /// `EDGE_*` lines stored.
    pub edges: usize,
    /// `VERTEX_*` lines stored.
    pub vertices: usize,
    /// Empty or whitespace-only lines.
    pub blank: usize,
    /// Lines whose first non-blank byte is `#`.
    pub comments: usize,
    /// Lines with an unknown tag, skipped because [`ReadOptions::skip_unknown`] was set.
    pub skipped: usize,
    /// Edges accepted although their whole information matrix is not positive definite: the
    /// blocks the model uses (see [`edge_information_2d`], [`edge_information_3d`]) are, and the
    /// rotation-translation coupling, which SE-Sync does not use, makes the whole matrix indefinite.
    pub indefinite_coupling: LineWarnings,
    /// Lines with a standard g2o tag that does not change the model ([`IGNORED_TAGS`], e.g. `FIX`),
    /// skipped whatever [`ReadOptions::skip_unknown`] says.
    pub ignored_tags: LineWarnings,
}

impl ReadSummary {
    /// All warnings: edges with indefinite coupling plus ignored standard tags.
    pub fn warnings(&self) -> usize {
        self.indefinite_coupling.count + self.ignored_tags.count
    }

    /// The first line that raised a warning (0: none).
    pub fn first_warning_line(&self) -> usize {
        match (
            self.indefinite_coupling.first_line,
            self.ignored_tags.first_line,
        ) {
            (0, b) => b,
            (a, 0) => a,
            (a, b) => a.min(b),
        }
    }
}

/// Read a whole g2o stream into `storage`, using `buf` as the only line buffer.
///
/// A line (the bytes before its `\n`, a trailing `\r` included) may be at most `buf.len()` bytes;
/// a longer one is [`ParseErrorKind::LineTooLong`]. Call [`GraphStorage::finish`] afterwards.
pub fn read_g2o<R: Read>(
    mut reader: R,
    buf: &mut [u8],
    storage: &mut GraphStorage<'_>,
    opts: &ReadOptions,
) -> Result<ReadSummary, ParseError> {
    let cap = buf.len();
    let mut summary = ReadSummary::default();
    // Invariant: start <= scanned <= end <= cap; buf[start..scanned] holds no '\n'.
    let mut start = 0usize;
    let mut scanned = 0usize;
    let mut end = 0usize;
    let mut eof = false;
    loop {
        let window = buf.get(scanned..end).unwrap_or(&[]);
        if let Some(off) = window.iter().position(|&b| b == b'\n') {
            let stop = scanned + off;
            let line = buf.get(start..stop).unwrap_or(&[]);
            feed(line, storage, opts, &mut summary)?;
            start = stop + 1;
            scanned = start;
            continue;
        }
        scanned = end;
        if eof {
            if start < end {
                let line = buf.get(start..end).unwrap_or(&[]);
                feed(line, storage, opts, &mut summary)?;
            }
            return Ok(summary);
        }
        if start > 0 {
            buf.copy_within(start..end, 0);
            end -= start;
            scanned = end;
            start = 0;
        }
        let next_line = summary.lines + 1;
        if end == cap {
            // Full buffer and no newline yet: the line fits only if the next byte ends it.
            let mut one = [0u8; 1];
            match reader.read(&mut one) {
                Ok(0) => eof = true,
                Ok(_) if one[0] == b'\n' => {
                    let line = buf.get(..end).unwrap_or(&[]);
                    feed(line, storage, opts, &mut summary)?;
                    start = 0;
                    scanned = 0;
                    end = 0;
                }
                Ok(_) => {
                    return Err(ParseError {
                        line: next_line,
                        kind: ParseErrorKind::LineTooLong { capacity: cap },
                    })
                }
                Err(_) => {
                    return Err(ParseError {
                        line: next_line,
                        kind: ParseErrorKind::Io,
                    })
                }
            }
            continue;
        }
        let free = buf.get_mut(end..).unwrap_or(&mut []);
        let room = free.len();
        match reader.read(free) {
            Ok(0) => eof = true,
            // A reader that claims more than it was given is clamped rather than trusted.
            Ok(n) => end += n.min(room),
            Err(_) => {
                return Err(ParseError {
                    line: next_line,
                    kind: ParseErrorKind::Io,
                })
            }
        }
    }
}

/// Count one line and parse it, attaching its line number to any error.
fn feed(
    line: &[u8],
    storage: &mut GraphStorage<'_>,
    opts: &ReadOptions,
    summary: &mut ReadSummary,
) -> Result<(), ParseError> {
    parse_line(line, storage, opts, summary).map_err(|kind| ParseError {
        line: summary.lines,
        kind,
    })
}

/// Parse one line (without its `\n`) into `storage`; for sources that already deliver lines.
///
/// Increments `summary.lines` first, so after an error `summary.lines` is the failing line number.
pub fn parse_line(
    line: &[u8],
    storage: &mut GraphStorage<'_>,
    opts: &ReadOptions,
    summary: &mut ReadSummary,
) -> Result<(), ParseErrorKind> {
    summary.lines += 1;
    let trimmed = line.trim_ascii();
    if trimmed.is_empty() {
        summary.blank += 1;
        return Ok(());
    }
    if trimmed.first() == Some(&b'#') {
        summary.comments += 1;
        return Ok(());
    }
    let text = core::str::from_utf8(trimmed).map_err(|_| ParseErrorKind::InvalidText)?;
    let mut tokens = text.split_ascii_whitespace();
    let tag = tokens.next().unwrap_or("");
    let (line_d, is_edge) = match tag {
        TAG_EDGE_SE2 => (2u8, true),
        TAG_EDGE_SE3 => (3, true),
        TAG_VERTEX_SE2 => (2, false),
        TAG_VERTEX_SE3 => (3, false),
        TAG_FIX => {
            fix(&mut tokens)?;
            summary.ignored_tags.record(summary.lines);
            return Ok(());
        }
        _ if IGNORED_TAGS.contains(&tag) => {
            summary.ignored_tags.record(summary.lines);
            return Ok(());
        }
        _ if opts.skip_unknown => {
            summary.skipped += 1;
            return Ok(());
        }
        _ => return Err(ParseErrorKind::UnknownTag),
    };
    let file_d = storage.dimension();
    if file_d != 0 && file_d != line_d {
        return Err(ParseErrorKind::MixedDimension { file_d, line_d });
    }
    let coupling = match (line_d, is_edge) {
        (2, true) => edge_2d(&mut tokens, storage)?,
        (3, true) => edge_3d(&mut tokens, storage)?,
        (2, false) => vertex_2d(&mut tokens, storage)?,
        _ => vertex_3d(&mut tokens, storage)?,
    };
    if coupling {
        summary.indefinite_coupling.record(summary.lines);
    }
    if is_edge {
        summary.edges += 1;
    } else {
        summary.vertices += 1;
    }
    Ok(())
}

/// `FIX id [id ...]`: the gauge is free in SE-Sync, so the ids are only checked to be ids.
fn fix(tokens: &mut SplitAsciiWhitespace<'_>) -> Result<(), ParseErrorKind> {
    let mut k = 0;
    for s in tokens {
        id(s, k)?;
        k += 1;
    }
    if k == 0 {
        return Err(ParseErrorKind::MissingField { index: 1 });
    }
    Ok(())
}

/// Exactly `N` fields after the tag, so later code indexes a fixed array.
fn fields<'a, const N: usize>(
    tokens: &mut SplitAsciiWhitespace<'a>,
) -> Result<[&'a str; N], ParseErrorKind> {
    let mut out = [""; N];
    for (k, slot) in out.iter_mut().enumerate() {
        *slot = tokens.next().ok_or(ParseErrorKind::MissingField {
            index: field_index(k),
        })?;
    }
    if tokens.next().is_some() {
        return Err(ParseErrorKind::ExtraField {
            index: field_index(N),
        });
    }
    Ok(out)
}

/// Line field index of array slot `k` (the tag is field 0), saturating for the error type.
fn field_index(k: usize) -> u8 {
    u8::try_from(k + 1).unwrap_or(u8::MAX)
}

/// A vertex id: a non-negative integer.
fn id(s: &str, k: usize) -> Result<u64, ParseErrorKind> {
    s.parse::<u64>().map_err(|_| ParseErrorKind::BadNumber {
        index: field_index(k),
    })
}

/// A finite real number.
fn num(s: &str, k: usize) -> Result<f64, ParseErrorKind> {
    let x = s.parse::<f64>().map_err(|_| ParseErrorKind::BadNumber {
        index: field_index(k),
    })?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ParseErrorKind::NonFinite {
            index: field_index(k),
        })
    }
}

/// Parse slots `first..first + M` of `f` as finite numbers.
fn nums<const N: usize, const M: usize>(
    f: &[&str; N],
    first: usize,
) -> Result<[f64; M], ParseErrorKind> {
    let mut out = [0.0; M];
    for (k, slot) in out.iter_mut().enumerate() {
        let s = f.get(first + k).copied().unwrap_or("");
        *slot = num(s, first + k)?;
    }
    Ok(out)
}

/// `EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33`; `Ok(true)` when the coupling is indefinite.
fn edge_2d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<bool, ParseErrorKind> {
    let f = fields::<11>(tokens)?;
    let a = id(f[0], 0)?;
    let b = id(f[1], 1)?;
    if a == b {
        return Err(ParseErrorKind::SelfLoop { vertex: a });
    }
    let v: [f64; 9] = nums(&f, 2)?;
    let info = [v[3], v[4], v[5], v[6], v[7], v[8]];
    let w = edge_information_2d(&info)?;
    storage
        .push_edge(
            2,
            a,
            b,
            planar_rotation(v[2]),
            [v[0], v[1], 0.0],
            w.kappa,
            w.tau,
        )
        .map_err(ParseErrorKind::Graph)?;
    Ok(w.indefinite_coupling)
}

/// `EDGE_SE3:QUAT i j tx ty tz qx qy qz qw` + 21 information entries; `Ok(true)` when the
/// coupling is indefinite.
fn edge_3d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<bool, ParseErrorKind> {
    let f = fields::<30>(tokens)?;
    let a = id(f[0], 0)?;
    let b = id(f[1], 1)?;
    if a == b {
        return Err(ParseErrorKind::SelfLoop { vertex: a });
    }
    let t: [f64; 3] = nums(&f, 2)?;
    let q: [f64; 4] = nums(&f, 5)?;
    let info: [f64; 21] = nums(&f, 9)?;
    let q = unit_quaternion(q).ok_or(ParseErrorKind::BadQuaternion)?;
    let w = edge_information_3d(&info)?;
    storage
        .push_edge(3, a, b, q, t, w.kappa, w.tau)
        .map_err(ParseErrorKind::Graph)?;
    Ok(w.indefinite_coupling)
}

/// `VERTEX_SE2 id x y theta`.
fn vertex_2d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<bool, ParseErrorKind> {
    let f = fields::<4>(tokens)?;
    let v = id(f[0], 0)?;
    let p: [f64; 3] = nums(&f, 1)?;
    let pose = Pose {
        q: planar_rotation(p[2]),
        t: [p[0], p[1], 0.0],
    };
    storage
        .set_pose(2, v, pose)
        .map_err(ParseErrorKind::Graph)?;
    Ok(false)
}

/// `VERTEX_SE3:QUAT id x y z qx qy qz qw`.
fn vertex_3d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<bool, ParseErrorKind> {
    let f = fields::<8>(tokens)?;
    let v = id(f[0], 0)?;
    let t: [f64; 3] = nums(&f, 1)?;
    let q: [f64; 4] = nums(&f, 4)?;
    let q = unit_quaternion(q).ok_or(ParseErrorKind::BadQuaternion)?;
    storage
        .set_pose(3, v, Pose { q, t })
        .map_err(ParseErrorKind::Graph)?;
    Ok(false)
}

/// Lower Cholesky factor of a symmetric matrix, `None` unless every pivot is positive and finite.
#[allow(clippy::needless_range_loop)] // All indices are below the const N.
fn cholesky<const N: usize>(a: &[[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let s = libm::sqrt(d);
        l[j][j] = s;
        for i in j + 1..N {
            let mut x = a[i][j];
            for k in 0..j {
                x -= l[i][k] * l[j][k];
            }
            l[i][j] = x / s;
        }
    }
    Some(l)
}

/// tr(A^-1) = ||L^-1||_F^2 from the Cholesky factor, by forward substitution (stable for SPD A).
#[allow(clippy::needless_range_loop)] // All indices are below the const N.
fn trace_inverse<const N: usize>(l: &[[f64; N]; N]) -> f64 {
    let mut sum = 0.0;
    for c in 0..N {
        // Solve L y = e_c; y[i] = 0 for i < c.
        let mut y = [0.0; N];
        for i in c..N {
            let mut x = if i == c { 1.0 } else { 0.0 };
            for k in c..i {
                x -= l[i][k] * y[k];
            }
            y[i] = x / l[i][i];
            sum += y[i] * y[i];
        }
    }
    sum
}

/// Symmetric N x N matrix from the upper triangle of a larger one, rows/cols `off..off + N`.
#[allow(clippy::needless_range_loop)] // All indices are below the const N.
fn block<const M: usize, const N: usize>(full: &[[f64; M]; M], off: usize) -> [[f64; N]; N] {
    let mut b = [[0.0; N]; N];
    for r in 0..N {
        for c in 0..N {
            b[r][c] = full
                .get(off + r)
                .and_then(|row| row.get(off + c))
                .copied()
                .unwrap_or(0.0);
        }
    }
    b
}

/// Check a derived weight is positive and finite.
fn weight(value: f64, weight: Weight) -> Result<f64, ParseErrorKind> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(ParseErrorKind::BadWeight { weight })
    }
}

/// The SE-Sync weights of one edge and what the reader noticed about the unused entries.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct EdgeInformation {
    /// Rotational concentration kappa (from the rotational block).
    pub kappa: f64,
    /// Translational precision tau (from the translational block).
    pub tau: f64,
    /// The used blocks are positive definite but the whole matrix is not: the rotation-translation
    /// coupling, which SE-Sync ignores, makes it indefinite (or singular).
    pub indefinite_coupling: bool,
}

/// Weights of a 2D edge from `I11 I12 I13 I22 I23 I33`: kappa = I33, tau = 2 / tr(inv T) with
/// T = [[I11, I12], [I12, I22]].
///
/// Only what the model uses is validated: T must be positive definite and I33 positive
/// ([`ParseErrorKind::InformationNotPositiveDefinite`] otherwise), and both weights positive and
/// finite ([`ParseErrorKind::BadWeight`]). The coupling I13, I23 is not used; when it makes the
/// whole 3x3 matrix indefinite the edge is still accepted, with `indefinite_coupling` set.
pub fn edge_information_2d(info: &[f64; 6]) -> Result<EdgeInformation, ParseErrorKind> {
    let [i11, i12, i13, i22, i23, i33] = *info;
    if info.iter().any(|x| !x.is_finite()) {
        return Err(ParseErrorKind::InformationNotPositiveDefinite);
    }
    let full = [[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]];
    let lt =
        cholesky::<2>(&block(&full, 0)).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    if i33 <= 0.0 {
        return Err(ParseErrorKind::InformationNotPositiveDefinite);
    }
    let kappa = weight(i33, Weight::Kappa)?;
    let tau = weight(2.0 / trace_inverse(&lt), Weight::Tau)?;
    Ok(EdgeInformation {
        kappa,
        tau,
        indefinite_coupling: cholesky(&full).is_none(),
    })
}

/// (kappa, tau) of [`edge_information_2d`].
pub fn edge_weights_2d(info: &[f64; 6]) -> Result<(f64, f64), ParseErrorKind> {
    edge_information_2d(info).map(|w| (w.kappa, w.tau))
}

/// Weights of a 3D edge from the 21-entry upper triangle of the 6x6 information (translation
/// first): kappa = 3 / (2 tr(inv R)), tau = 3 / tr(inv T), with T the translational and R the
/// rotational 3x3 diagonal block.
///
/// Only what the model uses is validated: T and R must be positive definite
/// ([`ParseErrorKind::InformationNotPositiveDefinite`] otherwise) and both weights positive and
/// finite ([`ParseErrorKind::BadWeight`]). The off-diagonal 3x3 coupling block is not used; when it
/// makes the whole 6x6 matrix indefinite the edge is still accepted, with `indefinite_coupling` set.
#[allow(clippy::needless_range_loop)] // r, c < 6.
pub fn edge_information_3d(info: &[f64; 21]) -> Result<EdgeInformation, ParseErrorKind> {
    if info.iter().any(|x| !x.is_finite()) {
        return Err(ParseErrorKind::InformationNotPositiveDefinite);
    }
    let mut full = [[0.0; 6]; 6];
    let mut entries = info.iter();
    for r in 0..6 {
        for c in r..6 {
            let x = entries.next().copied().unwrap_or(0.0);
            full[r][c] = x;
            full[c][r] = x;
        }
    }
    let lt =
        cholesky::<3>(&block(&full, 0)).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let lr =
        cholesky::<3>(&block(&full, 3)).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let kappa = weight(3.0 / (2.0 * trace_inverse(&lr)), Weight::Kappa)?;
    let tau = weight(3.0 / trace_inverse(&lt), Weight::Tau)?;
    Ok(EdgeInformation {
        kappa,
        tau,
        indefinite_coupling: cholesky(&full).is_none(),
    })
}

/// (kappa, tau) of [`edge_information_3d`].
pub fn edge_weights_3d(info: &[f64; 21]) -> Result<(f64, f64), ParseErrorKind> {
    edge_information_3d(info).map(|w| (w.kappa, w.tau))
}
