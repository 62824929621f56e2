//! The gateway's functional core against hand-made board frames.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::{Command as BusCommand, State as BusState};
use proprio_config::{HardwareMap, Joint, MotorMap};
use proprio_gateway::{Inbound, Limits, Link, Reply};
use proprio_wire::{
    encode, Command, CommandFlags, Decoder, Frame, Hello, Role, State, Status, MAX_FRAME,
};

const MS: u64 = 1_000_000;

/// Channel c drives model motor 7 − c, odd channels reversed, offsets 0.1·c.
fn map() -> HardwareMap {
    let entries: Vec<MotorMap> = (0..8)
        .map(|c| {
            let m = 7 - c;
            MotorMap {
                channel: c,
                leg: m / 2,
                joint: if m % 2 == 0 { Joint::Theta0 } else { Joint::Theta1 },
                direction: if c % 2 == 1 { -1 } else { 1 },
                offset: 0.1 * c as f64,
            }
        })
        .collect();
    HardwareMap::new(&entries).unwrap()
}

fn link() -> Link {
    Link::new(map(), LIMITS)
}

/// A 5 ms command timeout and a 30 ms hard cap.
const LIMITS: Limits = Limits {
    command_timeout_ns: 5 * MS,
    command_hold_max_ns: 30 * MS,
    max_pwm: 1.0,
    i_max: 60.0,
    r: 0.18,
};

/// Feeds states `seqs` whose board time is `board_us(seq)`, each arriving at host time
/// `seq` ms, and answers each with `latest`; returns the host time of the first stale reply.
fn first_stale(
    l: &mut Link,
    latest: &BusCommand,
    seqs: std::ops::RangeInclusive<u32>,
    board_us: impl Fn(u32) -> u64,
) -> Option<u64> {
    let mut out = [0u8; MAX_FRAME];
    for seq in seqs {
        let mut s = state(0);
        s.board_time_us = board_us(seq);
        let now = MS * u64::from(seq);
        feed(l, &frame(Frame::State(s), seq), now);
        let (n, why) = l.answer(&at(now), Some(latest), now, &mut out).unwrap();
        if why == Reply::Stale {
            assert_eq!(decode_command(&out[..n]).duty(), [0.0; 8]);
            return Some(now);
        }
    }
    None
}

/// A bus state received at host time `ns`, to answer.
fn at(ns: u64) -> BusState {
    BusState { received_ns: ns, ..BusState::default() }
}

fn frame(f: Frame, seq: u32) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME];
    let n = encode(&f, seq, &mut out).unwrap();
    out[..n].to_vec()
}

fn board_hello() -> Vec<u8> {
    frame(Frame::Hello(Hello::new(Role::Board, 7)), 0)
}

