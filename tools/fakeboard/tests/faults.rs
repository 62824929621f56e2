//! Fault injection against the board's own record: counts match the rates, the counters are
//! exactly consistent, and a host decoder gets exactly the frames the record says arrived
//! intact — never a corrupted one.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use std::collections::BTreeMap;

use common::{arm_and_clear, command, robot, Host};
use proprio_fakeboard::{
    Board, BoardConfig, BoardCounters, FaultConfig, Inbound, SentFrame, SentLog, Stall,
};
use proprio_wire::Kind;

const TICKS: u32 = 1000;

struct Run {
    counters: BoardCounters,
    host: Host,
    sent: Vec<SentFrame>,
    empty_ticks: Vec<u64>,
    log: String,
}

fn run(faults: FaultConfig, seed: u64) -> Run {
    let robot = robot();
    let config = BoardConfig { seed, faults, ..BoardConfig::default() };
    let mut board = Board::new(&robot, &config).unwrap();
    let mut host = Host::default();
    let mut sent = Vec::new();
    let mut empty_ticks = Vec::new();
    let mut log = SentLog::new(Vec::new()).unwrap();
    for k in 0..TICKS {
        let t = board.tick([command(&[0.0; 8], arm_and_clear(), k, &board)]);
        host.feed(&t);
        for f in t.frames {
            log.record(f).unwrap();
            if !f.dropped {
                assert_eq!(f.len, f.kind.wire_len());
                assert!(f.offset + f.len <= t.bytes.len());
            }
        }
        sent.extend_from_slice(t.frames);
        if t.bytes.is_empty() {
            empty_ticks.push(t.board_time_us / 1000);
        }
    }
    Run {
        counters: *board.counters(),
        host,
        sent,
        empty_ticks,
        log: String::from_utf8(log.into_inner()).unwrap(),
    }
}

/// The invariants that hold for any fault configuration.
fn check_consistency(r: &Run) {
    let c = &r.counters;
    assert_eq!(c.ticks, u64::from(TICKS));
    assert_eq!(c.state_frames, c.ticks - c.stall_ticks);
    assert_eq!(c.frames_sent + c.frames_dropped, c.state_frames + c.hello_frames);
    let copies = r.sent.iter().filter(|f| !f.dropped).count() as u64;
    assert_eq!(copies, c.frames_sent + c.frames_duplicated);
    let corrupted = r.sent.iter().filter(|f| f.corrupted).count() as u64;
    assert_eq!(corrupted, c.frames_corrupted);
    assert_eq!(r.sent.iter().filter(|f| f.dropped).count() as u64, c.frames_dropped);
    // The host decodes exactly the intact copies, and each matches what the board sent.
    let intact: Vec<&SentFrame> = r.sent.iter().filter(|f| !f.dropped && !f.corrupted).collect();
    let decoded = r.host.decoder.stats().frames_ok;
    assert_eq!(decoded, intact.len() as u64);
    assert_eq!(decoded, c.frames_sent + c.frames_duplicated - c.frames_corrupted);
    let mut by_seq: BTreeMap<u32, Vec<&SentFrame>> = BTreeMap::new();
    for f in &r.sent {
        by_seq.entry(f.seq).or_default().push(f);
    }
    for (seq, state) in &r.host.states {
        let copies = &by_seq[seq];
        assert!(
            copies.iter().any(|f| !f.corrupted
                && !f.dropped
                && f.kind == Kind::State
                && f.position_urad == state.position_urad
                && f.board_time_us == state.board_time_us),
            "decoded frame {seq} matches an intact copy the board sent"
        );
    }
    // The log has a header and one line per copy tried.
    assert_eq!(r.log.lines().count(), 1 + r.sent.len());
}

#[test]
fn a_clean_link_delivers_every_frame() {
    let r = run(FaultConfig::default(), 1);
    check_consistency(&r);
    let c = &r.counters;
    assert_eq!(c.frames_sent, u64::from(TICKS) + 1, "the states and the start-up Hello");
    assert_eq!(c.frames_dropped + c.frames_duplicated + c.frames_corrupted, 0);
    assert_eq!(r.host.decoder.stats().rejected(), 0);
    let seqs: Vec<u32> = r.host.states.iter().map(|(s, _)| *s).collect();
    assert_eq!(seqs, (1..=TICKS).collect::<Vec<_>>());
}

#[test]
fn half_the_frames_dropped() {
    let r = run(FaultConfig { drop_rate: 0.5, ..FaultConfig::default() }, 2);
    check_consistency(&r);
    let c = &r.counters;
    // Binomial(1001, 0.5): σ ≈ 16; ±5σ.
    assert!((420..=580).contains(&c.frames_dropped), "{}", c.frames_dropped);
    assert_eq!(c.frames_sent + c.frames_dropped, c.ticks + 1);
    assert_eq!(r.host.decoder.stats().rejected(), 0);
    // Dropped frames use up their sequence number: the gaps are exactly the drops.
    let received = r.host.states.len() + r.host.hellos.len();
    assert_eq!(received as u64, c.frames_sent);
}

