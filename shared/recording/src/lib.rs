//! Recording runs to MCAP (`recording.mcap`), and reading them back.
//!
//! What it is for: `proprio sim` and `proprio run` record every topic of a run — state,
//! command, residuals, behavior status, link health, detections, the staircase as felt — and
//! the simulator's truth
//! events into one MCAP file that a generic viewer (Foxglove) can open, and that the tools
//! (`proprio plot`, `proprio sysid`) read back through [`Recording`].
//!
//! # The file
//! One MCAP channel per [`Channel`], each with JSON messages (`message_encoding` `json`) and a
//! `jsonschema` schema naming every field (the JSON mapping of the bus payloads is this crate's
//! `json` module: field names are the structs' own, non-finite numbers are `null`). Chunks
//! are lz4-compressed. Besides the data channels:
//! - `/recorder`: the recorder's own status, every [`RecorderConfig::status_period`] and once
//!   at the end (`final: 1`), with the cumulative count of messages written and dropped per
//!   channel;
//! - a metadata record named `recorder` with the final counts (`written.<channel>`,
//!   `dropped.<channel>`), `complete` (`true` when nothing was dropped), the queue capacity and
//!   overflow policy. [`Recording::dropped`] reports them: a reader can always tell a
//!   recording that lost messages from a complete one.
//!
//! # Log time
//! Each push names its message's log time in ns; the recorder writes it as the MCAP
//! `log_time` and does not interpret it. The convention the runtime follows is **board time**
//! (the board's — or the simulated board's — clock, which in simulation is the simulated
//! time): a state's own `board_time_us · 1000`; for a command, residuals, behavior status,
//! link health or terrain estimate, the board time of the latest state sample it was computed
//! from; for a
//! detection `t_s · 10⁹`; for a truth event its `time_s · 10⁹` (the same simulated clock);
//! [`board_time_ns`] and [`seconds_to_ns`] compute them.
//! The MCAP `publish_time` is the host `CLOCK_MONOTONIC` the payload carries where it has one
//! (`State::received_ns`, `Command::computed_ns`, `Residuals::time_ns`,
//! `BehaviorStatus::time_ns`, `TerrainEstimate::time_ns`), else the log time.
//!
//! # Threads and lifecycle
//! The recorder keeps file I/O and serialisation off the real-time path: the loop pushes
//! plain `Copy` records into a bounded lock-free queue (crossbeam's `ArrayQueue`), and a
//! writer thread drains it. Each hook, when it runs and on which thread:
//!
//! | hook | when | thread | what it does |
//! |------|------|--------|--------------|
//! | [`Recorder::create`] | start-up, once | the caller's | creates the file, allocates the queue, spawns the writer thread |
//! | writer start | right after | writer (`proprio-recorder`) | writes the MCAP header, the schemas and channels |
//! | [`Recorder::state`] … [`Recorder::truth`] ([`RecorderHandle`] alike) | per message | the producer's (the control loop, a bus subscriber) | one lock-free push, no allocation, no system call; when the queue is full: [`Overflow::Drop`] drops and counts, never blocks; [`Overflow::Block`] spins and yields until there is room |
//! | drain | continuously; sleeps [`RecorderConfig::poll_interval`] when the queue is empty | writer | serialises each record to JSON and appends it to the current chunk (flushed to the file at 1 MiB) |
//! | status | every [`RecorderConfig::status_period`] | writer | writes a `/recorder` message with the counts so far |
//! | [`Recorder::finish`] | end of the run, once | the caller's, joining the writer | the writer drains what is left, writes the final `/recorder` status, the `recorder` metadata, the summary and footer; returns the [`RecorderStats`] |
//! | `Drop` of a [`Recorder`] not finished | when it goes out of scope (an error path) | the caller's, joining the writer | as `finish`, errors ignored: the file is still complete |
//!
//! Stop pushing before `finish`: a push that races with it, or comes after it, is counted as
//! dropped and may not be in the file's counts.
//!
//! # Reading
//! [`Recording::open`] loads every message back into typed vectors sorted by log time. A
//! file that is truncated, corrupt, not MCAP, or that lacks the recorder's metadata is an
//! error naming the file, never a panic.

