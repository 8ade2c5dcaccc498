//! A small, bounds-checked CDR codec: the serialisation of ROS 2 messages (OMG CDR, "XCDR1",
//! as Fast-CDR writes it for rmw_zenoh and rmw_fastrtps).
//!
//! A payload is a 4-byte encapsulation header — `00 01` (plain CDR, little-endian) and two
//! option bytes — then the message. Every primitive is aligned to its own size (8 at most)
//! relative to the first byte after the header. A string is a `u32` length that counts its
//! terminating NUL, the bytes, the NUL. A sequence `T[]` is a `u32` count then the elements; a
//! fixed array `T[N]` has no count.
//!
//! What the reader refuses, by name, and never panics on: a payload shorter than what it
//! announces (truncated anywhere), a sequence count that cannot fit in the bytes left (so a
//! count of 4 billion allocates nothing), a string without its NUL or not UTF-8, and any
//! encapsulation but `00 01`. Big-endian CDR (`00 00`) is refused too: rmw_zenoh writes in
//! the host's byte order and every platform ROS 2 supports is little-endian, so a big-endian
//! payload is a sender this agent has never been checked against — better named than
//! misread. Bytes after the message are ignored, as Fast-CDR does.

use thiserror::Error;

/// The header of every payload this crate writes: plain CDR, little-endian, no options.
pub const ENCAPSULATION_CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a payload could not be read. `at` offsets count from the payload's first byte
/// (the header included), as a hex dump of the sample shows it.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CdrError {
    #[error("{len} bytes: too short for the 4-byte CDR encapsulation header")]
    NoHeader { len: usize },
    #[error(
        "big-endian CDR (encapsulation 00 00) is not accepted: rmw_zenoh publishes little-endian \
         CDR (00 01) on every platform ROS 2 supports"
    )]
    BigEndian,
    #[error("encapsulation {0:02x} {1:02x}: only plain little-endian CDR (00 01) is accepted")]
    Encapsulation(u8, u8),
    #[error("truncated: `{what}` needs {need} bytes at offset {at}, the payload ends at {len}")]
    Truncated {
        what: &'static str,
        at: usize,
        need: usize,
        len: usize,
    },
    #[error("`{what}`: {count} elements of {size} bytes cannot fit in the {left} bytes left")]
    TooLong {
        what: &'static str,
        count: u32,
        size: usize,
        left: usize,
    },
    #[error("`{what}`: a string without its terminating NUL")]
    Unterminated { what: &'static str },
    #[error("`{what}`: the string is not UTF-8")]
    NotUtf8 { what: &'static str },
}

/// Reads one payload, front to back.
#[derive(Debug)]
pub struct CdrReader<'a> {
    /// the whole payload, header included
    bytes: &'a [u8],
    /// next byte to read, an index into `bytes`
    pos: usize,
}

