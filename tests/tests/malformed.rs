//! Malformed g2o input: every case gets its specific error and line number, and nothing panics,
//! including a few thousand pseudo-random mutations of valid files.

use sesync_core::g2o::{embedded_io, read_g2o, ReadOptions, DEFAULT_LINE_CAPACITY};
use sesync_core::graph::id_table_len;
use sesync_core::{
    Buffer, Edge, GraphError, GraphStorage, ParseError, ParseErrorKind as K, Weight,
};
use sesync_std::read_graph_from_bytes;

const V2: &str = "VERTEX_SE2 0 0 0 0";
const V3: &str = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1";
const E2: &str = "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1";
const E3: &str = "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";

const BLANK_EDGE: Edge = Edge::ZERO;

/// `template` with the whitespace-separated fields at the given indices replaced (tag = field 0).
fn with(template: &str, changes: &[(usize, &str)]) -> String {
    let mut f: Vec<&str> = template.split(' ').collect();
    for &(k, v) in changes {
        f[k] = v;
    }
    f.join(" ")
}

/// `template` without its last field.
fn short(template: &str) -> String {
    let mut f: Vec<&str> = template.split(' ').collect();
    f.pop();
    f.join(" ")
}

/// `template` with one more field.
fn long(template: &str) -> String {
    format!("{template} 0")
}

/// Parse with the core into fixed-size storage and finish; finish errors are reported at line 0.
fn parse(
    input: &[u8],
    opts: &ReadOptions,
    line_cap: usize,
    edge_cap: usize,
    vertex_cap: usize,
) -> Result<(usize, usize), ParseError> {
    let mut edges = vec![BLANK_EDGE; edge_cap];
    let mut ids = vec![0u64; vertex_cap];
    let mut poses = vec![None; vertex_cap];
    let mut table = vec![0u32; id_table_len(vertex_cap)];
    let mut buf = vec![0u8; line_cap];
    let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table).unwrap();
    read_g2o(input, &mut buf, &mut storage, opts)?;
    let g = storage.finish().map_err(|e| ParseError {
        line: 0,
        kind: K::Graph(e),
    })?;
    Ok((g.n(), g.m()))
}

struct Case {
    name: &'static str,
    input: String,
    skip_unknown: bool,
    line_cap: usize,
    edge_cap: usize,
    vertex_cap: usize,
    line: usize,
    kind: K,
}

fn case(name: &'static str, input: impl Into<String>, line: usize, kind: K) -> Case {
    Case {
        name,
        input: input.into(),
        skip_unknown: false,
        line_cap: DEFAULT_LINE_CAPACITY,
        edge_cap: 16,
        vertex_cap: 16,
        line,
        kind,
    }
}

impl Case {
    fn skip(mut self) -> Self {
        self.skip_unknown = true;
        self
    }
    fn caps(mut self, edges: usize, vertices: usize) -> Self {
        self.edge_cap = edges;
        self.vertex_cap = vertices;
        self
    }
    fn line_cap(mut self, n: usize) -> Self {
        self.line_cap = n;
        self
    }
}

