//! The behavior's imperative shell: bus, signals, tracing and the exit report, around
//! [`Behavior::step`](crate::Behavior::step). Run by `proprio-behavior` and `proprio behavior`.
//!
//! Lifecycle, all on the calling thread (iceoryx2 ports are not `Send`):
//! 1. **start-up**: load `robot.toml`, `gait.toml` and, with `--scenario`, the scenario's
//!    `[task]` (climb when absent); build the [`Behavior`]; open the bus under
//!    the prefix (subscribers of `state` and `residuals`, publishers of `behavior`,
//!    `command` and `terrain`) — the SIGINT/SIGTERM flag installed before all of it, so that a
//!    signal during start-up is a clean stop; reserve the mode-change list of the report;
//!    trace `behavior ready` and tell a supervisor [`ChildStatus::Ready`]
//!    (`proprio_bus::status`);
//! 2. **every state sample** (the gateway's `state` topic wakes the loop, 1 kHz): take the
//!    newest `residuals` (the observer's, from an earlier state; the last ones seen are kept
//!    when none is new), run [`Behavior::step`](crate::Behavior::step), publish the
//!    [`BehaviorStatus`] **then** the [`Command`] — with `status.seq == command.seq`, so that
//!    the observer pairs them (see the observer's `app` docs) — then, when a riser contact or
//!    a landing changed it, the staircase as felt on `terrain`, and time the step. States that
//!    queued up while the process was not scheduled are each computed, in order;
//! 3. **every mode change** is traced at info level with its reason and the leg whose
//!    detection caused it, and kept for the report;
//! 4. **shutdown** on SIGINT/SIGTERM (or `--seconds` of wall time): trace the counters and
//!    write the report (`--report`: cycles, compute time p50/p99/p99.9/max, mode changes).
//!
//! Nothing on the loop allocates: the state queue is a fixed array, the compute histogram has
//! fixed bins and the mode changes kept for the report live in a list reserved at start
//! ([`REPORT_MODE_CHANGES`]; later ones are traced and counted only).

use crate::report::{BehaviorReport, ModeChangeRecord};
use crate::{Behavior, ModeChange, Task};
use anyhow::Context;
use proprio_bus::status::{self, ChildStatus};
use proprio_bus::{
    qos, BehaviorStatus, Bus, Command, Mode, Publisher, Queue, Residuals, State, Subscriber,
    TerrainEstimate, Topic, Wake,
};
use proprio_config::task::{ScenarioTask, TaskKind};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg};
use proprio_rt::monotonic_ns;
use proprio_rt::Histogram;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};
use tracing::{info, info_span, warn};

/// Mode changes the report lists at most (all are traced and counted).
pub const REPORT_MODE_CHANGES: usize = 4096;

/// `proprio-behavior` / `proprio behavior` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct BehaviorArgs {
    /// iceoryx2 service prefix of the gateway and the observer.
    #[arg(long, default_value = "proprio")]
    pub prefix: String,
    /// Robot description (the leg's inverse kinematics, supply).
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gaits and the climb's numbers.
    #[arg(long, default_value = "config/gait.toml")]
    pub gait: PathBuf,
    /// Scenario whose `[task]` says what to do (default: climb).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long, value_parser = proprio_config::cli::seconds)]
    pub seconds: Option<f64>,
    /// Write cycles, compute times and mode changes as JSON to this file at exit.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Real-time setup of this process: --cpu N, --lock-memory.
    #[command(flatten)]
    pub rt: proprio_rt::RtArgs,
}

/// The behavior task a scenario asks for (its `[task]`; climb by default).
pub fn task_of(scenario: &ScenarioTask) -> Task {
    let t = &scenario.task;
    match t.kind {
        TaskKind::Climb => Task::Climb,
        TaskKind::FreeSwingRamp => Task::FreeSwingRamp {
            from_strides_per_s: t.from_strides_per_s,
            to_strides_per_s: t.to_strides_per_s,
            ramp_s: scenario.ramp_s(),
        },
    }
}

/// The snake-case name of a mode, as reports and `summary.json` write it ([`Mode::name`]).
pub fn mode_name(mode: Mode) -> &'static str {
    mode.name()
}

/// The short name of a leg (`FL`, `FR`, `RL`, `RR`).
pub fn leg_name(leg: Leg) -> &'static str {
    match leg {
        Leg::FrontLeft => "FL",
        Leg::FrontRight => "FR",
        Leg::RearLeft => "RL",
        Leg::RearRight => "RR",
    }
}

/// Traces a mode change at info level.
pub fn trace_change(c: &ModeChange) {
    info!(
        t_s = c.t_s,
        from = mode_name(c.from),
        to = mode_name(c.to),
        leg = c.leg.map_or("-", leg_name),
        "mode change: {}",
        c.reason
    );
}

struct Ports {
    /// Every state in order.
    states: Queue<State>,
    residuals: Subscriber<Residuals>,
    status: Publisher<BehaviorStatus>,
    command: Publisher<Command>,
    /// The staircase as felt, on each change.
    terrain: Publisher<TerrainEstimate>,
}

