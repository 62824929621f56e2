//! The in-process run (`--in-process`): the lockstep [`Harness`] running a [`Runtime`] —
//! board, gateway core, behavior and observer in one thread on the simulated clock, behind the
//! simulated host stalls — recorded without loss and summarised straight from the typed
//! values (no JSON in between).

use super::plan::{outcome, Plan};
use super::record::log_recording;
use super::SimArgs;
use crate::summary::{
    BoardSummary, ContactRecord, DetectionRecord, EndedBy, GatewayCounters, HostStallStats,
    LinkSummary, LoopStats, ModeChangeRecord, Runner, Summary, TerrainStep,
};
use anyhow::Context;
use proprio_behavior::app::{task_of, trace_change};
use proprio_bus::{Command, DetectionKind, LinkHealth, Mode, State};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_gateway::config::GatewayConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Answering, Controller, Harness, HostStalls, Runtime, Stalling};
use proprio_observer::ObserverConfig;
use proprio_recording::{Overflow, Recorder, RecorderConfig};
use proprio_rt::Histogram;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use tracing::info;

/// Compute per cycle beyond which an in-process cycle counts as a missed deadline.
const DEADLINE_NS: u64 = 1_000_000;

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

    fn link_health(&mut self, health: &LinkHealth) {
        self.inner.link_health(health);
    }
}

/// Runs the plan in process; its summary.
pub(super) fn run_in_process(
    args: &SimArgs,
    plan: &Plan,
    stop: &AtomicBool,
) -> anyhow::Result<Summary> {
    let robot: RobotConfig = proprio_config::load(&args.services.robot)?;
    let gait: GaitConfig = proprio_config::load(&args.services.gait)?;
    let observer: ObserverConfig = proprio_config::load(&args.services.observer_config)?;
    let gw: GatewayConfig = proprio_config::load(&args.services.gateway_config)?;
    let limits = Limits::from_config(&gw, &robot);
    let runtime = Runtime::new(&robot, &observer, &gait, task_of(&plan.scenario.scenario_task()))
        .context("cannot build the runtime")?;
    let stalls = HostStalls { rate: args.host_stall_rate, max_ms: args.host_stall_max_ms };
    let timed = Timed { inner: runtime, compute: Histogram::new(), cycles: 0, missed: 0 };
    let controller = Stalling::new(timed, stalls, plan.seed);
    let mut h = Harness::new(&robot, &plan.scenario, Some(plan.seed), limits, controller)
        .context("cannot build the lockstep harness")?
        .answering(Answering::for_wait_us(gw.bus.answer_wait_us));
    let rec = Recorder::create(
        plan.out.join("recording.mcap"),
        RecorderConfig::with_overflow(Overflow::Block),
    )?;

    let ticks = (plan.duration_s * 1000.0).round() as u64;
    let (mut seen_detections, mut seen_changes) = (0, 0);
    let mut ended_by = EndedBy::Duration;
    let mut last_board_ns = 0;
    let mut terrain_seq = 0;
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
            if rt.terrain().seq > terrain_seq {
                terrain_seq = rt.terrain().seq;
                rec.terrain(rt.terrain().board_time_us * 1000, rt.terrain());
            }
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
        match rt.behavior().mode() {
            Mode::Done => ended_by = EndedBy::Done,
            Mode::Refused => ended_by = EndedBy::Refused,
            _ => continue,
        }
        break;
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
        terrain: TerrainStep::all(&rt.behavior().terrain().estimates(), &plan.scenario),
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
        failure: None,
        restarts: Vec::new(),
    })
}
