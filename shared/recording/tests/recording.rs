//! Round trips, drops, blocking and damaged files.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_bus::TerrainEstimate;
use proprio_recording::{
    Channel, Overflow, Record, Recorder, RecorderConfig, Recording, RecordingError, TopicCounts,
};
use proprio_sim::{ContactKind, Event};
use std::time::Duration;

/// Every channel, `n` messages each, interleaved as a run would push them.
fn push_all(rec: &Recorder, n: u64) {
    for i in 0..n {
        let t = 1_000_000 * i;
        assert!(rec.state(t, &state(i)));
        assert!(rec.command(t, &command(i)));
        assert!(rec.residuals(t, &residuals(i)));
        assert!(rec.behavior(t, &behavior(i)));
        if i % 10 == 0 {
            assert!(rec.link(t, &link(i)));
            assert!(rec.detection(t, &detection(i)));
            assert!(rec.truth(t, &truth(i)));
            assert!(rec.terrain(t, &terrain(i)));
        }
    }
}

fn counts(n: u64) -> TopicCounts {
    let every10 = n.div_ceil(10);
    TopicCounts {
        state: n,
        command: n,
        residuals: n,
        behavior: n,
        link: every10,
        detection: every10,
        truth: every10,
        terrain: every10,
    }
}

#[test]
fn round_trip_every_topic() {
    let dir = TempDir::new("round-trip");
    let path = dir.path("recording.mcap");
    // A tiny queue: Block mode must still record everything.
    let rec = Recorder::create(&path, RecorderConfig::new(8, Overflow::Block)).unwrap();
    let n = 600;
    push_all(&rec, n);
    let stats = rec.finish().unwrap();
    assert_eq!(stats.written, counts(n));
    assert_eq!(stats.dropped, TopicCounts::default());

    let r = Recording::open(&path).unwrap();
    assert!(r.is_complete());
    assert_eq!(*r.dropped(), TopicCounts::default());
    assert_eq!(*r.written(), counts(n));
    let t = |i: u64| 1_000_000 * i;
    assert_eq!(r.states, (0..n).map(|i| (t(i), state(i))).collect::<Vec<_>>());
    assert_eq!(r.commands, (0..n).map(|i| (t(i), command(i))).collect::<Vec<_>>());
    assert_eq!(r.residuals, (0..n).map(|i| (t(i), residuals(i))).collect::<Vec<_>>());
    assert_eq!(r.behavior, (0..n).map(|i| (t(i), behavior(i))).collect::<Vec<_>>());
    let tenth = || (0..n).step_by(10);
    assert_eq!(r.link, tenth().map(|i| (t(i), link(i))).collect::<Vec<_>>());
    assert_eq!(r.detections, tenth().map(|i| (t(i), detection(i))).collect::<Vec<_>>());
    assert_eq!(r.truth, tenth().map(|i| (t(i), truth(i))).collect::<Vec<_>>());
    // NaN ≠ NaN: compare the unknown steps by their bits.
    let bits = |e: &TerrainEstimate| {
        (e.seq, e.steps, e.riser_x.map(f64::to_bits), e.tread_z.map(f64::to_bits))
    };
    let want: Vec<_> = tenth().map(|i| (t(i), bits(&terrain(i)))).collect();
    assert_eq!(r.terrain.iter().map(|(t, e)| (*t, bits(e))).collect::<Vec<_>>(), want);
    // The truth events come back typed.
    let toe = |e: &Event| matches!(e, Event::ToeFirstContact { .. });
    let kinds: Vec<bool> = r.truth.iter().take(4).map(|(_, e)| toe(&e.event)).collect();
    assert_eq!(kinds, [true, false, true, false]);
    assert_eq!(r.truth[0].1.leg(), Some(0));
    assert!(matches!(
        r.truth[0].1.event,
        Event::ToeFirstContact { kind: ContactKind::Riser(1), .. }
    ));
    assert_eq!(r.recorder_metadata()["complete"], "true");
    assert_eq!(r.recorder_metadata()["overflow"], "block");
}

