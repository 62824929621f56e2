//! The data path of `proprio sysid`: a run recorded to MCAP and read back through
//! `proprio_recording::Recording` gives exactly the dataset of the run itself, and a recording
//! whose recorder dropped messages is refused unless gaps are allowed.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_recording::{board_time_ns, Overflow, Recorder, RecorderConfig, Recording};
use proprio_sim::Scenario;
use proprio_sysid::{recording_gaps, run_in_harness, DataOptions, Dataset, RampPd, SysidError};
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

#[test]
fn a_recorded_run_reads_back_into_the_same_dataset() {
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let gait: GaitConfig = proprio_config::load(config("gait.toml")).unwrap();
    let mut scenario = Scenario::load(config("scenarios/free-swing-ramp.toml")).unwrap();
    scenario.run.duration_s = 2.0;
    let run =
        run_in_harness(&robot, &scenario, RampPd::for_scenario(&robot, &gait, &scenario).unwrap())
            .unwrap();
    // The harness answers each state with its own command: one tick of link lag.
    let opts = DataOptions::runtime(&robot, 1);
    let direct = Dataset::from_bus(&run.states, &run.commands, &opts);
    assert_eq!(direct.samples(), 2000);

    let path = std::env::temp_dir().join(format!("proprio-sysid-{}.mcap", std::process::id()));
    let rec = Recorder::create(&path, RecorderConfig::with_overflow(Overflow::Block)).unwrap();
    for s in &run.states {
        rec.state(board_time_ns(s), s);
    }
    for c in &run.commands {
        rec.command(c.computed_ns, c);
    }
    rec.finish().unwrap();
    let back = Recording::open(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(back.is_complete());
    let states: Vec<_> = back.states.iter().map(|(_, s)| *s).collect();
    let commands: Vec<_> = back.commands.iter().map(|(_, c)| *c).collect();
    let read = Dataset::from_bus(&states, &commands, &opts);
    assert_eq!(read, direct);
    // The first state has no command a tick before it, but the board is not armed
    // yet then, so their input is known: zero. Every tick has its input.
    assert_eq!(read.missing_commands, 0);
    assert!(read.segments[0].legs[0].pwm_in.iter().all(Option::is_some));
    assert_eq!(read.missing_states, 0);
}

#[test]
fn a_recording_that_dropped_messages_says_so() {
    assert_eq!(recording_gaps("r.mcap", 0, 0, 0, false), Ok(None));
    let e = recording_gaps("r.mcap", 12, 5, 7, false).unwrap_err();
    assert!(matches!(e, SysidError::Incomplete(_)));
    let msg = e.to_string();
    assert!(msg.contains("r.mcap") && msg.contains("dropped 12") && msg.contains("--allow-gaps"));
    let w = recording_gaps("r.mcap", 12, 5, 7, true).unwrap().unwrap();
    assert!(w.starts_with("WARNING") && w.contains("5 states, 7 commands"), "{w}");
}
