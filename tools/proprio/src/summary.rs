//! `summary.json`: what a `proprio sim` run did and what the truth was, one [`Summary`] for
//! both the multi-process and the in-process run, and the short human summary printed at the
//! end.
//!
//! Typed until the JSON edge: the runner, why the run ended, the final mode, detection kinds,
//! mode changes (the behavior's own [`ModeChangeRecord`]) and contact kinds are enums whose
//! serde names are the documented strings (docs/outputs.md); the multi-process run fills it
//! from the services' reports read with their own types, the in-process run from the typed
//! values themselves.
//!
//! Times (`t`) are simulated board time in seconds, except mode changes, which are behavior
//! time (seconds since the behavior's first state sample: in-process the first state arrives
//! in the board's first tick, so they agree to a millisecond; multi-process the board ran a
//! little while the services started).

use proprio_bus::{CommandLag, Detection, DetectionKind, LatencyStats, LinkHealth, Mode};
use proprio_fakeboard::BoardCounters;
use proprio_gateway::GatewayReport;
use proprio_observer::report::DetectionEntry;
use proprio_sim::{ContactKind, Event, Scenario, TruthEvent};
use proprio_terrain::StepEstimate;
use serde::{Deserialize, Serialize};

pub use proprio_behavior::ModeChangeRecord;

/// The whole of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scenario file the run used, as given.
    pub scenario: String,
    pub runner: Runner,
    /// Seed of the world's noise and faults (`--seed`, else the scenario's `[run] seed`).
    pub seed: u64,
    /// Simulated (board) time the run lasted, s.
    pub sim_time_s: f64,
    pub ended_by: EndedBy,
    pub outcome: Outcome,
    /// Every detection of the observer, in order: stairs, obstacles and touchdowns.
    pub detections: Vec<DetectionRecord>,
    /// The world's first contacts of each toe with each stair and obstacle, in order.
    pub truth: Vec<ContactRecord>,
    /// Every mode change of the behavior, in order.
    pub mode_changes: Vec<ModeChangeRecord>,
    /// The staircase as the legs felt it (the behavior's estimate, step by step) and, in
    /// simulation, the true step and the estimate's error.
    pub terrain: Vec<TerrainStep>,
    /// Timing of the control loop.
    #[serde(rename = "loop")]
    pub loop_stats: LoopStats,
    /// The gateway's and the board's link counters.
    pub link: LinkSummary,
    /// With `ended_by: "failed"`: the child that failed and how (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<Failure>,
    /// Every death of a child that the supervision policy answered with a restart, in order
    /// (empty in process, and under stop-all).
    #[serde(default)]
    pub restarts: Vec<Restart>,
}

/// A child's death that the supervision policy answered with a restart
/// (`tools/proprio/src/sim/policy.rs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Restart {
    /// `observer` or `behavior`.
    pub child: String,
    /// When it was found dead: wall time since supervision began, s.
    pub time_s: f64,
    /// The board's time in the newest state on the bus then, s; `null` before any state.
    pub board_time_s: Option<f64>,
    /// Its exit status in words (`signal: 9 (SIGKILL)`, `exit status: 1`).
    pub status: String,
    /// Its exit code, `null` if a signal ended it.
    pub exit_code: Option<i32>,
    /// The signal that ended it, `null` if it exited.
    pub signal: Option<i32>,
    /// How long the supervisor waited before starting it again, ms.
    pub backoff_ms: u64,
    /// The dead process's bus nodes whose stale resources the supervisor removed.
    pub stale_nodes_removed: u64,
    /// Started again; `false` when the run ended during the backoff.
    pub restarted: bool,
}

/// The child whose exit ended a run (`ended_by: "failed"`), and what the summary was made
/// from without its report.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Failure {
    /// `board`, `gateway`, `observer` or `behavior`.
    pub child: String,
    /// Its exit status in words (`signal: 9 (SIGKILL)`, `exit status: 1`).
    pub status: String,
    /// Its exit code, `null` if a signal ended it.
    pub exit_code: Option<i32>,
    /// The signal that ended it, `null` if it exited.
    pub signal: Option<i32>,
    /// The reports that were missing or did not read; what they hold was taken from the
    /// recording instead (see docs/outputs.md).
    pub missing_reports: Vec<String>,
}

