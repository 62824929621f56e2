//! `proprio sim`: the runtime's main job on the simulated robot — a scenario run end to end,
//! traced as it happens, summarised in `DIR/summary.json` and recorded in
//! `DIR/recording.mcap`.
//!
//! # Multi-process (the default)
//! Lifecycle, and which thread runs each step:
//! 1. **start-up** (main thread): load the scenario (its seed, duration and stair count),
//!    make `DIR`, choose a unique iceoryx2 prefix (or `--prefix`), install the SIGINT/SIGTERM
//!    flag;
//! 2. **children** (main thread starts them, described as data: [`children`]; a thread per
//!    output pipe and one per status channel): from this same executable, in order, each only
//!    once the previous one is up — `proprio observer` and `proprio behavior` (up when they
//!    report [`ChildStatus::Ready`] on their status channel, `proprio_bus::status`: they only
//!    wait for states then), then `proprio fakeboard --scenario F --seed N --seconds D
//!    --truth-log DIR/truth.jsonl --pace-prefix P` on a pseudo-terminal (it reports where, as
//!    [`ChildStatus::Pty`]; without `--pace-prefix` under `--no-host-pacing`: the board then
//!    does not wait for a lagging host, see `proprio_fakeboard::pacing`) and
//!    `proprio gateway --port <path>`, all under the prefix and each with
//!    `--report DIR/<name>.json`. (The board's clock runs from its start with the motors
//!    unpowered until the gateway links up; starting it last keeps that short.) Every line a
//!    child writes is streamed to the terminal prefixed with its name (the board's JSON report
//!    dump is left out: it is in `board.json`), for people: nothing is decided from it.
//!    Children get `PR_SET_PDEATHSIG` SIGTERM, so they do not outlive a killed supervisor
//!    ([`crate::supervise`]);
//! 3. **recorder** (its own thread, `proprio-sim-recorder`, with its own bus node, since
//!    iceoryx2 ports are not `Send`): subscribes to `state`, `command`, `residuals`,
//!    `behavior` and `link` and pushes every sample into a [`Recorder`] in
//!    [`Overflow::Drop`] mode (never slowing the services), each detection when the
//!    residuals' count grows; it raises the *done* flag when the behavior reports
//!    [`Mode::Done`]. After the children stopped it adds the truth log and finishes the file;
//! 4. **supervision** (main thread, every 20 ms): reap the children. The run ends when the
//!    board exits 0 (its `--seconds` of board time — the scenario's `[run] duration_s` or
//!    `--seconds` — passed), when the behavior reports done, when the board reports a fall
//!    ([`ChildStatus::Fell`]), or on Ctrl-C. Any other exit of a child is a failure;
//! 5. **stop** (main thread): SIGINT to board, gateway, behavior and observer in that order,
//!    SIGKILL after a grace period; a child that then exits non-zero is a failure. On any
//!    failure every child is stopped the same way and `proprio sim` exits non-zero naming the
//!    failing process;
//! 6. **summary** (main thread): from the reports (each read with the type its service wrote
//!    it with) and the truth log (typed [`TruthEvent`] lines), [`Summary`] into
//!    `DIR/summary.json` and a short human summary on stdout.
//!
//! # In-process (`--in-process`)
//! The same services' step functions in one thread on the simulated clock (the lockstep
//! [`Harness`] running a [`Runtime`]: board, gateway core, behavior and observer), no
//! sleeping, deterministic for a scenario and seed. Each millisecond the loop steps the harness,
//! traces new mode changes and detections at info level with their simulated time, pushes
//! state, command, residuals, status, detections and truth into the recorder
//! ([`Overflow::Block`]: nothing is lost), and stops on the same conditions. The compute time
//! of behavior + observer is measured around the controller's step, inside the harness loop.

