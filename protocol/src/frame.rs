//! Protocol v1 framing: `COBS(body) ‖ 0x00` with `body = postcard(message) ‖ crc32_le(postcard)`.
//!
//! The CRC is CRC-32/ISO-HDLC (zlib's), appended little-endian, exactly what postcard's
//! `use-crc` flavour produces. COBS guarantees the only `0x00` on the wire is the delimiter, so a
//! receiver that joins mid-stream or loses bytes resynchronises at the next `0x00`.

use core::fmt;
use core::marker::PhantomData;

use crate::cobs::{Accumulator, FrameEnd};
use crate::messages::Message;

/// Longest accepted decoded body (postcard bytes + 4 CRC bytes).
pub const MAX_BODY_LEN: usize = 128;
/// Longest frame on the wire, delimiter included.
pub const MAX_FRAME_LEN: usize = corncobs::max_encoded_len(MAX_BODY_LEN);
const MAX_ENCODED_LEN: usize = MAX_FRAME_LEN - 1;
const CRC_LEN: usize = 4;

// On the host, slice-by-16 tables (16 KiB) make the CRC ~8x faster than the bytewise table: the
// station decodes millions of frames when replaying. On the robot (no OS) the bytewise table
// (1 KiB) keeps the shim inside its 64 KB of flash, and a 50-byte frame costs a few hundred
// cycles a tick either way. Same polynomial, same bytes.
#[cfg(not(target_os = "none"))]
type CrcTable = crc::Table<16>;
#[cfg(target_os = "none")]
type CrcTable = crc::Table<1>;
static CRC32: crc::Crc<u32, CrcTable> = crc::Crc::<u32, CrcTable>::new(&crc::CRC_32_ISO_HDLC);

/// Why a frame was rejected. The decoder reports it and carries on at the next `0x00`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// The bytes between two delimiters are not valid COBS.
    BadCobs,
    /// The CRC does not match (or the body is too short to hold one).
    BadCrc,
    /// More than `MAX_BODY_LEN` bytes before the delimiter.
    TooLong,
    /// The CRC matched but the variant index is beyond what this side knows: a newer peer.
    /// `seq` is the varint after the tag, which every command carries first.
    UnknownVariant { tag: u32, seq: Option<u16> },
    /// The CRC matched and the variant is known, but its fields do not parse.
    Malformed { tag: u32, seq: Option<u16> },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::BadCobs => f.write_str("bad COBS encoding"),
            FrameError::BadCrc => f.write_str("bad CRC"),
            FrameError::TooLong => write!(f, "frame longer than {MAX_BODY_LEN} bytes"),
            FrameError::UnknownVariant { tag, .. } => write!(f, "unknown message variant {tag}"),
            FrameError::Malformed { tag, .. } => write!(f, "malformed fields in variant {tag}"),
        }
    }
}

impl core::error::Error for FrameError {}

/// Why a message could not be framed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The message serialises to more than `MAX_BODY_LEN` bytes.
    TooLong,
    /// The output buffer is smaller than the frame.
    BufferTooSmall,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::TooLong => write!(f, "message longer than {MAX_BODY_LEN} bytes"),
            EncodeError::BufferTooSmall => f.write_str("output buffer too small for the frame"),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Serialises `msg` into `body` as `postcard ‖ crc32_le`; returns the body length.
/// This is what `/raw/*` recordings and the golden vectors hold before COBS.
pub fn encode_body<M: Message>(msg: &M, body: &mut [u8; MAX_BODY_LEN]) -> Result<usize, EncodeError> {
    let n = postcard::to_slice(msg, &mut body[..MAX_BODY_LEN - CRC_LEN]).map_err(|_| EncodeError::TooLong)?.len();
    let crc = CRC32.checksum(&body[..n]);
    body[n..n + CRC_LEN].copy_from_slice(&crc.to_le_bytes());
    Ok(n + CRC_LEN)
}

/// Encodes `msg` as a complete frame (delimiter included) into `out`; returns its length.
/// `MAX_FRAME_LEN` bytes are always enough.
pub fn encode<M: Message>(msg: &M, out: &mut [u8]) -> Result<usize, EncodeError> {
    let mut body = [0u8; MAX_BODY_LEN];
    let n = encode_body(msg, &mut body)?;
    let body = &body[..n];
    if out.len() < corncobs::max_encoded_len(n) {
        return Err(EncodeError::BufferTooSmall);
    }
    // Includes the 0x00 delimiter.
    Ok(corncobs::encode_buf(body, out))
}

/// Encodes `msg` as one frame on the stack and hands it to `send`: what every sender does
/// (firmware replies, samples, the station's commands), written once. An error means the
/// message does not fit a frame, which no protocol message does; callers drop it.
pub fn with_frame<M: Message, R>(msg: &M, send: impl FnOnce(&[u8]) -> R) -> Result<R, EncodeError> {
    let mut frame = [0u8; MAX_FRAME_LEN];
    let n = encode(msg, &mut frame)?;
    Ok(send(&frame[..n]))
}