fn state(last_command_seq: u32) -> State {
    let mut s = State { last_command_seq, status: Status::ARMED, ..State::default() };
    s.set_position_rad(&[0.5, -0.4, 0.3, -0.2, 0.1, 0.0, -0.1, 0.2]);
    s.set_velocity_rad_s(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
    s.set_supply_v(16.0);
    s.board_time_us = 1234;
    s
}

/// Feeds bytes and collects what came out.
fn feed(link: &mut Link, bytes: &[u8], now: u64) -> Vec<Inbound> {
    let mut got = Vec::new();
    link.feed(bytes, now, |_, i| got.push(i));
    got
}

fn handshaken() -> Link {
    let mut l = link();
    let got = feed(&mut l, &board_hello(), 0);
    assert!(matches!(got[..], [Inbound::Hello { verdict: Ok(()), .. }]));
    l
}

fn decode_command(bytes: &[u8]) -> Command {
    let mut d = Decoder::new();
    let mut out = None;
    d.feed(bytes, |f, _| {
        if let Frame::Command(c) = f {
            out = Some(c);
        }
    });
    out.expect("a command frame")
}

fn command(pwm: [f64; 8], computed_ns: u64) -> BusCommand {
    BusCommand { seq: 1, pwm, arm: 1, rearm: 0, state_seq: 0, computed_ns }
}

#[test]
fn states_are_mapped_to_model_angles() {
    let mut l = handshaken();
    let got = feed(&mut l, &frame(Frame::State(state(0)), 10), 42);
    let [Inbound::State(s)] = got[..] else { panic!("{got:?}") };
    let raw = state(0);
    let (theta, dtheta) = map().to_model(&raw.position_rad(), &raw.velocity_rad_s());
    assert_eq!(s.theta, theta);
    assert_eq!(s.dtheta, dtheta);
    // Channel 1 is model motor 6, reversed, offset 0.1: θ6 = −(−0.4 − 0.1).
    assert!((s.theta[6] - 0.5).abs() < 1e-6);
    assert_eq!((s.seq, s.board_time_us, s.received_ns), (10, 1234, 42));
    assert_eq!(s.supply_v, 16.0);
}

#[test]
fn nothing_is_published_before_the_board_hello() {
    let mut l = link();
    assert_eq!(feed(&mut l, &frame(Frame::State(state(0)), 1), 0), [Inbound::BeforeHello]);
    assert!(!l.hello_ok());
}

#[test]
fn a_board_of_another_protocol_version_is_refused() {
    let mut l = link();
    let mut hello = Hello::new(Role::Board, 1);
    hello.version += 1;
    let got = feed(&mut l, &frame(Frame::Hello(hello), 0), 0);
    let [Inbound::Hello { verdict: Err(e), .. }] = got[..] else { panic!("{got:?}") };
    assert!(e.to_string().contains("version"), "{e}");
    assert!(!l.hello_ok());
}

#[test]
fn fresh_commands_are_clamped_and_mapped_to_raw() {
    let mut l = handshaken();
    feed(&mut l, &frame(Frame::State(state(0)), 1), 10 * MS);
    let mut out = [0u8; MAX_FRAME];
    let pwm = [0.9, -0.9, 0.1, f64::NAN, 0.5, -0.2, 0.3, 1.0];
    let (n, why) = l.answer(&at(10 * MS), Some(&command(pwm, 9 * MS)), 10 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Command);
    let c = decode_command(&out[..n]);
    assert_eq!(c.flags, CommandFlags::ARM);
    // The current limit at 16 V: 60·0.18/16 = 0.675; NaN → 0.
    let limit = 0.675;
    let model: Vec<f64> =
        pwm.iter().map(|&x| if x.is_nan() { 0.0 } else { x.clamp(-limit, limit) }).collect();
    let expect = map().pwm_to_raw(&model.try_into().unwrap());
    for (got, want) in c.duty().iter().zip(expect) {
        assert!((got - want).abs() < 1e-4, "{:?} vs {expect:?}", c.duty());
    }
}

#[test]
fn stale_or_missing_commands_give_zero_pwm() {
    let mut l = handshaken();
    feed(&mut l, &frame(Frame::State(state(0)), 1), 0);
    let mut out = [0u8; MAX_FRAME];
    let (n, why) = l.answer(&at(20 * MS), None, 20 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Stale);
    assert_eq!(decode_command(&out[..n]), Command::DISARMED);
    // 6 ms old with a 5 ms timeout: stale, zero PWM, but still armed.
    let (n, why) =
        l.answer(&at(20 * MS), Some(&command([0.3; 8], 14 * MS)), 20 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Stale);
    let c = decode_command(&out[..n]);
    assert_eq!((c.duty(), c.flags), ([0.0; 8], CommandFlags::ARM));
    // 4 ms old: fresh.
    let (_, why) =
        l.answer(&at(20 * MS), Some(&command([0.3; 8], 16 * MS)), 20 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Command);
    // From the future (another clock?): not trusted.
    let (_, why) =
        l.answer(&at(20 * MS), Some(&command([0.3; 8], 30 * MS)), 20 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Stale);
    assert_eq!(l.health(true).commands_zeroed_by_timeout, 3);
}

#[test]
fn a_command_from_a_recent_state_by_the_board_clock_is_fresh_however_late_the_host() {
    let mut l = handshaken();
    let mut out = [0u8; MAX_FRAME];
    let mut s = state(0);
    for seq in 1..=10u32 {
        s.board_time_us = 1000 * u64::from(seq);
        feed(&mut l, &frame(Frame::State(s), seq), MS * u64::from(seq));
    }
    // Computed from state 9 (1 board ms before state 10) but 30 host ms ago: the host
    // stalled, and the board with it.
    let mut c = command([0.3; 8], 0);
    c.state_seq = 9;
    let (_, why) = l.answer(&at(30 * MS), Some(&c), 30 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Command);
    // From state 4, 6 board ms and 30 host ms ago: stale by both clocks.
    c.state_seq = 4;
    let (_, why) = l.answer(&at(30 * MS), Some(&c), 30 * MS, &mut out).unwrap();
    assert_eq!(why, Reply::Stale);
    // A state this link never saw (or one from before the port reopened) proves nothing.
    c.state_seq = 11;
    assert_eq!(l.answer(&at(30 * MS), Some(&c), 30 * MS, &mut out).unwrap().1, Reply::Stale);
    c.state_seq = 9;
    l.restart();
    assert_eq!(l.answer(&at(30 * MS), Some(&c), 30 * MS, &mut out).unwrap().1, Reply::Stale);
}

#[test]
fn disarm_and_rearm_reach_the_board_flags() {
    let mut l = handshaken();
    let mut out = [0u8; MAX_FRAME];
    let mut c = command([0.2; 8], 0);
    c.arm = 0;
    let (n, why) = l.answer(&at(MS), Some(&c), MS, &mut out).unwrap();
    assert_eq!((why, decode_command(&out[..n])), (Reply::Disarmed, Command::DISARMED));
    c.arm = 1;
    c.rearm = 1;
    let (n, _) = l.answer(&at(MS), Some(&c), MS, &mut out).unwrap();
    assert_eq!(decode_command(&out[..n]).flags, CommandFlags::ARM | CommandFlags::CLEAR_TIMEOUT);
}

#[test]
fn gaps_duplicates_and_corruption_are_counted_not_published() {
    let mut l = handshaken();
    let mut stream = Vec::new();
    for seq in [1u32, 2, 2, 5, 6] {
        stream.extend(frame(Frame::State(state(0)), seq));
    }
    let mut bad = frame(Frame::State(state(0)), 7);
    bad[20] ^= 0x10;
    stream.extend(bad);
    stream.extend(frame(Frame::State(state(0)), 8));
    let got = feed(&mut l, &stream, 0);
    let seqs: Vec<u64> = got
        .iter()
        .filter_map(|i| if let Inbound::State(s) = i { Some(s.seq) } else { None })
        .collect();
    assert_eq!(seqs, [1, 2, 5, 6, 8]);
    let h = l.health(true);
    assert_eq!((h.duplicates, h.seq_gaps, h.crc_errors + h.malformed), (1, 3, 1));
    assert_eq!(h.frames_ok, 7, "the hello and six intact state frames");
}

#[test]
fn round_trip_and_frame_in_to_out_are_measured() {
    let mut l = handshaken();
    let mut out = [0u8; MAX_FRAME];
    // The gateway answers state 1 with command seq 1 at t = 1 ms + 30 µs.
    feed(&mut l, &frame(Frame::State(state(0)), 1), MS);
    l.answer(&at(MS), None, MS + 30_000, &mut out).unwrap();
    // The board reports command 1 applied in the state that arrives at 2 ms.
    feed(&mut l, &frame(Frame::State(state(1)), 2), 2 * MS);
    let h = l.health(true);
    assert_eq!(h.commands_sent, 1);
    assert_eq!(h.frame_in_to_out_us.count, 1);
    assert_eq!(h.frame_in_to_out_us.p50, 30.0);
    assert_eq!(h.round_trip_us.count, 1);
    assert_eq!(h.round_trip_us.max, 970.0);
}

#[test]
fn restart_requires_a_new_hello() {
    let mut l = handshaken();
    l.restart();
    assert!(!l.hello_ok());
    assert_eq!(feed(&mut l, &frame(Frame::State(state(0)), 3), 0), [Inbound::BeforeHello]);
}

/// The last command of a source that died at host time 10 ms, computed from state 10.
fn dead_source_command() -> BusCommand {
    let mut c = command([0.3; 8], 10 * MS);
    c.state_seq = 10;
    c
}

#[test]
fn a_frozen_board_clock_never_holds_a_dead_sources_command_past_the_cap() {
    let mut l = handshaken();
    let c = dead_source_command();
    // The board's time field stops advancing at state 10: by its clock every later state is
    // as old as the command's, so only the host-time cap ends the command.
    let stale_at = first_stale(&mut l, &c, 10..=2000, |seq| 1000 * u64::from(seq.min(10)));
    assert_eq!(stale_at, Some(10 * MS + LIMITS.command_hold_max_ns + MS));
}

#[test]
fn a_slow_board_clock_never_holds_a_dead_sources_command_past_the_cap() {
    let mut l = handshaken();
    let c = dead_source_command();
    // A board clock at a tenth of real speed would excuse 50 host ms at a 5 ms timeout.
    let stale_at = first_stale(&mut l, &c, 10..=2000, |seq| 100 * u64::from(seq));
    assert_eq!(stale_at, Some(10 * MS + LIMITS.command_hold_max_ns + MS));
}

#[test]
fn a_dead_source_on_a_true_board_clock_is_stale_after_the_timeout() {
    let mut l = handshaken();
    let c = dead_source_command();
    let stale_at = first_stale(&mut l, &c, 10..=2000, |seq| 1000 * u64::from(seq));
    assert_eq!(stale_at, Some(10 * MS + LIMITS.command_timeout_ns + MS));
}

#[test]
fn the_disarm_frame_is_sent_not_a_timeout() {
    let mut l = handshaken();
    let mut out = [0u8; MAX_FRAME];
    let n = l.disarm_frame(MS, &mut out).unwrap();
    assert_eq!(decode_command(&out[..n]), Command::DISARMED);
    let h = l.health(true);
    assert_eq!((h.commands_sent, h.commands_zeroed_by_timeout), (1, 0));
    assert_eq!(h.frame_in_to_out_us.count, 0, "answered no state");
}

#[test]
fn the_lag_is_one_tick_for_the_command_of_the_state_answered_and_two_for_the_one_before() {
    assert_eq!(proprio_gateway::lag_ticks(10, 10), 1);
    assert_eq!(proprio_gateway::lag_ticks(10, 9), 2);
    assert_eq!(proprio_gateway::lag_ticks(10, 3), 8);
    // A command from a state after the one answered (a board that restarted its numbering).
    assert_eq!(proprio_gateway::lag_ticks(10, 11), 0);
    assert_eq!(proprio_gateway::lag_ticks(10, 500), 0);
    // A source that leaves state_seq 0.
    assert_eq!(proprio_gateway::lag_ticks(10, 0), 11);
    assert_eq!(proprio_gateway::lag_ticks(u64::MAX, 0), u64::MAX);
}

#[test]
fn every_answer_counts_in_the_lag_histogram_once() {
    let mut l = handshaken();
    let mut out = [0u8; MAX_FRAME];
    let mut answer = |l: &mut Link, seq: u64, c: Option<BusCommand>| {
        let now = seq * MS;
        let s = BusState { seq, received_ns: now, ..BusState::default() };
        l.answer(&s, c.as_ref(), now, &mut out).unwrap().1
    };
    let from = |state_seq: u64, computed_ns: u64| BusCommand {
        state_seq,
        ..command([0.1; 8], computed_ns)
    };
    // No command yet: no lag, counted as none (and zeroed).
    assert_eq!(answer(&mut l, 1, None), Reply::Stale);
    // The newest command, of the state before: 2 ticks; the state's own: 1 tick.
    for seq in 2..=11 {
        assert_eq!(answer(&mut l, seq, Some(from(seq - 1, seq * MS))), Reply::Command);
    }
    for seq in 12..=14 {
        assert_eq!(answer(&mut l, seq, Some(from(seq, seq * MS))), Reply::Command);
    }
    // A disarming fresh command has its lag too.
    let off = BusCommand { arm: 0, ..from(13, 15 * MS) };
    assert_eq!(answer(&mut l, 15, Some(off)), Reply::Disarmed);
    // 20 ticks late but fresh by the host's clock: beyond the histogram.
    assert_eq!(answer(&mut l, 40, Some(from(20, 40 * MS))), Reply::Command);
    // Stale: none, whatever the state it came from.
    assert_eq!(answer(&mut l, 60, Some(from(59, 40 * MS))), Reply::Stale);
    let h = l.health(true);
    let lag = h.command_lag;
    assert_eq!(lag.ticks, [0, 3, 10, 1, 0, 0, 0, 0]);
    assert_eq!((lag.beyond, lag.none), (1, 2));
    assert_eq!(lag.none, h.commands_zeroed_by_timeout);
    assert_eq!(lag.answered(), h.commands_sent);
    // The disarm at exit answers no state: not counted.
    l.disarm_frame(70 * MS, &mut out).unwrap();
    let h = l.health(true);
    assert_eq!((h.commands_sent, h.command_lag.answered()), (18, 17));
    // The shell's waits that ran out.
    assert_eq!(h.answers_waited_out, 0);
    l.answer_waited_out();
    assert_eq!(l.health(true).answers_waited_out, 1);
}
