//! Runtime support for LCM-encoded messages.
//!
//! The wire format is LCM's: an 8-byte big-endian fingerprint, then the
//! members in declaration order, big-endian, with no tags and no padding
//! (see `shared/design/lcm.md`). Types implementing [`Message`] are emitted
//! by `lcm-gen-rs` from `.lcm` schema files; this crate holds only what
//! that generated code calls, so every process links a small, dependency-free
//! codec.
//!
//! Decoding never panics: short, long or foreign input gives a
//! [`DecodeError`] that says what was wrong and where.

use thiserror::Error;

/// Why a byte buffer could not be decoded as a message.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// The buffer ended before the message did.
    #[error("message truncated: needed {needed} more byte(s) at offset {offset} (buffer is {len} bytes)")]
    Truncated { offset: usize, needed: usize, len: usize },
    /// The fingerprint is not the one of the expected type.
    #[error("fingerprint 0x{found:016x} is not {expected_type} (0x{expected:016x}): a different or outdated type is on this channel")]
    WrongFingerprint { expected_type: &'static str, expected: u64, found: u64 },
    /// Bytes remain after the message was fully decoded.
    #[error("{extra} byte(s) left over after a complete {type_name}: sender and receiver disagree on the schema")]
    TrailingBytes { type_name: &'static str, extra: usize },
    /// A variable-length array's length member is negative or larger than the data.
    #[error("array '{field}' has length {length}, which is negative or larger than the {remaining} byte(s) left")]
    BadLength { field: &'static str, length: i64, remaining: usize },
    /// A string's length prefix is not positive or the string is not NUL-terminated.
    #[error("string at offset {offset} is malformed: {why}")]
    BadString { offset: usize, why: &'static str },
}

/// Why a message could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum EncodeError {
    /// A variable-length array does not have the length its length member declares.
    #[error("array '{field}' has {actual} element(s) but its length member '{length_member}' says {declared}: set it to the array's length")]
    LengthMismatch { field: &'static str, length_member: &'static str, declared: i64, actual: usize },
    /// A string contains a NUL byte, which LCM readers treat as its end.
    #[error("string '{field}' contains a NUL byte, which other LCM readers would cut the string at")]
    StringHasNul { field: &'static str },
    /// A string is longer than LCM's 32-bit length prefix can describe.
    #[error("string '{field}' is too long for LCM ({len} bytes)")]
    StringTooLong { field: &'static str, len: usize },
}

/// A type with an LCM encoding and fingerprint.
pub trait Message: Sized {
    /// `package.type` as in the schema.
    const TYPE_NAME: &'static str;
    /// The recursive fingerprint, as Debian's `lcm-gen` computes it.
    const FINGERPRINT: u64;

    /// Encodes the members (no fingerprint) for use inside another message.
    fn encode_body(&self, out: &mut Encoder) -> Result<(), EncodeError>;
    /// Decodes the members (no fingerprint) of a nested occurrence.
    fn decode_body(input: &mut Decoder<'_>) -> Result<Self, DecodeError>;

    /// Decodes the members into `self`, reusing its strings' and arrays' capacity (the
    /// generated types do; this default allocates). On an error `self` is left part
    /// overwritten: decode into a scratch message and keep it only on success.
    fn decode_body_into(&mut self, input: &mut Decoder<'_>) -> Result<(), DecodeError> {
        *self = Self::decode_body(input)?;
        Ok(())
    }

    /// Decodes a complete message into `self` (see [`Message::decode_body_into`]),
    /// rejecting a foreign fingerprint and leftover bytes as [`Message::decode`] does.
    fn decode_into(&mut self, bytes: &[u8]) -> Result<(), DecodeError> {
        framed::<Self, _>(bytes, |input| self.decode_body_into(input))
    }

    /// Encodes a complete message into `buf` (cleared first), reusing its capacity:
    /// once `buf` has grown to the message's size, encoding allocates nothing.
    fn encode_into(&self, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
        let mut out = Encoder::reusing(std::mem::take(buf));
        out.put_u64(Self::FINGERPRINT);
        let r = self.encode_body(&mut out);
        *buf = out.into_bytes();
        r
    }

    /// Encodes a complete message: fingerprint, then members.
    fn encode(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Encoder::with_capacity(64);
        out.put_u64(Self::FINGERPRINT);
        self.encode_body(&mut out)?;
        Ok(out.into_bytes())
    }

    /// Decodes a complete message, rejecting a foreign fingerprint and leftover bytes.
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        framed::<Self, _>(bytes, Self::decode_body)
    }
}

/// A complete message of `T`: its fingerprint, then `body`, then nothing left over.
fn framed<T: Message, R>(
    bytes: &[u8],
    body: impl FnOnce(&mut Decoder<'_>) -> Result<R, DecodeError>,
) -> Result<R, DecodeError> {
    let mut input = Decoder::new(bytes);
    let found = input.u64()?;
    if found != T::FINGERPRINT {
        return Err(DecodeError::WrongFingerprint { expected_type: T::TYPE_NAME, expected: T::FINGERPRINT, found });
    }
    let out = body(&mut input)?;
    match input.remaining() {
        0 => Ok(out),
        extra => Err(DecodeError::TrailingBytes { type_name: T::TYPE_NAME, extra }),
    }
}

/// Reads the fingerprint (first 8 bytes) of an encoded message, if there are 8 bytes.
pub fn fingerprint_of(bytes: &[u8]) -> Option<u64> {
    bytes.get(..8).map(|b| u64::from_be_bytes(b.try_into().expect("8 bytes")))
}

/// Big-endian writer for message members.
#[derive(Debug, Default)]
pub struct Encoder {
    buf: Vec<u8>,
}

impl Encoder {
    /// An empty encoder with room for `n` bytes.
    pub fn with_capacity(n: usize) -> Self {
        Self { buf: Vec::with_capacity(n) }
    }
    /// An encoder writing into `buf`, emptied (its capacity kept).
    pub fn reusing(mut buf: Vec<u8>) -> Self {
        buf.clear();
        Self { buf }
    }
    /// The bytes written so far.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
    pub fn put_u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    pub fn put_i8(&mut self, v: i8) {
        self.buf.push(v as u8);
    }
    pub fn put_u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    pub fn put_bool(&mut self, v: bool) {
        self.buf.push(u8::from(v));
    }
    pub fn put_i16(&mut self, v: i16) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    pub fn put_i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    pub fn put_i64(&mut self, v: i64) {
        self.buf.extend_from_slice(&v.to_be_bytes());
    }
    pub fn put_f32(&mut self, v: f32) {
        self.buf.extend_from_slice(&v.to_bits().to_be_bytes());
    }
    pub fn put_f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_bits().to_be_bytes());
    }
    /// Writes an LCM string: i32 length including the NUL, the bytes, then 0.
    pub fn put_string(&mut self, v: &str, field: &'static str) -> Result<(), EncodeError> {
        if v.as_bytes().contains(&0) {
            return Err(EncodeError::StringHasNul { field });
        }
        let len = i32::try_from(v.len() + 1).map_err(|_| EncodeError::StringTooLong { field, len: v.len() })?;
        self.put_i32(len);
        self.buf.extend_from_slice(v.as_bytes());
        self.buf.push(0);
        Ok(())
    }
    /// Checks that a variable array matches its length member before it is written.
    pub fn check_len(
        declared: i64,
        actual: usize,
        field: &'static str,
        length_member: &'static str,
    ) -> Result<(), EncodeError> {
        if declared >= 0 && declared as u64 == actual as u64 {
            Ok(())
        } else {
            Err(EncodeError::LengthMismatch { field, length_member, declared, actual })
        }
    }
}

/// Big-endian reader over a received buffer; every read is bounds-checked.
#[derive(Debug, Clone)]
pub struct Decoder<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Decoder<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }
    /// Bytes not yet read.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
    /// Offset of the next byte to read.
    pub fn position(&self) -> usize {
        self.pos
    }
    fn take<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let bytes = self.take_slice(N)?;
        Ok(bytes.try_into().expect("slice of length N"))
    }
    fn take_slice(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if self.remaining() < n {
            return Err(DecodeError::Truncated { offset: self.pos, needed: n - self.remaining(), len: self.buf.len() });
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_be_bytes(self.take()?))
    }
    pub fn i8(&mut self) -> Result<i8, DecodeError> {
        Ok(self.take::<1>()?[0] as i8)
    }
    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take::<1>()?[0])
    }
    /// LCM booleans are one byte; any non-zero value is true, as in lcm-gen's C.
    pub fn bool(&mut self) -> Result<bool, DecodeError> {
        Ok(self.take::<1>()?[0] != 0)
    }
    pub fn i16(&mut self) -> Result<i16, DecodeError> {
        Ok(i16::from_be_bytes(self.take()?))
    }
    pub fn i32(&mut self) -> Result<i32, DecodeError> {
        Ok(i32::from_be_bytes(self.take()?))
    }
    pub fn i64(&mut self) -> Result<i64, DecodeError> {
        Ok(i64::from_be_bytes(self.take()?))
    }
    pub fn f32(&mut self) -> Result<f32, DecodeError> {
        Ok(f32::from_bits(u32::from_be_bytes(self.take()?)))
    }
    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        Ok(f64::from_bits(u64::from_be_bytes(self.take()?)))
    }
    /// Reads an LCM string (i32 length including NUL, bytes, NUL) as UTF-8.
    pub fn string(&mut self) -> Result<String, DecodeError> {
        self.str_slice().map(str::to_string)
    }
    /// A string into `out`, reusing its capacity (no allocation when it fits).
    pub fn string_into(&mut self, out: &mut String) -> Result<(), DecodeError> {
        let text = self.str_slice()?;
        out.clear();
        out.push_str(text);
        Ok(())
    }
    /// An LCM string's text, borrowed from the input.
    fn str_slice(&mut self) -> Result<&'a str, DecodeError> {
        let offset = self.pos;
        let len = self.i32()?;
        if len < 1 {
            return Err(DecodeError::BadString { offset, why: "length prefix is not positive" });
        }
        let bytes = self.take_slice(len as usize)?;
        let (last, text) = bytes.split_last().expect("len >= 1");
        if *last != 0 {
            return Err(DecodeError::BadString { offset, why: "not NUL-terminated" });
        }
        std::str::from_utf8(text).map_err(|_| DecodeError::BadString { offset, why: "not valid UTF-8" })
    }
    /// Validates a variable array length: non-negative and, with each element
    /// taking at least `min_elem_bytes`, no larger than what is left. This keeps
    /// a forged length from causing a huge allocation.
    pub fn array_len(&self, length: i64, min_elem_bytes: usize, field: &'static str) -> Result<usize, DecodeError> {
        let remaining = self.remaining();
        let fits = length >= 0 && (length as u64).saturating_mul(min_elem_bytes.max(1) as u64) <= remaining as u64;
        if fits {
            Ok(length as usize)
        } else {
            Err(DecodeError::BadLength { field, length, remaining })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn string_round_trip_and_errors() {
        let mut e = Encoder::default();
        e.put_string("hi", "s").unwrap();
        let bytes = e.into_bytes();
        assert_eq!(bytes, [0, 0, 0, 3, b'h', b'i', 0]);
        assert_eq!(Decoder::new(&bytes).string().unwrap(), "hi");
        assert!(matches!(Decoder::new(&[0, 0, 0, 0]).string(), Err(DecodeError::BadString { .. })));
        assert!(matches!(
            Decoder::new(&[0, 0, 0, 2, b'a', b'b']).string(),
            Err(DecodeError::BadString { why: "not NUL-terminated", .. })
        ));
        assert!(matches!(Decoder::new(&[0x7f, 0, 0, 0, b'a']).string(), Err(DecodeError::Truncated { .. })));
        let mut e = Encoder::default();
        assert!(e.put_string("a\0b", "s").is_err());
    }

    #[test]
    fn array_len_rejects_forged_lengths() {
        let d = Decoder::new(&[0; 16]);
        assert_eq!(d.array_len(4, 4, "a").unwrap(), 4);
        assert!(d.array_len(5, 4, "a").is_err());
        assert!(d.array_len(-1, 1, "a").is_err());
        assert!(d.array_len(i64::MAX, 8, "a").is_err());
    }

    #[test]
    fn length_mismatch_is_an_encode_error() {
        assert!(Encoder::check_len(2, 2, "a", "n").is_ok());
        assert!(Encoder::check_len(3, 2, "a", "n").is_err());
        assert!(Encoder::check_len(-1, 0, "a", "n").is_err());
    }
}

/// What a generated schema says about one of its types, for tables and tools.
#[derive(Debug, Clone, Copy)]
pub struct TypeInfo {
    /// `package.type`.
    pub name: &'static str,
    pub fingerprint: u64,
    /// Decodes a complete message of this type and encodes it again.
    pub reencode: fn(&[u8]) -> Result<Vec<u8>, String>,
}

impl TypeInfo {
    pub const fn of<T: Message>() -> TypeInfo {
        TypeInfo { name: T::TYPE_NAME, fingerprint: T::FINGERPRINT, reencode: reencode::<T> }
    }
}

fn reencode<T: Message>(bytes: &[u8]) -> Result<Vec<u8>, String> {
    let msg = T::decode(bytes).map_err(|e| e.to_string())?;
    msg.encode().map_err(|e| e.to_string())
}
