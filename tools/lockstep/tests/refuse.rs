//! The climb refuses a riser it cannot climb (issue: refuse what it cannot climb): `stairs.toml`
//! with its risers raised to 0.24 m, above what the legs reach, from three start distances. The
//! first front bound's toes are held by the riser's face at the end of their swing; the climb
//! gives the bound up, stands in front of the riser and stays standing.
//!
//! With the default `climb.approach_reach` of 0 the body's front meets a riser this high in the
//! ground trot, before any bound (docs/climb.md §Trot to the stairs): the test trots with the
//! toes 5 cm ahead, as a gait for such stairs would.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_behavior::{ChangeReason, Task};
use proprio_bus::Mode;
use proprio_config::RobotConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, Runtime};
use proprio_sim::Scenario;
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

#[test]
fn a_riser_above_the_reach_is_refused_standing_in_front_of_it() {
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let mut gait: proprio_gait::GaitConfig = proprio_config::load(config("gait.toml")).unwrap();
    gait.climb.approach_reach = 0.05;
    for start in [0.6, 1.0, 1.6] {
        let mut scenario = Scenario::load(config("scenarios/stairs.toml")).unwrap();
        let stairs = scenario.world.stairs.as_mut().expect("stairs.toml has stairs");
        (stairs.rise, stairs.start_x) = (0.24, start);
        let runtime = Runtime::new(
            &robot,
            &proprio_config::load(config("observer.toml")).unwrap(),
            &gait,
            Task::Climb,
        )
        .unwrap();
        let limits = Limits::for_robot(&robot, 5.0, 30.0);
        let mut h = Harness::new(&robot, &scenario, None, limits, runtime).unwrap();
        let mut refused_at = None;
        for k in 0..30_000u32 {
            h.step();
            if h.world().fell().is_some() {
                break;
            }
            if h.controller().behavior().mode() == Mode::Refused {
                // Two seconds more: it has to stand, not fall afterwards.
                if k >= *refused_at.get_or_insert(k) + 2000 {
                    break;
                }
            }
        }
        assert_eq!(h.world().fell(), None, "from {start} m");
        assert_eq!(h.controller().behavior().mode(), Mode::Refused, "from {start} m");
        let last = h.controller().changes().last().copied().unwrap();
        assert_eq!(last.reason, ChangeReason::RiserOutOfReach, "from {start} m");
        assert_eq!(last.from, Mode::BoundFront, "from {start} m");
        // Nothing climbed; the riser that was refused is the one felt.
        assert_eq!(h.world().stairs_climbed(), 0, "from {start} m");
        let terrain = h.controller().behavior().terrain();
        assert_eq!(terrain.standing_on(), [0, 0], "from {start} m");
        let riser = terrain.estimate(1).and_then(|e| e.riser_x).unwrap();
        // Measured 4.5 cm ahead from every start: the trot's first stride with this reach drags
        // the rear stance toe back along the floor, loaded alone and sliding, and the leg
        // odometry takes its motion (docs/results.md §Leg odometry through slips and flights).
        assert!((riser - start).abs() < 0.05, "from {start} m: riser felt at {riser}");
        // Standing level, in front of it.
        let body = h.world().output().body;
        assert!(body.pitch.abs() < 3f64.to_radians(), "from {start} m: pitch {}", body.pitch);
        assert!(body.x + robot.body.hip_x < start, "from {start} m: body at {}", body.x);
    }
}
