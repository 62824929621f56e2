//! The multi-process run (`proprio sim`, `proprio run`): start the children in order
//! ([`super::children`]), the recorder thread beside them, supervise until the run ends, stop
//! them, and summarise from their reports — each read with the type its service wrote — and
//! the truth log. Supervision decides from exits, the children's typed statuses, the bus and
//! the signal flag, never from their output.

use super::children::children;
use super::plan::{outcome, Plan};
use super::record::{log_recording, read_truth_log, record, Flags};
use super::SimArgs;
use crate::summary::{
    BoardSummary, ContactRecord, DetectionRecord, EndedBy, GatewayCounters, LinkSummary, LoopStats,
    Runner, Summary, TerrainStep,
};
use crate::supervise::{read_report, start_all, stop_all, Service};
use anyhow::{anyhow, bail, Context};
use proprio_behavior::BehaviorReport;
use proprio_bus::ChildStatus;
use proprio_gateway::GatewayReport;
use proprio_observer::ObserverReport;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tracing::{info, warn};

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
        terrain: TerrainStep::all(&behavior.terrain, &plan.scenario),
        loop_stats: LoopStats {
            cycles: behavior.cycles,
            missed_deadlines: missed,
            frame_in_to_out_us: gateway.frame_in_to_out_us,
            host_stalls: None,
        },
        link: LinkSummary { gateway: GatewayCounters::from(&gateway), board: board_summary },
    })
}