use crate::summary::{
    human, BoardSummary, ContactRecord, DetectionRecord, EndedBy, GatewayCounters, HostStallStats,
    LinkSummary, LoopStats, ModeChangeRecord, Outcome, Runner, Summary,
};
use crate::supervise::{
    read_report, start_all, stop_all, Arg, ChildSpec, Output, Readiness, Service,
};
use anyhow::{anyhow, bail, Context};
use clap::Args;
use proprio_behavior::app::{task_of, trace_change};
use proprio_behavior::BehaviorReport;
use proprio_bus::ChildStatus;
use proprio_bus::{
    qos, BehaviorStatus, Bus, Command, DetectionKind, LinkHealth, Mode, Residuals, State, Topic,
    Wake,
};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_gateway::config::GatewayConfig;
use proprio_gateway::latency::Histogram;
use proprio_gateway::{GatewayReport, Limits};
use proprio_lockstep::{Controller, Harness, HostStalls, Runtime, Stalling};
use proprio_observer::{ObserverConfig, ObserverReport};
use proprio_recording::{Overflow, Recorder, RecorderConfig, RecorderStats};
use proprio_sim::{Fall, Scenario, TruthEvent};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// Compute per cycle beyond which an in-process cycle counts as a missed deadline.
const DEADLINE_NS: u64 = 1_000_000;

/// The services' configuration and bus prefix, shared by `proprio sim` and `proprio run`.
#[derive(clap::Args, Debug, Clone)]
pub struct ServiceArgs {
    /// iceoryx2 service prefix of the processes (default: a unique one).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Robot description.
    #[arg(long, default_value = "config/robot.toml")]
    pub robot: PathBuf,
    /// Gaits and the climb's numbers.
    #[arg(long, default_value = "config/gait.toml")]
    pub gait: PathBuf,
    /// Observer settings.
    #[arg(long, default_value = "config/observer.toml")]
    pub observer_config: PathBuf,
    /// Gateway settings.
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
    /// Do not ask for real-time (SCHED_FIFO) priority for the board, gateway, behavior and
    /// observer (see docs/design.md §Lifecycle: without it a busy machine stalls the 1 kHz loop).
    #[arg(long)]
    pub no_realtime: bool,
}

/// `--host-stall-max-ms` unless given, ms.
const HOST_STALL_MAX_MS: u64 = 8;

/// `proprio sim` arguments.
#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// The scenario to run.
    #[arg(long, default_value = "config/scenarios/stairs.toml")]
    pub scenario: PathBuf,
    /// Where to write summary.json, recording.mcap and the services' reports (default
    /// runs/<UTC timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run everything in one thread on the simulated clock (deterministic, faster than real
    /// time) instead of as processes.
    #[arg(long)]
    pub in_process: bool,
    /// Seed of the world's noise and faults (default: the scenario's [run] seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated seconds to run (default: the scenario's [run] duration_s).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// With --in-process: the probability per ms that the host stalls the controller (it is
    /// not stepped, and the gateway answers with its last command until that is stale), as a
    /// busy machine does to the processes. 0 to 0.5.
    #[arg(long, default_value_t = 0.0)]
    pub host_stall_rate: f64,
    /// With --in-process: the longest such stall, ms (each lasts 2 to this, uniformly). 2 to
    /// 1000.
    #[arg(long, default_value_t = HOST_STALL_MAX_MS)]
    pub host_stall_max_ms: u64,
    /// Multi-process: let the simulated world run on whatever the host's lag. By default the
    /// simulated board holds its next tick while the host's newest command is more than
    /// 5 ms behind (up to 1 s), so that a stall of this machine's processes — not the robot's —
    /// does not topple the robot; `link.board.host_pacing` counts the holds.
    #[arg(long, conflicts_with = "in_process")]
    pub no_host_pacing: bool,
    #[command(flatten)]
    pub services: ServiceArgs,
}

/// What a run is, once its arguments are resolved.
struct Plan {
    scenario: Scenario,
    seed: u64,
    duration_s: f64,
    out: PathBuf,
    /// `proprio run`: the real board's serial port; no simulated board, no truth, and the run
    /// lasts `duration_s` of wall time (infinite: until Ctrl-C or the behavior is done).
    port: Option<PathBuf>,
}

/// `proprio run` arguments: the services against a real board.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// The motor board's serial port.
    #[arg(long)]
    pub port: PathBuf,
    /// Where to write summary.json, recording.mcap and the services' reports (default
    /// runs/<UTC timestamp>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stop after this many seconds (default: until Ctrl-C or the behavior is done).
    #[arg(long)]
    pub seconds: Option<f64>,
    #[command(flatten)]
    pub services: ServiceArgs,
}

