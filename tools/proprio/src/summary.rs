//! `summary.json`: what a `proprio sim` run did and what the truth was, one [`Summary`] for
//! both the multi-process and the in-process run, and the short human summary printed at the
//! end.
//!
//! Times (`t`) are simulated board time in seconds, except mode changes, which are behavior
//! time (seconds since the behavior's first state sample: in-process the first state arrives
//! in the board's first tick, so they agree to a millisecond; multi-process the board ran a
//! little while the services started).

use proprio_bus::{Detection, DetectionKind, LatencyStats, LinkHealth};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The whole of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The scenario file the run used, as given.
    pub scenario: String,
    /// `"multi-process"` (board on a pseudo-terminal, gateway, observer and behavior as
    /// processes) or `"in-process"` (the lockstep harness, deterministic).
    pub runner: String,
    /// Seed of the world's noise and faults (`--seed`, else the scenario's `[run] seed`).
    pub seed: u64,
    /// Simulated (board) time the run lasted, s.
    pub sim_time_s: f64,
    /// Why the run ended: `"duration"` (the scenario's `[run] duration_s` or `--seconds` of
    /// board time passed), `"done"` (the behavior reported mode `done`), `"fell"` (the truth
    /// says the robot fell) or `"interrupted"` (Ctrl-C; the summary then covers the run so far).
    pub ended_by: String,
    pub outcome: Outcome,
    /// Every detection of the observer, in order: stairs, obstacles and touchdowns.
    pub detections: Vec<DetectionRecord>,
    /// The world's first contacts of each toe with each stair and obstacle, in order.
    pub truth: Vec<TruthRecord>,
    /// Every mode change of the behavior, in order.
    pub mode_changes: Vec<ModeChangeRecord>,
    /// Timing of the control loop.
    #[serde(rename = "loop")]
    pub loop_stats: LoopStats,
    /// The gateway's and the board's link counters.
    pub link: LinkSummary,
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
    /// Why it fell and when, e.g. `"pitch 1.07 rad at 12.345 s"`; `null` if it did not.
    pub fell_reason: Option<String>,
    /// The behavior's mode at the end (`stand`, `trot`, `bound_front`, `bound_rear`,
    /// `recover`, `tread_trot`, `exit`, `done`).
    pub final_mode: String,
}

/// One detection of the observer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectionRecord {
    /// Board time of the state sample that triggered it, s.
    pub t: f64,
    /// The leg, 0 FL, 1 FR, 2 RL, 3 RR.
    pub leg: u8,
    /// `"stair"`, `"obstacle"` or `"touchdown"`.
    pub kind: String,
    /// The position residual that triggered it (offline for a stair, online otherwise), rad.
    pub r_pos: f64,
    /// The velocity residual, rad/s.
    pub r_vel: f64,
}

/// One first contact of a toe, from the simulated world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthRecord {
    /// Simulated time, s.
    pub t: f64,
    /// The leg, 0 FL, 1 FR, 2 RL, 3 RR.
    pub leg: u8,
    /// What the toe touched first: `"riser N"`, `"edge N"` (the nosing of step N),
    /// `"tread N"`, `"landing"`, `"obstacle K"` (index in the scenario's list) or `"floor"`.
    pub kind: String,
}

/// One mode change of the behavior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeChangeRecord {
    /// Behavior time, s since its first state sample.
    pub t: f64,
    /// Mode names as in [`Outcome::final_mode`].
    pub from: String,
    pub to: String,
    /// Why, in words.
    pub reason: String,
    /// The leg whose detection caused it (0–3), `null` if none did.
    pub leg: Option<u8>,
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
    pub frame_in_to_out_us: Latency,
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

/// Quantiles of a latency, µs (from a fixed-bin histogram: quantiles are bin edges).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Latency {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    /// Samples.
    pub count: u64,
}

impl From<LatencyStats> for Latency {
    fn from(s: LatencyStats) -> Self {
        Self { p50: s.p50, p99: s.p99, p999: s.p999, max: s.max, count: s.count }
    }
}

