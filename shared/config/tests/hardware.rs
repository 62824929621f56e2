//! Raw ↔ model mapping of the eight board channels.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::{HardwareMap, Joint, MotorMap};
use proptest::prelude::*;

fn scrambled() -> Vec<MotorMap> {
    // Channels wired out of order, with mixed directions and offsets.
    let wiring = [
        (3, 1, Joint::Theta1),
        (0, 0, Joint::Theta0),
        (5, 2, Joint::Theta0),
        (1, 0, Joint::Theta1),
        (7, 3, Joint::Theta1),
        (2, 1, Joint::Theta0),
        (6, 3, Joint::Theta0),
        (4, 2, Joint::Theta1),
    ];
    wiring
        .iter()
        .enumerate()
        .map(|(n, &(channel, leg, joint))| MotorMap {
            channel,
            leg,
            joint,
            direction: if n % 3 == 0 { -1 } else { 1 },
            offset: 0.1 * n as f64 - 0.3,
        })
        .collect()
}

proptest! {
    #[test]
    fn raw_and_model_round_trip(pos in prop::array::uniform8(-4.0f64..4.0), vel in prop::array::uniform8(-50.0f64..50.0), pwm in prop::array::uniform8(-1.0f64..1.0)) {
        let map = HardwareMap::new(&scrambled()).unwrap();
        let (raw_p, raw_v) = map.to_raw(&pos, &vel);
        let (p2, v2) = map.to_model(&raw_p, &raw_v);
        for i in 0..8 {
            prop_assert!((p2[i] - pos[i]).abs() < 1e-12 && (v2[i] - vel[i]).abs() < 1e-12);
        }
        let back = map.pwm_to_model(&map.pwm_to_raw(&pwm));
        prop_assert_eq!(back, pwm);
    }
}

#[test]
fn mapping_applies_direction_offset_and_channel() {
    let entries = scrambled();
    let map = HardwareMap::new(&entries).unwrap();
    let mut raw = [0.0; 8];
    raw[3] = 1.0; // channel 3 is leg 1 θ1 = model motor 3, direction −1, offset −0.3
    let (pos, _) = map.to_model(&raw, &[0.0; 8]);
    assert!((pos[3] - (-(1.0 + 0.3))).abs() < 1e-12, "{pos:?}");
}

#[test]
fn duplicate_joint_is_refused() {
    let mut entries = scrambled();
    entries[1].joint = Joint::Theta1; // leg 0 θ1 twice
    let (key, _, allowed) = HardwareMap::new(&entries).unwrap_err();
    assert_eq!(key, "motor_map[3].joint");
    assert_eq!(allowed, "each joint of each leg once");
}
