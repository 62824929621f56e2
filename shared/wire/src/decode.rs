//! The streaming decoder: bytes in, in chunks of any size; checked frames out; everything else
//! counted and dropped.
//!
//! The decoder keeps the bytes since the last `0x00` in a fixed buffer of the longest stuffed
//! frame ([`MAX_FRAME`](crate::MAX_FRAME) − 2 bytes) and judges them when the next `0x00`
//! arrives. It allocates nothing, never blocks and never panics, whatever the input.
//!
//! # Counters
//!
//! A *run* is the bytes between two `0x00`. Empty runs (two zeros in a row, as between the
//! trailing and leading delimiters of consecutive frames) are normal and not counted anywhere.
//! Every non-empty run that ends in a `0x00` counts exactly once, in one of:
//!
//! - `frames_ok`: it was a valid frame and was yielded;
//! - `malformed`: invalid COBS, too short for header and CRC, a length that is not its kind's,
//!   or a payload rule broken (unknown role, non-zero padding);
//! - `crc_errors`: the CRC does not match;
//! - `unknown_kind`: the CRC matches but the kind is unknown (a newer peer);
//! - `oversize`: longer than the buffer. Counted as soon as the run overflows, not at its `0x00`;
//! - the start-up skip (below), which is counted in `resyncs` only.
//!
//! `resyncs` counts the times the decoder did not know where a frame starts and threw bytes
//! away unread until the next `0x00`: once per oversize run (the buffer cannot hold the start
//! of the frame any more), and once when the very first byte after [`Decoder::new`] or
//! [`Decoder::reset`] is not `0x00` (the decoder joined the stream in the middle of a frame,
//! whose tail is skipped rather than reported as a CRC error).
//!
//! `bytes_discarded` counts every non-`0x00` byte that is not part of a yielded frame, as soon
//! as it is known to be lost. So at any time, the non-`0x00` bytes fed equal `bytes_discarded`
//! plus the stuffed length of the yielded frames ([`Kind::wire_len`](crate::Kind::wire_len)
//! − 2 each) plus [`Decoder::buffered`].

use crate::frame::{parse_body, Frame, FrameError, MAX_STUFFED};

/// Counters of a [`Decoder`]; see the [module docs](self) for exactly what each counts.
///
/// All counters wrap at `u64::MAX` rather than panic (centuries at 3 Mbaud).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct DecoderStats {
    /// Valid frames yielded.
    pub frames_ok: u64,
    /// Runs whose CRC did not match.
    pub crc_errors: u64,
    /// Runs longer than the longest known frame.
    pub oversize: u64,
    /// CRC-valid runs of a kind this version does not know.
    pub unknown_kind: u64,
    /// Runs with invalid COBS, a wrong length for their kind, or an invalid payload.
    pub malformed: u64,
    /// Times bytes were skipped unread to find the next `0x00`.
    pub resyncs: u64,
    /// Non-`0x00` bytes that were not part of a yielded frame.
    pub bytes_discarded: u64,
}

impl DecoderStats {
    /// Runs refused for any reason: `crc_errors + oversize + unknown_kind + malformed`.
    pub const fn rejected(&self) -> u64 {
        self.crc_errors
            .wrapping_add(self.oversize)
            .wrapping_add(self.unknown_kind)
            .wrapping_add(self.malformed)
    }

