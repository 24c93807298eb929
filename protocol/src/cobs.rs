//! Gathering COBS frames from a byte stream: the one accumulator behind the protocol v1
//! decoder and the course stream's decoder, which differ only in how they parse a body.
//!
//! It holds at most one frame (`N` bytes, no heap). Bytes of an over-long frame are dropped
//! until the next delimiter, which is then reported once as too long; an empty frame (two
//! delimiters in a row, as senders use to flush a line) is skipped silently.

/// How a frame ended at its delimiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameEnd {
    /// The frame was longer than the accumulator holds; its bytes are gone.
    TooLong,
    /// Not valid COBS.
    BadCobs,
    /// Decoded in place: the body is [`Accumulator::body`] of this many bytes.
    Body(usize),
}

/// Gathers the bytes of one COBS frame at a time.
#[derive(Debug, Clone)]
pub struct Accumulator<const N: usize> {
    buf: [u8; N],
    len: usize,
    overflow: bool,
}

impl<const N: usize> Default for Accumulator<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Accumulator<N> {
    pub const fn new() -> Self {
        Accumulator { buf: [0; N], len: 0, overflow: false }
    }

    /// Bytes held of a frame not yet ended.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Drops a partial frame (after a reconnect, say, when its start belongs to another stream).
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflow = false;
    }

    /// Appends bytes of the current frame (no delimiter among them).
    pub fn extend(&mut self, chunk: &[u8]) {
        let room = N - self.len;
        if chunk.len() > room {
            self.overflow = true;
            return;
        }
        self.buf[self.len..self.len + chunk.len()].copy_from_slice(chunk);
        self.len += chunk.len();
    }

    /// A delimiter arrived: decodes what was gathered since the last one; `None` for an empty
    /// frame.
    pub fn end(&mut self) -> Option<FrameEnd> {
        let (len, overflow) = (self.len, self.overflow);
        self.reset();
        if overflow {
            return Some(FrameEnd::TooLong);
        }
        if len == 0 {
            return None;
        }
        Some(match corncobs::decode_in_place(&mut self.buf[..len]) {
            Ok(n) => FrameEnd::Body(n),
            Err(_) => FrameEnd::BadCobs,
        })
    }

    /// The first `n` decoded bytes, after [`end`](Self::end) returned `Body(n)`; valid until
    /// the next byte is taken.
    pub fn body(&self, n: usize) -> &[u8] {
        &self.buf[..n.min(N)]
    }
}