#[test]
fn messages_come_back_in_log_time_order() {
    let sink = GatedSink::new();
    sink.open();
    let rec = Recorder::to_writer(sink.clone(), "mem.mcap", RecorderConfig::default()).unwrap();
    for t in [30u64, 10, 20] {
        rec.push(Record::State(t, state(t)));
    }
    rec.finish().unwrap();
    let r = Recording::from_bytes(&sink.bytes(), "mem.mcap").unwrap();
    assert_eq!(r.states.iter().map(|s| s.0).collect::<Vec<_>>(), [10, 20, 30]);
    assert_eq!(r.states[0].1, state(10));
}

#[test]
fn drop_mode_drops_and_counts_when_the_writer_stalls_and_the_file_says_so() {
    let sink = GatedSink::new();
    let config = RecorderConfig { capacity: 4, ..RecorderConfig::with_overflow(Overflow::Drop) };
    // The writer thread stalls on its first write (the MCAP header) until the gate opens, so
    // it takes nothing from the queue: exactly `capacity` records fit.
    let rec = Recorder::to_writer(sink.clone(), "stalled.mcap", config).unwrap();
    let accepted: Vec<bool> = (0..10).map(|i| rec.state(i, &state(i))).collect();
    assert_eq!(accepted, [true, true, true, true, false, false, false, false, false, false]);
    for i in 0..3 {
        assert!(!rec.command(i, &command(i)));
    }
    assert!(!rec.truth(0, &truth(0)));
    let expect_dropped = TopicCounts { state: 6, command: 3, truth: 1, ..TopicCounts::default() };
    assert_eq!(rec.dropped(), expect_dropped);
    sink.open();
    let stats = rec.finish().unwrap();
    assert_eq!(stats.written, TopicCounts { state: 4, ..TopicCounts::default() });
    assert_eq!(stats.dropped, expect_dropped);

    let r = Recording::from_bytes(&sink.bytes(), "stalled.mcap").unwrap();
    assert!(!r.is_complete());
    assert_eq!(*r.dropped(), expect_dropped);
    assert_eq!(r.states.iter().map(|s| s.1.seq).collect::<Vec<_>>(), [0, 1, 2, 3]);
    assert!(r.commands.is_empty());
    assert_eq!(r.recorder_metadata()["complete"], "false");
    assert_eq!(r.recorder_metadata()["dropped.state"], "6");
}

#[test]
fn block_mode_waits_for_room_and_loses_nothing() {
    let sink = GatedSink::new();
    let config = RecorderConfig { capacity: 4, ..RecorderConfig::with_overflow(Overflow::Block) };
    let rec = Recorder::to_writer(sink.clone(), "blocked.mcap", config).unwrap();
    let handle = rec.handle();
    let producer = std::thread::spawn(move || {
        for i in 0..200 {
            assert!(handle.state(i, &state(i)));
        }
    });
    // While the writer is stalled the producer cannot get past the fifth push.
    std::thread::sleep(Duration::from_millis(50));
    assert!(!producer.is_finished());
    sink.open();
    producer.join().unwrap();
    let stats = rec.finish().unwrap();
    assert_eq!(stats.written.state, 200);
    assert_eq!(stats.dropped.total(), 0);
    let r = Recording::from_bytes(&sink.bytes(), "blocked.mcap").unwrap();
    assert_eq!(r.states.len(), 200);
    assert!(r.is_complete());
}

#[test]
fn a_recorder_dropped_without_finish_still_completes_its_file() {
    let dir = TempDir::new("dropped-recorder");
    let path = dir.path("recording.mcap");
    {
        let rec = Recorder::create(&path, RecorderConfig::with_overflow(Overflow::Block)).unwrap();
        push_all(&rec, 20);
    }
    let r = Recording::open(&path).unwrap();
    assert_eq!(*r.written(), counts(20));
}

fn small_recording() -> Vec<u8> {
    let sink = GatedSink::new();
    sink.open();
    let rec = Recorder::to_writer(
        sink.clone(),
        "small.mcap",
        RecorderConfig::with_overflow(Overflow::Block),
    )
    .unwrap();
    push_all(&rec, 30);
    rec.finish().unwrap();
    sink.bytes()
}