    fn count(&mut self, error: &FrameError) {
        let counter = match error {
            FrameError::Crc { .. } => &mut self.crc_errors,
            FrameError::UnknownKind(_) => &mut self.unknown_kind,
            FrameError::Oversize { .. } => &mut self.oversize,
            FrameError::Cobs
            | FrameError::TooShort { .. }
            | FrameError::Length { .. }
            | FrameError::Role(_)
            | FrameError::Reserved => &mut self.malformed,
        };
        *counter = counter.wrapping_add(1);
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Nothing seen since start-up or reset: a `0x00` puts us in sync, anything else means we
    /// joined mid-frame.
    Start,
    /// In sync: collecting a run into the buffer.
    Collect,
    /// Out of sync: dropping bytes until the next `0x00`.
    Skip,
}

/// Streaming frame decoder with a fixed buffer; see the [module docs](self).
///
/// ```
/// # use proprio_wire::Decoder;
/// let mut decoder = Decoder::new();
/// # let serial_chunk = [0u8; 64];
/// decoder.feed(&serial_chunk, |frame, seq| {
///     // hand `frame` on
/// #   let _ = (frame, seq);
/// });
/// ```
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: [u8; MAX_STUFFED],
    len: usize,
    mode: Mode,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// A decoder that has seen nothing yet.
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_STUFFED],
            len: 0,
            mode: Mode::Start,
            stats: DecoderStats {
                frames_ok: 0,
                crc_errors: 0,
                oversize: 0,
                unknown_kind: 0,
                malformed: 0,
                resyncs: 0,
                bytes_discarded: 0,
            },
        }
    }

    /// Feeds a chunk of the byte stream and calls `on_frame(frame, seq)` for each valid frame
    /// completed in it, in order. Returns how many frames were yielded.
    ///
    /// Chunks may split frames anywhere: feeding a stream in pieces gives the same frames and
    /// counters as feeding it whole.
    pub fn feed<F: FnMut(Frame, u32)>(&mut self, chunk: &[u8], mut on_frame: F) -> usize {
        let mut yielded = 0;
        for &byte in chunk {
            if let Some((frame, seq)) = self.push(byte) {
                on_frame(frame, seq);
                yielded += 1;
            }
        }
        yielded
    }

    /// Feeds one byte; returns the frame and its `seq` if this byte completed a valid frame.
    pub fn push(&mut self, byte: u8) -> Option<(Frame, u32)> {
        if byte == 0 {
            return self.end_run();
        }
        match self.mode {
            Mode::Start => {
                self.resync();
                self.discard(1);
            }
            Mode::Skip => self.discard(1),
            Mode::Collect => {
                if let Some(slot) = self.buf.get_mut(self.len) {
                    *slot = byte;
                    self.len += 1;
                } else {
                    self.stats.count(&FrameError::Oversize { len: self.len + 1 });
                    self.resync();
                    self.discard(self.len + 1);
                    self.len = 0;
                }
            }
        }
        None
    }

    /// The counters so far.
    pub const fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Bytes of the current, unfinished run held in the buffer.
    pub const fn buffered(&self) -> usize {
        self.len
    }

    /// Drops any partial frame and starts over as if new (the next byte that is not `0x00` is
    /// a start-up resync), keeping the counters; e.g. after reopening the serial port. The
    /// dropped bytes are counted in `bytes_discarded`.
    pub fn reset(&mut self) {
        self.discard(self.len);
        self.len = 0;
        self.mode = Mode::Start;
    }

    fn resync(&mut self) {
        self.mode = Mode::Skip;
        self.stats.resyncs = self.stats.resyncs.wrapping_add(1);
    }

    fn discard(&mut self, bytes: usize) {
        self.stats.bytes_discarded = self.stats.bytes_discarded.wrapping_add(bytes as u64);
    }

    /// A `0x00`: judge the run it ends, and be in sync from here on.
    fn end_run(&mut self) -> Option<(Frame, u32)> {
        let mode = core::mem::replace(&mut self.mode, Mode::Collect);
        let len = core::mem::take(&mut self.len);
        if mode != Mode::Collect || len == 0 {
            // Start: nothing before this zero. Skip: the skipped bytes are already counted.
            return None;
        }
        match decode_stuffed(&mut self.buf[..len]) {
            Ok(frame) => {
                self.stats.frames_ok = self.stats.frames_ok.wrapping_add(1);
                Some(frame)
            }
            Err(error) => {
                self.stats.count(&error);
                self.discard(len);
                None
            }
        }
    }
}

/// Un-stuffs a run in place and checks it.
fn decode_stuffed(run: &mut [u8]) -> Result<(Frame, u32), FrameError> {
    let report = cobs::decode_in_place_report(run).map_err(|_| FrameError::Cobs)?;
    // A run holds no zeros, so COBS reads all of it; anything else would be a COBS bug.
    if report.parsed_size() != run.len() {
        return Err(FrameError::Cobs);
    }
    let body = run.get(..report.frame_size()).ok_or(FrameError::Cobs)?;
    parse_body(body)
}