impl Failure {
    /// The failure of `child`, exited with `status`.
    pub fn new(child: &str, status: std::process::ExitStatus) -> Self {
        use std::os::unix::process::ExitStatusExt;
        Self {
            child: child.to_owned(),
            status: status.to_string(),
            exit_code: status.code(),
            signal: status.signal(),
            missing_reports: Vec::new(),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the {} exited unexpectedly ({})", self.child, self.status)
    }
}

/// How the run ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Runner {
    /// Board on a pseudo-terminal (or the real board), gateway, observer and behavior as
    /// processes.
    #[serde(rename = "multi-process")]
    MultiProcess,
    /// The lockstep harness in one thread, deterministic.
    #[serde(rename = "in-process")]
    InProcess,
}

impl Runner {
    /// As `summary.json` writes it.
    pub const fn name(self) -> &'static str {
        match self {
            Runner::MultiProcess => "multi-process",
            Runner::InProcess => "in-process",
        }
    }
}

impl std::fmt::Display for Runner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Why the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndedBy {
    /// The scenario's `[run] duration_s` or `--seconds` of board time passed.
    Duration,
    /// The behavior reported mode `done`.
    Done,
    /// The behavior reported mode `refused`: it stands in front of a step it cannot climb
    /// (the summary's mode changes say why, its terrain what it felt).
    Refused,
    /// The truth says the robot fell.
    Fell,
    /// Ctrl-C; the summary then covers the run so far.
    Interrupted,
    /// A child exited unexpectedly (`failure` names it); the summary covers the run so far.
    Failed,
}

impl EndedBy {
    /// As `summary.json` writes it.
    pub const fn name(self) -> &'static str {
        match self {
            EndedBy::Duration => "duration",
            EndedBy::Done => "done",
            EndedBy::Refused => "refused",
            EndedBy::Fell => "fell",
            EndedBy::Interrupted => "interrupted",
            EndedBy::Failed => "failed",
        }
    }
}

impl std::fmt::Display for EndedBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// What happened to the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// The highest tread that carried a front and a rear foot at once during the run.
    pub stairs_climbed: u32,
    /// Steps of the scenario's staircase (0 without stairs).
    pub stair_count: u32,
    /// `stairs_climbed == stair_count` on a scenario with stairs (false without stairs).
    pub reached_top: bool,
    /// The robot fell: pitch beyond 60° or the body touching the terrain.
    pub fell: bool,
    /// Why it fell and when, in words (the fall's [`Display`](std::fmt::Display), e.g.
    /// `"pitch 1.07 rad at 12.345 s"`); `null` if it did not.
    pub fell_reason: Option<String>,
    /// The behavior's mode at the end (`stand`, `trot`, `bound_front`, `bound_rear`,
    /// `recover`, `tread_trot`, `exit`, `done`).
    pub final_mode: Mode,
}

/// One step of the felt staircase: the behavior's estimate ([`StepEstimate`], m, `null` where
/// nothing was measured yet) and, on a simulated staircase, the truth and estimate − truth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TerrainStep {
    #[serde(flatten)]
    pub estimate: StepEstimate,
    /// The scenario's step, in the estimate's frame (x from the body centre's start).
    pub true_riser_x: Option<f64>,
    pub true_rise: Option<f64>,
    pub true_run: Option<f64>,
    pub riser_x_error: Option<f64>,
    pub rise_error: Option<f64>,
    pub run_error: Option<f64>,
}

impl TerrainStep {
    /// The `estimates` set against the staircase of `scenario` (none: no truth).
    pub fn all(estimates: &[StepEstimate], scenario: &Scenario) -> Vec<TerrainStep> {
        let stairs = scenario.world.stairs.filter(|s| s.count > 0);
        estimates
            .iter()
            .map(|&e| {
                let truth = stairs.filter(|s| e.step <= s.count as usize).map(|s| {
                    let x = s.start_x + (e.step - 1) as f64 * s.run - scenario.robot.start_x;
                    (x, s.rise, s.run)
                });
                let err = |est: Option<f64>, t: Option<f64>| est.zip(t).map(|(a, b)| a - b);
                let (tx, tr, tn) = (truth.map(|t| t.0), truth.map(|t| t.1), truth.map(|t| t.2));
                TerrainStep {
                    estimate: e,
                    true_riser_x: tx,
                    true_rise: tr,
                    true_run: tn,
                    riser_x_error: err(e.riser_x, tx),
                    rise_error: err(e.rise, tr),
                    run_error: err(e.run, tn),
                }
            })
            .collect()
    }
}