/// Alignment is relative to the first byte after the 4-byte header.
const BODY: usize = 4;

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header and starts reading after it.
    pub fn new(bytes: &'a [u8]) -> Result<Self, CdrError> {
        let Some(header) = bytes.get(..BODY) else {
            return Err(CdrError::NoHeader { len: bytes.len() });
        };
        match (header[0], header[1]) {
            (0x00, 0x01) => Ok(Self { bytes, pos: BODY }),
            (0x00, 0x00) => Err(CdrError::BigEndian),
            (a, b) => Err(CdrError::Encapsulation(a, b)),
        }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }

    fn align(&mut self, size: usize) {
        let offset = self.pos - BODY;
        self.pos += (size - offset % size) % size;
    }

    fn take(
        &mut self,
        what: &'static str,
        size: usize,
        align: usize,
    ) -> Result<&'a [u8], CdrError> {
        self.align(align);
        let end = self.pos.checked_add(size);
        match end.and_then(|end| self.bytes.get(self.pos..end)) {
            Some(slice) => {
                self.pos += size;
                Ok(slice)
            }
            None => Err(CdrError::Truncated {
                what,
                at: self.pos,
                need: size,
                len: self.bytes.len(),
            }),
        }
    }

    fn array<const N: usize>(&mut self, what: &'static str) -> Result<[u8; N], CdrError> {
        let slice = self.take(what, N, N)?;
        let mut out = [0u8; N];
        out.copy_from_slice(slice);
        Ok(out)
    }

    pub fn u8(&mut self, what: &'static str) -> Result<u8, CdrError> {
        Ok(self.array::<1>(what)?[0])
    }

    pub fn i8(&mut self, what: &'static str) -> Result<i8, CdrError> {
        Ok(i8::from_le_bytes(self.array(what)?))
    }

    pub fn i32(&mut self, what: &'static str) -> Result<i32, CdrError> {
        Ok(i32::from_le_bytes(self.array(what)?))
    }

    pub fn u32(&mut self, what: &'static str) -> Result<u32, CdrError> {
        Ok(u32::from_le_bytes(self.array(what)?))
    }

    pub fn f32(&mut self, what: &'static str) -> Result<f32, CdrError> {
        Ok(f32::from_le_bytes(self.array(what)?))
    }

    pub fn f64(&mut self, what: &'static str) -> Result<f64, CdrError> {
        Ok(f64::from_le_bytes(self.array(what)?))
    }

    /// A fixed array of `f64` (`float64[N]`: no count).
    pub fn f64_array<const N: usize>(&mut self, what: &'static str) -> Result<[f64; N], CdrError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64(what)?;
        }
        Ok(out)
    }

    /// A string: `u32` length counting the NUL, the bytes, the NUL. A length of 0 (which
    /// some writers use for an empty string) reads as empty.
    pub fn string(&mut self, what: &'static str) -> Result<String, CdrError> {
        let len = self.u32(what)? as usize;
        if len == 0 {
            return Ok(String::new());
        }
        if len > self.remaining() {
            return Err(CdrError::Truncated {
                what,
                at: self.pos,
                need: len,
                len: self.bytes.len(),
            });
        }
        let bytes = self.take(what, len, 1)?;
        let Some((&0, text)) = bytes.split_last() else {
            return Err(CdrError::Unterminated { what });
        };
        String::from_utf8(text.to_vec()).map_err(|_| CdrError::NotUtf8 { what })
    }

    /// The count of a sequence whose elements take at least `min_size` bytes each, checked
    /// against the bytes left so that no count can make the caller allocate more than the
    /// payload holds.
    pub fn sequence_len(&mut self, what: &'static str, min_size: usize) -> Result<usize, CdrError> {
        let count = self.u32(what)?;
        let fits = (count as usize)
            .checked_mul(min_size.max(1))
            .is_some_and(|bytes| bytes <= self.remaining());
        if fits {
            Ok(count as usize)
        } else {
            Err(CdrError::TooLong {
                what,
                count,
                size: min_size.max(1),
                left: self.remaining(),
            })
        }
    }

    /// `float32[]`.
    pub fn f32_sequence(&mut self, what: &'static str) -> Result<Vec<f32>, CdrError> {
        let n = self.sequence_len(what, 4)?;
        let bytes = self.take(what, n * 4, 4)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }

    /// `int32[]`.
    pub fn i32_sequence(&mut self, what: &'static str) -> Result<Vec<i32>, CdrError> {
        let n = self.sequence_len(what, 4)?;
        let bytes = self.take(what, n * 4, 4)?;
        Ok(bytes
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect())
    }

    /// `int8[]`.
    pub fn i8_sequence(&mut self, what: &'static str) -> Result<Vec<i8>, CdrError> {
        let n = self.sequence_len(what, 1)?;
        let bytes = self.take(what, n, 1)?;
        Ok(bytes.iter().map(|&b| b as i8).collect())
    }
}

