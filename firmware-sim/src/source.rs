//! The byte source a firmware reads a recorded graph from: a UART or a flash page reader that hands
//! out at most a few bytes per call. The core's streaming g2o reader pulls from it through
//! `embedded_io::Read`; the whole file is never handed to the core as one `&str`.

use core::convert::Infallible;

use embedded_io::{ErrorType, Read};

/// Bytes per `read` call by default (a small DMA or FIFO chunk).
pub const DEFAULT_CHUNK: usize = 64;

/// A stream over bytes in (simulated) flash, delivering at most `chunk` bytes per call.
pub struct ChunkedSource<'a> {
    bytes: &'a [u8],
    pos: usize,
    chunk: usize,
    calls: u64,
}

impl<'a> ChunkedSource<'a> {
    /// A stream over `bytes`, `chunk` (at least 1) bytes per call at most.
    pub fn new(bytes: &'a [u8], chunk: usize) -> Self {
        ChunkedSource {
            bytes,
            pos: 0,
            chunk: chunk.max(1),
            calls: 0,
        }
    }

    /// `read` calls served so far.
    pub fn calls(&self) -> u64 {
        self.calls
    }

    /// Bytes delivered so far.
    pub fn delivered(&self) -> usize {
        self.pos
    }
}

impl ErrorType for ChunkedSource<'_> {
    type Error = Infallible;
}

impl Read for ChunkedSource<'_> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        self.calls += 1;
        let rest = self.bytes.get(self.pos..).unwrap_or(&[]);
        let n = rest.len().min(buf.len()).min(self.chunk);
        buf[..n].copy_from_slice(&rest[..n]);
        self.pos += n;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hands_out_small_chunks_until_eof() {
        let data: Vec<u8> = (0..=200u8).collect();
        let mut s = ChunkedSource::new(&data, 64);
        let mut buf = [0u8; 100];
        let mut got = Vec::new();
        loop {
            let n = s.read(&mut buf).unwrap();
            if n == 0 {
                break;
            }
            assert!(n <= 64);
            got.extend_from_slice(&buf[..n]);
        }
        assert_eq!(got, data);
        assert_eq!(s.calls(), 5);
    }
}