/// One detection of the observer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectionRecord {
    /// Board time of the state sample that triggered it, s.
    pub t: f64,
    /// The leg, 0 FL, 1 FR, 2 RL, 3 RR.
    pub leg: u8,
    /// `"stair"`, `"obstacle"` or `"touchdown"`.
    pub kind: DetectionKind,
    /// The position residual that triggered it (offline for a stair, online otherwise), rad.
    #[serde(with = "proprio_bus::finite")]
    pub r_pos: f64,
    /// The velocity residual, rad/s.
    #[serde(with = "proprio_bus::finite")]
    pub r_vel: f64,
}

impl From<&Detection> for DetectionRecord {
    fn from(d: &Detection) -> Self {
        DetectionRecord::from(&DetectionEntry::from(d))
    }
}

impl From<&DetectionEntry> for DetectionRecord {
    /// One entry of the observer's report.
    fn from(d: &DetectionEntry) -> Self {
        Self { t: d.t_s, leg: d.leg, kind: d.kind, r_pos: d.r_pos, r_vel: d.r_vel }
    }
}

/// One first contact of a toe, from the simulated world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactRecord {
    /// Simulated time, s.
    pub t: f64,
    /// The leg, 0 FL, 1 FR, 2 RL, 3 RR.
    pub leg: u8,
    /// What the toe touched first, in words: `"riser N"`, `"edge N"` (the nosing of step N),
    /// `"tread N"`, `"landing"`, `"obstacle K"` (index in the scenario's list) or `"floor"`.
    #[serde(with = "in_words")]
    pub kind: ContactKind,
}

impl ContactRecord {
    /// The record of a truth event, if it is a toe's first contact.
    pub fn of(e: &TruthEvent) -> Option<Self> {
        match e.event {
            Event::ToeFirstContact { leg, kind } => Some(Self { t: e.time_s, leg, kind }),
            _ => None,
        }
    }

    /// A contact with a riser, its nosing or an obstacle (what a detection should follow).
    fn is_obstruction(&self) -> bool {
        matches!(self.kind, ContactKind::Riser(_) | ContactKind::Edge(_) | ContactKind::Obstacle(_))
    }
}

/// [`ContactKind`] as its words (`riser 3`).
mod in_words {
    use proprio_sim::ContactKind;
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(k: &ContactKind, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(k)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ContactKind, D::Error> {
        String::deserialize(d)?.parse().map_err(D::Error::custom)
    }
}

/// Timing of the control loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopStats {
    /// Control cycles: states the behavior computed a command from (1 per ms of board time
    /// once it runs).
    pub cycles: u64,
    /// In-process: cycles whose compute (behavior + observer) took over 1 ms. Multi-process:
    /// board ticks that ran more than a tick late plus commands the gateway zeroed because no
    /// fresh one came within its command timeout.
    pub missed_deadlines: u64,
    /// In-process: the compute time of behavior + observer per cycle (wall clock, around the
    /// controller's step). Multi-process: the gateway's state frame in → command frame out.
    /// Microseconds.
    pub frame_in_to_out_us: LatencyStats,
    /// In-process with `--host-stall-rate`: the simulated host stalls (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host_stalls: Option<HostStallStats>,
}

/// The host stalls an in-process run simulated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HostStallStats {
    /// `--host-stall-rate` and `--host-stall-max-ms`.
    pub rate: f64,
    pub max_ms: u64,
    /// Stalls, and the cycles they took (the controller not stepped).
    pub stalls: u64,
    pub stalled_cycles: u64,
}

/// Link counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkSummary {
    pub gateway: GatewayCounters,
    /// The simulated board's counters; `null` without one (`proprio run`).
    pub board: Option<BoardSummary>,
}

