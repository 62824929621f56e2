//! Frame kinds and the un-stuffed frame body: `kind, seq, payload, crc` (before COBS).
//!
//! [`encode`](crate::encode()) and the [`Decoder`](crate::Decoder) add and remove the COBS
//! layer and the delimiters; everything about what a body means and when it is refused lives
//! here, so the two directions cannot disagree.

use core::fmt;

use crc::{Crc, CRC_32_ISCSI};
use zerocopy::{FromBytes, IntoBytes};

use crate::payload::{Command, CommandWire, Hello, HelloWire, PayloadError, State, StateWire};

/// CRC-32C (Castagnoli). Chosen over the zip CRC-32 for its larger Hamming distance at frame
/// lengths like ours; the table is built at compile time (1 KiB of flash on the board).
const CRC32C: Crc<u32> = Crc::<u32>::new(&CRC_32_ISCSI);

/// Bytes before the payload: kind (1) and seq (4).
pub const HEADER_LEN: usize = 5;
/// Bytes of CRC after the payload.
pub const CRC_LEN: usize = 4;

/// The payload kinds this version knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    /// [`Hello`], both directions.
    Hello = 0x01,
    /// [`State`], board → host.
    State = 0x02,
    /// [`Command`], host → board.
    Command = 0x03,
}

impl Kind {
    /// Every kind, for code that needs to go through them all.
    pub const ALL: [Kind; 3] = [Kind::Hello, Kind::State, Kind::Command];

    /// The kind for a wire byte, `None` for kinds this version does not know.
    pub const fn from_u8(byte: u8) -> Option<Kind> {
        match byte {
            0x01 => Some(Kind::Hello),
            0x02 => Some(Kind::State),
            0x03 => Some(Kind::Command),
            _ => None,
        }
    }

    /// Payload length in bytes; every frame of this kind has exactly this payload.
    pub const fn payload_len(self) -> usize {
        match self {
            Kind::Hello => Hello::SIZE,
            Kind::State => State::SIZE,
            Kind::Command => Command::SIZE,
        }
    }

    /// Body length before COBS: header + payload + CRC.
    pub const fn body_len(self) -> usize {
        HEADER_LEN + self.payload_len() + CRC_LEN
    }

    /// Length on the wire, both delimiters included.
    pub const fn wire_len(self) -> usize {
        // COBS adds one byte per started run of 254 non-zero bytes, and at least one; the
        // assertion below keeps every body under 254 so it is always exactly one.
        self.body_len() + 1 + 2
    }
}

/// Longest body before COBS.
pub(crate) const MAX_BODY: usize = max_body_len();

/// Longest COBS-encoded body (between the delimiters), the decoder's buffer size.
pub(crate) const MAX_STUFFED: usize = MAX_BODY + 1;

const fn max_body_len() -> usize {
    let mut max = 0;
    let mut i = 0;
    while i < Kind::ALL.len() {
        if Kind::ALL[i].body_len() > max {
            max = Kind::ALL[i].body_len();
        }
        i += 1;
    }
    max
}

/// Longest frame on the wire; see [`MAX_FRAME`](crate::MAX_FRAME).
pub(crate) const fn max_wire_len() -> usize {
    MAX_STUFFED + 2
}

const _: () = assert!(MAX_BODY < 254, "Kind::wire_len assumes one byte of COBS overhead");
const _: () = assert!(cobs::max_encoding_length(MAX_BODY) == MAX_STUFFED);

/// One decoded frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Frame {
    /// Who the sender is and which protocol it speaks.
    Hello(Hello),
    /// Board measurements.
    State(State),
    /// Host command.
    Command(Command),
}

impl Frame {
    /// This frame's kind.
    pub const fn kind(&self) -> Kind {
        match self {
            Frame::Hello(_) => Kind::Hello,
            Frame::State(_) => Kind::State,
            Frame::Command(_) => Kind::Command,
        }
    }

