//! Streaming g2o reader and writer: no allocation, no panics, one fixed line buffer.
//!
//! The reader pulls bytes from any [`embedded_io::Read`], splits them into lines inside a caller
//! buffer and feeds each measurement into a [`GraphStorage`] (edges with `push_edge`, `VERTEX_*`
//! initial guesses with `set_pose`); the caller then calls [`GraphStorage::finish`]. Weights follow
//! the SE-Sync convention (see [`edge_weights_2d`] and [`edge_weights_3d`]).
//!
//! Field indices in errors count the tag as field 0, so in `EDGE_SE2 i j ...` the id `i` is field 1.

use core::fmt::{self, Write as _};
use core::str::SplitAsciiWhitespace;

use embedded_io::{Error as _, Read, Write};

use crate::error::{ParseError, ParseErrorKind, Weight};
use crate::graph::{Edge, Graph, GraphStorage, Pose};

/// The I/O traits the reader and writer use, re-exported so callers implement the same version.
pub use embedded_io;

/// Line buffer size that fits every line of the public benchmark files (longest is 313 bytes).
pub const DEFAULT_LINE_CAPACITY: usize = 512;

/// Tag of a planar relative-pose measurement.
pub const TAG_EDGE_SE2: &str = "EDGE_SE2";
/// Tag of a 3D relative-pose measurement with a quaternion.
pub const TAG_EDGE_SE3: &str = "EDGE_SE3:QUAT";
/// Tag of a planar initial guess.
pub const TAG_VERTEX_SE2: &str = "VERTEX_SE2";
/// Tag of a 3D initial guess with a quaternion.
pub const TAG_VERTEX_SE3: &str = "VERTEX_SE3:QUAT";

/// How tolerant the reader is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ReadOptions {
    /// Skip lines with unknown tags (counted in [`ReadSummary::skipped`]) instead of failing.
    pub skip_unknown: bool,
}

