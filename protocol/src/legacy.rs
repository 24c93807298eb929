//! The course firmware's own stream: `COBS(f32_le × N) ‖ 0x00`, no CRC, no header.
//!
//! The course's logger sends `{w1, w2, u1, u2}`; other lab versions send other floats, so the
//! station is told the layout (`"w1,w2,u1,u2"`, `_` for a float to ignore). Any other float a
//! student logs is named with its unit, `integral1[V]` or `error1[rad/s]`: a user signal. The
//! robot starts on `START` and stops on `STOP`.

use core::fmt;
use core::str::FromStr;

use crate::cobs::{Accumulator, FrameEnd};

/// Byte that makes the course firmware start streaming (`'A'`).
pub const START: u8 = 0x41;
/// Byte that makes it stop (`'B'`).
pub const STOP: u8 = 0x42;
/// Most floats a layout may name.
pub const MAX_FIELDS: usize = 16;
/// Most user signals (`name[unit]`) a layout may name.
pub const MAX_USER: usize = 8;
/// The longest user signal name and unit, in bytes.
pub const MAX_NAME: usize = 24;
pub const MAX_UNIT: usize = 12;
const MAX_BODY: usize = MAX_FIELDS * 4;
const MAX_ENCODED: usize = corncobs::max_encoded_len(MAX_BODY) - 1;

/// What one float of a legacy frame means. Motor index 0 is motor 1 (left).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// `w1`/`w2`: measured wheel speed, rad/s.
    Speed(u8),
    /// `r1`/`r2`: reference, rad/s.
    Reference(u8),
    /// `u1`/`u2`: applied voltage, V.
    Voltage(u8),
    /// `c1`/`c2`: PI command before the clamp, V.
    Command(u8),
    /// `_`: present on the wire, ignored.
    Ignore,
    /// `name[unit]`: a signal of the student's own, the layout's `n`-th (see [`Layout::users`]).
    User(u8),
}

/// A user signal's name and unit, as the layout names them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UserSignal {
    pub name: heapless::String<MAX_NAME>,
    pub unit: heapless::String<MAX_UNIT>,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (c, m) = match *self {
            Field::Speed(m) => ('w', m),
            Field::Reference(m) => ('r', m),
            Field::Voltage(m) => ('u', m),
            Field::Command(m) => ('c', m),
            Field::Ignore => return f.write_str("_"),
            Field::User(n) => return write!(f, "user{}", n + 1),
        };
        write!(f, "{c}{}", m + 1)
    }
}

/// Why a layout string was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LayoutError {
    Empty,
    TooManyFields,
    /// A token that is not `w1`…`c2` or `_`; `index` counts from 0.
    UnknownField {
        index: usize,
    },
    /// The same field named twice; `index` of the second.
    Duplicate {
        index: usize,
    },
    /// More than [`MAX_USER`] user signals.
    TooManyUsers,
    /// A user signal's name is not a letter then letters, digits or `_`, at most [`MAX_NAME`].
    BadName {
        index: usize,
    },
    /// A user signal's unit is empty, longer than [`MAX_UNIT`] bytes, or not text.
    BadUnit {
        index: usize,
    },
}

impl fmt::Display for LayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LayoutError::Empty => f.write_str("empty layout"),
            LayoutError::TooManyFields => write!(f, "more than {MAX_FIELDS} fields"),
            LayoutError::UnknownField { index } => write!(
                f,
                "field {} is not one of w1 w2 r1 r2 u1 u2 c1 c2 _ (w = speed, r = reference, u = voltage, c = command) \
                 nor a signal of your own with its unit, name[unit] (e.g. integral1[V])",
                index + 1
            ),
            LayoutError::TooManyUsers => write!(f, "more than {MAX_USER} signals of your own"),
            LayoutError::BadName { index } => write!(
                f,
                "field {}: a signal's name is a letter then letters, digits or _, at most {MAX_NAME}",
                index + 1
            ),
            LayoutError::BadUnit { index } => write!(
                f,
                "field {}: a signal's unit is text of 1 to {MAX_UNIT} bytes between [ and ], e.g. [V] or [rad/s]",
                index + 1
            ),
            LayoutError::Duplicate { index } => {
                write!(f, "field {} names a value already named", index + 1)
            }
        }
    }
}

