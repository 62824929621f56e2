//! (c) of `proprio bench loop`: the runtime's own loop — the simulated board on a
//! pseudo-terminal (`--loop-timing`), the gateway on it and `proprio hold --stamp-state` as
//! the command source, as processes under a unique prefix with the supervisor's machinery
//! (`crate::supervise`, as `proprio loopback` starts them). The board times each state frame
//! out → the command computed from it in (`proprio_fakeboard::looptime`) and stops by itself
//! once the cycles asked for were answered (`--loop-answers`), so that nothing after the run is
//! timed; then the others are stopped and the reports read.

use super::report::WakeMode;
use crate::realtime::priority_of;
use crate::supervise::{
    read_report, start_all, stop_all, Arg, ChildSpec, Output, Readiness, Service,
};
use anyhow::{bail, Context};
use proprio_bus::LatencyStats;
use proprio_fakeboard::Report as BoardReport;
use proprio_gateway::GatewayReport;
use proprio_rt::setup::ProcessRt;
use proprio_rt::RtArgs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How one loop row runs.
pub struct LoopPlan<'a> {
    pub prefix: &'a str,
    pub dir: &'a Path,
    pub robot: &'a PathBuf,
    pub gateway_config: &'a PathBuf,
    pub wake: WakeMode,
    /// The gateway's `--answer-wait-us` (0: it answers at once, pipelined).
    pub answer_wait_us: u64,
    pub cycles: u64,
    /// With `--realtime`: the board's and the command source's setup, and the gateway's.
    pub realtime: Option<(RtArgs, RtArgs)>,
}

/// What a loop row gave.
pub struct LoopMeasured {
    pub latency: LatencyStats,
    pub missing: u64,
    pub answers_waited_out: u64,
    /// Each process's name and what it got from the OS.
    pub processes: Vec<(&'static str, ProcessRt)>,
}

fn with_rt(mut args: Vec<Arg>, rt: Option<&RtArgs>) -> Vec<Arg> {
    if let Some(rt) = rt {
        args.extend(rt.to_args().into_iter().map(Arg::from));
    }
    args
}

pub fn measure(plan: &LoopPlan<'_>, stop: &AtomicBool) -> anyhow::Result<LoopMeasured> {
    let (board_report, gateway_report) =
        (plan.dir.join("board.json"), plan.dir.join("gateway.json"));
    let (board_rt, host_rt) = match &plan.realtime {
        Some((b, h)) => (Some(b), Some(h)),
        None => (None, None),
    };
    let priority = |name| plan.realtime.as_ref().map(|_| priority_of(name));
    let wake = plan.wake.name();
    let board = ChildSpec {
        ready: Readiness::Pty(Duration::from_secs(10)),
        // Its report is read from the file: the pretty dump on stderr is left out.
        output: Output::Prefixed { hide_report_dump: true },
        realtime: priority("board"),
        stop_first: true,
        ..ChildSpec::new(
            "simulated board",
            with_rt(
                vec![
                    "fakeboard".into(),
                    "--robot".into(),
                    plan.robot.into(),
                    "--loop-timing".into(),
                    "--loop-answers".into(),
                    plan.cycles.to_string().into(),
                    "--report".into(),
                    (&board_report).into(),
                ],
                board_rt,
            ),
        )
    };
    let gateway = ChildSpec {
        realtime: priority("gateway"),
        ..ChildSpec::new(
            "gateway",
            with_rt(
                vec![
                    "gateway".into(),
                    "--port".into(),
                    Arg::BoardPty,
                    "--prefix".into(),
                    plan.prefix.into(),
                    "--config".into(),
                    plan.gateway_config.into(),
                    "--robot".into(),
                    plan.robot.into(),
                    "--wake".into(),
                    wake.into(),
                    "--answer-wait-us".into(),
                    plan.answer_wait_us.to_string().into(),
                    "--report".into(),
                    (&gateway_report).into(),
                ],
                host_rt,
            ),
        )
    };
    // The command source shares the board's CPU: a busy-polling source on the gateway's would
    // wait behind the gateway's own busy wait for its command (both SCHED_FIFO).
    let source = ChildSpec {
        realtime: priority("hold"),
        ..ChildSpec::new(
            "command source",
            with_rt(
                vec![
                    "hold".into(),
                    "--prefix".into(),
                    plan.prefix.into(),
                    "--robot".into(),
                    plan.robot.into(),
                    "--wake".into(),
                    wake.into(),
                    "--stamp-state".into(),
                ],
                board_rt,
            ),
        )
    };
    let mut kids = start_all(&[board, gateway, source], stop, |_| {})?;
    let processes = wait_for_board(&mut kids, plan.cycles, stop)?;
    if let Some(e) = stop_all(&mut kids) {
        return Err(e);
    }
    let board: BoardReport = read_report(&board_report, "simulated board")?;
    let gateway: GatewayReport = read_report(&gateway_report, "gateway")?;
    let timing = board
        .loop_timing
        .context("the simulated board's report has no loop_timing (was --loop-timing given?)")?;
    Ok(LoopMeasured {
        latency: timing.latency_us,
        missing: timing.missing,
        answers_waited_out: gateway.answers_waited_out,
        processes,
    })
}

/// Waits until the board has exited by itself (`--loop-answers` reached) while the others run;
/// fails on its failure, another child's exit, `stop`, and after three times the run's length
/// plus a minute. What each child got from the OS, read half a second into the run (once each
/// has set itself up).
fn wait_for_board(
    kids: &mut [Service],
    answers: u64,
    stop: &AtomicBool,
) -> anyhow::Result<Vec<(&'static str, ProcessRt)>> {
    let start = Instant::now();
    let end = start + Duration::from_millis(3 * answers) + Duration::from_secs(60);
    let mut got = Vec::new();
    let [board, others @ ..] = kids else { bail!("no board") };
    loop {
        if got.is_empty() && start.elapsed() >= Duration::from_millis(500) {
            got = std::iter::once(&*board)
                .chain(others.iter())
                .map(|k| (k.name(), proprio_rt::setup::inspect(k.pid())))
                .collect();
        }
        if stop.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        if let Some(status) = board.exited()? {
            if !status.success() {
                bail!("the {} failed ({status})", board.name());
            }
            if got.is_empty() {
                bail!("the {} stopped within half a second", board.name());
            }
            return Ok(got);
        }
        for k in others.iter_mut() {
            k.ensure_running()?;
        }
        if Instant::now() > end {
            bail!("the loop did not answer {answers} states in time; giving up");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
