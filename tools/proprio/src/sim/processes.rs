//! The multi-process run (`proprio sim`, `proprio run`): start the children in order
//! ([`super::children`]), the recorder thread beside them, supervise until the run ends, stop
//! them, and summarise from their reports — each read with the type its service wrote — and
//! the truth log. Supervision decides from exits, the children's typed statuses, the bus and
//! the signal flag, never from their output. A run a child's death ended is summarised too
//! (`ended_by: "failed"`), from the reports there are and the recording.

use super::children::children;
use super::plan::{outcome, Plan};
use super::policy::{remove_dead_nodes_of, Policy};
use super::record::{log_recording, read_truth_log, record, Flags};
use super::SimArgs;
use crate::summary::{
    BoardSummary, ContactRecord, DetectionRecord, EndedBy, Failure, GatewayCounters, LinkSummary,
    LoopStats, Restart, Runner, Summary, TerrainStep,
};
use crate::supervise::{read_report, start_all, stop_each, Readiness, Service};
use anyhow::{anyhow, bail, Context};
use proprio_behavior::BehaviorReport;
use proprio_bus::{ChildStatus, Mode};
use proprio_gateway::GatewayReport;
use proprio_observer::ObserverReport;
use proprio_recording::Recording;
use proprio_sim::{Event, Fall, TruthEvent};
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tracing::{info, warn};

/// How supervision ended: the run's own end, or a child that exited when it should not have.
#[derive(Debug, Clone, Copy)]
enum Ended {
    Run(EndedBy),
    Died { child: &'static str, status: ExitStatus },
}

/// Refuses a prefix that live processes' bus nodes use (another run, a service started by
/// hand), naming it and them: two runs on one prefix would read each other's topics.
fn refuse_prefix_in_use(prefix: &str) -> anyhow::Result<()> {
    let live = proprio_bus::nodes_under(prefix)?;
    if live.is_empty() {
        return Ok(());
    }
    let who: Vec<String> = live
        .iter()
        .map(|n| match n.name.as_str() {
            "" => format!("pid {}", n.pid),
            name => format!("{name} (pid {})", n.pid),
        })
        .collect();
    bail!(
        "the bus prefix {prefix} is in use by {}: another run? Choose another --prefix (or none \
         for a unique one)",
        who.join(", ")
    )
}

/// Runs the plan as processes; its summary.
pub(super) fn run_processes(
    args: &SimArgs,
    plan: &Plan,
    stop: &AtomicBool,
) -> anyhow::Result<Summary> {
    let prefix = match &args.services.prefix {
        Some(p) => p.clone(),
        None => {
            let nanos =
                std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)?.subsec_nanos();
            format!("proprio-sim-{}-{nanos}", std::process::id())
        }
    };
    proprio_bus::validate_prefix(&prefix)?;
    refuse_prefix_in_use(&prefix)?;
    let out = &plan.out;
    let report = |name: &str| out.join(format!("{name}.json"));
    let truth_log = out.join("truth.jsonl");
    let flags = Arc::new(Flags::default());

    // On an early error the children started are stopped.
    let mut board_pty: Option<String> = None;
    let mut kids = start_all(&children(args, plan, &prefix), stop, |pty| {
        info!(%pty, %prefix, "simulated board up");
        board_pty = Some(pty.to_owned());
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
        .then(|| Instant::now().checked_add(Duration::from_secs_f64(plan.duration_s.min(1e9))))
        .flatten();
    let link = plan.port.as_deref().map(|port| LinkWait {
        port,
        timeout: plan.link_timeout,
        fail: plan.duration_s.is_finite(),
    });
    for kid in &kids {
        info!(name = kid.name(), policy = plan.policy.describe(kid.name()), "supervised");
    }
    let mut restarts = Restarts::new(&plan.policy, kids.len());
    let ctx = Watch { stop, flags: &flags, deadline, link, pty: board_pty.as_deref() };
    let supervised = supervise(&mut kids, &ctx, &mut restarts);
    // The board first, so that simulated time stops with the run.
    let stopped = stop_each(&mut kids);
    flags.quit.store(true, Ordering::Relaxed);
    let recorded = recorder.join().map_err(|_| anyhow!("the recorder thread panicked"));
    let mut ended = supervised.map_err(|e| anyhow!("{e:#}"))?;
    for (name, result) in stopped {
        // A child waiting for its restart died long before; its death is in `restarts`.
        if restarts.waiting(name) {
            continue;
        }
        match result {
            // A child that fails while stopping fails the run (the first one, unless one died
            // before).
            Ok(status) if !status.success() => {
                if let Ended::Run(_) = ended {
                    warn!(name, %status, "failed while stopping");
                    ended = Ended::Died { child: name, status };
                }
            }
            Ok(_) => {}
            Err(e) => return Err(e),
        }
    }
    match recorded? {
        Ok(stats) => log_recording(&out.join("recording.mcap"), &stats),
        Err(e) => warn!("no recording: {e:#}"),
    }
    summarise_processes(args, plan, ended, restarts.records, &report, &truth_log)
}

/// Whether `statuses` say the robot fell.
fn fell(statuses: &[ChildStatus]) -> bool {
    statuses.iter().any(|s| matches!(s, ChildStatus::Fell { .. }))
}

/// `proprio run`: the board's port, and how long the gateway has to link up with the board.
struct LinkWait<'a> {
    port: &'a Path,
    timeout: Duration,
    /// The run has an end (`--seconds`): no board within the timeout fails it. Without one it
    /// warns every timeout and goes on.
    fail: bool,
}

/// What supervision decides from, besides the children.
struct Watch<'a> {
    stop: &'a AtomicBool,
    flags: &'a Flags,
    deadline: Option<Instant>,
    link: Option<LinkWait<'a>>,
    /// The simulated board's pseudo-terminal, for a restarted child's arguments.
    pty: Option<&'a str>,
}