impl core::error::Error for LayoutError {}

/// The order of the floats in a legacy frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    fields: heapless::Vec<Field, MAX_FIELDS>,
    users: heapless::Vec<UserSignal, MAX_USER>,
}

impl Default for Layout {
    fn default() -> Self {
        Self::course()
    }
}

impl Layout {
    /// The course firmware's `{w1, w2, u1, u2}`.
    pub fn course() -> Self {
        let mut fields = heapless::Vec::new();
        for f in [Field::Speed(0), Field::Speed(1), Field::Voltage(0), Field::Voltage(1)] {
            let _ = fields.push(f);
        }
        Layout { fields, users: heapless::Vec::new() }
    }

    pub fn fields(&self) -> &[Field] {
        &self.fields
    }

    /// The user signals, in the order the layout names them (`Field::User(n)` is the `n`-th).
    pub fn users(&self) -> &[UserSignal] {
        &self.users
    }

    /// Body bytes of one frame (before COBS).
    pub fn body_len(&self) -> usize {
        self.fields.len() * 4
    }

    /// Splits a frame body into a sample; `body` must be exactly `body_len()` bytes.
    pub fn parse_body(&self, body: &[u8]) -> Result<LegacySample, LegacyError> {
        if body.len() != self.body_len() {
            return Err(LegacyError::WrongLength { expected: self.body_len(), got: body.len() });
        }
        let mut s = LegacySample::default();
        for (field, chunk) in self.fields.iter().zip(body.chunks_exact(4)) {
            let v = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
            let (slot, m) = match *field {
                Field::Speed(m) => (&mut s.speed_rad_s, m),
                Field::Reference(m) => (&mut s.reference_rad_s, m),
                Field::Voltage(m) => (&mut s.voltage_v, m),
                Field::Command(m) => (&mut s.command_v, m),
                Field::User(n) => {
                    s.user[usize::from(n)] = Some(v);
                    continue;
                }
                Field::Ignore => continue,
            };
            slot[usize::from(m)] = Some(v);
        }
        Ok(s)
    }
}

impl FromStr for Layout {
    type Err = LayoutError;

    /// Comma-separated fields, e.g. `w1,w2,u1,u2` or `w1,w2,_,r1,r2`. Spaces are ignored.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if s.is_empty() {
            return Err(LayoutError::Empty);
        }
        let mut fields: heapless::Vec<Field, MAX_FIELDS> = heapless::Vec::new();
        let mut users: heapless::Vec<UserSignal, MAX_USER> = heapless::Vec::new();
        for (index, token) in s.split(',').map(str::trim).enumerate() {
            let field = match parse_field(token) {
                Some(f) => f,
                None => {
                    let user = parse_user(token, index)?;
                    if users.iter().any(|u| u.name == user.name) {
                        return Err(LayoutError::Duplicate { index });
                    }
                    let n = users.len() as u8;
                    users.push(user).map_err(|_| LayoutError::TooManyUsers)?;
                    Field::User(n)
                }
            };
            if field != Field::Ignore && fields.contains(&field) {
                return Err(LayoutError::Duplicate { index });
            }
            fields.push(field).map_err(|_| LayoutError::TooManyFields)?;
        }
        Ok(Layout { fields, users })
    }
}

/// `name[unit]`: a user signal; the field's `index` for the error.
fn parse_user(token: &str, index: usize) -> Result<UserSignal, LayoutError> {
    let unknown = LayoutError::UnknownField { index };
    let (name, rest) = token.split_once('[').ok_or(unknown.clone())?;
    let unit = rest.strip_suffix(']').ok_or(unknown)?;
    let name = name.trim();
    let good_name = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    let mut n = heapless::String::new();
    if !good_name || n.push_str(name).is_err() {
        return Err(LayoutError::BadName { index });
    }
    let unit = unit.trim();
    let good_unit = !unit.is_empty() && unit.chars().all(|c| !c.is_control() && !matches!(c, '[' | ']' | ','));
    let mut u = heapless::String::new();
    if !good_unit || u.push_str(unit).is_err() {
        return Err(LayoutError::BadUnit { index });
    }
    Ok(UserSignal { name: n, unit: u })
}

