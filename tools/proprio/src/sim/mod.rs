//! `proprio sim`: the runtime's main job on the simulated robot — a scenario run end to end,
//! traced as it happens, summarised in `DIR/summary.json` and recorded in
//! `DIR/recording.mcap`.
//!
//! # Multi-process (the default)
//! Lifecycle, and which thread runs each step:
//! 1. **start-up** (main thread): load the scenario (its seed, duration and stair count),
//!    make `DIR`, choose a unique iceoryx2 prefix (or `--prefix`), install the SIGINT/SIGTERM
//!    flag;
//! 2. **children** (main thread starts them; a thread per output pipe and one per status
//!    channel; what they are is data, `children::children`): from this same executable, in
//!    order, each only once the previous one is up — `proprio observer` and `proprio behavior`
//!    (up when they report `ChildStatus::Ready` on their status channel, `proprio_bus::status`:
//!    they only wait for states then), then `proprio fakeboard --scenario F --seed N
//!    --seconds D --truth-log DIR/truth.jsonl --pace-prefix P` on a pseudo-terminal (it
//!    reports where, `ChildStatus::Pty`; without `--pace-prefix` under `--no-host-pacing`: the
//!    board then does not wait for a lagging host, see `proprio_fakeboard::pacing`) and
//!    `proprio gateway --port <path>`, all under the prefix and each with
//!    `--report DIR/<name>.json`. (The board's clock runs from its start with the motors
//!    unpowered until the gateway links up; starting it last keeps that short.) Every line a
//!    child writes is streamed to the terminal prefixed with its name (the board's JSON report
//!    dump is left out: it is in `board.json`), for people: nothing is decided from it.
//!    Children get `PR_SET_PDEATHSIG` SIGTERM, so they do not outlive a killed supervisor
//!    (`crate::supervise`);
//! 3. **recorder** (its own thread, `proprio-sim-recorder`, with its own bus node, since
//!    iceoryx2 ports are not `Send`): subscribes to `state`, `command`, `residuals`,
//!    `behavior` and `link` and pushes every sample into a `Recorder` in `Overflow::Drop` mode
//!    (never slowing the services), each detection when the residuals' count grows; it raises
//!    the *done* flag when the behavior reports `Mode::Done` (*refused* for `Mode::Refused`). After the children stopped it
//!    adds the truth log and finishes the file;
//! 4. **supervision** (main thread, every 20 ms): reap the children. The run ends when the
//!    board exits 0 (its `--seconds` of board time — the scenario's `[run] duration_s` or
//!    `--seconds` — passed), when the behavior reports done, when the board reports a fall
//!    (`ChildStatus::Fell`), or on Ctrl-C. Any other exit of a child is a failure — unless
//!    the supervision policy (`policy`, `--restart`) restarts that child: then its dead
//!    process's bus nodes are reclaimed, it is started again after a backoff (the others run
//!    on; the gateway sends zero PWM while no command is fresh) and the death is listed in the
//!    summary's `restarts`; a death past `--restart-max` is a failure;
//! 5. **stop** (main thread): SIGINT to board, gateway, behavior and observer in that order,
//!    SIGKILL after a grace period; a child that then exits non-zero is a failure. Children
//!    take repeated signals as one stop (a terminal's Ctrl-C reaches them before ours). On a
//!    child's death every child is stopped the same way and `proprio sim` exits non-zero
//!    naming the failing process, after the summary;
//! 6. **summary** (main thread): from the reports (each read with the type its service wrote
//!    it with) and the truth log (typed `TruthEvent` lines), `Summary` into
//!    `DIR/summary.json` and a short human summary on stdout. After a child's death
//!    (`ended_by: "failed"`, `failure` naming it) what its report would have said comes from
//!    the recording.
//!
//! Before any of it, `DIR` is claimed: a new `runs/<stamp>[-N]`, or an `--out` holding no
//! other run (unless `--force`), locked for the run (`plan::RunLock`); and a prefix that live
//! bus nodes use is refused. `proprio run` fails (or, without `--seconds`, warns and goes on)
//! when its gateway reports no `ChildStatus::Linked` within `--link-timeout`.
//!
//! # In-process (`--in-process`)
//! The same services' step functions in one thread on the simulated clock (the lockstep
//! `Harness` running a `Runtime`: board, gateway core, behavior and observer), no sleeping,
//! deterministic for a scenario and seed. Each millisecond the loop steps the harness, traces
//! new mode changes and detections at info level with their simulated time, pushes state,
//! command, residuals, status, detections and truth into the recorder (`Overflow::Block`:
//! nothing is lost), and stops on the same conditions. The compute time of behavior +
//! observer is measured around the controller's step, inside the harness loop.
//!
//! # Modules
//! - [`args`]: the command lines of `proprio sim` and `proprio run`;
//! - [`plan`]: what a run is once its arguments are resolved (scenario, seed, duration,
//!   `DIR`), the output directory, the signal flag, the outcome;
//! - [`in_process`]: the lockstep run;
//! - [`children`]: the children of a multi-process run, described as data;
//! - [`policy`]: what the supervisor does when a child dies (stop-all, or restart with
//!   backoff and a limit) and the reclaiming of a dead child's bus resources;
//! - [`processes`]: the multi-process run — start, supervise, restart, stop, summarise;
//! - [`record`]: the recorder thread of the multi-process run and the truth log.