/// `proprio run`: gateway (on `--port`), observer and behavior as processes with the recorder,
/// supervised as by `proprio sim`, without the simulated board and its truth.
pub fn run_robot(args: &RunArgs) -> anyhow::Result<()> {
    let seconds = args.seconds.unwrap_or(f64::INFINITY);
    if seconds.is_nan() || seconds <= 0.0 {
        bail!("--seconds {seconds} is out of range (allowed: > 0)");
    }
    let sim = SimArgs {
        scenario: PathBuf::from("(robot)"),
        out: args.out.clone(),
        in_process: false,
        seed: None,
        seconds: None,
        host_stall_rate: 0.0,
        host_stall_max_ms: HOST_STALL_MAX_MS,
        // A real board is not paced.
        no_host_pacing: true,
        services: args.services.clone(),
    };
    let plan = Plan {
        scenario: Scenario::default(),
        seed: 0,
        duration_s: seconds,
        out: out_dir(&sim.out)?,
        port: Some(args.port.clone()),
    };
    let stop = stop_on_signals()?;
    info!(port = %args.port.display(), out = %plan.out.display(), "run starting");
    let summary = run_processes(&sim, &plan, &stop)?;
    finish(&summary, &plan)
}

fn out_dir(out: &Option<PathBuf>) -> anyhow::Result<PathBuf> {
    let out = match out {
        Some(dir) => dir.clone(),
        None => PathBuf::from("runs").join(utc_stamp(std::time::SystemTime::now())),
    };
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    Ok(out)
}

fn stop_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("cannot install signal handler")?;
    }
    Ok(stop)
}

/// Writes `summary.json` and prints the human summary.
fn finish(summary: &Summary, plan: &Plan) -> anyhow::Result<()> {
    let path = plan.out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(summary)? + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("{}", human(summary));
    println!("  summary: {}", path.display());
    if summary.ended_by == EndedBy::Interrupted {
        bail!("interrupted");
    }
    Ok(())
}

pub fn run(args: &SimArgs) -> anyhow::Result<()> {
    if let Some(s) = args.seconds {
        if !(s > 0.0 && s.is_finite() && s <= 86_400.0) {
            bail!("--seconds {s} is out of range (allowed: > 0 and <= 86400)");
        }
    }
    let rate = args.host_stall_rate;
    if !(0.0..=0.5).contains(&rate) {
        bail!("--host-stall-rate {rate} is out of range (allowed: 0 to 0.5)");
    }
    if !(2..=1000).contains(&args.host_stall_max_ms) {
        bail!(
            "--host-stall-max-ms {} is out of range (allowed: 2 to 1000)",
            args.host_stall_max_ms
        );
    }
    if rate > 0.0 && !args.in_process {
        bail!("--host-stall-rate needs --in-process (the processes stall by themselves)");
    }
    let scenario = Scenario::load(&args.scenario)?;
    let seed = args.seed.unwrap_or(scenario.run.seed);
    let duration_s = args.seconds.unwrap_or(scenario.run.duration_s);
    let plan = Plan { scenario, seed, duration_s, out: out_dir(&args.out)?, port: None };
    let stop = stop_on_signals()?;
    info!(
        scenario = %args.scenario.display(),
        seed,
        duration_s,
        out = %plan.out.display(),
        runner = if args.in_process { "in-process" } else { "multi-process" },
        "sim starting"
    );
    let summary = if args.in_process {
        run_in_process(args, &plan, &stop)?
    } else {
        run_processes(args, &plan, &stop)?
    };
    finish(&summary, &plan)
}

