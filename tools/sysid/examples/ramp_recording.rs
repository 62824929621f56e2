//! Writes a recording of `config/scenarios/free-swing-ramp.toml` (or the scenario given) made
//! in the lockstep harness with `RampPd`: every state and command, as `proprio sim` records
//! them, for `proprio sysid`.
//!
//! ```sh
//! cargo run --release -p proprio-sysid --example ramp_recording -- runs/sysid/recording.mcap
//! cargo run --release -p proprio -- sysid runs/sysid/recording.mcap
//! ```

use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_recording::{board_time_ns, Overflow, Recorder, RecorderConfig};
use proprio_sim::Scenario;
use proprio_sysid::{run_in_harness, RampPd};
use std::process::ExitCode;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ramp_recording: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = args.next().ok_or("usage: ramp_recording OUT.mcap [SCENARIO.toml]")?;
    let scenario = args.next().unwrap_or_else(|| "config/scenarios/free-swing-ramp.toml".into());
    let robot: RobotConfig = proprio_config::load("config/robot.toml")?;
    let gait: GaitConfig = proprio_config::load("config/gait.toml")?;
    let scenario = Scenario::load(&scenario)?;
    let run = run_in_harness(&robot, &scenario, RampPd::for_scenario(&robot, &gait, &scenario)?)?;
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir)?;
    }
    let rec = Recorder::create(&out, RecorderConfig::with_overflow(Overflow::Block))?;
    let time: std::collections::HashMap<u64, u64> =
        run.states.iter().map(|s| (s.seq, board_time_ns(s))).collect();
    for s in &run.states {
        rec.state(board_time_ns(s), s);
    }
    for c in &run.commands {
        rec.command(time.get(&c.state_seq).copied().unwrap_or(0), c);
    }
    let stats = rec.finish()?;
    eprintln!(
        "{out}: {} states, {} commands, {} dropped",
        stats.written.state,
        stats.written.command,
        stats.dropped.total()
    );
    Ok(())
}