#[test]
fn duplicates_repeat_the_sequence_number() {
    let r = run(FaultConfig { duplicate_rate: 0.2, ..FaultConfig::default() }, 3);
    check_consistency(&r);
    let c = &r.counters;
    assert!((120..=280).contains(&c.frames_duplicated), "{}", c.frames_duplicated);
    let repeats =
        r.host.states.windows(2).filter(|w| w[0].0 == w[1].0 && w[0].1 == w[1].1).count() as u64;
    assert_eq!(repeats + u64::from(r.host.hellos.len() == 2), c.frames_duplicated);
}

#[test]
fn corrupted_frames_never_reach_the_host() {
    let r = run(FaultConfig { corrupt_rate: 2e-3, ..FaultConfig::default() }, 4);
    check_consistency(&r);
    let c = &r.counters;
    // 132 bytes per frame: P(corrupted) = 1 − (1 − 0.002)^132 ≈ 0.23.
    assert!((150..=320).contains(&c.frames_corrupted), "{}", c.frames_corrupted);
    assert!(c.bytes_corrupted >= c.frames_corrupted);
    let rejected = r.host.decoder.stats().rejected();
    assert!(rejected > 0 && rejected <= c.bytes_corrupted + c.frames_corrupted);
}

#[test]
fn garbage_between_frames_costs_no_frame() {
    let r = run(FaultConfig { garbage_rate: 0.3, ..FaultConfig::default() }, 5);
    check_consistency(&r);
    let c = &r.counters;
    assert!((220..=380).contains(&c.garbage_bursts), "{}", c.garbage_bursts);
    assert!(c.garbage_bytes >= c.garbage_bursts && c.garbage_bytes <= 64 * c.garbage_bursts);
    assert_eq!(r.host.decoder.stats().frames_ok, c.frames_sent);
    let frame_bytes: u64 = r.sent.iter().map(|f| f.len as u64).sum();
    assert_eq!(c.bytes_out, frame_bytes + c.garbage_bytes);
}

#[test]
fn a_stall_sends_nothing_for_its_length() {
    let r = run(
        FaultConfig {
            stall: Some(Stall { at_ms: 300, ms: 120 }),
            garbage_rate: 0.1,
            ..FaultConfig::default()
        },
        6,
    );
    check_consistency(&r);
    assert_eq!(r.counters.stall_ticks, 120);
    assert_eq!(r.empty_ticks, (300..420).collect::<Vec<_>>());
    // A stalled board builds no frames: sequence numbers continue, board time jumps.
    let around: Vec<_> = r
        .host
        .states
        .windows(2)
        .filter(|w| w[1].1.board_time_us - w[0].1.board_time_us > 1000)
        .map(|w| (w[0].0, w[1].0, w[0].1.board_time_us, w[1].1.board_time_us))
        .collect();
    assert_eq!(around.len(), 1);
    let (s0, s1, t0, t1) = around[0];
    assert_eq!(s1, s0 + 1);
    assert_eq!((t0, t1), (299_000, 420_000));
}

#[test]
fn all_faults_at_once_stay_consistent() {
    for seed in 0..4 {
        let r = run(
            FaultConfig {
                corrupt_rate: 1e-3,
                drop_rate: 0.1,
                duplicate_rate: 0.1,
                garbage_rate: 0.1,
                stall: Some(Stall { at_ms: 500, ms: 30 }),
            },
            seed,
        );
        check_consistency(&r);
    }
}

#[test]
fn sent_log_lines_have_the_documented_columns() {
    let r = run(FaultConfig { drop_rate: 0.1, corrupt_rate: 1e-3, ..FaultConfig::default() }, 7);
    let mut lines = r.log.lines();
    assert_eq!(
        lines.next(),
        Some("seq,board_time_us,corrupted,dropped,p0,p1,p2,p3,p4,p5,p6,p7,kind")
    );
    for (line, f) in lines.zip(&r.sent) {
        let cols: Vec<&str> = line.split(',').collect();
        assert_eq!(cols.len(), 13);
        assert_eq!(cols[0].parse::<u32>().unwrap(), f.seq);
        assert_eq!(cols[1].parse::<u64>().unwrap(), f.board_time_us);
        assert_eq!(cols[2], if f.corrupted { "1" } else { "0" });
        assert_eq!(cols[3], if f.dropped { "1" } else { "0" });
        for m in 0..8 {
            assert_eq!(cols[4 + m].parse::<i32>().unwrap(), f.position_urad[m]);
        }
    }
}

#[test]
fn decode_errors_of_the_receive_side_are_counted() {
    let robot = robot();
    let mut board = Board::new(&robot, &BoardConfig::default()).unwrap();
    let mut decoder = proprio_wire::Decoder::new();
    decoder.feed(&[0, 1, 2, 3, 0], |_, _| {});
    board.tick([Inbound::RxStats(decoder.stats())]);
    assert_eq!(board.counters().rx.malformed + board.counters().rx.crc_errors, 1);
}