/// `YYYY-MM-DDTHH-MM-SSZ` (no colons, so that it is a portable directory name).
fn utc_stamp(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}-{:02}-{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn stair_count(s: &Scenario) -> u32 {
    s.world.stairs.as_ref().map_or(0, |st| st.count)
}

fn outcome(s: &Scenario, climbed: u32, fell: Option<Fall>, mode: Mode) -> Outcome {
    let count = stair_count(s);
    Outcome {
        stairs_climbed: climbed,
        stair_count: count,
        reached_top: count > 0 && climbed >= count,
        fell: fell.is_some(),
        fell_reason: fell.map(|f| f.to_string()),
        final_mode: mode,
    }
}

// ---------------------------------------------------------------------------------------------
// In-process

/// The runtime with its compute time measured around each step it takes. The harness runs it
/// behind the simulated host stalls (`--host-stall-rate`; none by default), so that stalled
/// cycles are neither timed nor counted.
struct Timed {
    inner: Runtime,
    compute: Histogram,
    cycles: u64,
    missed: u64,
}

/// The runtime behind the stalls and the timing.
fn rt(c: &Stalling<Timed>) -> &Runtime {
    &c.inner.inner
}

impl Controller for Timed {
    fn step(&mut self, state: &State, now_ns: u64) -> Command {
        let t0 = Instant::now();
        let c = self.inner.step(state, now_ns);
        let ns = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.compute.record_ns(ns);
        self.cycles += 1;
        self.missed += u64::from(ns > DEADLINE_NS);
        c
    }
}

fn run_in_process(args: &SimArgs, plan: &Plan, stop: &AtomicBool) -> anyhow::Result<Summary> {
    let robot: RobotConfig = proprio_config::load(&args.services.robot)?;
    let gait: GaitConfig = proprio_config::load(&args.services.gait)?;
    let observer: ObserverConfig = proprio_config::load(&args.services.observer_config)?;
    let gw: GatewayConfig = proprio_config::load(&args.services.gateway_config)?;
    let limits = Limits::from_config(&gw, &robot);
    let runtime = Runtime::new(&robot, &observer, &gait, task_of(&plan.scenario))
        .context("cannot build the runtime")?;
    let stalls = HostStalls { rate: args.host_stall_rate, max_ms: args.host_stall_max_ms };
    let timed = Timed { inner: runtime, compute: Histogram::new(), cycles: 0, missed: 0 };
    let controller = Stalling::new(timed, stalls, plan.seed);
    let mut h = Harness::new(&robot, &plan.scenario, Some(plan.seed), limits, controller)
        .context("cannot build the lockstep harness")?;
    let rec = Recorder::create(
        plan.out.join("recording.mcap"),
        RecorderConfig::with_overflow(Overflow::Block),
    )?;

    let ticks = (plan.duration_s * 1000.0).round() as u64;
    let (mut seen_detections, mut seen_changes) = (0, 0);
    let mut ended_by = EndedBy::Duration;
    let mut last_board_ns = 0;
    for _ in 0..ticks {
        if stop.load(Ordering::Relaxed) {
            ended_by = EndedBy::Interrupted;
            break;
        }
        let step = h.step();
        let (state, command) = (step.state, step.command);
        for e in step.truth.events.as_slice() {
            rec.truth((e.time_s * 1e9) as u64, e);
            info!(t = e.time_s, event = ?e.event, "truth");
        }
        if let Some(s) = &state {
            last_board_ns = s.board_time_us * 1000;
            rec.state(last_board_ns, s);
        }
        if let Some(c) = &command {
            let rt = rt(h.controller());
            rec.command(last_board_ns, c);
            rec.behavior(last_board_ns, rt.status());
            rec.residuals(last_board_ns, rt.residuals());
        }
        if h.now_ns() % 100_000_000 == 0 {
            rec.link(h.now_ns(), &h.link().health(true));
        }
        let rt = rt(h.controller());
        for d in &rt.detections()[seen_detections..] {
            rec.detection((d.t_s * 1e9) as u64, d);
            let r = DetectionRecord::from(d);
            if r.kind == DetectionKind::Touchdown {
                tracing::debug!(t_s = r.t, leg = r.leg, "touchdown detected");
            } else {
                info!(
                    t_s = r.t,
                    leg = r.leg,
                    r_pos = r.r_pos,
                    r_vel = r.r_vel,
                    "{} detected",
                    r.kind
                );
            }
        }
        seen_detections = rt.detections().len();
        for c in &rt.changes()[seen_changes..] {
            trace_change(c);
        }
        seen_changes = rt.changes().len();
        if h.world().fell().is_some() {
            ended_by = EndedBy::Fell;
            break;
        }
        if rt.behavior().mode() == Mode::Done {
            ended_by = EndedBy::Done;
            break;
        }
    }
    let stats = rec.finish()?;
    log_recording(&plan.out.join("recording.mcap"), &stats);

    let world = h.world();
    let truth = world.events().iter().filter_map(ContactRecord::of).collect();
    let stalled = h.controller();
    let (t, rt) = (&stalled.inner, rt(stalled));
    let board =
        BoardSummary { counters: *h.board().counters(), max_late_us: None, clock_slips: None };
    Ok(Summary {
        scenario: args.scenario.display().to_string(),
        runner: Runner::InProcess,
        seed: plan.seed,
        sim_time_s: world.time_s(),
        ended_by,
        outcome: outcome(
            &plan.scenario,
            world.stairs_climbed(),
            world.fell(),
            rt.behavior().mode(),
        ),
        detections: rt.detections().iter().map(DetectionRecord::from).collect(),
        truth,
        mode_changes: rt.changes().iter().map(ModeChangeRecord::from).collect(),
        loop_stats: LoopStats {
            cycles: t.cycles,
            missed_deadlines: t.missed,
            frame_in_to_out_us: t.compute.stats(),
            host_stalls: (args.host_stall_rate > 0.0).then_some(HostStallStats {
                rate: args.host_stall_rate,
                max_ms: args.host_stall_max_ms,
                stalls: stalled.count,
                stalled_cycles: stalled.cycles,
            }),
        },
        link: LinkSummary {
            gateway: GatewayCounters::from(&h.link().health(true)),
            board: Some(board),
        },
    })
}

fn log_recording(path: &Path, stats: &RecorderStats) {
    let dropped = stats.dropped.total();
    if dropped > 0 {
        warn!(path = %path.display(), written = stats.written.total(), dropped, "recording incomplete");
    } else {
        info!(path = %path.display(), written = stats.written.total(), "recording written");
    }
}

// ---------------------------------------------------------------------------------------------
// Multi-process

/// Flags between the supervisor and the recorder thread.
#[derive(Default)]
struct Flags {
    /// The behavior reported `Done`.
    done: AtomicBool,
    /// The run is over: the recorder stops reading the bus.
    quit: AtomicBool,
}

/// The recorder thread: every topic of `prefix` into `path` until `flags.quit`, then the truth
/// log's events.
fn record(
    prefix: &str,
    path: &Path,
    truth_log: &Path,
    flags: &Flags,
) -> anyhow::Result<RecorderStats> {
    let rec = Recorder::create(path, RecorderConfig::with_overflow(Overflow::Drop))?;
    let bus = Bus::named(prefix, "sim-recorder", Wake::Spin)?;
    let buffer = qos::MAX_SUBSCRIBER_BUFFER;
    let states = bus.subscriber_with_buffer::<State>(Topic::State, buffer)?;
    let commands = bus.subscriber_with_buffer::<Command>(Topic::Command, buffer)?;
    let residuals = bus.subscriber_with_buffer::<Residuals>(Topic::Residuals, buffer)?;
    let statuses = bus.subscriber_with_buffer::<BehaviorStatus>(Topic::Behavior, buffer)?;
    let links = bus.subscriber_with_buffer::<LinkHealth>(Topic::Link, buffer)?;
    let mut board_ns = 0u64;
    let mut detections = 0u64;
    while !flags.quit.load(Ordering::Relaxed) {
        states.drain(|s| {
            board_ns = s.board_time_us * 1000;
            rec.state(board_ns, &s);
        })?;
        commands.drain(|c| {
            rec.command(board_ns, &c);
        })?;
        residuals.drain(|r| {
            rec.residuals(board_ns, &r);
            if r.detections_total > detections {
                detections = r.detections_total;
                rec.detection((r.detection.t_s * 1e9) as u64, &r.detection);
            }
        })?;
        statuses.drain(|b| {
            rec.behavior(board_ns, &b);
            if b.mode() == Some(Mode::Done) {
                flags.done.store(true, Ordering::Relaxed);
            }
        })?;
        links.drain(|l| {
            rec.link(board_ns, &l);
        })?;
        // The subscribers queue 16 samples: 16 ms at 1 kHz.
        std::thread::sleep(Duration::from_millis(2));
    }
    // The board has stopped: its truth log is complete (`proprio run` has none).
    if truth_log.exists() {
        for e in read_truth_log(truth_log)? {
            rec.truth((e.time_s * 1e9) as u64, &e);
        }
    }
    Ok(rec.finish()?)
}

/// The board's truth log (`--truth-log`): one [`TruthEvent`] a line, as the board writes them.
/// A line that is not one is an error naming the file and the line.
fn read_truth_log(path: &Path) -> anyhow::Result<Vec<TruthEvent>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the truth log {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line).with_context(|| {
                format!("the truth log {} line {}: not a truth event", path.display(), i + 1)
            })
        })
        .collect()
}

