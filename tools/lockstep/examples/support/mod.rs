//! What the developer examples share: a lockstep climb of a scenario with the shipped configs
//! (`config/`) and a gait file of the caller's choice.

use proprio_behavior::Task;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, Runtime};
use proprio_sim::Scenario;
use std::error::Error;
use std::path::{Path, PathBuf};

/// The repository's `config/`.
pub fn config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config")
}

/// The climb of `scenario` in lockstep, with `gait` for `config/gait.toml`.
pub fn climb(scenario: &Scenario, gait: &Path) -> Result<Harness<Runtime>, Box<dyn Error>> {
    let config = config_dir();
    let robot = proprio_config::load(config.join("robot.toml"))?;
    let runtime = Runtime::new(
        &robot,
        &proprio_config::load(config.join("observer.toml"))?,
        &proprio_config::load(gait)?,
        Task::Climb,
    )?;
    let limits = Limits::for_robot(&robot, 5.0, 30.0);
    Ok(Harness::new(&robot, scenario, None, limits, runtime)?)
}