/// What the reader saw, line by line; lets a host report what was ignored.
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
    match (line_d, is_edge) {
        (2, true) => edge_2d(&mut tokens, storage)?,
        (3, true) => edge_3d(&mut tokens, storage)?,
        (2, false) => vertex_2d(&mut tokens, storage)?,
        _ => vertex_3d(&mut tokens, storage)?,
    }
    if is_edge {
        summary.edges += 1;
    } else {
        summary.vertices += 1;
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

/// `EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33`.
fn edge_2d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<(), ParseErrorKind> {
    let f = fields::<11>(tokens)?;
    let a = id(f[0], 0)?;
    let b = id(f[1], 1)?;
    if a == b {
        return Err(ParseErrorKind::SelfLoop { vertex: a });
    }
    let v: [f64; 9] = nums(&f, 2)?;
    let info = [v[3], v[4], v[5], v[6], v[7], v[8]];
    let (kappa, tau) = edge_weights_2d(&info)?;
    storage
        .push_edge(2, a, b, rotation_2d(v[2]), [v[0], v[1], 0.0], kappa, tau)
        .map_err(ParseErrorKind::Graph)
}

/// `EDGE_SE3:QUAT i j tx ty tz qx qy qz qw` + 21 information entries.
fn edge_3d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<(), ParseErrorKind> {
    let f = fields::<30>(tokens)?;
    let a = id(f[0], 0)?;
    let b = id(f[1], 1)?;
    if a == b {
        return Err(ParseErrorKind::SelfLoop { vertex: a });
    }
    let t: [f64; 3] = nums(&f, 2)?;
    let q: [f64; 4] = nums(&f, 5)?;
    let info: [f64; 21] = nums(&f, 9)?;
    let r = quaternion_to_rotation(q).ok_or(ParseErrorKind::BadQuaternion)?;
    let (kappa, tau) = edge_weights_3d(&info)?;
    storage
        .push_edge(3, a, b, r, t, kappa, tau)
        .map_err(ParseErrorKind::Graph)
}

/// `VERTEX_SE2 id x y theta`.
fn vertex_2d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<(), ParseErrorKind> {
    let f = fields::<4>(tokens)?;
    let v = id(f[0], 0)?;
    let p: [f64; 3] = nums(&f, 1)?;
    let pose = Pose {
        r: rotation_2d(p[2]),
        t: [p[0], p[1], 0.0],
    };
    storage.set_pose(2, v, pose).map_err(ParseErrorKind::Graph)
}

/// `VERTEX_SE3:QUAT id x y z qx qy qz qw`.
fn vertex_3d(
    tokens: &mut SplitAsciiWhitespace<'_>,
    storage: &mut GraphStorage<'_>,
) -> Result<(), ParseErrorKind> {
    let f = fields::<8>(tokens)?;
    let v = id(f[0], 0)?;
    let t: [f64; 3] = nums(&f, 1)?;
    let q: [f64; 4] = nums(&f, 4)?;
    let r = quaternion_to_rotation(q).ok_or(ParseErrorKind::BadQuaternion)?;
    storage
        .set_pose(3, v, Pose { r, t })
        .map_err(ParseErrorKind::Graph)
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

/// (kappa, tau) from `I11 I12 I13 I22 I23 I33`: kappa = I33, tau = 2 / tr(inv [[I11,I12],[I12,I22]]).
///
/// The whole 3x3 information matrix must be positive definite first.
pub fn edge_weights_2d(info: &[f64; 6]) -> Result<(f64, f64), ParseErrorKind> {
    let [i11, i12, i13, i22, i23, i33] = *info;
    let full = [[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]];
    cholesky(&full).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let lt =
        cholesky::<2>(&block(&full, 0)).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let kappa = weight(i33, Weight::Kappa)?;
    let tau = weight(2.0 / trace_inverse(&lt), Weight::Tau)?;
    Ok((kappa, tau))
}

/// (kappa, tau) from the 21-entry upper triangle of the 6x6 information (translation first):
/// kappa = 3 / (2 tr(inv rotational block)), tau = 3 / tr(inv translational block).
///
/// The whole 6x6 information matrix must be positive definite first.
#[allow(clippy::needless_range_loop)] // r, c < 6.
pub fn edge_weights_3d(info: &[f64; 21]) -> Result<(f64, f64), ParseErrorKind> {
    let mut full = [[0.0; 6]; 6];
    let mut entries = info.iter();
    for r in 0..6 {
        for c in r..6 {
            let x = entries.next().copied().unwrap_or(0.0);
            full[r][c] = x;
            full[c][r] = x;
        }
    }
    cholesky(&full).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let lt =
        cholesky::<3>(&block(&full, 0)).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let lr =
        cholesky::<3>(&block(&full, 3)).ok_or(ParseErrorKind::InformationNotPositiveDefinite)?;
    let kappa = weight(3.0 / (2.0 * trace_inverse(&lr)), Weight::Kappa)?;
    let tau = weight(3.0 / trace_inverse(&lt), Weight::Tau)?;
    Ok((kappa, tau))
}

/// R(theta) = [[c, -s], [s, c]], column-major with leading dimension 2.
pub fn rotation_2d(theta: f64) -> [f64; 9] {
    let (s, c) = (libm::sin(theta), libm::cos(theta));
    [c, s, -s, c, 0.0, 0.0, 0.0, 0.0, 0.0]
}

/// Rotation (column-major 3x3) of the quaternion (qx, qy, qz, qw) after normalising it;
/// `None` for a zero or non-finite quaternion.
pub fn quaternion_to_rotation(q: [f64; 4]) -> Option<[f64; 9]> {
    // Scale by the largest component first so huge or tiny quaternions neither overflow nor vanish.
    let big = q.iter().fold(0.0f64, |m, x| m.max(libm::fabs(*x)));
    if !(big > 0.0 && big.is_finite()) || q.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let [x, y, z, w] = q.map(|c| c / big);
    let norm = libm::sqrt(x * x + y * y + z * z + w * w);
    let (x, y, z, w) = (x / norm, y / norm, z / norm, w / norm);
    let r00 = 1.0 - 2.0 * (y * y + z * z);
    let r11 = 1.0 - 2.0 * (x * x + z * z);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    let r01 = 2.0 * (x * y - z * w);
    let r10 = 2.0 * (x * y + z * w);
    let r02 = 2.0 * (x * z + y * w);
    let r20 = 2.0 * (x * z - y * w);
    let r12 = 2.0 * (y * z - x * w);
    let r21 = 2.0 * (y * z + x * w);
    Some([r00, r10, r20, r01, r11, r21, r02, r12, r22])
}

/// Unit quaternion (qx, qy, qz, qw), qw >= 0, of a column-major 3x3 rotation (Shepperd's method:
/// divide by the largest of the four candidates, so it is accurate for every rotation).
pub fn rotation_to_quaternion(r: &[f64; 9]) -> [f64; 4] {
    let at = |row: usize, col: usize| r.get(col * 3 + row).copied().unwrap_or(0.0);
    let (r00, r11, r22) = (at(0, 0), at(1, 1), at(2, 2));
    let trace = r00 + r11 + r22;
    let q = if trace >= r00 && trace >= r11 && trace >= r22 {
        let w = 0.5 * libm::sqrt(1.0 + trace);
        let f = 0.25 / w;
        [
            (at(2, 1) - at(1, 2)) * f,
            (at(0, 2) - at(2, 0)) * f,
            (at(1, 0) - at(0, 1)) * f,
            w,
        ]
    } else if r00 >= r11 && r00 >= r22 {
        let x = 0.5 * libm::sqrt(1.0 + r00 - r11 - r22);
        let f = 0.25 / x;
        [
            x,
            (at(0, 1) + at(1, 0)) * f,
            (at(0, 2) + at(2, 0)) * f,
            (at(2, 1) - at(1, 2)) * f,
        ]
    } else if r11 >= r22 {
        let y = 0.5 * libm::sqrt(1.0 - r00 + r11 - r22);
        let f = 0.25 / y;
        [
            (at(0, 1) + at(1, 0)) * f,
            y,
            (at(1, 2) + at(2, 1)) * f,
            (at(0, 2) - at(2, 0)) * f,
        ]
    } else {
        let z = 0.5 * libm::sqrt(1.0 - r00 - r11 + r22);
        let f = 0.25 / z;
        [
            (at(0, 2) + at(2, 0)) * f,
            (at(1, 2) + at(2, 1)) * f,
            z,
            (at(1, 0) - at(0, 1)) * f,
        ]
    };
    let norm = libm::sqrt(q.iter().map(|c| c * c).sum::<f64>());
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    if norm > 0.0 && norm.is_finite() {
        q.map(|c| sign * c / norm)
    } else {
        // Only reachable for non-finite input; NaN components make that visible in the output.
        q
    }
}

/// Why writing failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WriteError {
    /// The byte sink failed (its error kind).
    Io(embedded_io::ErrorKind),
    /// The byte sink accepted zero bytes of a non-empty write.
    WriteZero,
    /// A line did not fit the writer's fixed line buffer (cannot happen for finite numbers).
    Format,
    /// Dimension other than 2 or 3.
    Dimension { found: usize },
    /// A pose slice whose length is not the graph's vertex count.
    PoseCount { expected: usize, found: usize },
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WriteError::Io(kind) => write!(f, "write failed: {kind:?}"),
            WriteError::WriteZero => f.write_str("write failed: sink accepted no bytes"),
            WriteError::Format => f.write_str("line too long for the writer's buffer"),
            WriteError::Dimension { found } => write!(f, "dimension {found} is not 2 or 3"),
            WriteError::PoseCount { expected, found } => {
                write!(f, "{found} poses given for {expected} vertices")
            }
        }
    }
}

