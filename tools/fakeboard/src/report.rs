//! The board's truthful record: counters of everything it did (frames built, dropped,
//! duplicated, corrupted; garbage; stalls; commands; watchdog trips; timing), the link counters
//! of the binary's I/O, the JSON report written at exit, and the per-frame sent log.
//!
//! The report ([`Report`], `--report FILE`, `board.json`) is one type, written by the board and
//! read back by the supervisor (`proprio sim`, `proprio loopback`); a key renamed or missing is
//! an error when it is read, not a zero.

use std::io::{self, Write};

use proprio_model::LegParams;
use proprio_wire::{DecoderStats, Kind};
use serde::{Deserialize, Serialize};

/// Counters of the pure board: what it decided to send and what it received.
///
/// Invariants (checked by the tests):
/// - `state_frames = ticks − stall_ticks`;
/// - `frames_sent + frames_dropped = state_frames + hello_frames` (every frame built uses up
///   one sequence number, dropped or not);
/// - on a clean link the host decodes `frames_sent + frames_duplicated − frames_corrupted`
///   valid frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoardCounters {
    /// Ticks run (1 ms each).
    pub ticks: u64,
    /// State frames built (one per tick unless stalled).
    pub state_frames: u64,
    /// Hello frames built (one at start and one per host Hello).
    pub hello_frames: u64,
    /// Frames put on the wire (first copies; dropped ones excluded).
    pub frames_sent: u64,
    /// Frames withheld by drop injection.
    pub frames_dropped: u64,
    /// Extra copies sent by duplicate injection.
    pub frames_duplicated: u64,
    /// Copies sent with at least one corrupted byte.
    pub frames_corrupted: u64,
    /// Bytes with a bit flipped.
    pub bytes_corrupted: u64,
    /// Garbage bursts sent.
    pub garbage_bursts: u64,
    /// Garbage bytes sent.
    pub garbage_bytes: u64,
    /// All bytes handed to the link (frames and garbage).
    pub bytes_out: u64,
    /// Ticks in which the stall sent nothing.
    pub stall_ticks: u64,
    /// Valid command frames received and applied.
    pub commands_ok: u64,
    /// Host Hellos received.
    pub hellos_received: u64,
    /// Host Hellos that [`proprio_wire::Hello::check_peer`] refused (version, motors).
    pub hello_mismatches: u64,
    /// Valid frames the board has no use for (state frames, Hellos from another board).
    pub unexpected_frames: u64,
    /// Times the watchdog timeout latched.
    pub watchdog_trips: u64,
    /// Times a CLEAR_TIMEOUT|ARM command cleared it.
    pub watchdog_clears: u64,
    /// Of the trips, those after the drivers were first armed: a host that drove the motors
    /// and then fell silent. The trip of a board powered up before its host connects (the
    /// watchdog runs from power-up) is not one.
    #[serde(default)]
    pub watchdog_trips_armed: u64,
    /// Ticks run with the drivers armed (PWM applied); the rest applied zero PWM.
    #[serde(default)]
    pub armed_ticks: u64,
    /// Ticks the binary ran more than a tick behind their deadline (0 in lockstep).
    pub late_ticks: u64,
    /// The receive side's decoder counters (command decode errors etc.).
    pub rx: RxCounters,
    /// Ticks the binary held back for a lagging host (`--pace-prefix`; [`crate::pacing`]).
    pub host_pacing: crate::PaceCounters,
}

/// [`DecoderStats`] of the board's receiver, as a serialisable record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RxCounters {
    pub frames_ok: u64,
    pub crc_errors: u64,
    pub oversize: u64,
    pub unknown_kind: u64,
    pub malformed: u64,
    pub resyncs: u64,
    pub bytes_discarded: u64,
}

impl From<DecoderStats> for RxCounters {
    fn from(s: DecoderStats) -> Self {
        Self {
            frames_ok: s.frames_ok,
            crc_errors: s.crc_errors,
            oversize: s.oversize,
            unknown_kind: s.unknown_kind,
            malformed: s.malformed,
            resyncs: s.resyncs,
            bytes_discarded: s.bytes_discarded,
        }
    }
}