    /// Length on the wire, both delimiters included.
    pub const fn wire_len(&self) -> usize {
        self.kind().wire_len()
    }
}

/// Why a frame body was refused. [`Decoder`](crate::Decoder) counts these in
/// [`DecoderStats`](crate::DecoderStats); [`decode_body`](crate::decode_body) returns them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameError {
    /// The bytes between the delimiters are not valid COBS.
    Cobs,
    /// The bytes between the delimiters are longer than any frame of a known kind.
    Oversize {
        /// Stuffed length seen (saturates at the buffer size + 1 in the streaming decoder).
        len: usize,
    },
    /// Too short to hold a header and a CRC.
    TooShort {
        /// Body length after COBS.
        len: usize,
    },
    /// The CRC does not match the contents.
    Crc {
        /// CRC carried by the frame.
        received: u32,
        /// CRC computed over the frame.
        computed: u32,
    },
    /// The CRC is right but this version does not know the kind (a newer peer).
    UnknownKind(u8),
    /// The body length is not the one of its kind.
    Length {
        /// The frame's kind.
        kind: Kind,
        /// Body length after COBS.
        len: usize,
    },
    /// Hello with a role byte other than board (0) or host (1).
    Role(u8),
    /// Command with non-zero padding bytes.
    Reserved,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::Cobs => f.write_str("invalid COBS encoding"),
            FrameError::Oversize { len } => write!(
                f,
                "frame of {len} stuffed bytes is longer than the longest known frame \
                 ({MAX_STUFFED})"
            ),
            FrameError::TooShort { len } => write!(
                f,
                "frame of {len} bytes is shorter than header and CRC ({})",
                HEADER_LEN + CRC_LEN
            ),
            FrameError::Crc { received, computed } => write!(
                f,
                "CRC mismatch: frame carries {received:#010x}, contents give {computed:#010x}"
            ),
            FrameError::UnknownKind(k) => write!(f, "unknown frame kind {k:#04x}"),
            FrameError::Length { kind, len } => {
                write!(f, "{kind:?} frame of {len} bytes, expected {}", kind.body_len())
            }
            FrameError::Role(r) => write!(f, "hello with unknown role {r}"),
            FrameError::Reserved => f.write_str("command with non-zero reserved bytes"),
        }
    }
}

impl core::error::Error for FrameError {}

impl From<PayloadError> for FrameError {
    fn from(e: PayloadError) -> Self {
        match e {
            PayloadError::Role(r) => FrameError::Role(r),
            PayloadError::Reserved => FrameError::Reserved,
        }
    }
}

/// Writes the body of `frame` into `out`, returning its length (`frame.kind().body_len()`).
pub(crate) fn write_body(frame: &Frame, seq: u32, out: &mut [u8; MAX_BODY]) -> usize {
    let kind = frame.kind();
    let len = kind.body_len();
    let (header, rest) = out.split_at_mut(HEADER_LEN);
    header[0] = kind as u8;
    header[1..].copy_from_slice(&seq.to_le_bytes());
    let payload = &mut rest[..kind.payload_len()];
    match frame {
        Frame::Hello(h) => payload.copy_from_slice(HelloWire::from(h).as_bytes()),
        Frame::State(s) => payload.copy_from_slice(StateWire::from(s).as_bytes()),
        Frame::Command(c) => payload.copy_from_slice(CommandWire::from(c).as_bytes()),
    }
    let crc = CRC32C.checksum(&out[..len - CRC_LEN]);
    out[len - CRC_LEN..len].copy_from_slice(&crc.to_le_bytes());
    len
}