/// The simulated board's side of the link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoardSummary {
    /// The board's counters as its report writes them (`ticks`, `state_frames`,
    /// `frames_sent`, `frames_dropped`, `frames_corrupted`, `commands_ok`, `watchdog_trips`,
    /// `watchdog_clears`, `late_ticks`, `rx`, `host_pacing` …).
    #[serde(flatten)]
    pub counters: BoardCounters,
    /// Multi-process: the board's worst lateness of a tick, µs (from its link counters).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_late_us: Option<u64>,
    /// Multi-process: the times the board fell over 2 ms behind and let its clock slip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock_slips: Option<u64>,
}

/// The gateway's side of the link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GatewayCounters {
    /// Valid state frames decoded.
    pub frames_ok: u64,
    /// Frames rejected by their CRC.
    pub crc_errors: u64,
    /// Frames with bad COBS or a wrong length.
    pub malformed: u64,
    /// Times the decoder resynchronised on a frame boundary.
    pub resyncs: u64,
    /// Missing state sequence numbers.
    pub seq_gaps: u64,
    /// Duplicated state frames dropped.
    pub duplicates: u64,
    /// Command frames written.
    pub commands_sent: u64,
    /// Commands sent as zero PWM because none fresher than the command timeout was on the bus.
    pub commands_zeroed_by_timeout: u64,
    /// Board sends a state → the board reports the command computed from it applied, µs.
    pub round_trip_us: LatencyStats,
    /// Multi-process: board time from which an e-stop (`proprio stop`, SIGUSR1 to the gateway)
    /// held the drivers off, s; absent without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estop_at_board_s: Option<f64>,
    /// With an answer wait (`bus.answer_wait_us` of gateway.toml): states answered with the
    /// newest command because the one computed from them did not come within the wait.
    /// (Read as 0 from the summary of a run older than the field, as is `command_lag`.)
    #[serde(default)]
    pub answers_waited_out: u64,
    /// How late the answers acted, in board ticks (`{ticks, beyond, none}`): `ticks[1]` the
    /// states answered with the command computed from them, `ticks[2]` with the one of the
    /// state before (`CommandLag`, `shared/bus/src/payload.rs`).
    #[serde(default)]
    pub command_lag: CommandLag,
}

impl From<&LinkHealth> for GatewayCounters {
    fn from(h: &LinkHealth) -> Self {
        Self {
            frames_ok: h.frames_ok,
            crc_errors: h.crc_errors,
            malformed: h.malformed,
            resyncs: h.resyncs,
            seq_gaps: h.seq_gaps,
            duplicates: h.duplicates,
            commands_sent: h.commands_sent,
            commands_zeroed_by_timeout: h.commands_zeroed_by_timeout,
            round_trip_us: h.round_trip_us,
            estop_at_board_s: None,
            answers_waited_out: h.answers_waited_out,
            command_lag: h.command_lag,
        }
    }
}

impl From<&GatewayReport> for GatewayCounters {
    /// The gateway's `--report`.
    fn from(r: &GatewayReport) -> Self {
        Self {
            frames_ok: r.frames_ok,
            crc_errors: r.crc_errors,
            malformed: r.malformed,
            resyncs: r.resyncs,
            seq_gaps: r.seq_gaps,
            duplicates: r.duplicates,
            commands_sent: r.commands_sent,
            commands_zeroed_by_timeout: r.commands_zeroed_by_timeout,
            round_trip_us: r.round_trip_us,
            estop_at_board_s: r.estop_at_board_s,
            answers_waited_out: r.answers_waited_out,
            command_lag: r.command_lag,
        }
    }
}

/// Leg names for the human summary.
const LEGS: [&str; 4] = ["FL", "FR", "RL", "RR"];

fn leg(l: u8) -> &'static str {
    LEGS.get(usize::from(l)).copied().unwrap_or("?")
}

