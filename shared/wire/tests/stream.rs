//! The streaming decoder on real-life byte streams: garbage, arbitrary chunking, random input.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{arb_frame, arb_noise, decode_all, decode_chunked, encoded};
use crc::{Crc, CRC_32_ISCSI};
use proprio_wire::{decode_body, Decoder, DecoderStats, Frame, FrameError, Kind, MAX_FRAME};
use proptest::prelude::*;

/// A delimited frame built by hand (any kind byte, any payload), with a valid CRC.
fn raw_frame(kind: u8, seq: u32, payload: &[u8]) -> Vec<u8> {
    let mut body = vec![kind];
    body.extend_from_slice(&seq.to_le_bytes());
    body.extend_from_slice(payload);
    let crc = Crc::<u32>::new(&CRC_32_ISCSI).checksum(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    let mut out = vec![0u8; cobs::max_encoding_length(body.len()) + 2];
    let n = cobs::try_encode(&body, &mut out[1..]).unwrap();
    out.truncate(n + 2);
    out[n + 1] = 0;
    out
}

/// The documented meaning of every counter, computed straight from the input.
fn model(bytes: &[u8]) -> (Vec<(Frame, u32)>, DecoderStats, usize) {
    #[derive(PartialEq)]
    enum Mode {
        Start,
        Collect,
        Skip,
    }
    let cap = MAX_FRAME - 2;
    let mut s = DecoderStats::default();
    let mut frames = Vec::new();
    let mut mode = Mode::Start;
    let mut run: Vec<u8> = Vec::new();
    for &b in bytes {
        if b == 0 {
            if mode == Mode::Collect && !run.is_empty() {
                match decode_body(&run) {
                    Ok(f) => {
                        s.frames_ok += 1;
                        frames.push(f);
                    }
                    Err(e) => {
                        s.bytes_discarded += run.len() as u64;
                        match e {
                            FrameError::Crc { .. } => s.crc_errors += 1,
                            FrameError::UnknownKind(_) => s.unknown_kind += 1,
                            FrameError::Oversize { .. } => unreachable!("run fits the buffer"),
                            _ => s.malformed += 1,
                        }
                    }
                }
            }
            mode = Mode::Collect;
            run.clear();
            continue;
        }
        match mode {
            Mode::Start => {
                s.resyncs += 1;
                s.bytes_discarded += 1;
                mode = Mode::Skip;
            }
            Mode::Skip => s.bytes_discarded += 1,
            Mode::Collect if run.len() == cap => {
                s.oversize += 1;
                s.resyncs += 1;
                s.bytes_discarded += cap as u64 + 1;
                run.clear();
                mode = Mode::Skip;
            }
            Mode::Collect => run.push(b),
        }
    }
    (frames, s, run.len())
}

/// A stream of frames with optional noise between them.
fn arb_stream(noise: usize) -> impl Strategy<Value = (Vec<u8>, Vec<(Frame, u32)>)> {
    prop::collection::vec((arb_frame(), any::<u32>(), arb_noise(noise)), 0..8).prop_map(|parts| {
        let mut bytes = Vec::new();
        let mut frames = Vec::new();
        for (frame, seq, noise) in parts {
            bytes.extend_from_slice(&noise);
            bytes.extend_from_slice(&encoded(&frame, seq));
            frames.push((frame, seq));
        }
        (bytes, frames)
    })
}

/// Random bytes with valid, truncated and corrupted frames mixed in.
fn arb_mixed() -> impl Strategy<Value = Vec<u8>> {
    let piece = prop_oneof![
        arb_noise(64),
        (arb_frame(), any::<u32>()).prop_map(|(f, s)| encoded(&f, s)),
        (arb_frame(), any::<u32>(), any::<prop::sample::Index>()).prop_map(|(f, s, cut)| {
            let mut e = encoded(&f, s);
            e.truncate(cut.index(e.len()));
            e
        }),
        (arb_frame(), any::<u32>(), any::<prop::sample::Index>(), 1u8..=255).prop_map(
            |(f, s, at, x)| {
                let mut e = encoded(&f, s);
                let i = at.index(e.len());
                e[i] ^= x;
                e
            }
        ),
        prop::collection::vec(1u8..=255, 100..400),
    ];
    prop::collection::vec(piece, 0..12).prop_map(|v| v.concat())
}

proptest! {
    #[test]
    fn garbage_prefix_does_not_hide_the_frame(
        garbage in prop::collection::vec(any::<u8>(), 0..600),
        frame in arb_frame(),
        seq in any::<u32>(),
    ) {
        let mut bytes = garbage.clone();
        bytes.extend_from_slice(&encoded(&frame, seq));
        let (frames, stats) = decode_all(&bytes);
        prop_assert_eq!(frames.last(), Some(&(frame, seq)));
        prop_assert_eq!(stats.frames_ok, frames.len() as u64);
    }

    #[test]
    fn zero_free_garbage_prefix_is_one_resync(
        garbage in prop::collection::vec(1u8..=255, 1..600),
        frame in arb_frame(),
        seq in any::<u32>(),
    ) {
        let mut bytes = garbage.clone();
        bytes.extend_from_slice(&encoded(&frame, seq));
        let (frames, stats) = decode_all(&bytes);
        prop_assert_eq!(frames, vec![(frame, seq)]);
        prop_assert_eq!(stats, DecoderStats {
            frames_ok: 1,
            resyncs: 1,
            bytes_discarded: garbage.len() as u64,
            ..DecoderStats::default()
        });
    }

    #[test]
    fn chunking_does_not_matter_for_clean_streams(
        (bytes, sent) in arb_stream(0),
        lens in prop::collection::vec(0usize..150, 1..20),
    ) {
        let (whole, whole_stats) = decode_all(&bytes);
        prop_assert_eq!(&whole, &sent);
        prop_assert_eq!(whole_stats.frames_ok, sent.len() as u64);
        prop_assert_eq!(whole_stats.rejected() + whole_stats.resyncs + whole_stats.bytes_discarded, 0);
        let (chunked, chunked_stats) = decode_chunked(&bytes, &lens);
        prop_assert_eq!(chunked, whole);
        prop_assert_eq!(chunked_stats, whole_stats);
    }

    #[test]
    fn chunking_does_not_matter_for_noisy_streams(
        (bytes, sent) in arb_stream(40),
        lens in prop::collection::vec(0usize..150, 1..20),
    ) {
        let (whole, whole_stats) = decode_all(&bytes);
        // Noise ends at each frame's leading zero, so every frame sent gets through.
        for f in &sent {
            prop_assert!(whole.contains(f), "lost {:?}", f);
        }
        let (chunked, chunked_stats) = decode_chunked(&bytes, &lens);
        prop_assert_eq!(chunked, whole);
        prop_assert_eq!(chunked_stats, whole_stats);
    }

    #[test]
    fn byte_by_byte_equals_whole(bytes in arb_mixed()) {
        prop_assert_eq!(decode_chunked(&bytes, &[1]), decode_all(&bytes));
    }

    #[test]
    fn random_input_keeps_counters_consistent(bytes in arb_mixed()) {
        let mut decoder = Decoder::new();
        let mut frames = Vec::new();
        let n = decoder.feed(&bytes, |f, s| frames.push((f, s)));
        let stats = decoder.stats();

        // Exactly what the docs say, counter by counter.
        let (model_frames, model_stats, model_pending) = model(&bytes);
        prop_assert_eq!(&frames, &model_frames);
        prop_assert_eq!(stats, model_stats);
        prop_assert_eq!(decoder.buffered(), model_pending);

        // And the invariants that follow, checked without the model.
        prop_assert_eq!(stats.frames_ok, n as u64);
        prop_assert_eq!(stats.frames_ok, frames.len() as u64);
        let nonzero = bytes.iter().filter(|&&b| b != 0).count() as u64;
        let in_frames: u64 = frames.iter().map(|(f, _)| f.wire_len() as u64 - 2).sum();
        prop_assert_eq!(nonzero, stats.bytes_discarded + in_frames + decoder.buffered() as u64);
        prop_assert!(stats.resyncs >= stats.oversize && stats.resyncs <= stats.oversize + 1);
        // Each non-empty run after the first zero ends in exactly one counter (an oversize run
        // as soon as it overflows, even if its zero has not come yet).
        let mut runs = bytes.split(|&b| b == 0).skip(1).collect::<Vec<_>>();
        let open = runs.pop().unwrap_or(&[]);
        let closed = runs.iter().filter(|r| !r.is_empty()).count() as u64;
        let open_oversize = u64::from(open.len() > MAX_FRAME - 2);
        prop_assert_eq!(closed + open_oversize, stats.frames_ok + stats.rejected());
    }
}

#[test]
fn unknown_kind_is_counted_and_skipped() {
    let good = encoded(&Frame::Command(proprio_wire::Command::DISARMED), 9);
    let mut bytes = raw_frame(0x7F, 1, &[1, 2, 3, 4, 5]);
    bytes.extend_from_slice(&good);
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0].1, 9);
    assert_eq!(stats.unknown_kind, 1);
    assert_eq!(stats.rejected(), 1);
    assert_eq!(stats.bytes_discarded, (bytes.len() - good.len() - 2) as u64);
}

