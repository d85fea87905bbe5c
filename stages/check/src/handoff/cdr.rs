//! OMG CDR (XCDR1, little endian) as ROS 2's rmw implementations write it,
//! for the few types the hand-off sends.
//!
//! The rules (DDS-XTypes 1.3 §7.4.1 "XCDR version 1"; rosbag2 stores exactly
//! the bytes the middleware put on the wire):
//! - a 4-byte encapsulation header `00 01 00 00` (CDR_LE, no options);
//! - every primitive aligned to its own size (1, 2, 4 or 8), counted from
//!   the end of that header, not from the start of the buffer;
//! - a string is a `u32` length that includes a trailing NUL, the bytes, the
//!   NUL; a sequence is a `u32` count, then its elements (each aligned);
//!   structs add no padding of their own.
//!
//! The reader is the writer's mirror; it exists so tests and callers can
//! decode a bag back without a ROS installation.

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Builds one CDR message.
pub struct CdrWriter {
    buf: Vec<u8>,
}

impl Default for CdrWriter {
    fn default() -> Self {
        Self::new()
    }
}

impl CdrWriter {
    /// An empty message (just the encapsulation header).
    pub fn new() -> Self {
        Self {
            buf: CDR_LE_HEADER.to_vec(),
        }
    }

    /// Pads with zeros to a multiple of `n`, counted after the header.
    fn align(&mut self, n: usize) {
        let body = self.buf.len() - CDR_LE_HEADER.len();
        let pad = (n - body % n) % n;
        self.buf.resize(self.buf.len() + pad, 0);
    }

    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// A `string` (length with the NUL, bytes, NUL).
    pub fn string(&mut self, s: &str) {
        self.seq_len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// The `u32` count in front of a sequence.
    pub fn seq_len(&mut self, n: usize) {
        self.u32(u32::try_from(n).expect("CDR sequences hold at most 2³² − 1 elements"));
    }

    /// A `float64[]`.
    pub fn f64_seq(&mut self, v: &[f64]) {
        self.seq_len(v.len());
        for x in v {
            self.f64(*x);
        }
    }

    /// The finished message.
    pub fn finish(self) -> Vec<u8> {
        self.buf
    }
}

/// Why a CDR message could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CdrError {
    /// Not little-endian plain CDR.
    #[error("not a little-endian CDR message: encapsulation header {0:02x?}, expected 00 01 00 00")]
    Header(Vec<u8>),
    /// The message ends inside a field.
    #[error("the CDR message ends at byte {at} inside a {what}")]
    Truncated {
        /// Offset, counted from the start of the message.
        at: usize,
        /// The field being read.
        what: &'static str,
    },
    /// A string is not NUL-terminated UTF-8.
    #[error("the string at byte {at} is not NUL-terminated UTF-8")]
    BadString {
        /// Offset of its length.
        at: usize,
    },
    /// A field that must be zero padding is not.
    #[error("non-zero padding at byte {at}")]
    Padding {
        /// Offset.
        at: usize,
    },
}