/// Bytes of the writer's line buffer: 31 fields of at most 25 bytes each, with room to spare.
const OUT_LINE: usize = 1024;

/// One output line assembled in a fixed buffer, so each line is a single `write_all`.
struct OutLine {
    buf: [u8; OUT_LINE],
    len: usize,
}

impl OutLine {
    /// An empty line.
    fn new() -> Self {
        OutLine {
            buf: [0; OUT_LINE],
            len: 0,
        }
    }

    /// Append ` x`, shortest round-trip form; exponent form outside [1e-5, 1e16) to stay short.
    fn num(&mut self, x: f64) -> fmt::Result {
        let a = libm::fabs(x);
        if x == 0.0 || (1e-5..1e16).contains(&a) {
            write!(self, " {x}")
        } else {
            write!(self, " {x:e}")
        }
    }

    /// Append ` x` for each number.
    fn nums(&mut self, xs: &[f64]) -> fmt::Result {
        xs.iter().try_for_each(|&x| self.num(x))
    }

    /// Terminate the line and send it.
    fn send<W: Write>(&mut self, w: &mut W) -> Result<(), WriteError> {
        self.write_str("\n").map_err(|_| WriteError::Format)?;
        write_all(w, self.buf.get(..self.len).unwrap_or(&[]))
    }
}

impl fmt::Write for OutLine {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let b = s.as_bytes();
        let end = self.len.checked_add(b.len()).ok_or(fmt::Error)?;
        let dst = self.buf.get_mut(self.len..end).ok_or(fmt::Error)?;
        dst.copy_from_slice(b);
        self.len = end;
        Ok(())
    }
}

