//! The pure core of `proprio bench loop`: what one measurement is ([`Row`]), what a run of
//! them gives ([`Run`], with the ratio of the loop to the raw paths, [`Ratio`]), the one
//! `--json` type ([`BenchReport`]) and the table printed. No clock, no process, no I/O.

use proprio_bus::LatencyStats;
use proprio_rt::latency::OVERFLOW_US;
use serde::{Deserialize, Serialize};

/// The goal of issue 14: the loop's p99 at most this many times the raw paths' p99s summed.
pub const GOAL: f64 = 1.5;

/// What a row measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Path {
    /// (a) iceoryx2 round trip between two processes: a `State` out, a `Command` back.
    Iceoryx2,
    /// (b) pseudo-terminal round trip between two processes: a state frame's bytes out, a
    /// command frame's back.
    Pty,
    /// (c) the runtime's loop at the board: state frame out → gateway → command source →
    /// gateway → the command computed from that state in; the gateway answering each state
    /// with the command computed from it (`--answer-wait-us`).
    Loop,
    /// (c) the same with the gateway as it runs by default: each state answered at once with
    /// the newest command, so a state's own command goes out with the answer to the next one.
    LoopPipelined,
}

/// How the processes of a row wait: on an iceoryx2 event, or busy-polling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WakeMode {
    Event,
    Spin,
}

impl WakeMode {
    pub fn name(self) -> &'static str {
        match self {
            WakeMode::Event => "event",
            WakeMode::Spin => "spin",
        }
    }
}

/// One measurement: its latencies over the cycles answered, and the cycles not answered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Row {
    pub path: Path,
    /// `None` for the pseudo-terminal, where nothing waits on the bus.
    pub wake: Option<WakeMode>,
    /// Round trip (a, b) or state out → its command in (c), µs.
    pub latency_us: LatencyStats,
    /// Cycles that got no answer (within 50 ms for a and b; ever, for c), besides the
    /// `latency_us.count` answered (each row runs until the cycles asked were answered).
    pub missing: u64,
}

impl Row {
    /// The row's label in the table.
    pub fn label(&self) -> String {
        let wake = self.wake.map_or("", WakeMode::name);
        match self.path {
            Path::Iceoryx2 => format!("(a) iceoryx2 round trip, {wake}"),
            Path::Pty => "(b) pty round trip".to_owned(),
            Path::Loop => format!("(c) loop, {wake}"),
            Path::LoopPipelined => format!("(c) loop, {wake}, gateway pipelined"),
        }
    }
}

/// The loop's p99 over the raw paths' p99s summed, for one wake mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ratio {
    pub wake: WakeMode,
    pub loop_p99_us: f64,
    pub iceoryx2_p99_us: f64,
    pub pty_p99_us: f64,
    /// `loop_p99_us / (iceoryx2_p99_us + pty_p99_us)`.
    pub ratio: f64,
    /// `ratio <= GOAL`.
    pub goal_met: bool,
}

/// Loop p99 / (iceoryx2 p99 + pty p99) from `rows`, for `wake`; `None` when a row is
/// missing, or the raw paths sum to no time (nothing was measured).
pub fn ratio(rows: &[Row], wake: WakeMode) -> Option<Ratio> {
    let p99 = |path: Path, w: Option<WakeMode>| {
        rows.iter().find(|r| r.path == path && r.wake == w).map(|r| r.latency_us.p99)
    };
    let loop_p99_us = p99(Path::Loop, Some(wake))?;
    let iceoryx2_p99_us = p99(Path::Iceoryx2, Some(wake))?;
    let pty_p99_us = p99(Path::Pty, None)?;
    let raw = iceoryx2_p99_us + pty_p99_us;
    if raw.is_nan() || raw <= 0.0 || !loop_p99_us.is_finite() {
        return None;
    }
    let ratio = loop_p99_us / raw;
    Some(Ratio { wake, loop_p99_us, iceoryx2_p99_us, pty_p99_us, ratio, goal_met: ratio <= GOAL })
}

/// One process of a run and what it got from the OS, in words (`proprio_rt::setup`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Process {
    /// `board`, `gateway`, `hold`, `iceoryx2 echo`, … with the row it served.
    pub name: String,
    /// `SCHED_FIFO, CPU 0, 41231 KiB locked`, or what it runs with instead.
    pub got: String,
}

/// One run of every row: plain, or with `--realtime`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Run {
    /// SCHED_FIFO, locked memory and pinning were asked for.
    pub realtime: bool,
    pub rows: Vec<Row>,
    /// Per wake mode, from `rows` ([`ratio`]).
    pub ratios: Vec<Ratio>,
    pub processes: Vec<Process>,
    /// What the OS refused, in words (empty: everything asked was granted).
    pub refused: Vec<String>,
    /// States the gateway answered only after its wait ran out, per loop row (event, spin).
    pub answers_waited_out: Vec<u64>,
}

impl Run {
    /// The run of `rows`, with their ratios computed.
    pub fn new(realtime: bool, rows: Vec<Row>) -> Self {
        let ratios =
            [WakeMode::Event, WakeMode::Spin].into_iter().filter_map(|w| ratio(&rows, w)).collect();
        Self {
            realtime,
            rows,
            ratios,
            processes: Vec::new(),
            refused: Vec::new(),
            answers_waited_out: Vec::new(),
        }
    }
}

/// The `--json` output: the settings and one run, or two with `--realtime`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchReport {
    /// Cycles answered per row (at least).
    pub cycles: u64,
    /// Pace of the raw round trips, Hz; the loop runs at the board's 1 kHz.
    pub rate_hz: f64,
    /// Bytes out and back of (b): a state frame's and a command frame's wire lengths.
    pub pty_bytes: [usize; 2],
    /// The gateway's wait for each state's command in the (c) loop rows, µs.
    pub answer_wait_us: u64,
    pub runs: Vec<Run>,
}

