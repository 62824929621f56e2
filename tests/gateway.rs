//! The gateway process against a board played by the test itself over a pseudo-terminal, so
//! that every state frame and every reply can be paired: the command timeout, and the refusal
//! of a board speaking another protocol version.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, realtime_slot, unique_prefix, Proc, TempDir};
use proprio_bus::{Bus, Command as BusCommand, State as BusState, Topic, Wake};
use proprio_wire::{encode, Decoder, Frame, Hello, Role, State, Status, MAX_FRAME};
use serialport::{SerialPort, TTYPort};
use std::ffi::OsStr;
use std::io::{Read, Write};
use std::process::Stdio;
use std::time::{Duration, Instant};

/// The test's side of the link: the pty master, a decoder and a frame buffer.
struct Board {
    port: TTYPort,
    _slave: TTYPort,
    path: String,
    decoder: Decoder,
}

impl Board {
    fn new() -> Self {
        let (mut port, slave) = TTYPort::pair().expect("pseudo-terminal pair");
        port.set_timeout(Duration::from_millis(5)).unwrap();
        let path = slave.name().expect("slave path");
        Self { port, _slave: slave, path, decoder: Decoder::new() }
    }

    fn send(&mut self, frame: Frame, seq: u32) {
        let mut out = [0u8; MAX_FRAME];
        let n = encode(&frame, seq, &mut out).unwrap();
        self.port.write_all(&out[..n]).unwrap();
    }

    /// Frames received within `timeout`, stopping at the first one.
    fn receive(&mut self, timeout: Duration) -> Option<Frame> {
        let end = Instant::now() + timeout;
        let mut buf = [0u8; 256];
        while Instant::now() < end {
            let n = match self.port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
                Err(e) => panic!("board side read: {e}"),
            };
            for &b in &buf[..n] {
                if let Some((f, _)) = self.decoder.push(b) {
                    return Some(f);
                }
            }
        }
        None
    }

    fn handshake(&mut self, hello: Hello) {
        let got = self.receive(Duration::from_secs(10)).expect("the gateway's hello");
        assert!(matches!(got, Frame::Hello(h) if h.role == Role::Host), "{got:?}");
        self.send(Frame::Hello(hello), 0);
    }
}

/// The gateway on the board's pty; its stderr piped when the test reads it, else discarded.
fn gateway(board: &Board, prefix: &str, read_stderr: bool) -> Proc {
    gateway_with(board, prefix, read_stderr, &[])
}

/// [`gateway`] with more arguments.
fn gateway_with(board: &Board, prefix: &str, read_stderr: bool, more: &[&OsStr]) -> Proc {
    let mut cmd = proprio();
    cmd.args(["gateway", "--port", &board.path, "--prefix", prefix])
        .arg("--config")
        .arg(config("gateway.toml"))
        .arg("--robot")
        .arg(config("robot.toml"))
        .args(more)
        .stderr(if read_stderr { Stdio::piped() } else { Stdio::null() });
    Proc::spawn("gateway", cmd)
}

fn state_frame(board_time_us: u64) -> Frame {
    let mut s = State { status: Status::ARMED, ..State::default() };
    s.set_supply_v(16.0);
    s.board_time_us = board_time_us;
    s.set_position_rad(&[0.3, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3, -0.3]);
    Frame::State(s)
}