/// Parses and checks a body (after COBS), in the order that makes the counters meaningful:
/// the CRC first (so line noise counts as a CRC error, not as an unknown kind), then the kind,
/// then the length and payload rules.
pub(crate) fn parse_body(body: &[u8]) -> Result<(Frame, u32), FrameError> {
    let len = body.len();
    if len < HEADER_LEN + CRC_LEN {
        return Err(FrameError::TooShort { len });
    }
    let (covered, crc_bytes) = body.split_at(len - CRC_LEN);
    let received = u32::from_le_bytes([crc_bytes[0], crc_bytes[1], crc_bytes[2], crc_bytes[3]]);
    let computed = CRC32C.checksum(covered);
    if received != computed {
        return Err(FrameError::Crc { received, computed });
    }
    let kind = Kind::from_u8(covered[0]).ok_or(FrameError::UnknownKind(covered[0]))?;
    if len != kind.body_len() {
        return Err(FrameError::Length { kind, len });
    }
    let seq = u32::from_le_bytes([covered[1], covered[2], covered[3], covered[4]]);
    let payload = &covered[HEADER_LEN..];
    let length_error = FrameError::Length { kind, len };
    let frame = match kind {
        Kind::Hello => {
            let wire = HelloWire::ref_from_bytes(payload).map_err(|_| length_error)?;
            Frame::Hello(Hello::try_from(wire)?)
        }
        Kind::State => {
            let wire = StateWire::ref_from_bytes(payload).map_err(|_| length_error)?;
            Frame::State(State::from(wire))
        }
        Kind::Command => {
            let wire = CommandWire::ref_from_bytes(payload).map_err(|_| length_error)?;
            Frame::Command(Command::try_from(wire)?)
        }
    };
    Ok((frame, seq))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::payload::Role;

    #[test]
    fn crc_is_crc32c() {
        // The standard check value of CRC-32C.
        assert_eq!(CRC32C.checksum(b"123456789"), 0xE306_9283);
    }

    #[test]
    fn body_round_trips_and_has_the_documented_length() {
        let frames = [
            Frame::Hello(Hello::new(Role::Host, 0)),
            Frame::State(State::default()),
            Frame::Command(Command::DISARMED),
        ];
        for frame in frames {
            let mut buf = [0u8; MAX_BODY];
            let n = write_body(&frame, 0xDEAD_BEEF, &mut buf);
            assert_eq!(n, frame.kind().body_len());
            assert_eq!(parse_body(&buf[..n]), Ok((frame, 0xDEAD_BEEF)));
        }
    }

    #[test]
    fn checks_run_in_documented_order() {
        let mut buf = [0u8; MAX_BODY];
        let n = write_body(&Frame::Command(Command::DISARMED), 1, &mut buf);

        assert_eq!(parse_body(&buf[..3]), Err(FrameError::TooShort { len: 3 }));

        let mut bad_crc = buf;
        bad_crc[n - 1] ^= 1;
        assert!(matches!(parse_body(&bad_crc[..n]), Err(FrameError::Crc { .. })));

        // Re-sign each tampered body so only the rule under test fails.
        let resign = |body: &mut [u8]| {
            let l = body.len();
            let crc = CRC32C.checksum(&body[..l - CRC_LEN]);
            body[l - CRC_LEN..].copy_from_slice(&crc.to_le_bytes());
        };

        let mut unknown = buf;
        unknown[0] = 0x7F;
        resign(&mut unknown[..n]);
        assert_eq!(parse_body(&unknown[..n]), Err(FrameError::UnknownKind(0x7F)));

        let mut short = buf;
        resign(&mut short[..n - 1]);
        assert_eq!(
            parse_body(&short[..n - 1]),
            Err(FrameError::Length { kind: Kind::Command, len: n - 1 })
        );

        let mut reserved = buf;
        reserved[HEADER_LEN + 17] = 1;
        resign(&mut reserved[..n]);
        assert_eq!(parse_body(&reserved[..n]), Err(FrameError::Reserved));

        let mut hello = [0u8; MAX_BODY];
        let hn = write_body(&Frame::Hello(Hello::new(Role::Board, 3)), 1, &mut hello);
        hello[HEADER_LEN + 3] = 2;
        resign(&mut hello[..hn]);
        assert_eq!(parse_body(&hello[..hn]), Err(FrameError::Role(2)));
    }
}