/// Reads one CDR message, field by field, checking alignment padding.
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Checks the encapsulation header.
    pub fn new(buf: &'a [u8]) -> Result<Self, CdrError> {
        match buf.get(..4) {
            Some(h) if h == CDR_LE_HEADER => Ok(Self { buf, pos: 4 }),
            h => Err(CdrError::Header(h.unwrap_or(buf).to_vec())),
        }
    }

    fn take(&mut self, n: usize, what: &'static str) -> Result<&'a [u8], CdrError> {
        // every field this reader takes is a primitive aligned to its size
        let body = self.pos - CDR_LE_HEADER.len();
        let pad = (n - body % n) % n;
        let end = self.pos + pad + n;
        let bytes = self.buf.get(self.pos..end).ok_or(CdrError::Truncated {
            at: self.buf.len(),
            what,
        })?;
        if bytes[..pad].iter().any(|b| *b != 0) {
            return Err(CdrError::Padding { at: self.pos });
        }
        self.pos = end;
        Ok(&bytes[pad..])
    }

    /// An `int32`.
    pub fn i32(&mut self) -> Result<i32, CdrError> {
        let b = self.take(4, "int32")?;
        Ok(i32::from_le_bytes(b.try_into().expect("4 bytes")))
    }

    /// A `uint32`.
    pub fn u32(&mut self) -> Result<u32, CdrError> {
        let b = self.take(4, "uint32")?;
        Ok(u32::from_le_bytes(b.try_into().expect("4 bytes")))
    }

    /// A `float64`.
    pub fn f64(&mut self) -> Result<f64, CdrError> {
        let b = self.take(8, "float64")?;
        Ok(f64::from_le_bytes(b.try_into().expect("8 bytes")))
    }

    /// A sequence count.
    pub fn seq_len(&mut self) -> Result<usize, CdrError> {
        Ok(self.u32()? as usize)
    }

    /// A `string`.
    pub fn string(&mut self) -> Result<String, CdrError> {
        let at = self.pos;
        let n = self.seq_len()?;
        let end = self.pos + n;
        let bytes = self.buf.get(self.pos..end).ok_or(CdrError::Truncated {
            at: self.buf.len(),
            what: "string",
        })?;
        self.pos = end;
        match bytes.split_last() {
            Some((0, text)) => std::str::from_utf8(text)
                .map(str::to_owned)
                .map_err(|_| CdrError::BadString { at }),
            _ => Err(CdrError::BadString { at }),
        }
    }

    /// A `float64[]`.
    pub fn f64_seq(&mut self) -> Result<Vec<f64>, CdrError> {
        let n = self.seq_len()?;
        (0..n).map(|_| self.f64()).collect()
    }

    /// Bytes left after the last field read.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The alignment is counted after the header: a string of 3 bytes
    /// (length 4 with the NUL) ends at body offset 8, so a float64 follows
    /// without padding; one more byte and it needs 7 bytes of padding.
    #[test]
    fn primitives_align_to_their_size_counted_after_the_header() {
        let mut w = CdrWriter::new();
        w.string("abc");
        w.f64(1.5);
        let b = w.finish();
        assert_eq!(&b[..4], &CDR_LE_HEADER);
        assert_eq!(&b[4..8], &4u32.to_le_bytes());
        assert_eq!(&b[8..12], b"abc\0");
        assert_eq!(&b[12..20], &1.5f64.to_le_bytes());
        assert_eq!(b.len(), 20);

        let mut w = CdrWriter::new();
        w.string("abcd");
        w.f64(-2.0);
        let b = w.finish();
        // body: len (4) + "abcd\0" (5) = 9 → pad to 16
        assert_eq!(&b[8..13], b"abcd\0");
        assert_eq!(&b[13..20], &[0; 7]);
        assert_eq!(&b[20..28], &(-2.0f64).to_le_bytes());
    }

    #[test]
    fn an_int32_after_a_float64_needs_no_padding_and_the_reverse_does() {
        let mut w = CdrWriter::new();
        w.i32(-7);
        w.f64(3.0);
        w.u32(9);
        let b = w.finish();
        // body: i32 at 0, pad 4, f64 at 8, u32 at 16
        assert_eq!(b.len(), 4 + 20);
        assert_eq!(&b[8..12], &[0; 4]);
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.i32().unwrap(), -7);
        assert_eq!(r.f64().unwrap(), 3.0);
        assert_eq!(r.u32().unwrap(), 9);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn sequences_and_strings_round_trip() {
        let mut w = CdrWriter::new();
        w.string("");
        w.f64_seq(&[1.0, 2.0]);
        w.string("lbr_A1");
        w.f64_seq(&[]);
        let b = w.finish();
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.string().unwrap(), "");
        assert_eq!(r.f64_seq().unwrap(), vec![1.0, 2.0]);
        assert_eq!(r.string().unwrap(), "lbr_A1");
        assert_eq!(r.f64_seq().unwrap(), Vec::<f64>::new());
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn the_reader_refuses_a_big_endian_header_a_short_message_and_dirty_padding() {
        assert!(matches!(
            CdrReader::new(&[0, 0, 0, 0, 1]),
            Err(CdrError::Header(_))
        ));
        let mut r = CdrReader::new(&[0, 1, 0, 0, 1, 0]).unwrap();
        assert!(matches!(r.u32(), Err(CdrError::Truncated { .. })));
        let mut w = CdrWriter::new();
        w.i32(1);
        w.f64(1.0);
        let mut b = w.finish();
        b[9] = 1;
        let mut r = CdrReader::new(&b).unwrap();
        r.i32().unwrap();
        assert_eq!(r.f64(), Err(CdrError::Padding { at: 8 }));
    }
}