mod args;
mod children;
mod in_process;
mod plan;
mod policy;
mod processes;
mod record;

pub use args::{RunArgs, SimArgs};
pub(crate) use plan::utc_stamp;

use crate::summary::{human, EndedBy, Runner, Summary};
use anyhow::{bail, Context};
use args::HOST_STALL_MAX_MS;
use in_process::run_in_process;
use plan::{out_dir, stop_on_signals, Plan};
use policy::Policy;
use processes::run_processes;
use proprio_sim::Scenario;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;
use tracing::info;

/// `proprio run`: gateway (on `--port`), observer and behavior as processes with the recorder,
/// supervised as by `proprio sim`, without the simulated board and its truth.
pub fn run_robot(args: &RunArgs) -> anyhow::Result<()> {
    let seconds = args.seconds.unwrap_or(f64::INFINITY);
    let sim = SimArgs {
        scenario: PathBuf::from("(robot)"),
        out: args.out.clone(),
        force: args.force,
        in_process: false,
        seed: None,
        seconds: None,
        host_stall_rate: 0.0,
        host_stall_max_ms: HOST_STALL_MAX_MS,
        // A real board is not paced.
        no_host_pacing: true,
        services: args.services.clone(),
    };
    let (out, lock) = out_dir(&sim.out, sim.force)?;
    let plan = Plan {
        scenario: Scenario::default(),
        seed: 0,
        duration_s: seconds,
        out,
        port: Some(args.port.clone()),
        link_timeout: Duration::from_secs_f64(args.link_timeout),
        policy: args.services.supervision.policy(Policy::run_default()),
        _lock: lock,
    };
    let stop = stop_on_signals()?;
    info!(port = %args.port.display(), out = %plan.out.display(), "run starting");
    let summary = run_processes(&sim, &plan, &stop)?;
    finish(&summary, &plan)
}

/// Writes `summary.json` and prints the human summary (best effort: the terminal may be
/// gone); an interrupted or failed run is an error, after its summary.
fn finish(summary: &Summary, plan: &Plan) -> anyhow::Result<()> {
    let path = plan.out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    let mut stdout = std::io::stdout().lock();
    let _ = writeln!(stdout, "{}", human(summary));
    let _ = writeln!(stdout, "  summary: {}", path.display());
    let _ = stdout.flush();
    match (summary.ended_by, &summary.failure) {
        (EndedBy::Interrupted, _) => bail!("interrupted"),
        (EndedBy::Failed, Some(f)) => bail!("{f} (the run so far: {})", path.display()),
        (EndedBy::Failed, None) => bail!("the run failed (the run so far: {})", path.display()),
        _ => Ok(()),
    }
}

pub fn run(args: &SimArgs) -> anyhow::Result<()> {
    if args.host_stall_rate > 0.0 && !args.in_process {
        bail!("--host-stall-rate needs --in-process (the processes stall by themselves)");
    }
    if args.in_process && args.services.supervision.restart.is_some() {
        bail!("--restart needs the multi-process run (in process nothing can die alone)");
    }
    let scenario = Scenario::load(&args.scenario)?;
    if let Some(s) = args.seconds {
        // `--seconds` overrides `[run] duration_s` for the run's length only (the scenario
        // keeps its own, e.g. a ramp's default length), with the key's check and range.
        let mut overridden = scenario.clone();
        overridden.run.duration_s = s;
        proprio_config::check_overrides(
            &overridden,
            &args.scenario,
            &[("run.duration_s", "--seconds", true)],
        )?;
    }
    let seed = args.seed.unwrap_or(scenario.run.seed);
    let duration_s = args.seconds.unwrap_or(scenario.run.duration_s);
    let (out, lock) = out_dir(&args.out, args.force)?;
    let plan = Plan {
        scenario,
        seed,
        duration_s,
        out,
        port: None,
        // The simulated board's pseudo-terminal is there once it has reported it.
        link_timeout: Duration::from_secs(60),
        policy: args.services.supervision.policy(Policy::sim_default()),
        _lock: lock,
    };
    let stop = stop_on_signals()?;
    // The file actually read (a `config/…` path resolves in the configuration directory).
    let scenario_file = proprio_config::resolve(&args.scenario)?;
    info!(
        scenario = %scenario_file.display(),
        seed,
        duration_s,
        out = %plan.out.display(),
        runner = if args.in_process { Runner::InProcess } else { Runner::MultiProcess }.name(),
        "sim starting"
    );
    let summary = if args.in_process {
        run_in_process(args, &plan, &stop)?
    } else {
        run_processes(args, &plan, &stop)?
    };
    finish(&summary, &plan)
}