/// The children of a multi-process run, in the order they start: the observer and the behavior
/// first, each once it reports it is ready (building the observer's references takes a while),
/// then the simulated board (unless `proprio run` names the real board's port), then the
/// gateway on the board's pseudo-terminal — so that the board's motors are unpowered only as
/// long as the gateway takes to link up: the board's clock runs from its start. Each is
/// `proprio <command> --robot R … --report DIR/<name>.json` under the run's prefix.
fn children(args: &SimArgs, plan: &Plan, prefix: &str) -> Vec<ChildSpec> {
    let s = &args.services;
    let report = |name: &str| Arg::from(plan.out.join(format!("{name}.json")));
    let child = |name: &'static str, command: &str, extra: Vec<Arg>| {
        let mut argv: Vec<Arg> = vec![command.into(), "--robot".into(), (&s.robot).into()];
        argv.extend(extra);
        argv.extend(["--report".into(), report(name)]);
        ChildSpec {
            realtime: (!s.no_realtime).then(|| crate::realtime::priority_of(name)),
            output: Output::Prefixed { hide_report_dump: false },
            ..ChildSpec::new(name, argv)
        }
    };
    let mut kids = vec![
        ChildSpec {
            ready: Readiness::Ready(Duration::from_secs(60)),
            ..child(
                "observer",
                "observer",
                vec![
                    "--prefix".into(),
                    prefix.into(),
                    "--config".into(),
                    (&s.observer_config).into(),
                    "--gait".into(),
                    (&s.gait).into(),
                ],
            )
        },
        ChildSpec {
            ready: Readiness::Ready(Duration::from_secs(60)),
            ..child("behavior", "behavior", {
                let mut v: Vec<Arg> =
                    vec!["--prefix".into(), prefix.into(), "--gait".into(), (&s.gait).into()];
                if plan.port.is_none() {
                    // The scenario's [task]; on a real robot, the climb.
                    v.extend(["--scenario".into(), (&args.scenario).into()]);
                }
                v
            })
        },
    ];
    let port = match &plan.port {
        Some(port) => Arg::from(port),
        None => {
            let mut board: Vec<Arg> = vec![
                "--scenario".into(),
                (&args.scenario).into(),
                "--seed".into(),
                plan.seed.to_string().into(),
                "--seconds".into(),
                plan.duration_s.to_string().into(),
                "--truth-log".into(),
                plan.out.join("truth.jsonl").into(),
            ];
            if !args.no_host_pacing {
                board.extend(["--pace-prefix".into(), prefix.into()]);
            }
            kids.push(ChildSpec {
                ready: Readiness::Pty(Duration::from_secs(15)),
                // Its JSON report dump at exit is in board.json.
                output: Output::Prefixed { hide_report_dump: true },
                exit_ends_run: true,
                stop_first: true,
                ..child("board", "fakeboard", board)
            });
            Arg::BoardPty
        }
    };
    kids.push(child(
        "gateway",
        "gateway",
        vec![
            "--port".into(),
            port,
            "--prefix".into(),
            prefix.into(),
            "--config".into(),
            (&s.gateway_config).into(),
        ],
    ));
    kids
}