/// Counters of the binary's serial I/O (what the port did with the board's bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkCounters {
    /// Bytes the port accepted.
    pub bytes_written: u64,
    /// Bytes the port would not take (output full) and that were given up.
    pub bytes_unsent: u64,
    /// Frames not written completely (logged as dropped in the sent log).
    pub frames_unsent: u64,
    /// Pseudo-terminal only: times the unread input of the slave side was discarded because
    /// nobody was reading it (as bytes nobody listens to are lost on a real line).
    pub pty_flushes: u64,
    /// Bytes discarded by those flushes (at least; the kernel's flip buffer is not counted).
    pub pty_bytes_flushed: u64,
    /// Write errors other than a full output.
    pub write_errors: u64,
    /// Bytes read from the port.
    pub bytes_read: u64,
    /// Read errors other than timeouts, hangups included.
    pub read_errors: u64,
    /// Decoded frames the tick loop could not take (channel full).
    pub rx_channel_full: u64,
    /// Largest lateness of a tick behind its deadline, µs.
    pub max_late_us: u64,
    /// Times the board fell more than `MAX_CATCH_UP` behind and let its clock slip.
    pub clock_slips: u64,
}

/// The leg parameters, delay and supply the board simulated (the report's `truth`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthParams {
    pub l1: f64,
    pub l2: f64,
    pub m1: f64,
    pub m2: f64,
    #[serde(rename = "I1")]
    pub i1: f64,
    #[serde(rename = "I2")]
    pub i2: f64,
    #[serde(rename = "Jr")]
    pub jr: f64,
    #[serde(rename = "Kt")]
    pub kt: f64,
    #[serde(rename = "R")]
    pub r: f64,
    pub tau_s: f64,
    pub tau_k: f64,
    pub b_m: f64,
    pub b_j: f64,
    pub g: f64,
    pub delay_ms: f64,
    pub supply_v: f64,
    pub sag_v_per_s: f64,
}

impl TruthParams {
    pub fn new(p: &LegParams, delay_ms: f64, supply_v: f64, sag_v_per_s: f64) -> Self {
        Self {
            l1: p.l1,
            l2: p.l2,
            m1: p.m1,
            m2: p.m2,
            i1: p.i1,
            i2: p.i2,
            jr: p.jr,
            kt: p.kt,
            r: p.r,
            tau_s: p.tau_s,
            tau_k: p.tau_k,
            b_m: p.b_m,
            b_j: p.b_j,
            g: p.g,
            delay_ms,
            supply_v,
            sag_v_per_s,
        }
    }
}

/// The JSON report written at exit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Report {
    pub seed: u64,
    pub board_id: u32,
    pub board_time_s: f64,
    pub truth: TruthParams,
    pub board: BoardCounters,
    pub link: LinkCounters,
    /// What happened in the scenario's world, when there was one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub world: Option<WorldRecord>,
    /// With `--loop-timing`: state frame out → the command computed from it in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_timing: Option<crate::LoopTiming>,
}

/// The world's truth at the end of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldRecord {
    /// Highest tread carrying a front and a rear foot at once.
    pub stairs_climbed: u32,
    pub fell: Option<proprio_sim::Fall>,
    /// Every truth event, in order.
    pub events: Vec<proprio_sim::TruthEvent>,
}

/// One frame the board tried to send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SentFrame {
    pub seq: u32,
    pub board_time_us: u64,
    pub kind: Kind,
    /// At least one byte of this copy had a bit flipped.
    pub corrupted: bool,
    /// Not put on the wire (drop injection, or the port would not take it all).
    pub dropped: bool,
    /// Raw positions exactly as in the frame, µrad (zeros for a Hello).
    pub position_urad: [i32; 8],
    /// Where this copy is in the tick's bytes (`len` 0 for a dropped frame).
    pub offset: usize,
    pub len: usize,
}

/// The `--sent-log` CSV: a header, then one line per frame copy the board tried to send:
/// `seq,board_time_us,corrupted,dropped,p0,…,p7,kind` (`kind` is `state` or `hello`; it comes
/// last so the columns before it are the documented ones).
pub struct SentLog<W: Write> {
    out: W,
}

impl<W: Write> SentLog<W> {
    /// Writes the header.
    pub fn new(mut out: W) -> io::Result<Self> {
        writeln!(out, "seq,board_time_us,corrupted,dropped,p0,p1,p2,p3,p4,p5,p6,p7,kind")?;
        Ok(Self { out })
    }

    /// Appends one line. Integer formatting into a buffered writer: no allocation.
    pub fn record(&mut self, f: &SentFrame) -> io::Result<()> {
        let p = &f.position_urad;
        let kind = match f.kind {
            Kind::State => "state",
            Kind::Hello => "hello",
            Kind::Command => "command",
        };
        writeln!(
            self.out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            f.seq,
            f.board_time_us,
            u8::from(f.corrupted),
            u8::from(f.dropped),
            p[0],
            p[1],
            p[2],
            p[3],
            p[4],
            p[5],
            p[6],
            p[7],
            kind
        )
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    pub fn into_inner(self) -> W {
        self.out
    }
}