/// Parses a decoded body (`postcard ‖ crc`): checks the CRC, then the variant, then the fields.
pub fn decode_body<M: Message>(body: &[u8]) -> Result<M, FrameError> {
    if body.len() > MAX_BODY_LEN {
        return Err(FrameError::TooLong);
    }
    if body.len() <= CRC_LEN {
        return Err(FrameError::BadCrc);
    }
    let (payload, crc) = body.split_at(body.len() - CRC_LEN);
    let expected = CRC32.checksum(payload).to_le_bytes();
    if crc != expected {
        return Err(FrameError::BadCrc);
    }
    let (tag, rest) = read_varint(payload).ok_or(FrameError::Malformed { tag: u32::MAX, seq: None })?;
    let tag = u32::try_from(tag).map_err(|_| FrameError::UnknownVariant { tag: u32::MAX, seq: None })?;
    let seq = read_varint(rest).and_then(|(s, _)| u16::try_from(s).ok());
    if tag >= M::VARIANTS {
        return Err(FrameError::UnknownVariant { tag, seq });
    }
    match postcard::take_from_bytes::<M>(payload) {
        Ok((msg, [])) => Ok(msg),
        // Trailing bytes mean the sender's layout differs from ours: as untrustworthy as bad fields.
        Ok(_) | Err(_) => Err(FrameError::Malformed { tag, seq }),
    }
}

/// Decodes one frame's COBS bytes (without the delimiter) in place.
pub fn decode_frame<M: Message>(encoded: &mut [u8]) -> Result<M, FrameError> {
    if encoded.len() > MAX_ENCODED_LEN {
        return Err(FrameError::TooLong);
    }
    let n = corncobs::decode_in_place(encoded).map_err(|_| FrameError::BadCobs)?;
    decode_body(&encoded[..n])
}

/// A postcard varint (LEB128, at most 10 bytes for u64).
fn read_varint(bytes: &[u8]) -> Option<(u64, &[u8])> {
    let mut value: u64 = 0;
    for (i, &b) in bytes.iter().enumerate().take(10) {
        value |= u64::from(b & 0x7f) << (7 * i);
        if b & 0x80 == 0 {
            return Some((value, &bytes[i + 1..]));
        }
    }
    None
}

/// Streaming decoder: feed bytes in any chunking, get messages or typed errors.
///
/// It holds at most one frame (`MAX_FRAME_LEN` bytes, no heap). Bytes of an over-long frame are
/// dropped until the next delimiter, which is reported once as `TooLong`; an empty frame (two
/// delimiters in a row, as senders use to flush a line) is skipped silently.
#[derive(Clone)]
pub struct Decoder<M> {
    frames: Accumulator<MAX_ENCODED_LEN>,
    _message: PhantomData<fn() -> M>,
}

impl<M> fmt::Debug for Decoder<M> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Decoder").field("pending", &self.frames.pending()).finish()
    }
}

impl<M: Message> Default for Decoder<M> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: Message> Decoder<M> {
    pub const fn new() -> Self {
        Decoder { frames: Accumulator::new(), _message: PhantomData }
    }

    /// Bytes held of a frame not yet ended.
    pub fn pending(&self) -> usize {
        self.frames.pending()
    }

    /// Drops a partial frame (after a reconnect, say, when its start belongs to another stream).
    pub fn reset(&mut self) {
        self.frames.reset();
    }

    /// Takes one byte; returns a result when it ended a non-empty frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<M, FrameError>> {
        if byte == 0 {
            self.end_frame()
        } else {
            self.extend(&[byte]);
            None
        }
    }

    fn extend(&mut self, chunk: &[u8]) {
        self.frames.extend(chunk);
    }

    /// A delimiter arrived: decodes what was gathered since the last one.
    fn end_frame(&mut self) -> Option<Result<M, FrameError>> {
        self.end_frame_with_body().map(|(r, _)| r)
    }

    /// Like `end_frame`, also returning how many decoded body bytes the accumulator now holds
    /// (0 when the frame was too long or not COBS).
    fn end_frame_with_body(&mut self) -> Option<(Result<M, FrameError>, usize)> {
        Some(match self.frames.end()? {
            FrameEnd::TooLong => (Err(FrameError::TooLong), 0),
            FrameEnd::BadCobs => (Err(FrameError::BadCobs), 0),
            FrameEnd::Body(n) => (decode_body(self.frames.body(n)), n),
        })
    }

    /// Like [`Self::feed`], but hands `f` each frame's decoded body — postcard ‖ CRC exactly as
    /// received — with its result, for a recorder that keeps the raw bytes.
    pub fn feed_each(&mut self, mut bytes: &[u8], mut f: impl FnMut(Result<M, FrameError>, &[u8])) {
        while !bytes.is_empty() {
            let Some(end) = bytes.iter().position(|&b| b == 0) else {
                self.extend(bytes);
                return;
            };
            self.extend(&bytes[..end]);
            bytes = &bytes[end + 1..];
            if let Some((result, n)) = self.end_frame_with_body() {
                f(result, self.frames.body(n));
            }
        }
    }

    /// Iterates over the results of the frames that `bytes` completes.
    pub fn feed<'a>(&'a mut self, bytes: &'a [u8]) -> Feed<'a, M> {
        Feed { decoder: self, bytes }
    }
}

/// Iterator returned by [`Decoder::feed`].
#[derive(Debug)]
pub struct Feed<'a, M> {
    decoder: &'a mut Decoder<M>,
    bytes: &'a [u8],
}

impl<M: Message> Iterator for Feed<'_, M> {
    type Item = Result<M, FrameError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.bytes.is_empty() {
            let Some(end) = self.bytes.iter().position(|&b| b == 0) else {
                self.decoder.extend(self.bytes);
                self.bytes = &[];
                return None;
            };
            let (frame, rest) = (&self.bytes[..end], &self.bytes[end + 1..]);
            self.bytes = rest;
            self.decoder.extend(frame);
            let result = self.decoder.end_frame();
            if result.is_some() {
                return result;
            }
        }
        None
    }
}