impl Latency {
    /// From a `{p50, p99, p999, max, count}` JSON object (the services' reports).
    pub fn from_json(v: &Value) -> Self {
        let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
        Self {
            p50: f("p50"),
            p99: f("p99"),
            p999: f("p999"),
            max: f("max"),
            count: v["count"].as_u64().unwrap_or(0),
        }
    }
}

/// Link counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkSummary {
    pub gateway: GatewayCounters,
    /// The board's counters as its report writes them (`ticks`, `state_frames`,
    /// `frames_sent`, `frames_dropped`, `frames_corrupted`, `commands_ok`, `watchdog_trips`,
    /// `watchdog_clears`, `late_ticks`, `rx`, `host_pacing` …; see
    /// `proprio_fakeboard::BoardCounters`), and from its link counters `max_late_us` and
    /// `clock_slips`.
    pub board: Value,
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
    pub round_trip_us: Latency,
}

impl GatewayCounters {
    pub fn from_health(h: &LinkHealth) -> Self {
        Self {
            frames_ok: h.frames_ok,
            crc_errors: h.crc_errors,
            malformed: h.malformed,
            resyncs: h.resyncs,
            seq_gaps: h.seq_gaps,
            duplicates: h.duplicates,
            commands_sent: h.commands_sent,
            commands_zeroed_by_timeout: h.commands_zeroed_by_timeout,
            round_trip_us: h.round_trip_us.into(),
        }
    }

    /// From the gateway's `--report` JSON.
    pub fn from_json(v: &Value) -> Self {
        let u = |k: &str| v[k].as_u64().unwrap_or(0);
        Self {
            frames_ok: u("frames_ok"),
            crc_errors: u("crc_errors"),
            malformed: u("malformed"),
            resyncs: u("resyncs"),
            seq_gaps: u("seq_gaps"),
            duplicates: u("duplicates"),
            commands_sent: u("commands_sent"),
            commands_zeroed_by_timeout: u("commands_zeroed_by_timeout"),
            round_trip_us: Latency::from_json(&v["round_trip_us"]),
        }
    }
}

/// The name of a detection kind.
pub fn kind_name(kind: Option<DetectionKind>) -> &'static str {
    match kind {
        Some(DetectionKind::None) => "none",
        Some(DetectionKind::Stair) => "stair",
        Some(DetectionKind::Obstacle) => "obstacle",
        Some(DetectionKind::Touchdown) => "touchdown",
        None => "unknown",
    }
}

impl DetectionRecord {
    pub fn from_detection(d: &Detection) -> Self {
        Self {
            t: d.t_s,
            leg: d.leg,
            kind: kind_name(d.kind()).into(),
            r_pos: d.r_pos,
            r_vel: d.r_vel,
        }
    }

    /// From one entry of the observer's `--report` `detections`.
    pub fn from_json(v: &Value) -> Option<Self> {
        Some(Self {
            t: v["t_s"].as_f64()?,
            leg: u8::try_from(v["leg"].as_u64()?).ok()?,
            kind: v["kind"].as_str()?.to_owned(),
            r_pos: v["r_pos"].as_f64().unwrap_or(f64::NAN),
            r_vel: v["r_vel"].as_f64().unwrap_or(f64::NAN),
        })
    }
}

impl ModeChangeRecord {
    /// From one entry of the behavior's report (`proprio_behavior::app::mode_change_json`).
    pub fn from_json(v: &Value) -> Option<Self> {
        Some(Self {
            t: v["t"].as_f64()?,
            from: v["from"].as_str()?.to_owned(),
            to: v["to"].as_str()?.to_owned(),
            reason: v["reason"].as_str()?.to_owned(),
            leg: v["leg"].as_u64().and_then(|l| u8::try_from(l).ok()),
        })
    }
}

/// A terrain feature as the world serialises it (`"Floor"`, `{"Riser": 3}`, …) in words.
pub fn contact_name(v: &Value) -> String {
    match v {
        Value::String(s) => s.to_lowercase(),
        Value::Object(m) => match m.iter().next() {
            Some((k, n)) => format!("{} {n}", k.to_lowercase()),
            None => "unknown".into(),
        },
        _ => "unknown".into(),
    }
}