/// Kills the command source while it drives the board and checks every reply after: a
/// command is fresh by the host's clock or by the board's (`board_us`, this board's time field
/// for a state number), never past the hard cap of host time.
fn killed_command_source_is_zeroed(name: &str, board_us: fn(u32) -> u64) {
    let _slot = realtime_slot();
    let prefix = unique_prefix(name);
    let mut board = Board::new();
    let _gw = gateway(&board, &prefix, false);
    board.handshake(Hello::new(Role::Board, 1));

    let bus = Bus::new(&prefix, Wake::Event).unwrap();
    let states = bus.subscriber_with_buffer::<BusState>(Topic::State, 16).unwrap();
    let commands = bus.subscriber_with_buffer::<BusCommand>(Topic::Command, 16).unwrap();
    let mut holder_cmd = proprio();
    holder_cmd.args(["hold", "--prefix", &prefix]).arg("--robot").arg(config("robot.toml"));
    let mut holder = Some(Proc::spawn("hold", holder_cmd));

    let gw: proprio_gateway::GatewayConfig = proprio_config::load(config("gateway.toml")).unwrap();
    let timeout_ns = (gw.safety.command_timeout_ms * 1e6) as u64;
    let hold_max_ns = (gw.safety.command_hold_max_ms * 1e6) as u64;
    let mut received_ns = std::collections::HashMap::new();
    let mut last_computed = 0u64;
    // The newest state a command was computed from.
    let mut last_state = 0u64;
    let mut replies: Vec<(u32, [f64; 8])> = Vec::new();
    let mut killed_at_seq = None;
    for seq in 1..=3000u32 {
        board.send(state_frame(board_us(seq)), seq);
        let reply = loop {
            match board.receive(Duration::from_secs(2)).expect("one command frame per state frame")
            {
                Frame::Command(c) => break c,
                _ => continue,
            }
        };
        replies.push((seq, reply.duty()));
        states
            .drain(|s| {
                received_ns.insert(s.seq as u32, s.received_ns);
            })
            .unwrap();
        commands
            .drain(|c| {
                last_computed = last_computed.max(c.computed_ns);
                last_state = last_state.max(c.state_seq);
            })
            .unwrap();
        let driving = reply.duty().iter().any(|&d| d != 0.0);
        if killed_at_seq.is_none() && driving && seq > 200 {
            holder.take(); // SIGKILL, reaped
            killed_at_seq = Some(seq);
        }
        if let Some(k) = killed_at_seq {
            if seq > k + 300 {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let killed_at = killed_at_seq.expect("the holder's commands never reached the board");
    commands
        .drain(|c| {
            last_computed = last_computed.max(c.computed_ns);
            last_state = last_state.max(c.state_seq);
        })
        .unwrap();
    assert!(replies[..killed_at as usize].iter().any(|(_, d)| d.iter().any(|&x| x != 0.0)));
    let last_state_us = board_us(last_state as u32);
    let mut checked = 0;
    for (seq, duty) in &replies {
        let Some(&rx) = received_ns.get(seq) else { continue };
        let host_age_ns = rx.saturating_sub(last_computed);
        let board_age_ns = board_us(*seq).saturating_sub(last_state_us) * 1000;
        let stale =
            host_age_ns > hold_max_ns || (host_age_ns > timeout_ns && board_age_ns > timeout_ns);
        if rx > last_computed && stale {
            assert_eq!(
                duty,
                &[0.0; 8],
                "state {seq} arrived {} µs after the last command and was answered with PWM",
                host_age_ns / 1000
            );
            checked += 1;
        }
    }
    assert!(checked > 200, "too few replies after the timeout to judge ({checked})");
}

/// The gateway waiting for each state's own command (`--answer-wait-us 500`) against a
/// `proprio hold`: its report's lag histogram counts every state answered once — lags for the
/// fresh commands, `none` for the zeroed ones. How many come within the wait depends on this
/// machine's load, so no share of same-cycle answers is asserted.
#[test]
fn the_lag_histogram_counts_every_state_answered_once() {
    let _slot = realtime_slot();
    let prefix = unique_prefix("lag");
    let dir = TempDir::new("gateway-lag");
    let report = dir.path("gateway.json");
    let mut board = Board::new();
    let more =
        ["--answer-wait-us".as_ref(), "500".as_ref(), "--report".as_ref(), report.as_os_str()];
    let mut gw = gateway_with(&board, &prefix, false, &more);
    board.handshake(Hello::new(Role::Board, 1));
    let mut holder_cmd = proprio();
    holder_cmd.args(["hold", "--prefix", &prefix]).arg("--robot").arg(config("robot.toml"));
    let _holder = Proc::spawn("hold", holder_cmd);

    const STATES: u32 = 1500;
    let mut driving = 0u64;
    for seq in 1..=STATES {
        board.send(state_frame(u64::from(seq) * 1000), seq);
        let reply = loop {
            match board.receive(Duration::from_secs(2)).expect("one command frame per state frame")
            {
                Frame::Command(c) => break c,
                _ => continue,
            }
        };
        driving += u64::from(reply.duty().iter().any(|&d| d != 0.0));
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(gw.stop(Duration::from_secs(10)).success());
    let r: proprio_gateway::GatewayReport =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let lag = r.command_lag;
    assert!(driving > 0, "the holder's commands never reached the board");
    assert_eq!(lag.answered(), u64::from(STATES), "{lag:?}");
    // Every frame sent answered a state, but the disarm at exit.
    assert_eq!(r.commands_sent, lag.answered() + 1, "{r:?}");
    assert_eq!(lag.none, r.commands_zeroed_by_timeout, "{r:?}");
    assert!(lag.with_command() >= driving, "{lag:?}, {driving} replies with PWM");
    assert!(r.answers_waited_out <= u64::from(STATES));
}

#[test]
fn killed_command_source_gives_zero_pwm_within_the_command_timeout() {
    killed_command_source_is_zeroed("cmd-timeout", |seq| u64::from(seq) * 1000);
}

#[test]
fn a_frozen_board_clock_holds_a_dead_sources_pwm_no_longer_than_the_cap() {
    // The board's time field stops at state 100, long before the source dies.
    killed_command_source_is_zeroed("frozen-clock", |seq| u64::from(seq.min(100)) * 1000);
}

#[test]
fn a_slow_board_clock_holds_a_dead_sources_pwm_no_longer_than_the_cap() {
    // A tenth of real speed: 10 ms of board time would be 100 ms of host time.
    killed_command_source_is_zeroed("slow-clock", |seq| u64::from(seq) * 100);
}

#[test]
fn a_board_of_another_protocol_version_is_refused_with_a_clear_message() {
    let _slot = realtime_slot();
    let prefix = unique_prefix("version");
    let mut board = Board::new();
    let mut gw = gateway(&board, &prefix, true);
    let mut hello = Hello::new(Role::Board, 1);
    hello.version = proprio_wire::PROTOCOL_VERSION + 1;
    board.handshake(hello);
    let status = gw.wait(Duration::from_secs(10)).expect("the gateway should exit");
    assert!(!status.success());
    // Nothing after the refusal: a board of another version could misread any command.
    while let Some(frame) = board.receive(Duration::from_millis(200)) {
        assert!(!matches!(frame, Frame::Command(_)), "a command was sent to a refused board");
    }
    let mut err = String::new();
    gw.child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(err.contains("refusing the board") && err.contains("version"), "{err}");
}

#[test]
fn a_missing_port_is_named_and_retried_until_stopped() {
    let prefix = unique_prefix("missing-port");
    let path = format!("/dev/proprio-no-such-port-{}", std::process::id());
    let mut cmd = proprio();
    cmd.args(["gateway", "--port", &path, "--prefix", &prefix])
        .arg("--config")
        .arg(config("gateway.toml"))
        .arg("--robot")
        .arg(config("robot.toml"))
        .stderr(Stdio::piped());
    let mut gw = Proc::spawn("gateway", cmd);
    // It keeps retrying (with backoff) rather than exiting...
    assert!(gw.wait(Duration::from_millis(800)).is_none(), "the gateway gave up on a missing port");
    // ...and stops cleanly when asked.
    assert!(gw.stop(Duration::from_secs(5)).success());
    let mut err = String::new();
    gw.child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let retries = err.matches("cannot open serial port").count();
    assert!(retries >= 2 && err.contains(&path), "{retries} retries logged:\n{err}");
}

#[test]
fn a_board_gone_silent_is_named_and_asked_for_its_hello_again() {
    let _slot = realtime_slot();
    let prefix = unique_prefix("silent-board");
    let mut board = Board::new();
    let mut gw = gateway(&board, &prefix, true);
    board.handshake(Hello::new(Role::Board, 1));
    for seq in 1..=50u32 {
        board.send(state_frame(u64::from(seq) * 1000), seq);
        std::thread::sleep(Duration::from_millis(1));
    }
    // Silence: the gateway answers what it got, then asks for a hello again.
    let gw_cfg: proprio_gateway::GatewayConfig =
        proprio_config::load(config("gateway.toml")).unwrap();
    let silence = Duration::from_secs_f64(gw_cfg.serial.silence_timeout_ms * 1e-3);
    let end = Instant::now() + silence * 4 + Duration::from_secs(5);
    let mut hello_again = false;
    while Instant::now() < end {
        match board.receive(Duration::from_millis(50)) {
            Some(Frame::Hello(h)) if h.role == Role::Host => {
                hello_again = true;
                break;
            }
            _ => {}
        }
    }
    assert!(hello_again, "no new hello after {silence:?} of silence");
    // The rebooted board answers; its states are served again.
    board.send(Frame::Hello(Hello::new(Role::Board, 1)), 0);
    let mut answered = false;
    for seq in 1..=100u32 {
        board.send(state_frame(u64::from(seq) * 1000), seq);
        if matches!(board.receive(Duration::from_millis(100)), Some(Frame::Command(_))) {
            answered = true;
            break;
        }
    }
    assert!(answered, "states after the new handshake are not answered");
    assert!(gw.stop(Duration::from_secs(5)).success());
    let mut err = String::new();
    gw.child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(err.contains("went silent"), "{err}");
}
