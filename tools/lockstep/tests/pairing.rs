//! In one process and as processes, the observer is given the same inputs: the lockstep
//! runtime goes through the observer's own `Pairing`, so a board whose motors are off gives
//! the observer zero PWM here too.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::{BehaviorStatus, GaitId};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, ScheduledTrot};
use proprio_observer::pairing::{CommandMatch, Lookup, StatusMatch};
use proprio_observer::{Observer, ObserverConfig, Pairing};
use proprio_sim::Scenario;
use proprio_wire::Status;
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

#[test]
fn the_harness_observer_sees_what_the_observer_process_would() {
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let gait: GaitConfig = proprio_config::load(config("gait.toml")).unwrap();
    let oc: ObserverConfig = proprio_config::load(config("observer.toml")).unwrap();
    let scenario = Scenario::load(config("scenarios/flat.toml")).unwrap();
    let trot = ScheduledTrot::new(&robot, &oc, &gait).unwrap();
    let mut h =
        Harness::new(&robot, &scenario, None, Limits::for_robot(&robot, 5.0, 30.0), trot).unwrap();

    // The observer process's side: the topics read into a `Pairing` as they arrive, status
    // before command, then the state's command looked up by `state_seq`.
    let mut process = Observer::new(&robot, &oc, &gait).unwrap();
    let mut pairing = Pairing::new();
    // The same observer handed the commanded PWM and status as they are, board off or not.
    let mut unruled = Observer::new(&robot, &oc, &gait).unwrap();
    let (mut off, mut differed) = (0, 0);
    for _ in 0..300 {
        let step = h.step();
        let (Some(state), Some(command)) = (step.state, step.command) else { continue };
        let status: BehaviorStatus = *h.controller().status();
        pairing.push_status(status);
        pairing.push_command(command);
        let Lookup::Found(c) = pairing.lookup(&state) else { panic!("command not found") };
        let inputs = pairing.inputs(&state, Some(c));
        assert_eq!(
            (inputs.command, inputs.status_match),
            (CommandMatch::Matched, StatusMatch::Paired)
        );
        let expected = *process.step(&state, &inputs.pwm, &inputs.status);
        assert_eq!(*h.controller().residuals(), expected, "state {}", state.seq);

        let driving = Status(state.board_status).driving();
        assert_eq!(inputs.board_off, !driving);
        if !driving {
            off += 1;
            assert_eq!(inputs.pwm, [0.0; 8]);
            assert_eq!(inputs.status.gait(), Some(GaitId::None));
            assert!(command.pwm.iter().any(|&u| u != 0.0), "the trot commands PWM");
        }
        let raw = *unruled.step(&state, &command.pwm, &status);
        differed += usize::from(raw.prediction_theta != expected.prediction_theta);
    }
    // The board arms on the first command it takes: the first states report it off.
    assert!(off >= 1, "the board never reported its motors off");
    assert!(differed >= 1, "the board-off rule changed nothing the observer predicted");
}
