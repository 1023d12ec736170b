//! The g2o reader on arbitrary bytes: any input gives a graph or a typed error at a line that
//! exists, never a panic, and the summary's counts add up to the lines read.
//!
//! The first four bytes choose the read chunk size, the line buffer, the edge and vertex
//! capacities and `skip_unknown`, so the reassembly of lines across reads and every capacity error
//! are reachable from small buffers.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sesync_core::g2o::embedded_io::{ErrorType, Read};
use sesync_core::g2o::{read_g2o, ReadOptions};
use sesync_core::graph::id_table_len;
use sesync_core::{Edge, GraphStorage, ParseErrorKind};

/// Hands out at most `chunk` bytes per read.
struct Chunked<'a> {
    data: &'a [u8],
    chunk: usize,
}

impl ErrorType for Chunked<'_> {
    type Error = core::convert::Infallible;
}

impl Read for Chunked<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        let n = self.chunk.min(buf.len()).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

fuzz_target!(|data: &[u8]| {
    let [a, b, c, e, text @ ..] = data else {
        return;
    };
    let chunk = 1 + *a as usize % 64;
    let line_cap = 8 + (*b as usize) * 2; // 8..518, around DEFAULT_LINE_CAPACITY
    let edge_cap = 1 + *c as usize % 32;
    let vertex_cap = 1 + (*e as usize & 0x3f) % 32;
    let opts = ReadOptions {
        skip_unknown: e & 0x80 != 0,
    };
    let keep_poses = e & 0x40 != 0;
    let mut edges = vec![Edge::ZERO; edge_cap];
    let mut ids = vec![0u64; vertex_cap];
    let mut poses = vec![None; if keep_poses { vertex_cap } else { 0 }];
    let mut table = vec![0u32; id_table_len(vertex_cap)];
    let mut buf = vec![0u8; line_cap];
    let mut storage = GraphStorage::new(&mut edges, &mut ids, &mut poses, &mut table)
        .expect("buffers sized by id_table_len");
    let lines = text.iter().filter(|&&x| x == b'\n').count() + 1;
    let reader = Chunked { data: text, chunk };
    match read_g2o(reader, &mut buf, &mut storage, &opts) {
        Ok(s) => {
            assert!(s.lines <= lines, "{} lines read of {lines}", s.lines);
            let counted =
                s.edges + s.vertices + s.blank + s.comments + s.skipped + s.ignored_tags.count;
            assert_eq!(counted, s.lines, "{s:?}");
            assert!(s.indefinite_coupling.count <= s.edges);
            assert_eq!(storage.edge_count(), s.edges);
            if let Ok(g) = storage.finish() {
                assert_eq!(g.m(), s.edges);
                assert!(g.n() >= 2 && g.n() <= vertex_cap);
                for e in g.edges() {
                    assert!(e.kappa > 0.0 && e.kappa.is_finite());
                    assert!(e.tau > 0.0 && e.tau.is_finite());
                }
            }
        }
        Err(err) => {
            assert!(
                err.line >= 1 && err.line <= lines,
                "{err:?} of {lines} lines"
            );
            if let ParseErrorKind::LineTooLong { capacity } = err.kind {
                assert_eq!(capacity, line_cap);
            }
        }
    }
});