/// `write_all` that reports a zero-length write as an error instead of panicking.
fn write_all<W: Write>(w: &mut W, mut bytes: &[u8]) -> Result<(), WriteError> {
    while !bytes.is_empty() {
        match w.write(bytes) {
            Ok(0) => return Err(WriteError::WriteZero),
            Ok(n) => bytes = bytes.get(n..).unwrap_or(&[]),
            Err(e) => return Err(WriteError::Io(e.kind())),
        }
    }
    Ok(())
}

/// Check a dimension for the writer.
fn check_d(d: usize) -> Result<(), WriteError> {
    if d == 2 || d == 3 {
        Ok(())
    } else {
        Err(WriteError::Dimension { found: d })
    }
}

/// Write `VERTEX_SE2 id x y theta` or `VERTEX_SE3:QUAT id x y z qx qy qz qw`.
pub fn write_vertex<W: Write>(w: &mut W, d: usize, id: u64, pose: &Pose) -> Result<(), WriteError> {
    check_d(d)?;
    let mut line = OutLine::new();
    let res = if d == 2 {
        let theta = libm::atan2(pose.r[1], pose.r[0]);
        write!(line, "{TAG_VERTEX_SE2} {id}")
            .and_then(|_| line.nums(&[pose.t[0], pose.t[1], theta]))
    } else {
        let q = rotation_to_quaternion(&pose.r);
        write!(line, "{TAG_VERTEX_SE3} {id}")
            .and_then(|_| line.nums(&pose.t))
            .and_then(|_| line.nums(&q))
    };
    res.map_err(|_| WriteError::Format)?;
    line.send(w)
}

/// Write one edge with an isotropic information matrix that [`read_g2o`] maps back to its kappa
/// and tau (2D: I33 = kappa, translation tau*I; 3D: rotation 2*kappa*I, translation tau*I).
pub fn write_edge<W: Write>(
    w: &mut W,
    d: usize,
    id_i: u64,
    id_j: u64,
    e: &Edge,
) -> Result<(), WriteError> {
    check_d(d)?;
    let mut line = OutLine::new();
    let (k, t) = (e.kappa, e.tau);
    let res = if d == 2 {
        let theta = libm::atan2(e.r[1], e.r[0]);
        write!(line, "{TAG_EDGE_SE2} {id_i} {id_j}")
            .and_then(|_| line.nums(&[e.t[0], e.t[1], theta, t, 0.0, 0.0, t, 0.0, k]))
    } else {
        let q = rotation_to_quaternion(&e.r);
        let k2 = 2.0 * k;
        #[rustfmt::skip]
        let info = [
            t, 0.0, 0.0, 0.0, 0.0, 0.0,
               t,   0.0, 0.0, 0.0, 0.0,
                    t,   0.0, 0.0, 0.0,
                         k2,  0.0, 0.0,
                              k2,  0.0,
                                   k2,
        ];
        write!(line, "{TAG_EDGE_SE3} {id_i} {id_j}")
            .and_then(|_| line.nums(&e.t))
            .and_then(|_| line.nums(&q))
            .and_then(|_| line.nums(&info))
    };
    res.map_err(|_| WriteError::Format)?;
    line.send(w)
}

/// Write a graph: vertex lines (from `poses`, indexed by dense vertex, or the graph's initial
/// guesses where it has them when `poses` is `None`), then the edges if `edges` is set; flushes.
pub fn write_g2o<W: Write>(
    w: &mut W,
    graph: &Graph<'_>,
    poses: Option<&[Pose]>,
    edges: bool,
) -> Result<(), WriteError> {
    let d = graph.d();
    check_d(d)?;
    match poses {
        Some(p) => {
            if p.len() != graph.n() {
                return Err(WriteError::PoseCount {
                    expected: graph.n(),
                    found: p.len(),
                });
            }
            for (k, pose) in p.iter().enumerate() {
                write_vertex(w, d, graph.id(k), pose)?;
            }
        }
        None => {
            for k in 0..graph.n() {
                if let Some(pose) = graph.initial_pose(k) {
                    write_vertex(w, d, graph.id(k), &pose)?;
                }
            }
        }
    }
    if edges {
        for e in graph.edges() {
            write_edge(w, d, graph.id(e.i as usize), graph.id(e.j as usize), e)?;
        }
    }
    w.flush().map_err(|e| WriteError::Io(e.kind()))
}
