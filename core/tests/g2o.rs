//! Integration tests of the streaming g2o reader and writer (std is fine here).

use core::convert::Infallible;

use embedded_io::{ErrorType, Read, Write};
use sesync_core::g2o::{
    edge_information_2d, edge_information_3d, edge_weights_2d, edge_weights_3d,
    quaternion_to_rotation, read_g2o, rotation_2d, rotation_to_quaternion, write_edge, write_g2o,
    write_vertex, LineWarnings, ReadOptions, ReadSummary, WriteError, DEFAULT_LINE_CAPACITY,
};
use sesync_core::graph::{id_table_len, pack_rotation, rotation_error};
use sesync_core::{Edge, Graph, GraphError, GraphStorage, ParseError, ParseErrorKind, Pose};

const ZERO_EDGE: Edge = Edge::ZERO;

/// A graph read into owned buffers: everything `finish` produced, plus the summary.
#[derive(Debug)]
struct Loaded {
    d: usize,
    edges: Vec<Edge>,
    ids: Vec<u64>,
    poses: Vec<Option<Pose>>,
    summary: ReadSummary,
}

/// Hands out at most `chunk` bytes per `read`, to exercise line reassembly.
struct Chunked<'a> {
    data: &'a [u8],
    chunk: usize,
}

impl ErrorType for Chunked<'_> {
    type Error = Infallible;
}

impl Read for Chunked<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let n = self.chunk.min(buf.len()).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

/// An in-memory sink (embedded-io's Vec impl needs its `alloc` feature).
#[derive(Default)]
struct Sink(Vec<u8>);