/// The table `proprio bench loop` prints, one block per run.
pub fn table(r: &BenchReport) -> String {
    let mut out = format!(
        "proprio bench loop: {} cycles per row; (a), (b) paced at {} Hz, (c) at the board's 1 kHz; \
         pty {} B out, {} B back; gateway waits ≤ {} µs for each state's command\n",
        r.cycles, r.rate_hz, r.pty_bytes[0], r.pty_bytes[1], r.answer_wait_us
    );
    for run in &r.runs {
        out.push('\n');
        out.push_str(&run_table(run));
    }
    out
}

/// A percentile in the table: whole µs, or `≥66560` in the histogram's overflow bin.
fn percentile(us: f64) -> String {
    if us >= OVERFLOW_US {
        format!("≥{OVERFLOW_US:.0}")
    } else {
        format!("{us:.0}")
    }
}

fn run_table(run: &Run) -> String {
    let mut out = format!(
        "{}\n{:<40} {:>8} {:>8} {:>8} {:>9} {:>8} {:>8}\n",
        if run.realtime { "realtime (SCHED_FIFO, mlockall, pinned)" } else { "plain" },
        "µs",
        "p50",
        "p99",
        "p99.9",
        "max",
        "samples",
        "missing"
    );
    for row in &run.rows {
        let l = &row.latency_us;
        out.push_str(&format!(
            "{:<40} {:>8} {:>8} {:>8} {:>9.0} {:>8} {:>8}\n",
            row.label(),
            percentile(l.p50),
            percentile(l.p99),
            percentile(l.p999),
            l.max,
            l.count,
            row.missing
        ));
    }
    for q in &run.ratios {
        out.push_str(&format!(
            "loop p99 / (iceoryx2 p99 + pty p99), {}: {:.0} / ({:.0} + {:.0}) = {:.2}: goal ≤ {GOAL} {}\n",
            q.wake.name(),
            q.loop_p99_us,
            q.iceoryx2_p99_us,
            q.pty_p99_us,
            q.ratio,
            if q.goal_met { "met" } else { "NOT met" }
        ));
    }
    if !run.answers_waited_out.is_empty() {
        let waited: Vec<String> = run.answers_waited_out.iter().map(u64::to_string).collect();
        out.push_str(&format!(
            "states answered after the gateway's wait ran out (event, spin): {}\n",
            waited.join(", ")
        ));
    }
    if run.realtime {
        for p in &run.processes {
            out.push_str(&format!("  {:<26} {}\n", p.name, p.got));
        }
        for why in &run.refused {
            out.push_str(&format!("  refused: {why}\n"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(path: Path, wake: Option<WakeMode>, p50: f64, p99: f64) -> Row {
        let latency_us = LatencyStats { p50, p99, p999: p99 + 10.0, max: p99 + 100.0, count: 1000 };
        Row { path, wake, latency_us, missing: 0 }
    }

    fn rows() -> Vec<Row> {
        vec![
            row(Path::Iceoryx2, Some(WakeMode::Event), 60.0, 110.0),
            row(Path::Iceoryx2, Some(WakeMode::Spin), 10.0, 20.0),
            row(Path::Pty, None, 100.0, 180.0),
            row(Path::Loop, Some(WakeMode::Event), 200.0, 435.0),
            row(Path::Loop, Some(WakeMode::Spin), 150.0, 400.0),
            row(Path::LoopPipelined, Some(WakeMode::Event), 1100.0, 1300.0),
        ]
    }

    #[test]
    fn the_ratio_is_the_loop_over_the_raw_paths_summed() {
        let r = ratio(&rows(), WakeMode::Event).unwrap();
        assert_eq!(r.ratio, 435.0 / 290.0);
        assert!(r.goal_met, "exactly 1.5 meets the goal");
        let s = ratio(&rows(), WakeMode::Spin).unwrap();
        assert_eq!((s.loop_p99_us, s.iceoryx2_p99_us, s.pty_p99_us), (400.0, 20.0, 180.0));
        assert!(!s.goal_met, "2.0");
        // Without a row, or with raw paths of no time, there is no ratio.
        let no_pty: Vec<Row> = rows().into_iter().filter(|r| r.path != Path::Pty).collect();
        assert_eq!(ratio(&no_pty, WakeMode::Event), None);
        let mut zero = rows();
        for r in &mut zero {
            if r.path != Path::Loop {
                r.latency_us.p99 = 0.0;
            }
        }
        assert_eq!(ratio(&zero, WakeMode::Event), None);
        assert_eq!(Run::new(false, rows()).ratios.len(), 2);
    }

    #[test]
    fn the_table_has_every_row_and_the_verdicts_and_the_json_reads_back() {
        let report = BenchReport {
            cycles: 1000,
            rate_hz: 1000.0,
            pty_bytes: [132, 32],
            answer_wait_us: 700,
            runs: vec![Run::new(false, rows())],
        };
        let t = table(&report);
        for label in rows().iter().map(Row::label) {
            assert!(t.contains(&label), "{label} in\n{t}");
        }
        assert!(t.contains("= 1.50: goal ≤ 1.5 met") && t.contains("= 2.00: goal ≤ 1.5 NOT met"));
        assert_eq!(percentile(109.6), "110");
        assert_eq!(percentile(OVERFLOW_US), "≥66560");
        let json = serde_json::to_string(&report).unwrap();
        assert_eq!(serde_json::from_str::<BenchReport>(&json).unwrap(), report);
        assert!(json.contains(r#""path":"loop_pipelined""#), "{json}");
    }
}