/// A truth event as the world serialises it (the board's `--truth-log` lines, or
/// `serde_json::to_value` of a `TruthEvent`), if it is a toe's first contact.
pub fn truth_record(v: &Value) -> Option<TruthRecord> {
    let c = v["event"].get("ToeFirstContact")?;
    Some(TruthRecord {
        t: v["time_s"].as_f64()?,
        leg: u8::try_from(c["leg"].as_u64()?).ok()?,
        kind: contact_name(&c["kind"]),
    })
}

/// A fall as the world serialises it (`{"time_s": t, "reason": {"Pitch": {"pitch": p}}}` or
/// `{"BodyContact": {"kind": …}}`), in words.
pub fn fall_reason(v: &Value) -> String {
    let t = v["time_s"].as_f64().unwrap_or(f64::NAN);
    let r = &v["reason"];
    let what = if let Some(p) = r.get("Pitch") {
        format!("pitch {:.2} rad", p["pitch"].as_f64().unwrap_or(f64::NAN))
    } else if let Some(b) = r.get("BodyContact") {
        format!("body touched the {}", contact_name(&b["kind"]))
    } else {
        r.to_string()
    };
    format!("{what} at {t:.3} s")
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
    let _ = writeln!(
        out,
        "{} run of {} (seed {}): {:.2} s simulated, ended by {}",
        s.runner, s.scenario, s.seed, s.sim_time_s, s.ended_by
    );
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
    let events: Vec<_> = s.detections.iter().filter(|d| d.kind != "touchdown").collect();
    let touchdowns = s.detections.len() - events.len();
    let _ = writeln!(out, "  detections: {} stair/obstacle, {touchdowns} touchdowns", events.len());
    for d in &events {
        // The latest first contact of that leg before the detection, with a riser or obstacle.
        let hit = s.truth.iter().rfind(|t| {
            t.leg == d.leg
                && t.t <= d.t
                && (t.kind.starts_with("riser")
                    || t.kind.starts_with("obstacle")
                    || t.kind.starts_with("edge"))
        });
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
        .filter(|t| t.kind.starts_with("riser") || t.kind.starts_with("obstacle"))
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
    let p = &s.link.board["host_pacing"];
    if let Some(n) = p["pauses"].as_u64().filter(|&n| n > 0) {
        let ms = |key: &str| p[key].as_u64().unwrap_or(0) as f64 * 1e-3;
        let _ = write!(
            out,
            "\n  host pacing: the world waited for the host {n} times, {:.0} ms in all, the longest {:.1} ms",
            ms("paused_us"),
            ms("max_pause_us")
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn truth_events_read_in_words() {
        let v =
            json!({"time_s": 2.5, "event": {"ToeFirstContact": {"leg": 1, "kind": {"Riser": 1}}}});
        assert_eq!(truth_record(&v), Some(TruthRecord { t: 2.5, leg: 1, kind: "riser 1".into() }));
        let v = json!({"time_s": 9.0, "event": {"ToeFirstContact": {"leg": 3, "kind": "Landing"}}});
        assert_eq!(truth_record(&v).unwrap().kind, "landing");
        let v = json!({"time_s": 3.0, "event": {"StairsClimbed": {"tread": 1}}});
        assert_eq!(truth_record(&v), None);
        let f = json!({"time_s": 4.25, "reason": {"Pitch": {"pitch": 1.1}}});
        assert_eq!(fall_reason(&f), "pitch 1.10 rad at 4.250 s");
        let f = json!({"time_s": 1.0, "reason": {"BodyContact": {"kind": {"Edge": 2}}}});
        assert_eq!(fall_reason(&f), "body touched the edge 2 at 1.000 s");
    }

    #[test]
    fn world_serialisation_matches_what_the_summary_reads() {
        use proprio_sim::{ContactKind, Event, TruthEvent};
        let e = TruthEvent {
            time_s: 1.25,
            event: Event::ToeFirstContact { leg: 2, kind: ContactKind::Obstacle(0) },
        };
        let v = serde_json::to_value(e).unwrap();
        assert_eq!(
            truth_record(&v),
            Some(TruthRecord { t: 1.25, leg: 2, kind: "obstacle 0".into() })
        );
    }
}
