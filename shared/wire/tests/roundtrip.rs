//! Every frame of every kind survives encode → decode unchanged, at its documented length.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{arb_command, arb_frame, arb_hello, arb_state, decode_all, encoded};
use proprio_wire::{
    decode_body, encode, Command, CommandFlags, EncodeError, Frame, Kind, State, MAX_FRAME, MOTORS,
};
use proptest::prelude::*;

fn assert_round_trip(frame: Frame, seq: u32) {
    let bytes = encoded(&frame, seq);
    assert_eq!(bytes.len(), frame.kind().wire_len());
    assert_eq!(bytes[0], 0);
    assert_eq!(bytes[bytes.len() - 1], 0);
    assert!(!bytes[1..bytes.len() - 1].contains(&0));
    let (frames, stats) = decode_all(&bytes);
    assert_eq!(frames, vec![(frame, seq)]);
    assert_eq!(stats.frames_ok, 1);
    assert_eq!(stats.rejected(), 0);
    assert_eq!(stats.bytes_discarded, 0);
    assert_eq!(decode_body(&bytes[1..bytes.len() - 1]), Ok((frame, seq)));
}

fn within(got: &[f64], want: &[f64], tolerance: f64) -> bool {
    got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() <= tolerance)
}

proptest! {
    #[test]
    fn hello_round_trips(hello in arb_hello(), seq in any::<u32>()) {
        assert_round_trip(Frame::Hello(hello), seq);
    }

    #[test]
    fn state_round_trips(state in arb_state(), seq in any::<u32>()) {
        assert_round_trip(Frame::State(state), seq);
    }

    #[test]
    fn command_round_trips(command in arb_command(), seq in any::<u32>()) {
        assert_round_trip(Frame::Command(command), seq);
    }

    #[test]
    fn too_small_buffers_are_refused(frame in arb_frame(), short in 0usize..MAX_FRAME) {
        let needed = frame.wire_len();
        let mut buf = vec![0xA5u8; short];
        let result = encode(&frame, 0, &mut buf);
        if short < needed {
            prop_assert_eq!(result, Err(EncodeError::BufferTooSmall { needed, available: short }));
            prop_assert!(buf.iter().all(|&b| b == 0xA5));
        } else {
            prop_assert_eq!(result, Ok(needed));
        }
    }

    /// SI values survive the trip within half a fixed-point step, when in range.
    #[test]
    fn si_values_round_trip_within_resolution(
        pos in prop::array::uniform8(-2000.0f64..2000.0),
        vel in prop::array::uniform8(-2000.0f64..2000.0),
        volts in 0.0f64..60.0,
        acc in prop::array::uniform3(-1000.0f64..1000.0),
        duty in prop::array::uniform8(-1.0f64..=1.0),
    ) {
        let mut s = State::default();
        s.set_position_rad(&pos);
        s.set_velocity_rad_s(&vel);
        s.set_supply_v(volts);
        s.set_imu_accel_m_s2(&acc);
        let (frames, _) = decode_all(&encoded(&Frame::State(s), 1));
        let Some((Frame::State(back), _)) = frames.first().copied() else {
            panic!("state frame lost: {frames:?}");
        };
        // Half a step of resolution, plus f64 rounding.
        prop_assert!(within(&back.position_rad(), &pos, 0.5e-6 + 1e-12));
        prop_assert!(within(&back.velocity_rad_s(), &vel, 0.5e-6 + 1e-12));
        prop_assert!(within(&[back.supply_v()], &[volts], 0.5e-3 + 1e-12));
        prop_assert!(within(&back.imu_accel_m_s2(), &acc, 0.5e-3 + 1e-12));

        let c = Command::from_duty(&duty, CommandFlags::ARM);
        let (frames, _) = decode_all(&encoded(&Frame::Command(c), 2));
        prop_assert_eq!(frames.len(), 1);
        let Frame::Command(back) = frames[0].0 else { panic!("not a command") };
        prop_assert!(within(&back.duty(), &duty, 0.5 / 32767.0 + 1e-12));
        prop_assert!(back.flags.contains(CommandFlags::ARM));
    }
}

#[test]
fn extreme_values_round_trip() {
    let state = State {
        board_time_us: u64::MAX,
        position_urad: [i32::MIN, i32::MAX, 0, -1, 1, i32::MIN, i32::MAX, 0],
        velocity_urad_s: [i32::MAX; MOTORS],
        supply_mv: u32::MAX,
        imu_orientation_urad: [i32::MIN; 3],
        imu_rate_urad_s: [0; 3],
        imu_accel_mm_s2: [-1; 3],
        status: proprio_wire::Status(u32::MAX),
        last_command_seq: u32::MAX,
    };
    assert_round_trip(Frame::State(state), u32::MAX);
    assert_round_trip(Frame::State(State::default()), 0);
    let cmd = Command { pwm: [i16::MIN, i16::MAX, 0, -1, 1, 0, 0, 0], flags: CommandFlags(0xFF) };
    assert_round_trip(Frame::Command(cmd), 0);
    assert_round_trip(Frame::Command(Command::DISARMED), 1);
}

#[test]
fn max_frame_is_the_longest_kind() {
    let longest = Kind::ALL.iter().map(|k| k.wire_len()).max();
    assert_eq!(longest, Some(MAX_FRAME));
    assert_eq!(MAX_FRAME, 132);
}
