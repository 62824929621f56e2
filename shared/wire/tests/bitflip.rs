//! No single-bit error turns a frame into a different accepted frame.
//!
//! Each bit of an encoded frame, delimiters included, is flipped in turn. A flip may create or
//! destroy a `0x00` and so split or merge runs; whatever it does, the decoder may yield the
//! original frame or nothing, never something else. The frame is also checked in context,
//! between two intact frames, which must get through regardless.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{arb_frame, decode_all, encoded};
use proprio_wire::{Command, CommandFlags, Frame, Hello, Role, State, Status, MOTORS};
use proptest::prelude::*;

/// Returns how many flips still yielded the original (for information; the property is that
/// nothing else is ever yielded).
fn check_every_flip(frame: Frame, seq: u32) -> usize {
    let clean = encoded(&frame, seq);
    let before = encoded(&Frame::Hello(Hello::new(Role::Host, 0)), 1000);
    let after = encoded(&Frame::Command(Command::DISARMED), 1001);
    let mut survived = 0;
    for bit in 0..clean.len() * 8 {
        let mut bad = clean.clone();
        bad[bit / 8] ^= 1 << (bit % 8);

        let (alone, stats) = decode_all(&bad);
        for got in &alone {
            assert_eq!(got, &(frame, seq), "bit {bit} of {clean:02x?} gave another frame");
        }
        assert_eq!(stats.frames_ok, alone.len() as u64);
        survived += alone.len();

        let stream = [&before[..], &bad, &after].concat();
        let (framed, _) = decode_all(&stream);
        assert_eq!(framed.first().map(|f| f.1), Some(1000), "bit {bit}: frame before lost");
        assert_eq!(framed.last().map(|f| f.1), Some(1001), "bit {bit}: frame after lost");
        for got in &framed[1..framed.len() - 1] {
            assert_eq!(got, &(frame, seq), "bit {bit} of {clean:02x?} gave another frame");
        }
    }
    survived
}

fn patterned_state(fill: i32) -> State {
    State {
        board_time_us: 0x0102_0304_0506_0708,
        position_urad: [fill; MOTORS],
        velocity_urad_s: core::array::from_fn(|i| fill.wrapping_mul(i as i32 + 1)),
        supply_mv: 24_000,
        imu_orientation_urad: [0, -1, 1],
        imu_rate_urad_s: [fill, 0, -fill],
        imu_accel_mm_s2: [0, 0, -9810],
        status: Status::ARMED | Status::WATCHDOG_TIMEOUT,
        last_command_seq: 0xFFFF_FFFF,
    }
}

#[test]
fn every_single_bit_flip_of_sample_frames_is_rejected() {
    let frames = [
        // Mostly zeros: many COBS code bytes, the case where flips move zeros around.
        (Frame::State(State::default()), 0),
        // No zeros at all: one long COBS run.
        (Frame::State(patterned_state(-0x0101_0101)), 0x0101_0101),
        (Frame::State(patterned_state(0x0000_0100)), 7),
        (Frame::Hello(Hello::new(Role::Board, 0xDEAD_BEEF)), 1),
        (Frame::Hello(Hello::new(Role::Host, 0)), 0),
        (Frame::Command(Command::DISARMED), 0),
        (
            Frame::Command(Command::from_duty(
                &[1.0, -1.0, 0.5, -0.5, 0.0, 0.25, -0.25, 0.125],
                CommandFlags::ARM | CommandFlags::CLEAR_TIMEOUT,
            )),
            u32::MAX,
        ),
    ];
    for (frame, seq) in frames {
        assert_eq!(check_every_flip(frame, seq), 0, "{frame:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn every_single_bit_flip_of_random_frames_is_rejected(frame in arb_frame(), seq in any::<u32>()) {
        check_every_flip(frame, seq);
    }
}