/// Decodes one complete frame from the bytes between its delimiters (COBS-stuffed, without
/// the `0x00`s), for callers that do their own framing; [`Decoder`] is the streaming form.
///
/// Applies exactly the checks the decoder does; a `0x00` inside `stuffed` is invalid COBS.
pub fn decode_body(stuffed: &[u8]) -> Result<(Frame, u32), FrameError> {
    let mut buf = [0u8; MAX_STUFFED];
    let Some(run) = buf.get_mut(..stuffed.len()) else {
        return Err(FrameError::Oversize { len: stuffed.len() });
    };
    if stuffed.is_empty() {
        return Err(FrameError::TooShort { len: 0 });
    }
    if stuffed.contains(&0) {
        return Err(FrameError::Cobs);
    }
    run.copy_from_slice(stuffed);
    decode_stuffed(run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{encode, Command, CommandFlags, MAX_FRAME};

    fn command_frame(seq: u32) -> ([u8; MAX_FRAME], usize) {
        let mut buf = [0u8; MAX_FRAME];
        let frame = Frame::Command(Command::from_duty(&[0.25; 8], CommandFlags::ARM));
        let n = encode(&frame, seq, &mut buf).unwrap();
        (buf, n)
    }

    #[test]
    fn yields_a_frame_fed_byte_by_byte() {
        let (buf, n) = command_frame(5);
        let mut d = Decoder::new();
        let mut got = None;
        for &b in &buf[..n] {
            if let Some(f) = d.push(b) {
                assert!(got.is_none());
                got = Some(f);
            }
        }
        assert_eq!(got.map(|(_, seq)| seq), Some(5));
        assert_eq!(d.stats(), DecoderStats { frames_ok: 1, ..DecoderStats::default() });
    }

    #[test]
    fn empty_runs_are_not_errors() {
        let mut d = Decoder::new();
        assert_eq!(d.feed(&[0; 50], |_, _| {}), 0);
        assert_eq!(d.stats(), DecoderStats::default());
    }

    #[test]
    fn joining_mid_frame_is_one_resync_not_a_crc_error() {
        let (buf, n) = command_frame(1);
        let mut stream = [0u8; 2 * MAX_FRAME];
        // The tail of a frame (from its 11th byte), then a whole frame.
        let tail = &buf[10..n];
        stream[..tail.len()].copy_from_slice(tail);
        stream[tail.len()..tail.len() + n].copy_from_slice(&buf[..n]);
        let mut d = Decoder::new();
        assert_eq!(d.feed(&stream[..tail.len() + n], |_, _| {}), 1);
        let s = d.stats();
        assert_eq!(s.resyncs, 1);
        assert_eq!(s.crc_errors + s.malformed, 0);
        assert_eq!(s.bytes_discarded, (tail.len() - 1) as u64);
    }

    #[test]
    fn oversize_run_is_counted_once_and_skipped() {
        let (buf, n) = command_frame(2);
        let mut d = Decoder::new();
        d.push(0);
        let long = [0x55u8; 3 * MAX_FRAME];
        d.feed(&long, |_, _| {});
        assert_eq!(d.stats().oversize, 1);
        assert_eq!(d.stats().resyncs, 1);
        assert_eq!(d.stats().bytes_discarded, long.len() as u64);
        assert_eq!(d.buffered(), 0);
        assert_eq!(d.feed(&buf[..n], |_, _| {}), 1);
        assert_eq!(d.stats().oversize, 1);
    }

    #[test]
    fn reset_drops_the_partial_frame() {
        let (buf, n) = command_frame(3);
        let mut d = Decoder::new();
        d.feed(&buf[..n / 2], |_, _| {});
        assert_eq!(d.buffered(), n / 2 - 1);
        d.reset();
        assert_eq!(d.stats().bytes_discarded, (n / 2 - 1) as u64);
        // The rest of the interrupted frame is a start-up skip; the next frame gets through.
        assert_eq!(d.feed(&buf[n / 2..n], |_, _| {}), 0);
        assert_eq!(d.feed(&buf[..n], |_, _| {}), 1);
        assert_eq!(d.stats().resyncs, 1);
    }

    #[test]
    fn decode_body_matches_the_decoder() {
        let (buf, n) = command_frame(4);
        let (frame, seq) = decode_body(&buf[1..n - 1]).unwrap();
        assert_eq!(seq, 4);
        assert_eq!(frame.kind(), crate::Kind::Command);
        assert_eq!(decode_body(&buf[..n]), Err(FrameError::Cobs));
        assert_eq!(decode_body(&[]), Err(FrameError::TooShort { len: 0 }));
        assert_eq!(decode_body(&[1; MAX_FRAME]), Err(FrameError::Oversize { len: MAX_FRAME }));
    }
}