fn run_processes(args: &SimArgs, plan: &Plan, stop: &AtomicBool) -> anyhow::Result<Summary> {
    let prefix = match &args.services.prefix {
        Some(p) => p.clone(),
        None => {
            let nanos =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.subsec_nanos();
            format!("proprio-sim-{}-{nanos}", std::process::id())
        }
    };
    proprio_bus::validate_prefix(&prefix)?;
    let out = &plan.out;
    let report = |name: &str| out.join(format!("{name}.json"));
    let truth_log = out.join("truth.jsonl");
    let flags = Arc::new(Flags::default());

    // On an early error the children started are stopped.
    let mut kids = start_all(&children(args, plan, &prefix), |pty| {
        info!(%pty, %prefix, "simulated board up");
    })?;

    let recorder = {
        let (prefix, flags) = (prefix.clone(), Arc::clone(&flags));
        let (path, log) = (out.join("recording.mcap"), truth_log.clone());
        std::thread::Builder::new()
            .name("proprio-sim-recorder".into())
            .spawn(move || {
                let r = record(&prefix, &path, &log, &flags);
                // A failed recorder must not leave the supervisor waiting for `done`.
                flags.quit.store(true, Ordering::Relaxed);
                r
            })
            .context("cannot start the recorder thread")?
    };

    let deadline = plan
        .port
        .is_some()
        .then(|| {
            std::time::Instant::now().checked_add(Duration::from_secs_f64(plan.duration_s.min(1e9)))
        })
        .flatten();
    let supervised = supervise(&mut kids, stop, &flags, deadline);
    // The board first, so that simulated time stops with the run.
    let stopped = stop_all(&mut kids);
    let failure = supervised.as_ref().err().map(|e| anyhow!("{e:#}")).or(stopped);
    flags.quit.store(true, Ordering::Relaxed);
    let recorded = recorder.join().map_err(|_| anyhow!("the recorder thread panicked"))?;
    if let Some(e) = failure {
        return Err(e);
    }
    let ended_by = supervised?;
    match recorded {
        Ok(stats) => log_recording(&out.join("recording.mcap"), &stats),
        Err(e) => warn!("no recording: {e:#}"),
    }
    summarise_processes(args, plan, ended_by, &report, &truth_log)
}

