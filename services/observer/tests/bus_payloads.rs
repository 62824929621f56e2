//! The observer's payloads travel over the bus unchanged.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::{BehaviorStatus, Bus, Detection, DetectionKind, Residuals, Topic, Wake};

fn prefix(test: &str) -> String {
    format!("proprio-test/{}-{}-{test}", std::process::id(), proprio_rt::monotonic_ns())
}

#[test]
fn behavior_status_and_residuals_round_trip() {
    let bus = Bus::named(&prefix("observer-payloads"), "test", Wake::Spin).unwrap();

    let status_sub = bus.subscriber::<BehaviorStatus>(Topic::Behavior).unwrap();
    let status_pub = bus.publisher::<BehaviorStatus>(Topic::Behavior).unwrap();
    let mut status =
        BehaviorStatus { seq: 7, gait_time_s: 1.5, kp: 0.9, kd: 0.01, ..Default::default() };
    status.phase = [0.1, 0.6, 0.6, 0.1];
    status.in_expected_flight = [0, 1, 1, 0];
    status.expect_touchdown_s[1] = 1.6;
    status.target_theta[5] = -0.7;
    status_pub.send(status).unwrap();
    assert_eq!(status_sub.latest().unwrap(), Some(status));

    let res_sub = bus.subscriber::<Residuals>(Topic::Residuals).unwrap();
    let res_pub = bus.publisher::<Residuals>(Topic::Residuals).unwrap();
    let mut r = Residuals { seq: 42, online_valid: 1, detections_total: 3, ..Default::default() };
    r.online_r_vel[3] = 12.5;
    r.toe_force[7] = -20.0;
    r.detection = Detection {
        t_s: 0.225,
        r_pos: 0.04,
        r_vel: 12.5,
        seq: 225,
        leg: 3,
        kind: DetectionKind::Obstacle.code(),
    };
    res_pub.send(r).unwrap();
    assert_eq!(res_sub.latest().unwrap(), Some(r));
}
