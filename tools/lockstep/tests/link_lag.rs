//! The runtime's observer follows the link's measured lag (issue 14): the harness's gateway
//! core counts the lag of every answer, hands its link health to the runtime every 100 ms, and
//! the observer adds the lag most answers had to robot.toml's actuation delay. Answering each
//! state with its own command gives 1 tick, answering at once with the newest command 2; the
//! observer's guess from observer.toml is 1 either way.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_behavior::Task;
use proprio_config::RobotConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Answering, Harness, Runtime};
use proprio_observer::ObserverConfig;
use proprio_sim::Scenario;
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

/// Two seconds of the climb on flat ground answered as `answering` says: the lag histogram
/// of the link and the observer's lag at the end.
fn run(answering: Answering) -> ([u64; 8], u32, u32) {
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let observer: ObserverConfig = proprio_config::load(config("observer.toml")).unwrap();
    let gait = proprio_config::load(config("gait.toml")).unwrap();
    let runtime = Runtime::new(&robot, &observer, &gait, Task::Climb).unwrap();
    let scenario = Scenario::load(config("scenarios/flat.toml")).unwrap();
    let limits = Limits::for_robot(&robot, 10.0, 30.0);
    let mut h =
        Harness::new(&robot, &scenario, None, limits, runtime).unwrap().answering(answering);
    for _ in 0..2000 {
        h.step();
    }
    let lag = h.link().health(true).command_lag;
    (lag.ticks, h.controller().observer().link_lag_ticks(), observer.online.link_lag_ticks)
}

#[test]
fn the_observer_takes_the_lag_the_link_measured() {
    let (same, used, configured) = run(Answering::SameCycle);
    // Every state answered with its own command, but the first (no command yet).
    assert!(same[1] >= 1990 && same[2] == 0, "{same:?}");
    assert_eq!((used, configured), (1, 1));

    let (newest, used, _) = run(Answering::Newest);
    assert!(newest[2] >= 1990 && newest[1] == 0, "{newest:?}");
    assert_eq!(used, 2, "the observer follows the link's 2 ticks, not observer.toml's 1");
}

#[test]
fn the_gateway_s_answer_wait_decides_the_answering() {
    assert_eq!(Answering::for_wait_us(500.0), Answering::SameCycle);
    // The harness's controller takes 30 µs: a shorter wait does not see its command.
    assert_eq!(Answering::for_wait_us(30.0), Answering::SameCycle);
    assert_eq!(Answering::for_wait_us(29.0), Answering::Newest);
    assert_eq!(Answering::for_wait_us(0.0), Answering::Newest);
}
