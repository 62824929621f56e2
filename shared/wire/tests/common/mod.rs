//! Strategies and helpers shared by the integration tests.
#![allow(dead_code)] // each test binary uses a different subset

use proprio_wire::{
    encode, Command, CommandFlags, Decoder, DecoderStats, Frame, Hello, Role, State, Status,
    MAX_FRAME, MOTORS,
};
use proptest::prelude::*;

pub fn arb_hello() -> impl Strategy<Value = Hello> {
    (any::<u16>(), any::<u8>(), prop_oneof![Just(Role::Board), Just(Role::Host)], any::<u32>())
        .prop_map(|(version, motors, role, board_id)| Hello { version, motors, role, board_id })
}

pub fn arb_state() -> impl Strategy<Value = State> {
    (
        any::<u64>(),
        any::<[i32; MOTORS]>(),
        any::<[i32; MOTORS]>(),
        any::<u32>(),
        any::<[i32; 3]>(),
        any::<[i32; 3]>(),
        any::<[i32; 3]>(),
        any::<u32>(),
        any::<u32>(),
    )
        .prop_map(|(t, pos, vel, mv, ori, rate, acc, status, last)| State {
            board_time_us: t,
            position_urad: pos,
            velocity_urad_s: vel,
            supply_mv: mv,
            imu_orientation_urad: ori,
            imu_rate_urad_s: rate,
            imu_accel_mm_s2: acc,
            status: Status(status),
            last_command_seq: last,
        })
}

pub fn arb_command() -> impl Strategy<Value = Command> {
    (any::<[i16; MOTORS]>(), any::<u8>())
        .prop_map(|(pwm, flags)| Command { pwm, flags: CommandFlags(flags) })
}

pub fn arb_frame() -> impl Strategy<Value = Frame> {
    prop_oneof![
        arb_hello().prop_map(Frame::Hello),
        arb_state().prop_map(Frame::State),
        arb_command().prop_map(Frame::Command),
    ]
}

/// Bytes with zeros common enough that random input contains delimiters and short runs.
pub fn arb_noise(max_len: usize) -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(prop_oneof![1 => Just(0u8), 4 => any::<u8>()], 0..=max_len)
}

pub fn encoded(frame: &Frame, seq: u32) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(frame, seq, &mut buf).expect("MAX_FRAME holds every frame");
    buf[..n].to_vec()
}

/// Feeds `bytes` in one chunk to a fresh decoder.
pub fn decode_all(bytes: &[u8]) -> (Vec<(Frame, u32)>, DecoderStats) {
    decode_chunked(bytes, &[bytes.len()])
}

/// Feeds `bytes` to a fresh decoder in chunks of the given lengths (cycled; a 0 is an empty
/// chunk), then returns what it yielded and its counters.
pub fn decode_chunked(bytes: &[u8], lens: &[usize]) -> (Vec<(Frame, u32)>, DecoderStats) {
    let mut decoder = Decoder::new();
    let mut out = Vec::new();
    let mut feed = |decoder: &mut Decoder, chunk: &[u8]| {
        let before = out.len();
        let n = decoder.feed(chunk, |f, s| out.push((f, s)));
        assert_eq!(n, out.len() - before, "feed's count matches the callbacks");
    };
    if lens.iter().all(|&l| l == 0) {
        feed(&mut decoder, bytes);
    } else {
        let mut rest = bytes;
        for &len in lens.iter().cycle() {
            if rest.is_empty() {
                break;
            }
            let (chunk, tail) = rest.split_at(len.min(rest.len()));
            feed(&mut decoder, chunk);
            rest = tail;
        }
    }
    (out, decoder.stats())
}