/// Whether `statuses` say the robot fell.
fn fell(statuses: &[ChildStatus]) -> bool {
    statuses.iter().any(|s| matches!(s, ChildStatus::Fell { .. }))
}

/// Reaps the children until the run ends; why it ended, or the failure naming the child. It
/// decides from exits, the children's statuses ([`ChildStatus::Fell`]), the behavior's mode on
/// the bus (`flags.done`), the deadline and the signal flag — never from their output.
fn supervise(
    kids: &mut [Service],
    stop: &AtomicBool,
    flags: &Flags,
    deadline: Option<std::time::Instant>,
) -> anyhow::Result<EndedBy> {
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(EndedBy::Interrupted);
        }
        if deadline.is_some_and(|d| std::time::Instant::now() >= d) {
            return Ok(EndedBy::Duration);
        }
        let mut fallen = false;
        for kid in kids.iter_mut() {
            fallen |= fell(&kid.statuses()?);
            if let Some(status) = kid.exited()? {
                // Everything it said, its statuses included, is in once this returns.
                kid.drain();
                if kid.spec.exit_ends_run && status.success() {
                    fallen |= fell(&kid.statuses()?);
                    return Ok(if fallen { EndedBy::Fell } else { EndedBy::Duration });
                }
                bail!("the {} exited unexpectedly ({status})", kid.name());
            }
        }
        if fallen {
            return Ok(EndedBy::Fell);
        }
        if flags.done.load(Ordering::Relaxed) {
            return Ok(EndedBy::Done);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn summarise_processes(
    args: &SimArgs,
    plan: &Plan,
    ended_by: EndedBy,
    report: &dyn Fn(&str) -> PathBuf,
    truth_log: &Path,
) -> anyhow::Result<Summary> {
    // `proprio run` has no simulated board: no board report, no world, no truth.
    let board: Option<proprio_fakeboard::Report> = match plan.port {
        Some(_) => None,
        None => Some(read_report(&report("board"), "board")?),
    };
    let gateway: GatewayReport = read_report(&report("gateway"), "gateway")?;
    let observer: ObserverReport = read_report(&report("observer"), "observer")?;
    let behavior: BehaviorReport = read_report(&report("behavior"), "behavior")?;
    let world = board.as_ref().and_then(|b| b.world.as_ref());
    let truth = match board {
        Some(_) => read_truth_log(truth_log)?.iter().filter_map(ContactRecord::of).collect(),
        None => Vec::new(),
    };
    // The board's own lateness (its clock slips when this machine stalls it) beside its counters.
    let board_summary = board.as_ref().map(|b| BoardSummary {
        counters: b.board,
        max_late_us: Some(b.link.max_late_us),
        clock_slips: Some(b.link.clock_slips),
    });
    let late_ticks = board.as_ref().map_or(0, |b| b.board.late_ticks);
    let missed = late_ticks + gateway.commands_zeroed_by_timeout;
    Ok(Summary {
        scenario: args.scenario.display().to_string(),
        runner: Runner::MultiProcess,
        seed: plan.seed,
        // Without a simulated board (`proprio run`): the behavior's cycles, one per board ms.
        sim_time_s: board.as_ref().map_or(behavior.cycles as f64 * 1e-3, |b| b.board_time_s),
        ended_by,
        outcome: outcome(
            &plan.scenario,
            world.map_or(0, |w| w.stairs_climbed),
            world.and_then(|w| w.fell),
            behavior.mode,
        ),
        detections: observer.detections.iter().map(DetectionRecord::from).collect(),
        truth,
        mode_changes: behavior.mode_changes,
        loop_stats: LoopStats {
            cycles: behavior.cycles,
            missed_deadlines: missed,
            frame_in_to_out_us: gateway.frame_in_to_out_us,
            host_stalls: None,
        },
        link: LinkSummary { gateway: GatewayCounters::from(&gateway), board: board_summary },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps_are_civil_dates() {
        let t = |s: u64| utc_stamp(std::time::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(t(0), "1970-01-01T00-00-00Z");
        // 2024-02-29 12:34:56 UTC (a leap day).
        assert_eq!(t(1_709_210_096), "2024-02-29T12-34-56Z");
        assert_eq!(t(951_782_400), "2000-02-29T00-00-00Z");
    }

    #[test]
    fn a_renamed_or_missing_report_field_is_an_error_naming_the_file() {
        use proprio_bus::LinkHealth;
        let dir = std::env::temp_dir().join(format!("proprio-report-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("gateway.json");
        let good =
            GatewayReport::new(&LinkHealth { frames_ok: 7, ..LinkHealth::default() }, 0, 0, 0);
        let text = serde_json::to_string_pretty(&good).unwrap();
        std::fs::write(&path, &text).unwrap();
        let back: GatewayReport = read_report(&path, "gateway").unwrap();
        assert_eq!(back, good);
        for (bad, field) in [
            (text.replace("\"commands_zeroed_by_timeout\"", "\"zeroed\""), "zeroed"),
            (text.replace("\"frames_ok\": 7,", ""), "frames_ok"),
        ] {
            std::fs::write(&path, bad).unwrap();
            let e = format!("{:#}", read_report::<GatewayReport>(&path, "gateway").unwrap_err());
            assert!(
                e.contains("the gateway's report") && e.contains(&path.display().to_string()),
                "{e}"
            );
            assert!(e.contains(field), "{e}");
        }
        std::fs::remove_file(&path).unwrap();
        let e = format!("{:#}", read_report::<GatewayReport>(&path, "gateway").unwrap_err());
        assert!(e.contains("the gateway wrote no report") && e.contains("gateway.json"), "{e}");
        // A truth log line that is not an event is named by its line.
        let log = dir.join("truth.jsonl");
        std::fs::write(
            &log,
            "{\"time_s\":1.0,\"event\":{\"StairsClimbed\":{\"tread\":1}}}\n{\"time_s\":2.0}\n",
        )
        .unwrap();
        let e = format!("{:#}", read_truth_log(&log).unwrap_err());
        assert!(e.contains("truth.jsonl line 2"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
