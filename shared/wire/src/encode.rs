//! Encoding a frame into the caller's buffer: `0x00, COBS(body), 0x00`, no allocation.

use core::fmt;

use crate::frame::{write_body, Frame, MAX_BODY};

/// Why [`encode`] wrote nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The output buffer is shorter than the frame ([`MAX_FRAME`](crate::MAX_FRAME) always
    /// fits).
    BufferTooSmall {
        /// Bytes the frame needs.
        needed: usize,
        /// Bytes the buffer has.
        available: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall { needed, available } => write!(
                f,
                "output buffer of {available} bytes is too small for a {needed}-byte frame"
            ),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Writes `frame` with sequence number `seq` to the start of `out` as one delimited frame and
/// returns its length, which is always `frame.wire_len()`.
///
/// The buffer must hold at least `frame.wire_len()` bytes; [`MAX_FRAME`](crate::MAX_FRAME)
/// holds any frame. On error nothing is written.
pub fn encode(frame: &Frame, seq: u32, out: &mut [u8]) -> Result<usize, EncodeError> {
    let needed = frame.wire_len();
    let too_small = EncodeError::BufferTooSmall { needed, available: out.len() };
    let Some(out) = out.get_mut(..needed) else {
        return Err(too_small);
    };
    let mut body = [0u8; MAX_BODY];
    let body_len = write_body(frame, seq, &mut body);
    let (start, rest) = out.split_at_mut(1);
    let (stuffed, end) = rest.split_at_mut(needed - 2);
    // Cannot fail: `needed` is COBS's exact output length for a body of this length.
    let stuffed_len = cobs::try_encode(&body[..body_len], stuffed).map_err(|_| too_small)?;
    debug_assert_eq!(stuffed_len, needed - 2);
    start[0] = 0;
    end[0] = 0;
    Ok(needed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Command, CommandFlags, Hello, Kind, Role, State, MAX_FRAME};

    #[test]
    fn frames_are_delimited_and_zero_free_inside() {
        let frames = [
            Frame::Hello(Hello::new(Role::Board, 0)),
            Frame::State(State::default()),
            Frame::Command(Command::from_duty(&[0.0; 8], CommandFlags::ARM)),
        ];
        for frame in frames {
            let mut buf = [0xAAu8; MAX_FRAME + 4];
            let n = encode(&frame, 0, &mut buf).unwrap();
            assert_eq!(n, frame.wire_len());
            assert_eq!(buf[0], 0);
            assert_eq!(buf[n - 1], 0);
            assert!(buf[1..n - 1].iter().all(|&b| b != 0));
            // Nothing written past the frame.
            assert!(buf[n..].iter().all(|&b| b == 0xAA));
        }
    }

    #[test]
    fn short_buffer_is_an_error_and_untouched() {
        let frame = Frame::State(State::default());
        let mut buf = [0xAAu8; 131];
        assert_eq!(
            encode(&frame, 0, &mut buf),
            Err(EncodeError::BufferTooSmall { needed: 132, available: 131 })
        );
        assert!(buf.iter().all(|&b| b == 0xAA));
        assert_eq!(
            encode(&frame, 0, &mut []).unwrap_err(),
            EncodeError::BufferTooSmall { needed: Kind::State.wire_len(), available: 0 }
        );
    }

    #[test]
    fn exact_buffer_is_enough() {
        let frame = Frame::Command(Command::DISARMED);
        let mut buf = [0u8; 32];
        assert_eq!(encode(&frame, 9, &mut buf), Ok(32));
    }
}