fn parse_field(token: &str) -> Option<Field> {
    if token == "_" {
        return Some(Field::Ignore);
    }
    let mut chars = token.chars();
    let (kind, motor) = (chars.next()?, chars.next()?);
    if chars.next().is_some() {
        return None;
    }
    let m = match motor {
        '1' => 0,
        '2' => 1,
        _ => return None,
    };
    Some(match kind.to_ascii_lowercase() {
        'w' => Field::Speed(m),
        'r' => Field::Reference(m),
        'u' => Field::Voltage(m),
        'c' => Field::Command(m),
        _ => return None,
    })
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, field) in self.fields.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            match field {
                Field::User(n) => match self.users.get(usize::from(*n)) {
                    Some(u) => write!(f, "{}[{}]", u.name, u.unit)?,
                    None => write!(f, "{field}")?,
                },
                _ => write!(f, "{field}")?,
            }
        }
        Ok(())
    }
}

/// The values one legacy frame carried; `None` where the layout does not name the field.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegacySample {
    pub speed_rad_s: [Option<f32>; 2],
    pub reference_rad_s: [Option<f32>; 2],
    pub voltage_v: [Option<f32>; 2],
    pub command_v: [Option<f32>; 2],
    /// The layout's user signals, in its order (`Field::User(n)` at `n`).
    pub user: [Option<f32>; MAX_USER],
}

/// Why a legacy frame was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegacyError {
    BadCobs,
    /// The frame holds another number of floats than the layout names: wrong layout, or bytes lost.
    WrongLength {
        expected: usize,
        got: usize,
    },
    TooLong,
}

impl fmt::Display for LegacyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LegacyError::BadCobs => f.write_str("bad COBS encoding"),
            LegacyError::WrongLength { expected, got } => {
                write!(f, "frame of {got} bytes where the layout expects {expected}")
            }
            LegacyError::TooLong => write!(f, "frame longer than {MAX_FIELDS} floats"),
        }
    }
}

impl core::error::Error for LegacyError {}

/// Encodes floats as one legacy frame (delimiter included); returns its length, or `None` if
/// there are more than `MAX_FIELDS` values or `out` is too small.
pub fn encode(values: &[f32], out: &mut [u8]) -> Option<usize> {
    if values.len() > MAX_FIELDS {
        return None;
    }
    let mut body = [0u8; MAX_BODY];
    for (chunk, v) in body.chunks_exact_mut(4).zip(values) {
        chunk.copy_from_slice(&v.to_le_bytes());
    }
    let body = &body[..values.len() * 4];
    if out.len() < corncobs::max_encoded_len(body.len()) {
        return None;
    }
    Some(corncobs::encode_buf(body, out))
}

/// Streaming decoder for legacy frames, same resynchronisation rules as the v1 decoder.
#[derive(Debug, Clone)]
pub struct LegacyDecoder {
    layout: Layout,
    frames: Accumulator<MAX_ENCODED>,
    /// Decoded bytes of the last completed frame, still in the accumulator.
    last_len: usize,
}

impl LegacyDecoder {
    pub fn new(layout: Layout) -> Self {
        LegacyDecoder { layout, frames: Accumulator::new(), last_len: 0 }
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    pub fn reset(&mut self) {
        self.frames.reset();
    }

    /// Takes one byte; returns a result when it ended a non-empty frame.
    pub fn push(&mut self, byte: u8) -> Option<Result<LegacySample, LegacyError>> {
        if byte != 0 {
            self.frames.extend(&[byte]);
            return None;
        }
        self.last_len = 0;
        Some(match self.frames.end()? {
            FrameEnd::TooLong => Err(LegacyError::TooLong),
            FrameEnd::BadCobs => Err(LegacyError::BadCobs),
            FrameEnd::Body(n) => {
                self.last_len = n;
                self.layout.parse_body(self.frames.body(n))
            }
        })
    }

    /// The decoded bytes (the floats) of the frame the last `push` completed, for recorders
    /// that keep the exact bytes; valid until the next `push`.
    pub fn last_body(&self) -> &[u8] {
        self.frames.body(self.last_len)
    }
}