/// Writes one payload (little-endian, header first).
#[derive(Debug, Clone)]
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    pub fn new() -> Self {
        Self::with_capacity(64)
    }

    /// A writer with room for `bytes` bytes of message.
    pub fn with_capacity(bytes: usize) -> Self {
        let mut buf = Vec::with_capacity(BODY + bytes);
        buf.extend_from_slice(&ENCAPSULATION_CDR_LE);
        Self { buf }
    }

    fn align(&mut self, size: usize) {
        let offset = self.buf.len() - BODY;
        let pad = (size - offset % size) % size;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }

    pub fn i8(&mut self, v: i8) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f32(&mut self, v: f32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    pub fn f64_array(&mut self, values: &[f64]) {
        for &v in values {
            self.f64(v);
        }
    }

    /// A sequence count. Panics never: a count past `u32::MAX` cannot be written in CDR, and
    /// the messages of this crate never hold one (it is clamped, and the payload then
    /// fails to decode on the other side rather than be misread).
    fn count(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    pub fn string(&mut self, s: &str) {
        self.count(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    pub fn sequence_len(&mut self, n: usize) {
        self.count(n);
    }

    pub fn f32_sequence(&mut self, values: &[f32]) {
        self.count(values.len());
        for &v in values {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    }

    pub fn i32_sequence(&mut self, values: &[i32]) {
        self.count(values.len());
        for &v in values {
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
    }

    pub fn i8_sequence(&mut self, values: &[i8]) {
        self.count(values.len());
        self.buf.extend(values.iter().map(|&v| v as u8));
    }

    /// The payload, header included.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_is_relative_to_the_body() {
        let mut w = CdrWriter::new();
        w.u8(7);
        w.f64(1.5);
        let bytes = w.finish();
        // header, one byte, seven bytes of padding, then the f64
        assert_eq!(bytes.len(), 4 + 8 + 8);
        assert_eq!(&bytes[4..12], &[7, 0, 0, 0, 0, 0, 0, 0]);
        let mut r = CdrReader::new(&bytes).expect("header");
        assert_eq!(r.u8("a"), Ok(7));
        assert_eq!(r.f64("b"), Ok(1.5));
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn strings_count_their_nul() {
        let mut w = CdrWriter::new();
        w.string("laser");
        let bytes = w.finish();
        assert_eq!(&bytes[4..], &[6, 0, 0, 0, b'l', b'a', b's', b'e', b'r', 0]);
        let mut r = CdrReader::new(&bytes).expect("header");
        assert_eq!(r.string("frame_id").as_deref(), Ok("laser"));
    }

    #[test]
    fn header_problems_are_named() {
        assert_eq!(
            CdrReader::new(&[0, 1]).err(),
            Some(CdrError::NoHeader { len: 2 })
        );
        assert_eq!(
            CdrReader::new(&[0, 0, 0, 0]).err(),
            Some(CdrError::BigEndian)
        );
        assert_eq!(
            CdrReader::new(&[0, 3, 0, 0]).err(),
            Some(CdrError::Encapsulation(0, 3))
        );
        // the option bytes are not checked
        assert!(CdrReader::new(&[0, 1, 0, 3]).is_ok());
    }

    #[test]
    fn a_huge_count_allocates_nothing_and_is_refused() {
        let mut bytes = ENCAPSULATION_CDR_LE.to_vec();
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        bytes.extend_from_slice(&[0; 8]);
        let mut r = CdrReader::new(&bytes).expect("header");
        assert_eq!(
            r.f32_sequence("ranges"),
            Err(CdrError::TooLong {
                what: "ranges",
                count: u32::MAX,
                size: 4,
                left: 8
            })
        );
    }

    #[test]
    fn string_faults_are_named() {
        let mut bytes = ENCAPSULATION_CDR_LE.to_vec();
        bytes.extend_from_slice(&3u32.to_le_bytes());
        bytes.extend_from_slice(b"abc");
        let mut r = CdrReader::new(&bytes).expect("header");
        assert_eq!(r.string("s"), Err(CdrError::Unterminated { what: "s" }));

        let mut bytes = ENCAPSULATION_CDR_LE.to_vec();
        bytes.extend_from_slice(&3u32.to_le_bytes());
        bytes.extend_from_slice(&[0xff, 0xfe, 0]);
        let mut r = CdrReader::new(&bytes).expect("header");
        assert_eq!(r.string("s"), Err(CdrError::NotUtf8 { what: "s" }));

        let mut bytes = ENCAPSULATION_CDR_LE.to_vec();
        bytes.extend_from_slice(&4_000_000_000u32.to_le_bytes());
        let mut r = CdrReader::new(&bytes).expect("header");
        assert!(matches!(r.string("s"), Err(CdrError::Truncated { .. })));
    }
}
