//! Pushing into the recorder allocates nothing (docs/design.md §Real-time rules: real-time paths
//! allocate nothing after start-up), whether the record fits, is dropped, or waits in Block mode.
//! Counted with the testkit's allocator, which tallies the current thread's allocations only: the
//! writer thread's serialisation is not counted, as intended.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_recording::{Overflow, Recorder, RecorderConfig};
use proprio_testkit::allocations_during;

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

fn push_every_kind(rec: &Recorder, i: u64) -> u32 {
    let pushed = [
        rec.state(i, &state(i)),
        rec.command(i, &command(i)),
        rec.residuals(i, &residuals(i)),
        rec.behavior(i, &behavior(i)),
        rec.link(i, &link(i)),
        rec.detection(i, &detection(i)),
        rec.truth(i, &truth(i)),
    ];
    pushed.iter().map(|p| u32::from(*p)).sum()
}

#[test]
fn pushes_allocate_nothing_in_drop_mode_full_or_not() {
    // A stalled writer: the queue fills, then every push drops.
    let sink = GatedSink::new();
    let config = RecorderConfig { capacity: 64, ..RecorderConfig::with_overflow(Overflow::Drop) };
    let rec = Recorder::to_writer(sink.clone(), "mem.mcap", config).unwrap();
    let (accepted, n) =
        allocations_during(|| (0..100).map(|i| push_every_kind(&rec, i)).sum::<u32>());
    assert_eq!(accepted, 64, "the queue should have filled");
    assert!(rec.dropped().total() > 0);
    assert_eq!(n, 0, "{n} allocations in 700 pushes");
    sink.open();
    rec.finish().unwrap();
}

#[test]
fn pushes_allocate_nothing_in_block_mode() {
    let sink = GatedSink::new();
    sink.open();
    let config = RecorderConfig { capacity: 16, ..RecorderConfig::with_overflow(Overflow::Block) };
    let rec = Recorder::to_writer(sink.clone(), "mem.mcap", config).unwrap();
    // 7000 pushes through a 16-record queue: most of them wait for the writer.
    let (accepted, n) =
        allocations_during(|| (0..1000).map(|i| push_every_kind(&rec, i)).sum::<u32>());
    assert_eq!(accepted, 7000);
    assert_eq!(n, 0, "{n} allocations in 7000 pushes");
    let stats = rec.finish().unwrap();
    assert_eq!(stats.written.total(), 7000);
}
