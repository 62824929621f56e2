//! The lockstep harness on the shipped scenarios: standing through the real byte path,
//! determinism, and every scenario running with sensible truth.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::State;
use proprio_config::RobotConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, StandingPd};
use proprio_model::motor::PdGains;
use proprio_model::Vec2;
use proprio_sim::{ContactKind, Scenario};
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

fn robot() -> RobotConfig {
    proprio_config::load(config("robot.toml")).unwrap()
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(config(&format!("scenarios/{name}.toml"))).unwrap()
}

fn limits(robot: &RobotConfig) -> Limits {
    Limits::for_robot(robot, 5.0, 30.0)
}

fn standing(name: &str, seed: Option<u64>) -> Harness<StandingPd> {
    let robot = robot();
    let pd =
        StandingPd::new(&robot.leg_params(), Vec2::new(0.0, -0.2), PdGains { kp: 1.2, kd: 0.015 })
            .unwrap();
    Harness::new(&robot, &scenario(name), seed, limits(&robot), pd).unwrap()
}

#[test]
fn standing_pd_holds_height_for_ten_seconds_through_the_link() {
    let mut h = standing("flat", None);
    let mut z_at_1s = None;
    let (mut z_min, mut z_max, mut pitch_max) = (f64::MAX, f64::MIN, 0.0f64);
    let mut states = 0;
    for ms in 0..10_000 {
        let step = h.step();
        states += usize::from(step.state.is_some());
        let body = step.truth.body;
        assert!(body.z.is_finite() && body.pitch.is_finite(), "blow-up at {ms} ms");
        if ms >= 1000 {
            let z0 = *z_at_1s.get_or_insert(body.z);
            z_min = z_min.min(body.z - z0);
            z_max = z_max.max(body.z - z0);
            pitch_max = pitch_max.max(body.pitch.abs());
        }
    }
    assert_eq!(states, 10_000, "every state frame should arrive on a clean link");
    assert!(z_min > -0.01 && z_max < 0.01, "height drifted by {z_min}..{z_max} m after 1 s");
    assert!(pitch_max < 0.02, "pitch reached {pitch_max} rad");
    assert!(z_at_1s.unwrap() > 0.15, "the robot sank to {} m", z_at_1s.unwrap());
    assert!(h.world().fell().is_none());
    let health = h.link().health(true);
    assert_eq!(health.crc_errors + health.seq_gaps, 0);
    // Each state answered with the command computed from it, the first one too.
    assert_eq!(health.commands_zeroed_by_timeout, 0);
    assert_eq!(health.command_lag.ticks[1], 10_000, "{:?}", health.command_lag);
}

fn trajectory(seed: Option<u64>) -> Vec<State> {
    let mut h = standing("stairs", seed);
    (0..2000).filter_map(|_| h.step().state).collect()
}

#[test]
fn same_seed_is_bit_identical_and_another_seed_is_not() {
    let a = trajectory(None);
    let b = trajectory(None);
    assert_eq!(a.len(), 2000);
    assert!(a.iter().zip(&b).all(|(x, y)| x.theta == y.theta
        && x.dtheta == y.dtheta
        && x.imu_orientation == y.imu_orientation));
    let c = trajectory(Some(12345));
    let differ = a
        .iter()
        .zip(&c)
        .filter(|(x, y)| x.theta != y.theta || x.imu_orientation != y.imu_orientation)
        .count();
    assert!(differ > 1000, "another seed changed only {differ} of 2000 samples");
}

#[test]
fn every_shipped_scenario_runs_with_sensible_truth() {
    for name in ["flat", "stairs", "stairs-obstacle", "free-swing"] {
        let mut h = standing(name, None);
        let mut contacts = [0usize; 4];
        for _ in 0..3000 {
            let step = h.step();
            let s = step.state.expect("a state every tick");
            assert!(
                s.theta.iter().chain(&s.dtheta).all(|x| x.is_finite()),
                "{name}: non-finite state"
            );
            for (leg, toe) in step.truth.toes.iter().enumerate() {
                match toe.kind {
                    ContactKind::None => {}
                    ContactKind::Floor => contacts[leg] += 1,
                    other => {
                        panic!("{name}: leg {leg} touched {other:?} while standing at the start")
                    }
                }
            }
        }
        let w = h.world();
        assert!(w.fell().is_none(), "{name}: fell standing");
        assert!(w.events().is_empty(), "{name}: truth events while standing: {:?}", w.events());
        if name == "free-swing" {
            assert_eq!(contacts, [0; 4], "{name}: a toe touched something in free air");
        } else {
            assert!(
                contacts.iter().all(|&c| c > 2900),
                "{name}: toes not on the floor: {contacts:?}"
            );
        }
    }
}
