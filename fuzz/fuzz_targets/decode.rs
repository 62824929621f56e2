//! Arbitrary bytes in arbitrary chunks into the streaming decoder: no panic, chunking does not
//! matter, counters account for every byte, and every yielded frame round-trips.
//!
//! Input layout: the first byte says how many chunk lengths follow (0–15); those bytes are the
//! chunk lengths (cycled, 0 = an empty chunk); the rest is the byte stream.

#![no_main]

use libfuzzer_sys::fuzz_target;
use proprio_wire::{decode_body, encode, Decoder, Frame, MAX_FRAME};

fn feed_chunked(stream: &[u8], lens: &[u8]) -> (Decoder, Vec<(Frame, u32)>) {
    let mut decoder = Decoder::new();
    let mut frames = Vec::new();
    let mut rest = stream;
    let mut i = 0;
    while !rest.is_empty() {
        let len = match lens.get(i % lens.len().max(1)) {
            None => rest.len(),
            Some(0) => {
                // Empty chunks are legal; feed one, then move on by a byte so the loop ends.
                decoder.feed(&[], |f, s| frames.push((f, s)));
                1
            }
            Some(&l) => usize::from(l),
        };
        let (chunk, tail) = rest.split_at(len.min(rest.len()));
        let before = frames.len();
        let n = decoder.feed(chunk, |f, s| frames.push((f, s)));
        assert_eq!(n, frames.len() - before);
        rest = tail;
        i += 1;
    }
    (decoder, frames)
}

fuzz_target!(|data: &[u8]| {
    let Some((&n, rest)) = data.split_first() else {
        return;
    };
    let (lens, stream) = rest.split_at(usize::from(n % 16).min(rest.len()));

    let mut whole = Decoder::new();
    let mut whole_frames = Vec::new();
    whole.feed(stream, |f, s| whole_frames.push((f, s)));
    let (chunked, chunked_frames) = feed_chunked(stream, lens);

    assert_eq!(whole_frames, chunked_frames);
    assert_eq!(whole.stats(), chunked.stats());
    assert_eq!(whole.buffered(), chunked.buffered());

    let stats = whole.stats();
    assert_eq!(stats.frames_ok, whole_frames.len() as u64);
    assert!(stats.resyncs >= stats.oversize && stats.resyncs <= stats.oversize + 1);
    // Every non-zero byte is in a yielded frame, discarded, or still buffered.
    let nonzero = stream.iter().filter(|&&b| b != 0).count() as u64;
    let in_frames: u64 = whole_frames
        .iter()
        .map(|(f, _)| f.wire_len() as u64 - 2)
        .sum();
    assert_eq!(
        nonzero,
        stats.bytes_discarded + in_frames + whole.buffered() as u64
    );

    for &(frame, seq) in &whole_frames {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(&frame, seq, &mut buf).expect("MAX_FRAME holds every frame");
        assert_eq!(n, frame.wire_len());
        assert_eq!(decode_body(&buf[1..n - 1]), Ok((frame, seq)));
        let mut again = Decoder::new();
        let mut frames = Vec::new();
        again.feed(&buf[..n], |f, s| frames.push((f, s)));
        assert_eq!(frames, [(frame, seq)]);
        assert_eq!(again.stats().rejected(), 0);
    }
});
