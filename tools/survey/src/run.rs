//! One case in lockstep: the simulated board and world, the gateway's core and the runtime
//! (behavior + observer) in one thread on the simulated clock, as `proprio sim --in-process`
//! runs them, scored against the world's truth into a [`Row`].

use crate::case::{Case, CaseKind};
use crate::row::{Row, TerrainError, Timing};
use crate::score::{self, Outcome};
use proprio_behavior::app::mode_name;
use proprio_behavior::Task;
use proprio_bus::Mode;
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Answering, Harness, Runtime};
use proprio_observer::ObserverConfig;
use proprio_sim::StairsSpec;
use proprio_terrain::Terrain;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Simulated ms a case runs on after the behavior refused a step: a refusal that falls while
/// standing is a fall (two seconds: a pitched body settles on its legs within one).
pub const REFUSAL_STAND_MS: u64 = 2000;

/// The configuration every case shares.
#[derive(Debug, Clone)]
pub struct Setup {
    pub robot: RobotConfig,
    pub gait: GaitConfig,
    pub observer: ObserverConfig,
    pub limits: Limits,
    /// How the lockstep gateway answers (gateway.toml's `bus.answer_wait_us`).
    pub answering: Answering,
}

/// A case was interrupted (Ctrl-C) before it finished: it has no row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interrupted;

/// Runs `case`; a case that cannot run, or panics, is a row with its error. `stop` ends it
/// early without a row.
pub fn run_case(setup: &Setup, case: &Case, stop: &AtomicBool) -> Result<Row, Interrupted> {
    let wall = Instant::now();
    let ran = catch_unwind(AssertUnwindSafe(|| simulate(setup, case, stop)));
    let wall_s = wall.elapsed().as_secs_f64();
    match ran {
        Ok(Ok(Some(mut row))) => {
            row.timing.wall_s = wall_s;
            Ok(row)
        }
        Ok(Ok(None)) => Err(Interrupted),
        Ok(Err(e)) => Ok(Row::error(case, e, wall_s)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            Ok(Row::error(case, format!("panicked: {what}"), wall_s))
        }
    }
}

fn simulate(setup: &Setup, case: &Case, stop: &AtomicBool) -> Result<Option<Row>, String> {
    let scenario = case.scenario(&setup.robot);
    let runtime = Runtime::new(&setup.robot, &setup.observer, &setup.gait, Task::Climb)
        .map_err(|e| format!("cannot build the runtime: {e}"))?;
    let mut h = Harness::new(&setup.robot, &scenario, None, setup.limits, runtime)
        .map_err(|e| format!("cannot build the lockstep harness: {e}"))?
        .answering(setup.answering);
    let ticks = (scenario.run.duration_s * 1000.0).round() as u64;
    let mut refused_at = None;
    for tick in 0..ticks {
        // Checked every 100 simulated ms: cheap, and Ctrl-C answered within a few ms.
        if tick % 100 == 0 && stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        h.step();
        let mode = h.controller().behavior().mode();
        if h.world().fell().is_some() || mode == Mode::Done {
            break;
        }
        // A refusal counts once the robot has stood REFUSAL_STAND_MS in front of the step.
        if mode == Mode::Refused && tick >= *refused_at.get_or_insert(tick) + REFUSAL_STAND_MS {
            break;
        }
    }
    let world = h.world();
    let rt = h.controller();
    let contacts = score::contacts(world.events());
    let (detections, missed) = score::match_detections(rt.detections(), &contacts);
    let fall = score::fall(world.fell());
    let stair_count = scenario.world.stairs.map_or(0, |s| s.count);
    let climbed = world.stairs_climbed();
    let outcome = match (fall, case.params.kind) {
        (Some(_), _) => Outcome::Fell,
        (None, CaseKind::Flat) => Outcome::Trotted,
        (None, CaseKind::Stairs) if climbed >= stair_count => Outcome::ReachedTop,
        (None, CaseKind::Stairs) if rt.behavior().mode() == Mode::Refused => Outcome::Refused,
        (None, CaseKind::Stairs) => Outcome::Stuck,
    };
    Ok(Some(Row {
        index: case.index,
        id: case.id.clone(),
        seed: case.seed,
        world_seed: case.world_seed(),
        params: case.params.clone(),
        outcome,
        fall_cause: fall.map(|f| f.0),
        fall_t: fall.map(|f| f.1),
        stairs_climbed: climbed,
        stair_count,
        final_mode: mode_name(rt.behavior().mode()).into(),
        detections,
        missed,
        timing: Timing { sim_s: world.time_s(), wall_s: 0.0 },
        terrain: terrain_errors(rt.behavior().terrain(), scenario.world.stairs),
        version: env!("CARGO_PKG_VERSION").into(),
        commit: env!("PROPRIO_COMMIT").into(),
        error: None,
    }))
}

/// The felt staircase against `stairs`: each step's rise and run error, m.
fn terrain_errors(terrain: &Terrain, stairs: Option<StairsSpec>) -> Vec<TerrainError> {
    let Some(stairs) = stairs else { return Vec::new() };
    terrain
        .estimates()
        .iter()
        .filter(|e| e.step <= stairs.count as usize)
        .map(|e| TerrainError {
            step: e.step,
            rise: e.rise.map(|r| r - stairs.rise),
            run: e.run.map(|r| r - stairs.run),
        })
        .collect()
}