impl ErrorType for Sink {
    type Error = Infallible;
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        self.0.extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

/// A sink that refuses every byte.
struct Stuck;

impl ErrorType for Stuck {
    type Error = Infallible;
}

impl Write for Stuck {
    fn write(&mut self, _: &[u8]) -> Result<usize, Infallible> {
        Ok(0)
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

fn load_from<R: Read>(
    reader: R,
    line_cap: usize,
    opts: &ReadOptions,
) -> Result<Loaded, ParseError> {
    let cap = 64;
    let mut edges = vec![ZERO_EDGE; cap];
    let mut ids = vec![0u64; cap];
    let mut poses = vec![None; cap];
    let mut table = vec![0u32; id_table_len(cap)];
    let mut buf = vec![0u8; line_cap];
    let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table).unwrap();
    let summary = read_g2o(reader, &mut buf, &mut storage, opts)?;
    let g = storage.finish().map_err(|e| ParseError {
        line: 0,
        kind: ParseErrorKind::Graph(e),
    })?;
    Ok(Loaded {
        d: g.d(),
        edges: g.edges().to_vec(),
        ids: (0..g.n()).map(|k| g.id(k)).collect(),
        poses: (0..g.n()).map(|k| g.initial_pose(k)).collect(),
        summary,
    })
}

fn load(text: &str) -> Loaded {
    load_from(
        text.as_bytes(),
        DEFAULT_LINE_CAPACITY,
        &ReadOptions::default(),
    )
    .unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn assert_close(a: &[f64], b: &[f64], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{a:?} vs {b:?}");
    }
}

const SMALL_2D: &str = "\
VERTEX_SE2 10 0 0 0
VERTEX_SE2 20 1.5 -0.25 0.3
EDGE_SE2 10 20 1.5 -0.25 0.3 4 1 0 2 0 7
EDGE_SE2 20 30 0.1 2e-3 -3.0 10 0 0 10 0 100
EDGE_SE2 30 10 -1 0.5 1.25 5.0000e+01 0 0.5 50 -0.5 25
";

const SMALL_3D: &str = "\
VERTEX_SE3:QUAT 5 0 0 0 0 0 0 1
VERTEX_SE3:QUAT 7 1 2 3 0.1 0.2 0.3 0.9
EDGE_SE3:QUAT 5 7 1 2 3 0.1 0.2 0.3 0.9 1 0 0 0.1 0 0 2 0 0 0 0 4 0 0 0 2 1 0 2 0 4
EDGE_SE3:QUAT 7 9 0 0 1 0 0 0.7071067811865476 0.7071067811865476 10 0 0 0 0 0 10 0 0 0 0 10 0 0 0 20 0 0 20 0 20
EDGE_SE3:QUAT 9 5 0.5 0.5 0.5 1 0 0 0 3 0 0 0 0 0 3 0 0 0 0 3 0 0 0 5 0 0 5 0 5
";

#[test]
fn hand_checked_weights_2d() {
    // [[4,1],[1,2]]^-1 has trace (4+2)/7, so tau = 2 / (6/7) = 7/3; kappa = I33 = 7.
    let (kappa, tau) = edge_weights_2d(&[4.0, 1.0, 0.0, 2.0, 0.0, 7.0]).unwrap();
    assert_eq!(kappa, 7.0);
    assert!(rel(tau, 7.0 / 3.0) < 1e-15, "{tau}");
    // Off-diagonal rotation/translation coupling is ignored by the reduction but checked for SPD.
    let (kappa, tau) = edge_weights_2d(&[50.0, 0.0, 0.5, 50.0, -0.5, 25.0]).unwrap();
    assert_eq!(kappa, 25.0);
    assert!(rel(tau, 50.0) < 1e-15, "{tau}");
    // Coupling that makes the whole matrix indefinite is not used, so it is accepted.
    assert_eq!(
        edge_weights_2d(&[1.0, 0.0, 2.0, 1.0, 0.0, 1.0]),
        Ok((1.0, 1.0))
    );
}

#[test]
fn hand_checked_weights_3d() {
    // Translation diag(1, 2, 4): tr inv = 1.75, tau = 3 / 1.75 = 12/7.
    // Rotation [[2,1,0],[1,2,0],[0,0,4]]: tr inv = 4/3 + 1/4 = 19/12, kappa = 3 / (2 * 19/12) = 18/19.
    #[rustfmt::skip]
    let info = [
        1.0, 0.0, 0.0, 0.1, 0.0, 0.0,
             2.0, 0.0, 0.0, 0.0, 0.0,
                  4.0, 0.0, 0.0, 0.0,
                       2.0, 1.0, 0.0,
                            2.0, 0.0,
                                 4.0,
    ];
    let (kappa, tau) = edge_weights_3d(&info).unwrap();
    assert!(rel(kappa, 18.0 / 19.0) < 1e-15, "{kappa}");
    assert!(rel(tau, 12.0 / 7.0) < 1e-15, "{tau}");
    // Same blocks, but a coupling so strong that the 6x6 matrix is indefinite: same weights.
    let mut coupled = info;
    coupled[3] = 5.0;
    assert_eq!(edge_weights_3d(&coupled), edge_weights_3d(&info));
}

/// Upper triangle (21 entries, row by row) of the 6x6 matrix [[T, C], [C^T, R]].
fn upper_6x6(t: [[f64; 3]; 3], c: [[f64; 3]; 3], r: [[f64; 3]; 3]) -> [f64; 21] {
    let mut full = [[0.0; 6]; 6];
    for a in 0..3 {
        for b in 0..3 {
            full[a][b] = t[a][b];
            full[a][b + 3] = c[a][b];
            full[b + 3][a] = c[a][b];
            full[a + 3][b + 3] = r[a][b];
        }
    }
    let mut out = [0.0; 21];
    let mut k = 0;
    for (a, row) in full.iter().enumerate() {
        for &x in &row[a..] {
            out[k] = x;
            k += 1;
        }
    }
    out
}

const DIAG3: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

#[test]
fn positive_definite_used_blocks_with_indefinite_coupling_are_accepted_and_flagged() {
    // 3D: T = R = I and C = 2 I: both blocks PD, but [[I, 2I], [2I, I]] has eigenvalue -1.
    let two = [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]];
    let w = edge_information_3d(&upper_6x6(DIAG3, two, DIAG3)).unwrap();
    assert!(w.indefinite_coupling);
    // kappa = 3 / (2 tr I) = 1/2, tau = 3 / tr I = 1: the coupling changes nothing.
    assert_eq!((w.kappa, w.tau), (0.5, 1.0));
    let plain = edge_information_3d(&upper_6x6(DIAG3, [[0.0; 3]; 3], DIAG3)).unwrap();
    assert!(!plain.indefinite_coupling);
    assert_eq!((plain.kappa, plain.tau), (w.kappa, w.tau));
    // A single off-diagonal coupling entry just past definiteness (|c| > 1 with unit blocks).
    let mut c = [[0.0; 3]; 3];
    c[2][0] = 1.0 + 1e-9;
    assert!(
        edge_information_3d(&upper_6x6(DIAG3, c, DIAG3))
            .unwrap()
            .indefinite_coupling
    );
    c[2][0] = 1.0 - 1e-9;
    assert!(
        !edge_information_3d(&upper_6x6(DIAG3, c, DIAG3))
            .unwrap()
            .indefinite_coupling
    );
    // 2D: T = I, I33 = 1, I13 = 2: indefinite as a whole.
    let w = edge_information_2d(&[1.0, 0.0, 2.0, 1.0, 0.0, 1.0]).unwrap();
    assert!(w.indefinite_coupling);
    assert_eq!((w.kappa, w.tau), (1.0, 1.0));
    let w = edge_information_2d(&[1.0, 0.0, 0.5, 1.0, 0.5, 1.0]).unwrap();
    assert!(!w.indefinite_coupling);
}

#[test]
fn an_indefinite_or_non_finite_used_block_is_rejected() {
    let not_pd = Err(ParseErrorKind::InformationNotPositiveDefinite);
    // Indefinite translational block [[1, 2], [2, 1]] in 3D, with zero coupling.
    let mut t = DIAG3;
    t[0][1] = 2.0;
    t[1][0] = 2.0;
    let zero = [[0.0; 3]; 3];
    assert_eq!(edge_information_3d(&upper_6x6(t, zero, DIAG3)), not_pd);
    // Indefinite rotational block.
    assert_eq!(edge_information_3d(&upper_6x6(DIAG3, zero, t)), not_pd);
    // Singular (PSD, not PD) rotational block.
    let mut r = DIAG3;
    r[2][2] = 0.0;
    assert_eq!(edge_information_3d(&upper_6x6(DIAG3, zero, r)), not_pd);
    // A non-finite entry anywhere, even in the unused coupling.
    let mut c = zero;
    c[1][2] = f64::NAN;
    assert_eq!(edge_information_3d(&upper_6x6(DIAG3, c, DIAG3)), not_pd);
    c[1][2] = f64::INFINITY;
    assert_eq!(edge_information_3d(&upper_6x6(DIAG3, c, DIAG3)), not_pd);
    // 2D: indefinite translational block, non-positive I33, a NaN coupling.
    assert_eq!(edge_information_2d(&[1.0, 2.0, 0.0, 1.0, 0.0, 1.0]), not_pd);
    assert_eq!(edge_information_2d(&[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]), not_pd);
    assert_eq!(
        edge_information_2d(&[1.0, 0.0, 0.0, 1.0, 0.0, -3.0]),
        not_pd
    );
    assert_eq!(
        edge_information_2d(&[1.0, 0.0, f64::NAN, 1.0, 0.0, 1.0]),
        not_pd
    );
}

#[test]
fn reader_counts_coupling_warnings_and_ignored_tags_with_first_line() {
    let text = "VERTEX_SE2 0 0 0 0\n\
        EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n\
        FIX 0\n\
        EDGE_SE2 1 2 1 0 0 1 0 2 1 0 1\n\
        EDGE_SE2 2 0 1 0 0 1 0 0 1 -3 1\n\
        FIX 1 2\n";
    let g = load(text);
    assert_eq!(g.edges.len(), 3);
    let s = g.summary;
    assert_eq!(
        s.indefinite_coupling,
        LineWarnings {
            count: 2,
            first_line: 4
        }
    );
    assert_eq!(
        s.ignored_tags,
        LineWarnings {
            count: 2,
            first_line: 3
        }
    );
    assert_eq!((s.warnings(), s.first_warning_line()), (4, 3));
    assert_eq!(s.skipped, 0);
    // The coupled edges carry the weights of their blocks alone.
    assert_eq!((g.edges[1].kappa, g.edges[1].tau), (1.0, 1.0));
    // FIX takes ids only.
    for (bad, kind) in [
        ("FIX", ParseErrorKind::MissingField { index: 1 }),
        ("FIX 0 x", ParseErrorKind::BadNumber { index: 2 }),
        ("FIX -1", ParseErrorKind::BadNumber { index: 1 }),
    ] {
        let input = format!("EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n{bad}\n");
        let err = load_from(input.as_bytes(), 128, &ReadOptions::default()).unwrap_err();
        assert_eq!(err, ParseError { line: 2, kind }, "{bad}");
    }
}

#[test]
fn reads_small_2d_graph() {
    let g = load(SMALL_2D);
    assert_eq!(g.d, 2);
    assert_eq!(g.ids, vec![10, 20, 30]);
    assert_eq!(g.edges.len(), 3);
    assert_eq!(
        g.summary,
        ReadSummary {
            lines: 5,
            edges: 3,
            vertices: 2,
            blank: 0,
            comments: 0,
            skipped: 0,
            ..ReadSummary::default()
        }
    );
    assert_eq!(g.summary.warnings(), 0);
    let e = &g.edges[0];
    assert_eq!((e.i, e.j), (0, 1));
    assert_eq!(e.t[..2], [1.5, -0.25]);
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    assert_close(&e.rotation(2)[..4], &[c, s, -s, c], 1e-15);
    assert_eq!(e.kappa, 7.0);
    assert!(rel(e.tau, 7.0 / 3.0) < 1e-15);
    let e = &g.edges[1];
    assert_eq!((e.i, e.j), (1, 2));
    assert_eq!(e.t[..2], [0.1, 0.002]);
    assert_eq!((e.kappa, e.tau), (100.0, 10.0));
    let e = &g.edges[2];
    assert_eq!((e.i, e.j), (2, 0));
    assert_eq!(e.kappa, 25.0);
    assert!(rel(e.tau, 50.0) < 1e-15);
    assert_eq!(g.poses[0], Some(Pose::identity(2)));
    let p = g.poses[1].unwrap();
    assert_eq!(p.t[..2], [1.5, -0.25]);
    assert_close(&p.rotation(2)[..4], &[c, s, -s, c], 1e-15);
    assert_eq!(g.poses[2], None);
}

#[test]
fn reads_small_3d_graph() {
    let g = load(SMALL_3D);
    assert_eq!(g.d, 3);
    assert_eq!(g.ids, vec![5, 7, 9]);
    let e = &g.edges[0];
    assert!(rel(e.kappa, 18.0 / 19.0) < 1e-15);
    assert!(rel(e.tau, 12.0 / 7.0) < 1e-15);
    assert_eq!(e.t, [1.0, 2.0, 3.0]);
    // The quaternion (0.1, 0.2, 0.3, 0.9) is not unit: the reader normalises it.
    let n = (0.01f64 + 0.04 + 0.09 + 0.81).sqrt();
    let (x, y, z, w) = (0.1 / n, 0.2 / n, 0.3 / n, 0.9 / n);
    let r00 = 1.0 - 2.0 * (y * y + z * z);
    let r10 = 2.0 * (x * y + z * w);
    let r01 = 2.0 * (x * y - z * w);
    let r = e.rotation(3);
    assert_close(&[r[0], r[1], r[3]], &[r00, r10, r01], 1e-15);
    // 90 degrees about z: R = [[0,-1,0],[1,0,0],[0,0,1]].
    let e = &g.edges[1];
    assert_close(
        &e.rotation(3),
        &[0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        1e-15,
    );
    assert!(rel(e.kappa, 10.0) < 1e-15 && rel(e.tau, 10.0) < 1e-15);
    // 180 degrees about x.
    let e = &g.edges[2];
    assert_close(
        &e.rotation(3),
        &[1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0],
        1e-15,
    );
    assert!(rel(e.kappa, 2.5) < 1e-15 && rel(e.tau, 3.0) < 1e-15);
    assert_eq!(g.poses[0], Some(Pose::IDENTITY));
    assert_eq!(g.poses[1].unwrap().t, [1.0, 2.0, 3.0]);
    assert_eq!(g.poses[2], None);
}

#[test]
fn crlf_tabs_comments_and_spaces_are_equivalent() {
    let messy = "# a comment\r\n\r\n   \t \r\nVERTEX_SE2\t10  0 0\t0\r\n  # indented comment\r\n\
        VERTEX_SE2 20 1.5 -0.25 0.3   \r\n\tEDGE_SE2 10\t\t20 1.5 -0.25 0.3 4 1 0 2 0 7\r\n\
        EDGE_SE2 20 30 0.1 2e-3 -3.0 10 0 0 10 0 100\r\n\r\n\
        EDGE_SE2  30 10 -1 0.5 1.25 5.0000e+01 0 0.5 50 -0.5 25";
    let a = load(SMALL_2D);
    let b = load(messy);
    assert_eq!(a.edges, b.edges);
    assert_eq!(a.ids, b.ids);
    assert_eq!(a.poses, b.poses);
    assert_eq!(b.summary.lines, 10);
    assert_eq!(b.summary.blank, 3);
    assert_eq!(b.summary.comments, 2);
    assert_eq!(b.summary.edges, 3);
    assert_eq!(b.summary.vertices, 2);
}

#[test]
fn unknown_tags_fail_or_are_counted() {
    let text = "VERTEX_SE2 0 0 0 0\nFIX 0\nVERTEX_XY 5 1 2\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n\
        EDGE_SE2_XY 1 5 1 2 1 0 1\n# done\n";
    // FIX is a standard tag that does not change the model: skipped, a warning; VERTEX_XY is not.
    let err = load_from(text.as_bytes(), 128, &ReadOptions::default()).unwrap_err();
    assert_eq!(
        err,
        ParseError {
            line: 3,
            kind: ParseErrorKind::UnknownTag
        }
    );
    let g = load_from(text.as_bytes(), 128, &ReadOptions { skip_unknown: true }).unwrap();
    assert_eq!(g.summary.skipped, 2);
    assert_eq!(g.summary.ignored_tags.count, 1);
    assert_eq!(g.summary.comments, 1);
    assert_eq!(g.summary.lines, 6);
    assert_eq!(g.edges.len(), 1);
    assert_eq!(g.ids, vec![0, 1]);
}

#[test]
fn tiny_reads_and_buffers_give_the_same_graph() {
    let a = load(SMALL_3D);
    let longest = SMALL_3D.lines().map(str::len).max().unwrap();
    for chunk in [1, 2, 3, 7, 64, 4096] {
        for cap in [longest, longest + 1, 300, 4096] {
            let b = load_from(
                Chunked {
                    data: SMALL_3D.as_bytes(),
                    chunk,
                },
                cap,
                &ReadOptions::default(),
            )
            .unwrap();
            assert_eq!(a.edges, b.edges, "chunk {chunk} cap {cap}");
            assert_eq!(a.poses, b.poses);
        }
    }
    // One byte short of the longest line (line 4): rejected with that line number.
    let err = load_from(SMALL_3D.as_bytes(), longest - 1, &ReadOptions::default()).unwrap_err();
    assert_eq!(
        err,
        ParseError {
            line: 4,
            kind: ParseErrorKind::LineTooLong {
                capacity: longest - 1
            }
        }
    );
}

#[test]
fn line_exactly_filling_the_buffer_is_accepted() {
    let line = "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1";
    for text in [line.to_string(), format!("{line}\n"), format!("{line}\n\n")] {
        let g = load_from(text.as_bytes(), line.len(), &ReadOptions::default()).unwrap();
        assert_eq!(g.edges.len(), 1);
    }
    let crlf = format!("{line}\r\n");
    let err = load_from(crlf.as_bytes(), line.len(), &ReadOptions::default()).unwrap_err();
    assert_eq!(err.line, 1);
    assert_eq!(
        err.kind,
        ParseErrorKind::LineTooLong {
            capacity: line.len()
        }
    );
}

fn write_graph(text: &str, edges: bool) -> String {
    let cap = 64;
    let mut e = vec![ZERO_EDGE; cap];
    let mut ids = vec![0u64; cap];
    let mut poses = vec![None; cap];
    let mut table = vec![0u32; id_table_len(cap)];
    let mut buf = [0u8; DEFAULT_LINE_CAPACITY];
    let mut storage = GraphStorage::new(&mut e, &mut ids, &mut poses, &mut table).unwrap();
    read_g2o(
        text.as_bytes(),
        &mut buf,
        &mut storage,
        &ReadOptions::default(),
    )
    .unwrap();
    let g = storage.finish().unwrap();
    let mut sink = Sink::default();
    write_g2o(&mut sink, &g, None, edges).unwrap();
    String::from_utf8(sink.0).unwrap()
}

fn assert_same_graph(a: &Loaded, b: &Loaded) {
    assert_eq!(a.d, b.d);
    assert_eq!(a.ids, b.ids);
    assert_eq!(a.edges.len(), b.edges.len());
    for (x, y) in a.edges.iter().zip(&b.edges) {
        assert_eq!((x.i, x.j), (y.i, y.j));
        assert_eq!(x.t, y.t, "translations are printed to round-trip exactly");
        assert_close(&x.rotation(a.d), &y.rotation(a.d), 1e-15);
        assert!(rel(x.kappa, y.kappa) < 4.0 * f64::EPSILON, "{x:?} {y:?}");
        assert!(rel(x.tau, y.tau) < 4.0 * f64::EPSILON, "{x:?} {y:?}");
    }
    for (p, q) in a.poses.iter().zip(&b.poses) {
        match (p, q) {
            (Some(p), Some(q)) => {
                assert_eq!(p.t, q.t);
                assert_close(&p.rotation(a.d), &q.rotation(a.d), 1e-15);
            }
            (None, None) => {}
            _ => panic!("initial guesses differ: {p:?} vs {q:?}"),
        }
    }
}

#[test]
fn round_trip_2d() {
    let a = load(SMALL_2D);
    let text = write_graph(SMALL_2D, true);
    assert_eq!(text.lines().count(), 5);
    let lines: Vec<Vec<&str>> = text.lines().map(|l| l.split(' ').collect()).collect();
    assert_eq!(lines[0], ["VERTEX_SE2", "10", "0", "0", "0"]);
    assert_eq!(lines[1][..4], ["VERTEX_SE2", "20", "1.5", "-0.25"]);
    // theta comes back through atan2(sin, cos): equal to within an ulp or two, not bit for bit.
    assert!((lines[1][4].parse::<f64>().unwrap() - 0.3).abs() < 1e-15);
    assert_eq!(lines[3][..5], ["EDGE_SE2", "20", "30", "0.1", "0.002"]);
    // Written weights are exact isotropic blocks.
    assert_eq!(lines[3][6..], ["10", "0", "0", "10", "0", "100"]);
    assert_eq!(lines[4][6..], ["50", "0", "0", "50", "0", "25"]);
    let b = load(&text);
    assert_same_graph(&a, &b);
    // A second round trip changes nothing beyond rounding either.
    let c = load(&write_graph(&text, true));
    assert_same_graph(&a, &c);
}

#[test]
fn round_trip_3d() {
    let a = load(SMALL_3D);
    let text = write_graph(SMALL_3D, true);
    assert_eq!(text.lines().count(), 5);
    let b = load(&text);
    assert_same_graph(&a, &b);
    let without_edges = write_graph(SMALL_3D, false);
    assert_eq!(without_edges.lines().count(), 2);
    assert!(without_edges.starts_with("VERTEX_SE3:QUAT 5 0 0 0 0 0 0 1\n"));
}

#[test]
fn writer_formats_extreme_numbers_compactly_and_exactly() {
    let mut sink = Sink::default();
    let pose = Pose {
        q: Pose::IDENTITY.q,
        t: [1e-300, -6.02214076e23, 0.1],
    };
    write_vertex(&mut sink, 3, 42, &pose).unwrap();
    let text = String::from_utf8(sink.0).unwrap();
    assert_eq!(
        text,
        "VERTEX_SE3:QUAT 42 1e-300 -6.02214076e23 0.1 0 0 0 1\n"
    );
    let mut sink = Sink::default();
    let e = Edge::new(
        3,
        0,
        1,
        &quaternion_to_rotation([0.0, 0.0, 1.0, 0.0]).unwrap(),
        [f64::MAX, f64::MIN_POSITIVE, -5e-324],
        1.5,
        1e20,
    );
    write_edge(&mut sink, 3, 3, 4, &e).unwrap();
    let text = String::from_utf8(sink.0).unwrap();
    let fields: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(fields.len(), 31);
    assert_eq!(fields[3].parse::<f64>().unwrap(), f64::MAX);
    assert_eq!(fields[4].parse::<f64>().unwrap(), f64::MIN_POSITIVE);
    assert_eq!(fields[5].parse::<f64>().unwrap(), -5e-324);
    assert_eq!(fields[6..10], ["0", "0", "1", "0"]);
    assert_eq!(fields[10], "1e20");
    assert_eq!(fields[25], "3");
    assert_eq!(
        write_vertex(&mut Sink::default(), 4, 0, &pose),
        Err(WriteError::Dimension { found: 4 })
    );
    assert_eq!(
        write_vertex(&mut Stuck, 2, 0, &pose),
        Err(WriteError::WriteZero)
    );
}

#[test]
fn quaternion_round_trip_covers_every_shepperd_branch() {
    let qs = [
        [0.0, 0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
        [0.1, 0.2, 0.3, 0.9],
        [0.9, -0.2, 0.3, 0.1],
        [-0.2, 0.9, 0.3, -0.1],
        [0.3, 0.2, -0.9, 0.1],
        [0.5, 0.5, 0.5, 0.5],
    ];
    for q in qs {
        let r = quaternion_to_rotation(q).unwrap();
        let back = rotation_to_quaternion(&r);
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        // q and -q are the same rotation; the writer picks qw >= 0.
        let s = if q[3] < 0.0 { -1.0 / n } else { 1.0 / n };
        let want = q.map(|c| c * s);
        assert_close(&back, &want, 1e-15);
    }
    assert_eq!(quaternion_to_rotation([0.0; 4]), None);
    assert_eq!(quaternion_to_rotation([0.0, f64::NAN, 0.0, 1.0]), None);
    // Huge and tiny quaternions normalise without overflow or underflow.
    let big = quaternion_to_rotation([0.0, 0.0, 1e300, 1e300]).unwrap();
    let small = quaternion_to_rotation([0.0, 0.0, 1e-310, 1e-310]).unwrap();
    assert_close(&big, &small, 0.0);
    assert_close(&big[..2], &[0.0, 1.0], 1e-15);
}

// Packed edges: 80 bytes, decoded to exactly the rotation the reader made from the file, and
// validated as a rotation with the edge's index in the error.

#[test]
fn an_edge_is_80_bytes_and_a_pose_56() {
    assert_eq!(core::mem::size_of::<Edge>(), 80);
    assert_eq!(core::mem::size_of::<Pose>(), 56);
    // The identities of either dimension decode to the identity matrix.
    assert_eq!(Pose::identity(2).rotation(2)[..4], [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(
        Pose::identity(3).rotation(3),
        [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    );
    assert_eq!(Pose::IDENTITY, Pose::identity(3));
}

#[test]
fn a_stored_3d_edge_decodes_to_the_readers_rotation_bit_for_bit() {
    // Non-unit, negative-w, huge and tiny quaternions: the reader normalises each once.
    let quats = [
        [0.1, 0.2, 0.3, 0.9],
        [0.0, 0.0, 1.0, 0.0],
        [-0.3, 0.5, -0.1, -0.8],
        [1e200, -3e199, 2e199, 5e199],
        [1e-200, 2e-200, -4e-201, 9e-201],
        [
            core::f64::consts::FRAC_1_SQRT_2,
            0.0,
            0.0,
            core::f64::consts::FRAC_1_SQRT_2,
        ],
    ];
    let mut text = String::new();
    for (k, q) in quats.iter().enumerate() {
        text += &format!(
            "EDGE_SE3:QUAT {k} {} 1 2 3 {:e} {:e} {:e} {:e} 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1\n",
            k + 1,
            q[0],
            q[1],
            q[2],
            q[3]
        );
    }
    let g = load(&text);
    let (d, edges) = (g.d, g.edges);
    assert_eq!((d, edges.len()), (3, quats.len()));
    for (e, q) in edges.iter().zip(&quats) {
        let want = quaternion_to_rotation(*q).unwrap();
        assert_eq!(e.rotation(3), want, "{q:?}");
        assert!(rotation_error(3, &e.rotation(3)) < 1e-15);
    }
}

#[test]
fn a_stored_2d_edge_decodes_to_the_readers_rotation_bit_for_bit() {
    let thetas = [0.3, -2.9, core::f64::consts::PI, 1e-300, 0.0];
    let mut text = String::new();
    for (k, th) in thetas.iter().enumerate() {
        text += &format!("EDGE_SE2 {k} {} 1 0 {th} 1 0 0 1 0 1\n", k + 1);
    }
    let g = load(&text);
    let (d, edges) = (g.d, g.edges);
    assert_eq!((d, edges.len()), (2, thetas.len()));
    for (e, th) in edges.iter().zip(&thetas) {
        assert_eq!(e.rotation(2)[..4], rotation_2d(*th)[..4], "{th}");
        assert_eq!(e.q[2..], [0.0, 0.0]);
    }
}

#[test]
fn packing_a_rotation_matrix_round_trips() {
    // Rotations about several axes, including angles near pi (Shepperd's other branches).
    for (k, angle) in [0.1f64, 1.7, 3.1, core::f64::consts::PI - 1e-4, -2.5]
        .iter()
        .enumerate()
    {
        let axis = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.6, 0.0, 0.8],
        ][k % 4];
        let r = axis_angle(axis, *angle);
        let e = Edge::new(3, 0, 1, &r, [0.0; 3], 1.0, 1.0);
        for (a, b) in e.rotation(3).iter().zip(&r) {
            assert!((a - b).abs() < 1e-15, "{angle}: {a} vs {b}");
        }
        assert!(e.q[3] >= 0.0);
    }
    let (c, s) = (0.4f64.cos(), 0.4f64.sin());
    let r2 = [c, s, -s, c, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(pack_rotation(2, &r2), [c, s, 0.0, 0.0]);
    assert_eq!(Edge::new(2, 0, 1, &r2, [0.0; 3], 1.0, 1.0).rotation(2), r2);
}

/// Column-major rotation by `angle` about the unit `axis` (Rodrigues).
fn axis_angle(axis: [f64; 3], angle: f64) -> [f64; 9] {
    let (s, c) = angle.sin_cos();
    let [x, y, z] = axis;
    let t = 1.0 - c;
    [
        t * x * x + c,
        t * x * y + s * z,
        t * x * z - s * y,
        t * x * y - s * z,
        t * y * y + c,
        t * y * z + s * x,
        t * x * z + s * y,
        t * y * z - s * x,
        t * z * z + c,
    ]
}

#[test]
fn a_packed_rotation_that_is_not_one_is_a_typed_error_naming_the_edge() {
    let good = |d: usize| Edge::new(d, 0, 1, &rotation_2d(0.0), [1.0, 0.0, 0.0], 1.0, 1.0);
    let ok3 = Edge {
        q: [0.0, 0.0, 0.0, 1.0],
        ..good(3)
    };
    // 3D: a quaternion 1% too long, about an axis (decodes to a matrix 2% off orthogonal) or
    // about none (decodes to the identity, but is not what it claims to be).
    for q in [[0.0, 0.0, 0.6, 0.8 * 1.0125], [0.0, 0.0, 0.0, 1.01]] {
        let long = Edge {
            i: 1,
            j: 2,
            q,
            ..ok3
        };
        match Graph::new(3, 3, &[ok3, long], &[], &[]) {
            Err(GraphError::NotRotation { edge: 1, error }) => assert!(error > 0.01, "{error}"),
            other => panic!("{q:?}: {other:?}"),
        }
    }
    // 2D: (cos, sin) of length 0.9.
    let short = Edge {
        i: 1,
        j: 2,
        q: [0.9, 0.0, 0.0, 0.0],
        ..good(2)
    };
    match Graph::new(2, 3, &[good(2), short], &[], &[]) {
        Err(GraphError::NotRotation { edge: 1, error }) => assert!(error > 0.1, "{error}"),
        other => panic!("{other:?}"),
    }
    // A NaN anywhere in the packed rotation.
    let nan = Edge {
        q: [0.0, f64::NAN, 0.0, 1.0],
        ..ok3
    };
    assert_eq!(
        Graph::new(3, 2, &[nan], &[], &[]).err(),
        Some(GraphError::NonFinite { edge: 0 })
    );
    assert!(Graph::new(3, 2, &[ok3], &[], &[]).is_ok());
}