/// The supervision policy at work: each child's restarts so far, the restart it waits for,
/// and the record of every death it answered.
struct Restarts<'a> {
    policy: &'a Policy,
    /// Per child, in start order: restarts done.
    done: Vec<u32>,
    /// Per child: when it is due to start again (it is dead meanwhile), and its record.
    due: Vec<Option<(Instant, usize)>>,
    /// Per child: restarted, and not yet reported ready.
    starting: Vec<Option<Instant>>,
    records: Vec<Restart>,
}

impl<'a> Restarts<'a> {
    fn new(policy: &'a Policy, children: usize) -> Self {
        Self {
            policy,
            done: vec![0; children],
            due: vec![None; children],
            starting: vec![None; children],
            records: Vec::new(),
        }
    }

    /// Whether the child named `name` is dead, waiting for its restart.
    fn waiting(&self, name: &str) -> bool {
        self.due.iter().filter_map(|d| d.map(|(_, r)| r)).any(|r| self.records[r].child == name)
    }
}

/// Reaps the children until the run ends; why it ended, or the failure naming the child. It
/// decides from exits, the children's statuses ([`ChildStatus::Fell`], the gateway's
/// [`ChildStatus::Linked`]), the behavior's mode on the bus (`flags.done`), the deadline and
/// the signal flag — never from their output. A child the policy restarts is, on its death,
/// reclaimed from the bus and started again after its backoff, while the others run on.
fn supervise(kids: &mut [Service], ctx: &Watch, restarts: &mut Restarts) -> anyhow::Result<Ended> {
    let started = Instant::now();
    let mut linked = false;
    let mut warnings = 0u32;
    let no_board = |w: &LinkWait| {
        format!(
            "no board on {} after {:.0} s: the gateway never exchanged a hello with one (is it \
             the board's serial port, and is the board on?)",
            w.port.display(),
            started.elapsed().as_secs_f64()
        )
    };
    loop {
        if ctx.stop.load(Ordering::Relaxed) {
            return Ok(Ended::Run(EndedBy::Interrupted));
        }
        if ctx.deadline.is_some_and(|d| Instant::now() >= d) {
            if let Some(w) = ctx.link.as_ref().filter(|_| !linked) {
                bail!("{}", no_board(w));
            }
            return Ok(Ended::Run(EndedBy::Duration));
        }
        let mut fallen = false;
        for (i, kid) in kids.iter_mut().enumerate() {
            if let Some((due, record)) = restarts.due[i] {
                if Instant::now() < due {
                    continue;
                }
                let spec = kid.spec.clone();
                *kid = Service::start(&spec, ctx.pty)
                    .with_context(|| format!("cannot restart the {}", spec.name))?;
                restarts.records[record].restarted = true;
                restarts.due[i] = None;
                restarts.starting[i] = Some(Instant::now());
            }
            let statuses = kid.statuses()?;
            fallen |= fell(&statuses);
            if !linked && statuses.contains(&ChildStatus::Linked) {
                linked = true;
                if warnings > 0 {
                    info!("the gateway linked with the board at last");
                }
            }
            if let Some(since) = restarts.starting[i] {
                if statuses.contains(&ChildStatus::Ready) {
                    info!(name = kid.name(), pid = kid.pid(), "restarted and ready");
                    restarts.starting[i] = None;
                } else if let Readiness::Ready(t) = kid.spec.ready {
                    if since.elapsed() > t {
                        bail!(
                            "the {} restarted did not report that it is ready within {t:?}",
                            kid.name()
                        );
                    }
                }
            }
            if let Some(status) = kid.exited()? {
                // Everything it said, its statuses included, is in once this returns.
                kid.drain();
                if kid.spec.exit_ends_run && status.success() {
                    fallen |= fell(&kid.statuses()?);
                    return Ok(Ended::Run(if fallen { EndedBy::Fell } else { EndedBy::Duration }));
                }
                // A Ctrl-C at the terminal reaches the children too: one may be gone before
                // this loop saw the flag.
                if ctx.stop.load(Ordering::Relaxed) {
                    return Ok(Ended::Run(EndedBy::Interrupted));
                }
                let name = kid.name();
                let policy = restarts.policy;
                if policy.restarts(name) && restarts.done[i] < policy.restart_max {
                    let backoff = policy.backoff_after(restarts.done[i]);
                    // Before it starts again: its ports' slots in every service are freed, and
                    // a new node of the same name finds no dead one.
                    let removed = remove_dead_nodes_of(kid.pid()).unwrap_or_else(|e| {
                        warn!(name, "{e:#}");
                        0
                    });
                    let board_us = ctx.flags.board_time_us.load(Ordering::Relaxed);
                    let failure = Failure::new(name, status);
                    warn!(
                        name,
                        %status,
                        stale_nodes_removed = removed,
                        "exited unexpectedly; restarting it in {} ms ({} of {})",
                        backoff.as_millis(),
                        restarts.done[i] + 1,
                        policy.restart_max
                    );
                    restarts.records.push(Restart {
                        child: name.to_owned(),
                        time_s: started.elapsed().as_secs_f64(),
                        board_time_s: (board_us > 0).then_some(board_us as f64 * 1e-6),
                        status: failure.status,
                        exit_code: failure.exit_code,
                        signal: failure.signal,
                        backoff_ms: backoff.as_millis() as u64,
                        stale_nodes_removed: removed,
                        restarted: false,
                    });
                    restarts.done[i] += 1;
                    restarts.starting[i] = None;
                    restarts.due[i] = Some((Instant::now() + backoff, restarts.records.len() - 1));
                    continue;
                }
                if policy.restarts(name) {
                    warn!(name, %status, "exited unexpectedly, past its {} restarts", policy.restart_max);
                } else {
                    warn!(name, %status, "exited unexpectedly");
                }
                return Ok(Ended::Died { child: name, status });
            }
        }
        if fallen {
            return Ok(Ended::Run(EndedBy::Fell));
        }
        if ctx.flags.done.load(Ordering::Relaxed) {
            return Ok(Ended::Run(EndedBy::Done));
        }
        if ctx.flags.refused.load(Ordering::Relaxed) {
            return Ok(Ended::Run(EndedBy::Refused));
        }
        if let Some(w) = ctx.link.as_ref().filter(|_| !linked) {
            if started.elapsed() >= w.timeout * (warnings + 1) {
                if w.fail {
                    bail!("{}", no_board(w));
                }
                warn!("{}; still trying", no_board(w));
                warnings += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The report `who` wrote to `path`. With `lenient` (a run a child's death ended) a report
/// that is missing or does not read is a warning, and `who` joins `missing`; otherwise an
/// error.
fn report_of<T: serde::de::DeserializeOwned>(
    path: &Path,
    who: &str,
    lenient: bool,
    missing: &mut Vec<String>,
) -> anyhow::Result<Option<T>> {
    match read_report(path, who) {
        Ok(r) => Ok(Some(r)),
        Err(e) if lenient => {
            warn!("{e:#}; the summary takes what it can from the recording");
            missing.push(who.to_owned());
            Ok(None)
        }
        Err(e) => Err(e),
    }
}

fn summarise_processes(
    args: &SimArgs,
    plan: &Plan,
    ended: Ended,
    restarts: Vec<Restart>,
    report: &dyn Fn(&str) -> PathBuf,
    truth_log: &Path,
) -> anyhow::Result<Summary> {
    let (ended_by, mut failure) = match ended {
        Ended::Run(by) => (by, None),
        Ended::Died { child, status } => (EndedBy::Failed, Some(Failure::new(child, status))),
    };
    let lenient = failure.is_some();
    let mut missing = Vec::new();
    // `proprio run` has no simulated board: no board report, no world, no truth.
    let board: Option<proprio_fakeboard::Report> = match plan.port {
        Some(_) => None,
        None => report_of(&report("board"), "board", lenient, &mut missing)?,
    };
    let gateway: Option<GatewayReport> =
        report_of(&report("gateway"), "gateway", lenient, &mut missing)?;
    let observer: Option<ObserverReport> =
        report_of(&report("observer"), "observer", lenient, &mut missing)?;
    let behavior: Option<BehaviorReport> =
        report_of(&report("behavior"), "behavior", lenient, &mut missing)?;
    // A restarted child's report is its last process's: what it counts over the whole run
    // comes from the recording.
    let restarted = |child: &str| restarts.iter().any(|r| r.child == child);
    // What a missing report held, from the recording (complete: the recorder ran to the end).
    let recording = if missing.is_empty() && restarts.is_empty() {
        Recording::default()
    } else {
        Recording::open(plan.out.join("recording.mcap")).unwrap_or_else(|e| {
            warn!("{e}");
            Recording::default()
        })
    };
    let events: Vec<TruthEvent> = match (&plan.port, truth_log.exists()) {
        (None, true) => match read_truth_log(truth_log) {
            Ok(events) => events,
            Err(e) if lenient => {
                warn!("{e:#}");
                Vec::new()
            }
            Err(e) => return Err(e),
        },
        (None, false) if !lenient => {
            bail!("the board wrote no truth log ({})", truth_log.display())
        }
        _ => Vec::new(),
    };
    let truth = events.iter().filter_map(ContactRecord::of).collect();
    let world = board.as_ref().and_then(|b| b.world.as_ref());
    let (stairs_climbed, fall) = match world {
        Some(w) => (w.stairs_climbed, w.fell),
        // Without the board's report: from its truth log, as it happened.
        None => (
            events
                .iter()
                .filter_map(|e| match e.event {
                    Event::StairsClimbed { tread } => Some(tread),
                    _ => None,
                })
                .max()
                .unwrap_or(0),
            events.iter().find_map(|e| match e.event {
                Event::Fell { reason } => Some(Fall { time_s: e.time_s, reason }),
                _ => None,
            }),
        ),
    };
    // The board's own lateness (its clock slips when this machine stalls it) beside its counters.
    let board_summary = board.as_ref().map(|b| BoardSummary {
        counters: b.board,
        max_late_us: Some(b.link.max_late_us),
        clock_slips: Some(b.link.clock_slips),
    });
    let late_ticks = board.as_ref().map_or(0, |b| b.board.late_ticks);
    let last_link = recording.link.last().map(|(_, l)| *l).unwrap_or_default();
    let (gateway_counters, frame_in_to_out_us) = match &gateway {
        Some(g) => (GatewayCounters::from(g), g.frame_in_to_out_us),
        None => (GatewayCounters::from(&last_link), last_link.frame_in_to_out_us),
    };
    let missed = late_ticks + gateway_counters.commands_zeroed_by_timeout;
    // Without the behavior's report: its commands and its last status on the bus; its mode
    // changes (with their reasons) are in its report only.
    let (cycles, mode, mode_changes, terrain) = match behavior {
        // Its mode changes and terrain estimate are its last process's (docs/outputs.md).
        Some(b) if restarted("behavior") => {
            (recording.commands.len() as u64, b.mode, b.mode_changes, b.terrain)
        }
        Some(b) => (b.cycles, b.mode, b.mode_changes, b.terrain),
        None => (
            recording.commands.len() as u64,
            recording.behavior.last().and_then(|(_, s)| s.mode()).unwrap_or(Mode::Stand),
            Vec::new(),
            Vec::new(),
        ),
    };
    let detections = match &observer {
        Some(o) if !restarted("observer") => {
            o.detections.iter().map(DetectionRecord::from).collect()
        }
        _ => recording.detections.iter().map(|(_, d)| DetectionRecord::from(d)).collect(),
    };
    let sim_time_s = match &board {
        Some(b) => b.board_time_s,
        // Without a simulated board (`proprio run`): the behavior's cycles, one per board ms.
        None if plan.port.is_some() => cycles as f64 * 1e-3,
        // Without its report: the newest state the recorder saw.
        None => recording.states.last().map_or(0.0, |(_, s)| s.board_time_us as f64 * 1e-6),
    };
    if let Some(f) = failure.as_mut() {
        f.missing_reports = missing;
    }
    Ok(Summary {
        scenario: args.scenario.display().to_string(),
        runner: Runner::MultiProcess,
        seed: plan.seed,
        sim_time_s,
        ended_by,
        outcome: outcome(&plan.scenario, stairs_climbed, fall, mode),
        detections,
        truth,
        mode_changes,
        terrain: TerrainStep::all(&terrain, &plan.scenario),
        loop_stats: LoopStats {
            cycles,
            missed_deadlines: missed,
            frame_in_to_out_us,
            host_stalls: None,
        },
        link: LinkSummary { gateway: gateway_counters, board: board_summary },
        failure,
        restarts,
    })
}
