//! What the lockstep climb tests share: the shipped configuration and a climb to its end.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used, dead_code)]

use proprio_behavior::Task;
use proprio_bus::Mode;
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, Runtime};
use proprio_sim::Scenario;
use std::path::PathBuf;

/// `config/<name>` of the repository.
pub fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

/// The shipped `gait.toml`.
pub fn gait() -> GaitConfig {
    proprio_config::load(config("gait.toml")).unwrap()
}

/// Climbs `scenario` with the shipped robot, observer and gait until the behavior is done, the
/// robot falls or 60 s pass.
pub fn climb(scenario: &Scenario) -> Harness<Runtime> {
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let runtime = Runtime::new(
        &robot,
        &proprio_config::load(config("observer.toml")).unwrap(),
        &gait(),
        Task::Climb,
    )
    .unwrap();
    let limits = Limits::for_robot(&robot, 5.0, 30.0);
    let mut h = Harness::new(&robot, scenario, None, limits, runtime).unwrap();
    for _ in 0..60_000 {
        h.step();
        if h.world().fell().is_some() || h.controller().behavior().mode() == Mode::Done {
            break;
        }
    }
    h
}