fn cases() -> Vec<Case> {
    let two = |a: &str, b: &str| format!("{a}\n{b}\n");
    vec![
        // Field counts.
        case(
            "2D edge missing I33",
            short(E2),
            1,
            K::MissingField { index: 11 },
        ),
        case(
            "2D edge extra field",
            long(E2),
            1,
            K::ExtraField { index: 12 },
        ),
        case("tag only", "EDGE_SE2", 1, K::MissingField { index: 1 }),
        case(
            "3D edge missing last",
            short(E3),
            1,
            K::MissingField { index: 30 },
        ),
        case(
            "3D edge extra field",
            long(E3),
            1,
            K::ExtraField { index: 31 },
        ),
        case(
            "2D vertex short",
            two(E2, &short(V2)),
            2,
            K::MissingField { index: 4 },
        ),
        case(
            "3D vertex long",
            two(E3, &long(V3)),
            2,
            K::ExtraField { index: 9 },
        ),
        // Numbers.
        case(
            "two dots",
            with(E2, &[(3, "1.0.0")]),
            1,
            K::BadNumber { index: 3 },
        ),
        case(
            "word",
            with(E2, &[(9, "abc")]),
            1,
            K::BadNumber { index: 9 },
        ),
        case(
            "dangling exponent",
            with(E2, &[(5, "1e")]),
            1,
            K::BadNumber { index: 5 },
        ),
        case(
            "hex",
            with(E3, &[(10, "0x10")]),
            1,
            K::BadNumber { index: 10 },
        ),
        case(
            "comma decimal",
            with(E3, &[(4, "1,5")]),
            1,
            K::BadNumber { index: 4 },
        ),
        case("nan", with(E2, &[(4, "nan")]), 1, K::NonFinite { index: 4 }),
        case(
            "NaN vertex",
            two(V2, &with(V2, &[(3, "NaN")])),
            2,
            K::NonFinite { index: 3 },
        ),
        case(
            "inf",
            with(E2, &[(11, "inf")]),
            1,
            K::NonFinite { index: 11 },
        ),
        case(
            "-infinity",
            with(E3, &[(30, "-infinity")]),
            1,
            K::NonFinite { index: 30 },
        ),
        case(
            "overflow",
            with(E3, &[(3, "1e400")]),
            1,
            K::NonFinite { index: 3 },
        ),
        // Ids.
        case(
            "negative id",
            with(E2, &[(1, "-1")]),
            1,
            K::BadNumber { index: 1 },
        ),
        case(
            "fractional id",
            with(E2, &[(2, "1.5")]),
            1,
            K::BadNumber { index: 2 },
        ),
        case(
            "id past u64",
            with(E3, &[(1, "18446744073709551616")]),
            1,
            K::BadNumber { index: 1 },
        ),
        case(
            "negative vertex id",
            with(V3, &[(1, "-7")]),
            1,
            K::BadNumber { index: 1 },
        ),
        case(
            "2D self loop",
            with(E2, &[(1, "3"), (2, "3")]),
            1,
            K::SelfLoop { vertex: 3 },
        ),
        case(
            "3D self loop",
            two(E3, &with(E3, &[(2, "0")])),
            2,
            K::SelfLoop { vertex: 0 },
        ),
        // Information matrices (only the upper triangle is written, so asymmetry cannot occur;
        // what can go wrong is definiteness).
        case(
            "negative I11",
            with(E2, &[(6, "-1")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "zero information",
            with(E2, &[(6, "0"), (9, "0"), (11, "0")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "zero I33",
            with(E2, &[(11, "0")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "singular translation",
            with(E2, &[(7, "1")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "indefinite translation",
            with(E2, &[(7, "2")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        // The coupling is not used (an indefinite whole matrix is a warning), the blocks are.
        case(
            "3D indefinite rotational block",
            with(E3, &[(26, "2")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "3D indefinite translational block",
            with(E3, &[(11, "1.5")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "NaN in the unused coupling",
            with(E3, &[(13, "nan")]),
            1,
            K::NonFinite { index: 13 },
        ),
        case(
            "3D negative rotation diagonal",
            with(E3, &[(28, "-1")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "3D zero translation diagonal",
            with(E3, &[(21, "0")]),
            1,
            K::InformationNotPositiveDefinite,
        ),
        case(
            "2D tau underflows",
            with(E2, &[(6, "1e-310"), (9, "1e-310")]),
            1,
            K::BadWeight {
                weight: Weight::Tau,
            },
        ),
        case(
            "3D kappa underflows",
            with(E3, &[(25, "1e-310"), (28, "1e-310"), (30, "1e-310")]),
            1,
            K::BadWeight {
                weight: Weight::Kappa,
            },
        ),
        // Quaternions.
        case(
            "zero edge quaternion",
            with(E3, &[(9, "0")]),
            1,
            K::BadQuaternion,
        ),
        case(
            "zero vertex quaternion",
            two(V3, &with(V3, &[(8, "0.0")])),
            2,
            K::BadQuaternion,
        ),
        // Tags and dimensions.
        case(
            "FIX without id",
            two(E2, "FIX"),
            2,
            K::MissingField { index: 1 },
        ),
        case(
            "FIX of a non-id",
            two(E2, "FIX 0 a"),
            2,
            K::BadNumber { index: 2 },
        ),
        case(
            "2D prior",
            two(E2, "EDGE_SE2_PRIOR 0 1 0 0 1 0 0 1 0 1"),
            2,
            K::UnknownTag,
        ),
        case(
            "landmark vertex",
            two(V2, "VERTEX_XY 5 1 2"),
            2,
            K::UnknownTag,
        ),
        case(
            "lowercase tag",
            "edge_se2 0 1 1 0 0 1 0 0 1 0 1",
            1,
            K::UnknownTag,
        ),
        case(
            "tag with suffix",
            "EDGE_SE2_XY 1 5 1 2 1 0 1",
            1,
            K::UnknownTag,
        ),
        case(
            "skipped lines still count",
            format!("FIX 0\nVERTEX_XY 1 2 3\n{}", with(E2, &[(2, "0")])),
            3,
            K::SelfLoop { vertex: 0 },
        )
        .skip(),
        case(
            "2D then 3D",
            two(E2, E3),
            2,
            K::MixedDimension {
                file_d: 2,
                line_d: 3,
            },
        ),
        case(
            "3D vertex then 2D edge",
            two(V3, E2),
            2,
            K::MixedDimension {
                file_d: 3,
                line_d: 2,
            },
        ),
        case(
            "2D vertex then 3D vertex",
            two(V2, V3),
            2,
            K::MixedDimension {
                file_d: 2,
                line_d: 3,
            },
        ),
        case(
            "vertex defined twice with different values",
            format!("{E2}\n{V2}\n{}\n", with(V2, &[(3, "0.5")])),
            3,
            K::Graph(GraphError::DuplicateVertex { vertex: 0 }),
        ),
        // Text and buffers.
        case(
            "NUL byte as a number",
            with(E2, &[(3, "\u{0}")]),
            1,
            K::BadNumber { index: 3 },
        ),
        case(
            "line too long",
            two(V2, E2),
            2,
            K::LineTooLong { capacity: 24 },
        )
        .line_cap(24),
        case(
            "line numbers with CRLF, blanks, comments",
            format!("\r\n\r\n# c\r\n  \t\r\n{}\r\n", short(E2)),
            5,
            K::MissingField { index: 11 },
        ),
        // Capacity.
        case(
            "edge capacity",
            format!(
                "{E2}\n{}\n{}\n",
                with(E2, &[(2, "2")]),
                with(E2, &[(1, "2")])
            ),
            3,
            K::Graph(GraphError::Capacity {
                buffer: Buffer::Edges,
                capacity: 2,
            }),
        )
        .caps(2, 16),
        case(
            "vertex capacity from edges",
            format!("{E2}\n{}\n", with(E2, &[(1, "1"), (2, "2")])),
            2,
            K::Graph(GraphError::Capacity {
                buffer: Buffer::Vertices,
                capacity: 2,
            }),
        )
        .caps(16, 2),
        case(
            "vertex capacity from vertex lines",
            format!(
                "{V2}\n{}\n{}\n",
                with(V2, &[(1, "1")]),
                with(V2, &[(1, "2")])
            ),
            3,
            K::Graph(GraphError::Capacity {
                buffer: Buffer::Vertices,
                capacity: 2,
            }),
        )
        .caps(16, 2),
        // Whole-file problems surface from finish() (line 0 here).
        case("empty file", "", 0, K::Graph(GraphError::Empty)),
        case(
            "only comments and blanks",
            "# nothing\n\n   \n# here\n",
            0,
            K::Graph(GraphError::Empty),
        ),
        case(
            "only vertices",
            two(V2, &with(V2, &[(1, "1")])),
            0,
            K::Graph(GraphError::Empty),
        ),
        case(
            "only unknown lines, skipped",
            "FIX 0\nFIX 1\n",
            0,
            K::Graph(GraphError::Empty),
        )
        .skip(),
    ]
}

#[test]
fn malformed_inputs_give_their_specific_error_and_line() {
    let cases = cases();
    assert!(cases.len() >= 30, "{} cases", cases.len());
    for c in &cases {
        let opts = ReadOptions {
            skip_unknown: c.skip_unknown,
        };
        let got = parse(
            c.input.as_bytes(),
            &opts,
            c.line_cap,
            c.edge_cap,
            c.vertex_cap,
        );
        assert_eq!(
            got,
            Err(ParseError {
                line: c.line,
                kind: c.kind
            }),
            "case {:?}: {:?}",
            c.name,
            c.input
        );
        // The host loader sizes its buffers itself; it must agree on every line-level error.
        let roomy = c.edge_cap == 16 && c.vertex_cap == 16 && c.line_cap == DEFAULT_LINE_CAPACITY;
        if roomy {
            let err = read_graph_from_bytes(c.input.as_bytes(), &opts).unwrap_err();
            assert_eq!(err.line, c.line, "host loader, case {:?}", c.name);
            let text = err.to_string();
            if c.line > 0 {
                assert!(text.starts_with(&format!("<input>:{}: ", c.line)), "{text}");
            }
        }
    }
}

#[test]
fn invalid_utf8_is_reported_as_text_error() {
    let input = b"EDGE_SE2 0 1 1 0 0 1 0 0 1 0 \xff\n";
    let got = parse(input, &ReadOptions::default(), 128, 4, 4);
    assert_eq!(
        got,
        Err(ParseError {
            line: 1,
            kind: K::InvalidText
        })
    );
    // A comment may hold any bytes.
    let ok = parse(
        b"# caf\xe9\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n",
        &ReadOptions::default(),
        128,
        4,
        4,
    );
    assert_eq!(ok, Ok((2, 1)));
}

#[test]
fn skipping_unknown_tags_reads_the_rest() {
    let input = format!("FIX 0\n{E2}\nVERTEX_XY 7 1 2\nEDGE_SE2_XY 1 7 1 2 1 0 1\n{V2}\n");
    // FIX is recognized and skipped (a warning); the landmark tags are unknown.
    let strict = parse(input.as_bytes(), &ReadOptions::default(), 128, 4, 4);
    assert_eq!(
        strict,
        Err(ParseError {
            line: 3,
            kind: K::UnknownTag
        })
    );
    let opts = ReadOptions { skip_unknown: true };
    assert_eq!(parse(input.as_bytes(), &opts, 128, 4, 4), Ok((2, 1)));
    let loaded = read_graph_from_bytes(input.as_bytes(), &opts).unwrap();
    assert_eq!(loaded.summary().skipped, 2);
    assert_eq!(loaded.summary().ignored_tags.count, 1);
    assert_eq!(loaded.summary().warnings(), 1);
    assert_eq!((loaded.n(), loaded.m()), (2, 1));
}

#[test]
fn indefinite_coupling_and_repeated_identical_vertices_are_accepted() {
    let input = format!(
        "{V3}\n{V3}\n{E3}\n{}\n{}\n",
        with(E3, &[(13, "2")]),
        with(E3, &[(1, "1"), (2, "2"), (15, "-3")])
    );
    assert_eq!(
        parse(input.as_bytes(), &ReadOptions::default(), 256, 4, 4),
        Ok((3, 3))
    );
    let loaded = read_graph_from_bytes(input.as_bytes(), &ReadOptions::default()).unwrap();
    let s = loaded.summary();
    assert_eq!(
        (
            s.indefinite_coupling.count,
            s.indefinite_coupling.first_line
        ),
        (2, 4)
    );
    assert_eq!(s.warnings(), 2);
    // The coupled edges get the weights of their blocks alone (identity blocks: kappa 1/2, tau 1).
    for e in loaded.graph().edges() {
        assert_eq!((e.kappa, e.tau), (0.5, 1.0));
    }
}

/// Fails after handing out `ok` bytes.
struct Failing<'a> {
    data: &'a [u8],
    ok: usize,
}

impl embedded_io::ErrorType for Failing<'_> {
    type Error = embedded_io::ErrorKind;
}

impl embedded_io::Read for Failing<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        if self.ok == 0 {
            return Err(embedded_io::ErrorKind::Other);
        }
        let n = buf.len().min(self.ok).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        self.ok -= n;
        Ok(n)
    }
}

#[test]
fn io_failure_reports_the_line_being_read() {
    let text = format!("{E2}\n{E2}\n{E2}\n");
    // Fail in the middle of line 2.
    let reader = Failing {
        data: text.as_bytes(),
        ok: E2.len() + 5,
    };
    let mut edges = [BLANK_EDGE; 4];
    let mut ids = [0u64; 4];
    let mut table = [0u32; 8];
    let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut [], &mut table).unwrap();
    let mut buf = [0u8; 64];
    let err = read_g2o(reader, &mut buf, &mut storage, &ReadOptions::default()).unwrap_err();
    assert_eq!(
        err,
        ParseError {
            line: 2,
            kind: K::Io
        }
    );
    assert_eq!(storage.edge_count(), 1);
}

/// xorshift64: a tiny deterministic generator so the fuzz corpus is the same on every run.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One random edit: overwrite, insert, delete, duplicate a run, or truncate.
fn mutate(rng: &mut XorShift, data: &mut Vec<u8>) {
    const ALPHABET: &[u8] = b"0123456789.-+eE \t\r\n#naifINF_:QUATSEXDGV\x00\xff";
    let pick = |rng: &mut XorShift| {
        if rng.below(4) == 0 {
            rng.next() as u8
        } else {
            ALPHABET[rng.below(ALPHABET.len())]
        }
    };
    let at = rng.below(data.len() + 1);
    match rng.below(5) {
        0 if at < data.len() => data[at] = pick(rng),
        1 => data.insert(at, pick(rng)),
        2 if at < data.len() => {
            data.remove(at);
        }
        3 if at < data.len() => {
            let len = rng.below(40).min(data.len() - at);
            let run: Vec<u8> = data[at..at + len].to_vec();
            let to = rng.below(data.len() + 1);
            data.splice(to..to, run);
        }
        _ => data.truncate(at),
    }
}

#[test]
fn random_mutations_never_panic() {
    let seeds = [
        format!(
            "{V2}\n{}\n{E2}\n{}\n# c\n\n{}\n",
            with(V2, &[(1, "1")]),
            with(E2, &[(1, "1"), (2, "2")]),
            with(E2, &[(1, "2"), (2, "0")])
        ),
        format!(
            "{V3}\r\n{E3}\r\n{}\r\n{}\r\n",
            with(E3, &[(1, "1"), (2, "2"), (9, "0.5"), (6, "0.5")]),
            with(E3, &[(1, "2"), (2, "0"), (13, "0.1")])
        ),
    ];
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let (mut ok, mut err) = (0usize, 0usize);
    for seed in &seeds {
        assert_eq!(
            parse(seed.as_bytes(), &ReadOptions::default(), 256, 8, 8).map(|r| r.1),
            Ok(3)
        );
        for round in 0..2500 {
            let mut data = seed.clone().into_bytes();
            for _ in 0..1 + rng.below(4) {
                mutate(&mut rng, &mut data);
            }
            let lines = data.iter().filter(|&&b| b == b'\n').count() + 1;
            let opts = ReadOptions {
                skip_unknown: round % 2 == 0,
            };
            // Small buffers so capacity and line-length errors are reachable too.
            match parse(
                &data,
                &opts,
                96 + rng.below(64),
                2 + rng.below(3),
                2 + rng.below(3),
            ) {
                Ok((n, m)) => {
                    assert!(n >= 2 && m >= 1);
                    ok += 1;
                }
                Err(e) => {
                    assert!(e.line <= lines, "{e:?} past the last line {lines}");
                    if e.line == 0 {
                        assert!(matches!(e.kind, K::Graph(_)), "{e:?}");
                    }
                    err += 1;
                }
            }
            // The host loader on the same bytes: Ok or a one-line error, never a panic.
            match read_graph_from_bytes(&data, &opts) {
                Ok(g) => assert_eq!(g.graph().m(), g.m()),
                Err(e) => assert!(!e.to_string().contains('\n')),
            }
        }
    }
    // The corpus exercises both outcomes.
    assert!(ok > 100 && err > 100, "ok {ok} err {err}");
    assert_eq!(ok + err, 5000);
}