mod json;
mod reader;
mod recorder;

pub use reader::Recording;
pub use recorder::{
    Overflow, Record, Recorder, RecorderConfig, RecorderHandle, RecorderStats, TopicCounts,
};

use std::path::PathBuf;

/// A data channel of a recording (the MCAP topic, and the counters' key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    State,
    Command,
    Residuals,
    Behavior,
    Link,
    Detection,
    Truth,
    Terrain,
}

impl Channel {
    /// Every channel, in file order.
    pub const ALL: [Channel; 8] = [
        Channel::State,
        Channel::Command,
        Channel::Residuals,
        Channel::Behavior,
        Channel::Link,
        Channel::Detection,
        Channel::Truth,
        Channel::Terrain,
    ];

    /// The MCAP topic, e.g. `/state`.
    pub const fn topic(self) -> &'static str {
        match self {
            Channel::State => "/state",
            Channel::Command => "/command",
            Channel::Residuals => "/residuals",
            Channel::Behavior => "/behavior",
            Channel::Link => "/link",
            Channel::Detection => "/detection",
            Channel::Truth => "/truth",
            Channel::Terrain => "/terrain",
        }
    }

    /// The short name used in counters, e.g. `state`.
    pub const fn name(self) -> &'static str {
        match self {
            Channel::State => "state",
            Channel::Command => "command",
            Channel::Residuals => "residuals",
            Channel::Behavior => "behavior",
            Channel::Link => "link",
            Channel::Detection => "detection",
            Channel::Truth => "truth",
            Channel::Terrain => "terrain",
        }
    }

    /// Position in [`Channel::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The channel of MCAP topic `topic`, if it is one.
    pub fn from_topic(topic: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.topic() == topic)
    }
}

/// The log time of a state sample and of what was computed from it: its board time, ns.
pub const fn board_time_ns(state: &proprio_bus::State) -> u64 {
    state.board_time_us.saturating_mul(1000)
}

/// The log time of a time in seconds on the board's (or simulated) clock, ns: for detections
/// (`t_s`) and truth events (`time_s`). Negative or non-finite times give 0.
pub fn seconds_to_ns(t_s: f64) -> u64 {
    if t_s.is_finite() && t_s > 0.0 {
        (t_s * 1e9).round() as u64
    } else {
        0
    }
}

/// The MCAP topic of the recorder's own status messages.
pub const RECORDER_TOPIC: &str = "/recorder";
/// The name of the MCAP metadata record with the recorder's final counts.
pub const RECORDER_METADATA: &str = "recorder";

/// Why a recording could not be written or read. Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("recorder for {}: {message}", path.display())]
    Config { path: PathBuf, message: String },
    #[error("cannot create {}: {source}", path.display())]
    Create {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot start the recorder thread for {}: {source}", path.display())]
    Spawn {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("writing {} failed: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("writing {}: cannot encode a {channel} message: {source}", path.display())]
    Encode {
        path: PathBuf,
        channel: &'static str,
        #[source]
        source: serde_json::Error,
    },
    #[error("the recorder thread for {} panicked", path.display())]
    WriterPanicked { path: PathBuf },
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{} is not a complete MCAP recording (truncated, corrupt, or not MCAP): {source}",
        path.display()
    )]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },
    #[error("{}: message {index} on {topic} does not decode: {source}", path.display())]
    Decode {
        path: PathBuf,
        topic: String,
        index: u64,
        #[source]
        source: serde_json::Error,
    },
    #[error(
        "{}: no `recorder` metadata record: not written by proprio's recorder, or not \
         finished, so whether it is complete is unknown",
        path.display()
    )]
    NoRecorderInfo { path: PathBuf },
    #[error("{}: the `recorder` metadata is malformed: {message}", path.display())]
    BadRecorderInfo { path: PathBuf, message: String },
    #[error(
        "{}: {found} messages on {topic} but the recorder wrote {written}: messages are missing",
        path.display()
    )]
    Inconsistent { path: PathBuf, topic: &'static str, found: u64, written: u64 },
}