/// Runs the behavior until a signal or `--seconds`.
pub fn run(args: &BehaviorArgs) -> anyhow::Result<()> {
    // First: a Ctrl-C (or a supervisor's SIGINT) while the behavior builds and opens the bus
    // is a clean stop too, not death by the signal.
    let stop = proprio_rt::stop_on_signals().context("cannot install signal handler")?;
    for why in args.rt.apply() {
        warn!("{why}");
    }
    let robot: RobotConfig = proprio_config::load(&args.robot)?;
    let gait: GaitConfig = proprio_config::load(&args.gait)?;
    let task = match &args.scenario {
        Some(path) => task_of(&proprio_config::load::<ScenarioTask>(path)?),
        None => Task::Climb,
    };
    let mut behavior = Behavior::new(&robot, &gait, task).context("cannot build the behavior")?;
    let bus = Bus::named(&args.prefix, "behavior", Wake::Event)?;
    let ports = Ports {
        states: bus.queue(Topic::State)?,
        residuals: bus.polled_subscriber::<Residuals>(Topic::Residuals, 1)?,
        status: bus.publisher::<BehaviorStatus>(Topic::Behavior)?,
        command: bus.publisher::<Command>(Topic::Command)?,
        terrain: bus.publisher::<TerrainEstimate>(Topic::Terrain)?,
    };
    let until = args.seconds.map(|s| Instant::now() + Duration::from_secs_f64(s));
    let stopping = || stop.load(Ordering::Relaxed) || until.is_some_and(|t| Instant::now() >= t);

    let span = info_span!("behavior", prefix = %args.prefix);
    let _enter = span.enter();
    info!(task = ?task, "behavior ready");
    // The supervisor starts the next process on this, not on the line above.
    if let Err(e) = status::send(&ChildStatus::Ready) {
        warn!("{e}");
    }

    let mut lp = Loop {
        behavior: &mut behavior,
        ports: &ports,
        residuals: Residuals::default(),
        cycles: 0,
        changes_total: 0,
        compute: Histogram::new(),
        changes: Vec::with_capacity(REPORT_MODE_CHANGES),
    };
    let mut queued = [State::default(); qos::MAX_SUBSCRIBER_BUFFER];
    while !stopping() {
        let count = ports.states.drain_into(&mut queued)?;
        if count == 0 {
            ports.states.wait(Duration::from_millis(20))?;
            continue;
        }
        for s in &queued[..count] {
            lp.cycle(s)?;
        }
    }

    let mode = lp.behavior.mode();
    info!(
        cycles = lp.cycles,
        mode = mode_name(mode),
        mode_changes = lp.changes_total,
        compute_p99_us = lp.compute.quantile_us(0.99),
        "behavior stopped"
    );
    if let Some(path) = &args.report {
        let report = BehaviorReport {
            cycles: lp.cycles,
            mode,
            bounds_done: lp.behavior.bounds_done(),
            mode_changes_total: lp.changes_total,
            mode_changes: lp.changes.iter().map(ModeChangeRecord::from).collect(),
            compute_us: lp.compute.stats(),
            terrain: lp.behavior.terrain().estimates(),
        };
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("cannot write the report {}", path.display()))?;
    }
    Ok(())
}

struct Loop<'a> {
    behavior: &'a mut Behavior,
    ports: &'a Ports,
    residuals: Residuals,
    cycles: u64,
    changes_total: u64,
    compute: Histogram,
    changes: Vec<ModeChange>,
}

impl Loop<'_> {
    /// One state sample.
    fn cycle(&mut self, s: &State) -> anyhow::Result<()> {
        if let Some(r) = self.ports.residuals.latest()? {
            self.residuals = r;
        }
        let t0 = monotonic_ns();
        let out = self.behavior.step(s, &self.residuals, monotonic_ns());
        self.compute.record_ns(monotonic_ns().saturating_sub(t0));
        // Status first: the observer reads it after the command that carries its seq.
        self.ports.status.send(out.status)?;
        self.ports.command.send(out.command)?;
        if let Some(t) = out.terrain {
            self.ports.terrain.send(t)?;
        }
        self.cycles += 1;
        if let Some(c) = out.change {
            self.changes_total += 1;
            trace_change(&c);
            if self.changes.len() < self.changes.capacity() {
                self.changes.push(c);
            } else if self.changes.len() == REPORT_MODE_CHANGES {
                warn!(
                    "more than {REPORT_MODE_CHANGES} mode changes: the report lists the first only"
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn task_follows_the_scenario() {
        let climb: ScenarioTask = proprio_config::parse(Path::new("t.toml"), "").unwrap();
        assert_eq!(task_of(&climb), Task::Climb);
        let ramp: ScenarioTask = proprio_config::parse(
            Path::new("t.toml"),
            "[task]\nkind = \"free_swing_ramp\"\nfrom_strides_per_s = 1.5\n\
             to_strides_per_s = 3.0\n[run]\nduration_s = 8.0\n",
        )
        .unwrap();
        assert_eq!(
            task_of(&ramp),
            Task::FreeSwingRamp { from_strides_per_s: 1.5, to_strides_per_s: 3.0, ramp_s: 8.0 }
        );
    }

    #[test]
    fn names_of_modes_and_legs() {
        assert_eq!(mode_name(Mode::Done), "done");
        assert_eq!(mode_name(Mode::BoundFront), "bound_front");
        assert_eq!(leg_name(Leg::RearLeft), "RL");
    }
}