/// The short human summary printed at the end of a run.
pub fn human(s: &Summary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let o = &s.outcome;
    // A run against a board (`proprio run`) has no simulated world: its time is the board's.
    if s.runner == Runner::MultiProcess && s.link.board.is_none() {
        let _ = writeln!(
            out,
            "run on the board: {:.2} s of control ({} cycles), ended by {}",
            s.sim_time_s, s.loop_stats.cycles, s.ended_by
        );
    } else {
        let _ = writeln!(
            out,
            "{} run of {} (seed {}): {:.2} s simulated, ended by {}",
            s.runner, s.scenario, s.seed, s.sim_time_s, s.ended_by
        );
    }
    if let Some(f) = &s.failure {
        let _ = writeln!(out, "  FAILED: {f}");
    }
    for r in &s.restarts {
        let _ = writeln!(
            out,
            "  {} died ({}) after {:.1} s{}",
            r.child,
            r.status,
            r.time_s,
            if r.restarted { ", restarted" } else { "; the run ended before its restart" }
        );
    }
    let _ = writeln!(
        out,
        "  stairs climbed {}/{}{}; {}; final mode {}",
        o.stairs_climbed,
        o.stair_count,
        if o.reached_top { " (top reached)" } else { "" },
        match &o.fell_reason {
            Some(r) => format!("FELL: {r}"),
            None => "did not fall".into(),
        },
        o.final_mode
    );
    let events: Vec<_> =
        s.detections.iter().filter(|d| d.kind != DetectionKind::Touchdown).collect();
    let touchdowns = s.detections.len() - events.len();
    let _ = writeln!(out, "  detections: {} stair/obstacle, {touchdowns} touchdowns", events.len());
    for d in &events {
        // The latest first contact of that leg before the detection, with a riser or obstacle.
        let hit = s.truth.iter().rfind(|t| t.leg == d.leg && t.t <= d.t && t.is_obstruction());
        let _ = match hit {
            Some(t) => writeln!(
                out,
                "    {:>8.3} s  {} {:<8} (truth: {} at {:.3} s, {:.0} ms before)",
                d.t,
                leg(d.leg),
                d.kind,
                t.kind,
                t.t,
                (d.t - t.t) * 1e3
            ),
            None => writeln!(
                out,
                "    {:>8.3} s  {} {:<8} (no truth contact before it)",
                d.t,
                leg(d.leg),
                d.kind
            ),
        };
    }
    let firsts: Vec<_> = s
        .truth
        .iter()
        .filter(|t| matches!(t.kind, ContactKind::Riser(_) | ContactKind::Obstacle(_)))
        .collect();
    let _ = writeln!(
        out,
        "  truth: {} first contacts ({} with a riser or obstacle)",
        s.truth.len(),
        firsts.len()
    );
    for t in firsts.iter().take(12) {
        let _ = writeln!(out, "    {:>8.3} s  {} {}", t.t, leg(t.leg), t.kind);
    }
    if firsts.len() > 12 {
        let _ = writeln!(out, "    … {} more in summary.json", firsts.len() - 12);
    }
    let l = &s.loop_stats;
    let _ = writeln!(
        out,
        "  loop: {} cycles, {} missed deadlines, frame-in → frame-out p50 {:.1} µs p99 {:.1} µs max {:.1} µs",
        l.cycles, l.missed_deadlines, l.frame_in_to_out_us.p50, l.frame_in_to_out_us.p99, l.frame_in_to_out_us.max
    );
    let g = &s.link.gateway;
    let _ = write!(
        out,
        "  link: {} frames ok, {} CRC errors, {} malformed, {} commands zeroed by timeout",
        g.frames_ok, g.crc_errors, g.malformed, g.commands_zeroed_by_timeout
    );
    let lag = &g.command_lag;
    if lag.with_command() > 0 {
        let _ = write!(out, "\n  command lag, ticks (1 = same cycle):");
        for (n, count) in lag.ticks.iter().enumerate().filter(|(_, c)| **c > 0) {
            let _ = write!(out, " {n}: {count}");
        }
        if lag.beyond > 0 {
            let _ = write!(out, " >{}: {}", proprio_bus::LAG_TICKS - 1, lag.beyond);
        }
        let _ = write!(
            out,
            " ({:.2} % same cycle); {} answers waited out",
            100.0 * lag.same_cycle_fraction(),
            g.answers_waited_out
        );
    }
    if let Some(t) = g.estop_at_board_s {
        let _ =
            write!(out, "\n  E-STOP: the gateway held the drivers off from {t:.3} s (board time)");
    }
    let pacing = s.link.board.map(|b| b.counters.host_pacing).filter(|p| p.pauses > 0);
    if let Some(p) = pacing {
        let _ = write!(
            out,
            "\n  host pacing: the world waited for the host {} times, {:.0} ms in all, the longest {:.1} ms",
            p.pauses,
            p.paused_us as f64 * 1e-3,
            p.max_pause_us as f64 * 1e-3
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_sim::{Fall, FallReason};

    #[test]
    fn truth_events_read_in_words() {
        let e = TruthEvent {
            time_s: 2.5,
            event: Event::ToeFirstContact { leg: 1, kind: ContactKind::Riser(1) },
        };
        let r = ContactRecord::of(&e).unwrap();
        assert_eq!(r, ContactRecord { t: 2.5, leg: 1, kind: ContactKind::Riser(1) });
        let v = serde_json::to_value(r).unwrap();
        assert_eq!(v, serde_json::json!({"t": 2.5, "leg": 1, "kind": "riser 1"}));
        assert_eq!(serde_json::from_value::<ContactRecord>(v).unwrap(), r);
        let e = TruthEvent {
            time_s: 9.0,
            event: Event::ToeFirstContact { leg: 3, kind: ContactKind::Landing },
        };
        assert_eq!(serde_json::to_value(ContactRecord::of(&e)).unwrap()["kind"], "landing");
        let e = TruthEvent { time_s: 3.0, event: Event::StairsClimbed { tread: 1 } };
        assert_eq!(ContactRecord::of(&e), None);
        let f = Fall { time_s: 4.25, reason: FallReason::Pitch { pitch: 1.1 } };
        assert_eq!(f.to_string(), "pitch 1.10 rad at 4.250 s");
        let f =
            Fall { time_s: 1.0, reason: FallReason::BodyContact { kind: ContactKind::Edge(2) } };
        assert_eq!(f.to_string(), "body touched the edge 2 at 1.000 s");
    }

    #[test]
    fn gateway_counters_carry_the_command_lag_and_older_summaries_still_read() {
        let mut h = LinkHealth { answers_waited_out: 2, ..LinkHealth::default() };
        h.command_lag.ticks[1] = 5;
        h.command_lag.none = 1;
        let g = GatewayCounters::from(&h);
        assert_eq!((g.command_lag, g.answers_waited_out), (h.command_lag, 2));
        assert_eq!(GatewayCounters::from(&GatewayReport::new(&h, 0, 0, 0)), g);
        let mut v = serde_json::to_value(g).unwrap();
        assert_eq!(v["command_lag"]["ticks"][1], 5);
        let o = v.as_object_mut().unwrap();
        o.remove("command_lag");
        o.remove("answers_waited_out");
        let old: GatewayCounters = serde_json::from_value(v).unwrap();
        assert_eq!((old.command_lag, old.answers_waited_out), (CommandLag::default(), 0));
    }

    #[test]
    fn world_serialisation_matches_what_the_summary_reads() {
        // A truth-log line, as the board writes it, read back typed.
        let line = r#"{"time_s":1.25,"event":{"ToeFirstContact":{"leg":2,"kind":{"Obstacle":0}}}}"#;
        let e: TruthEvent = serde_json::from_str(line).unwrap();
        assert_eq!(
            ContactRecord::of(&e),
            Some(ContactRecord { t: 1.25, leg: 2, kind: ContactKind::Obstacle(0) })
        );
        assert_eq!(serde_json::to_string(&e).unwrap(), line);
    }

    #[test]
    fn names_in_summary_json_are_the_documented_strings() {
        let name = |v: serde_json::Value| v.as_str().unwrap().to_owned();
        assert_eq!(name(serde_json::to_value(Runner::InProcess).unwrap()), "in-process");
        assert_eq!(name(serde_json::to_value(Runner::MultiProcess).unwrap()), "multi-process");
        for (e, text) in [
            (EndedBy::Duration, "duration"),
            (EndedBy::Done, "done"),
            (EndedBy::Refused, "refused"),
            (EndedBy::Fell, "fell"),
            (EndedBy::Interrupted, "interrupted"),
            (EndedBy::Failed, "failed"),
        ] {
            assert_eq!(name(serde_json::to_value(e).unwrap()), text);
            assert_eq!(e.to_string(), text);
        }
        assert_eq!(Runner::InProcess.to_string(), "in-process");
        let d =
            DetectionRecord { t: 1.0, leg: 0, kind: DetectionKind::Stair, r_pos: 0.1, r_vel: 0.2 };
        assert_eq!(serde_json::to_value(d).unwrap()["kind"], "stair");
    }
}
