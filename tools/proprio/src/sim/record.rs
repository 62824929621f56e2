//! The recorder thread of a multi-process run (`proprio-sim-recorder`): every topic of the
//! run's prefix into `DIR/recording.mcap`, the *done* flag for the supervisor when the behavior
//! reports [`Mode::Done`] (or [`Mode::Refused`]), and the truth log's events once the board has stopped; and the
//! truth log itself, read as typed [`TruthEvent`] lines.

use anyhow::Context;
use proprio_bus::{
    qos, BehaviorStatus, Bus, Command, LinkHealth, Mode, Residuals, State, TerrainEstimate, Topic,
    Wake,
};
use proprio_recording::{Overflow, Recorder, RecorderConfig, RecorderStats};
use proprio_sim::TruthEvent;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use tracing::{info, warn};

/// Flags between the supervisor and the recorder thread.
#[derive(Default)]
pub(super) struct Flags {
    /// The behavior reported `Done`.
    pub done: AtomicBool,
    /// The behavior reported `Refused`.
    pub refused: AtomicBool,
    /// The run is over: the recorder stops reading the bus.
    pub quit: AtomicBool,
    /// The board's time in the newest state the recorder read, µs (0 before any): when a
    /// restarted child died, in the recording's time.
    pub board_time_us: AtomicU64,
}

/// The recorder thread: every topic of `prefix` into `path` until `flags.quit`, then the truth
/// log's events.
pub(super) fn record(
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
    let terrain = bus.subscriber_with_buffer::<TerrainEstimate>(Topic::Terrain, buffer)?;
    let mut board_ns = 0u64;
    let mut detections = 0u64;
    while !flags.quit.load(Ordering::Relaxed) {
        states.drain(|s| {
            board_ns = s.board_time_us * 1000;
            rec.state(board_ns, &s);
        })?;
        flags.board_time_us.store(board_ns / 1000, Ordering::Relaxed);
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
            match b.mode() {
                Some(Mode::Done) => flags.done.store(true, Ordering::Relaxed),
                Some(Mode::Refused) => flags.refused.store(true, Ordering::Relaxed),
                _ => {}
            }
        })?;
        links.drain(|l| {
            rec.link(board_ns, &l);
        })?;
        terrain.drain(|t| {
            rec.terrain(t.board_time_us * 1000, &t);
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
pub(super) fn read_truth_log(path: &Path) -> anyhow::Result<Vec<TruthEvent>> {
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

/// Traces what the recorder wrote, and warns if it dropped anything.
pub(super) fn log_recording(path: &Path, stats: &RecorderStats) {
    let dropped = stats.dropped.total();
    if dropped > 0 {
        warn!(path = %path.display(), written = stats.written.total(), dropped, "recording incomplete");
    } else {
        info!(path = %path.display(), written = stats.written.total(), "recording written");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_truth_log_line_that_is_not_an_event_is_named_by_its_line() {
        let dir = std::env::temp_dir().join(format!("proprio-truth-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let log = dir.join("truth.jsonl");
        let good = "{\"time_s\":1.0,\"event\":{\"StairsClimbed\":{\"tread\":1}}}\n";
        std::fs::write(&log, good).unwrap();
        let events = read_truth_log(&log).unwrap();
        assert!(matches!(events[..], [TruthEvent { time_s: 1.0, .. }]), "{events:?}");
        std::fs::write(&log, format!("{good}{{\"time_s\":2.0}}\n")).unwrap();
        let e = format!("{:#}", read_truth_log(&log).unwrap_err());
        assert!(e.contains("truth.jsonl line 2") && e.contains("event"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