#[test]
fn a_truncated_or_corrupt_file_is_an_error_not_a_panic() {
    let bytes = small_recording();
    assert!(Recording::from_bytes(&bytes, "whole.mcap").is_ok());
    // Every cut near the ends (header, schemas; summary, footer), every 7th in between.
    let n = bytes.len();
    let cuts = (0..n).filter(|c| *c < 2048 || *c + 2048 > n || c % 7 == 0);
    for cut in cuts {
        let err = Recording::from_bytes(&bytes[..cut], "cut.mcap")
            .expect_err(&format!("cut at {cut} of {} read as whole", bytes.len()));
        assert!(err.to_string().contains("cut.mcap"), "{err}");
    }
    // Flipped bits anywhere: an error or a read, never a panic; inside the data they are
    // caught (chunk CRCs, JSON, the recorder's counts).
    let mut caught = 0;
    for at in (0..bytes.len()).step_by(7) {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5a;
        if Recording::from_bytes(&bad, "flipped.mcap").is_err() {
            caught += 1;
        }
    }
    assert!(caught > bytes.len() / 7 / 2, "only {caught} corruptions caught");
}

#[test]
fn errors_name_the_file() {
    let dir = TempDir::new("errors");
    let missing = dir.path("missing.mcap");
    let err = Recording::open(&missing).unwrap_err();
    assert!(matches!(err, RecordingError::Read { .. }), "{err}");
    assert!(err.to_string().contains("missing.mcap"), "{err}");

    let not_mcap = dir.path("notes.txt");
    std::fs::write(&not_mcap, "hello, not an MCAP file at all").unwrap();
    let err = Recording::open(&not_mcap).unwrap_err();
    assert!(matches!(err, RecordingError::Mcap { .. }), "{err}");
    assert!(err.to_string().contains("notes.txt"), "{err}");

    // Valid MCAP files that proprio's recorder did not write.
    let foreign = |name: &str, message: Option<&[u8]>| {
        let path = dir.path(name);
        let mut w = mcap::Writer::new(std::fs::File::create(&path).unwrap()).unwrap();
        let c = w.add_channel(0, "/state", "json", &Default::default()).unwrap();
        if let Some(data) = message {
            let header = mcap::records::MessageHeader {
                channel_id: c,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
        path
    };
    let err = Recording::open(foreign("empty.mcap", None)).unwrap_err();
    assert!(matches!(err, RecordingError::NoRecorderInfo { .. }), "{err}");
    assert!(err.to_string().contains("empty.mcap"), "{err}");
    let err = Recording::open(foreign("odd.mcap", Some(b"{}"))).unwrap_err();
    assert!(matches!(err, RecordingError::Decode { .. }), "{err}");
    assert!(err.to_string().contains("odd.mcap") && err.to_string().contains("/state"), "{err}");

    let err =
        Recorder::create(dir.path("no/such/dir/r.mcap"), RecorderConfig::default()).unwrap_err();
    assert!(matches!(err, RecordingError::Create { .. }), "{err}");
    let err = Recorder::create(
        dir.path("r.mcap"),
        RecorderConfig { capacity: 0, ..RecorderConfig::default() },
    )
    .unwrap_err();
    assert!(err.to_string().contains("capacity"), "{err}");
}

#[test]
fn channels_and_topics() {
    for c in Channel::ALL {
        assert_eq!(Channel::from_topic(c.topic()), Some(c));
        assert_eq!(format!("/{}", c.name()), c.topic());
    }
    assert_eq!(Channel::from_topic("/recorder"), None);
    assert_eq!(proprio_recording::board_time_ns(&state(3)), 3_007_000);
    assert_eq!(proprio_recording::seconds_to_ns(1.5), 1_500_000_000);
    assert_eq!(proprio_recording::seconds_to_ns(-1.0), 0);
    assert_eq!(proprio_recording::seconds_to_ns(f64::NAN), 0);
}

#[test]
fn recorder_and_handles_can_move_to_other_threads() {
    fn send<T: Send>() {}
    fn send_sync_clone<T: Send + Sync + Clone>() {}
    send::<Recorder>();
    send_sync_clone::<proprio_recording::RecorderHandle>();
    send::<Recording>();
}