#[test]
fn unknown_kind_longer_than_the_buffer_is_oversize() {
    let mut bytes = raw_frame(0x7F, 1, &[7; 200]);
    bytes.extend_from_slice(&encoded(&Frame::Command(proprio_wire::Command::DISARMED), 3));
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(frames.len(), 1);
    assert_eq!((stats.oversize, stats.resyncs, stats.unknown_kind), (1, 1, 0));
}

#[test]
fn wrong_length_for_kind_is_malformed() {
    for kind in Kind::ALL {
        for len in [0, kind.payload_len() - 1, kind.payload_len() + 1] {
            let (frames, stats) = decode_all(&raw_frame(kind as u8, 0, &vec![0; len]));
            assert!(frames.is_empty());
            // One byte more than the longest kind does not fit the buffer at all.
            let counted = if kind.wire_len() + len - kind.payload_len() > MAX_FRAME {
                stats.oversize
            } else {
                stats.malformed
            };
            assert_eq!(counted, 1, "{kind:?} with {len} payload bytes");
            assert_eq!(stats.rejected(), 1);
        }
    }
}

#[test]
fn correct_hand_built_frames_are_accepted() {
    // Zero payload: a valid Hello needs role 0 (board) and a Command zero padding.
    for kind in Kind::ALL {
        let (frames, stats) = decode_all(&raw_frame(kind as u8, 77, &vec![0; kind.payload_len()]));
        assert_eq!(frames.len(), 1, "{kind:?}");
        assert_eq!(frames[0].0.kind(), kind);
        assert_eq!(stats.frames_ok, 1);
    }
}

#[test]
fn merged_frames_from_a_lost_delimiter_are_oversize() {
    // The trailing and leading zeros between two state frames are lost: one long run.
    let a = encoded(&Frame::State(proprio_wire::State::default()), 1);
    let b = encoded(&Frame::State(proprio_wire::State::default()), 2);
    let c = encoded(&Frame::State(proprio_wire::State::default()), 3);
    let mut bytes = a[..a.len() - 1].to_vec();
    bytes.extend_from_slice(&b[1..]);
    bytes.extend_from_slice(&c);
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(frames.iter().map(|f| f.1).collect::<Vec<_>>(), vec![3]);
    assert_eq!((stats.oversize, stats.resyncs), (1, 1));
}
