//! The built `proprio-fakeboard` binary on a pseudo-terminal: the `PTY <path>` line, state
//! frames and Hellos on the wire, commands round-tripping, the sent log against what a host
//! decoded, the report, and SIGTERM. Guard timeouts only stop a hung test; nothing here
//! asserts how long anything took.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command as Process, Stdio};
use std::time::{Duration, Instant};

use proprio_wire::{
    encode, Command, CommandFlags, Decoder, Frame, Hello, Role, State, Status, MAX_FRAME,
    PROTOCOL_VERSION,
};
use serialport::{SerialPort, TTYPort};

const GUARD: Duration = Duration::from_secs(30);

/// Kills the board if a test fails before it exits.
struct Board {
    child: Child,
    /// Held so the board's stdout stays open.
    _stdout: Option<BufReader<ChildStdout>>,
    pty: String,
}

impl Drop for Board {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn robot_toml() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robot.toml")
}

fn start(args: &[&str]) -> Board {
    let mut child = Process::new(env!("CARGO_BIN_EXE_proprio-fakeboard"))
        .arg("--robot")
        .arg(robot_toml())
        .args(args)
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the board starts");
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).expect("a line on stdout");
    let pty = line
        .strip_prefix("PTY ")
        .unwrap_or_else(|| panic!("first line is `PTY <path>`, got {line:?}"))
        .trim_end()
        .to_owned();
    assert!(Path::new(&pty).exists(), "{pty} exists");
    Board { child, _stdout: Some(stdout), pty }
}

fn open(path: &str) -> TTYPort {
    serialport::new(path, 3_000_000)
        .timeout(Duration::from_millis(50))
        .open_native()
        .expect("the pseudo-terminal opens")
}

fn send(port: &mut TTYPort, frame: Frame, seq: u32) {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(&frame, seq, &mut buf).unwrap();
    port.write_all(&buf[..n]).unwrap();
}

#[derive(Default)]
struct Seen {
    decoder: Decoder,
    states: Vec<(u32, State)>,
    hellos: Vec<(u32, Hello)>,
}

impl Seen {
    /// Reads and decodes until `done` holds; false if the board went away first.
    fn read_until(&mut self, port: &mut TTYPort, mut done: impl FnMut(&Seen) -> bool) -> bool {
        let start = Instant::now();
        let mut buf = [0u8; 4096];
        while !done(self) {
            assert!(start.elapsed() < GUARD, "guard timeout");
            match port.read(&mut buf) {
                Ok(0) => return false,
                Ok(n) => {
                    let (states, hellos) = (&mut self.states, &mut self.hellos);
                    self.decoder.feed(&buf[..n], |frame, seq| match frame {
                        Frame::State(s) => states.push((seq, s)),
                        Frame::Hello(h) => hellos.push((seq, h)),
                        Frame::Command(_) => panic!("the board sent a command"),
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                // The board exited: the master is gone.
                Err(_) => return false,
            }
        }
        true
    }
}

fn wait_exit(board: &mut Board) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = board.child.try_wait().unwrap() {
            return status;
        }
        assert!(start.elapsed() < GUARD, "the board did not exit");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fakeboard-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn streams_state_answers_hello_applies_commands_and_reports() {
    let report = temp("report.json");
    let mut board =
        start(&["--seconds", "1", "--board-id", "4242", "--report", report.to_str().unwrap()]);
    let mut port = open(&board.pty);
    let mut seen = Seen::default();
    assert!(seen.read_until(&mut port, |s| s.states.len() >= 20));

    send(&mut port, Frame::Hello(Hello::new(Role::Host, 0)), 0);
    let before = seen.states.last().unwrap().0;
    assert!(
        seen.read_until(&mut port, |s| s.hellos.iter().any(|(seq, _)| *seq > before)),
        "a Hello in reply"
    );
    for (_, h) in &seen.hellos {
        assert_eq!(h.role, Role::Board);
        assert_eq!(h.version, PROTOCOL_VERSION);
        assert_eq!(h.board_id, 4242);
    }

    // A command round trip: the board arms and echoes the command's seq.
    let flags = CommandFlags::ARM | CommandFlags::CLEAR_TIMEOUT;
    let mut seq = 1000;
    let armed = |s: &Seen| {
        s.states
            .last()
            .is_some_and(|(_, st)| st.status.contains(Status::ARMED) && st.last_command_seq >= 1000)
    };
    while !armed(&seen) {
        send(&mut port, Frame::Command(Command::from_duty(&[0.0; 8], flags)), seq);
        seq += 1;
        let n = seen.states.len();
        assert!(
            seen.read_until(&mut port, |s| s.states.len() > n + 2),
            "the board exited before arming"
        );
    }

    // Every frame arrived in order on a clean link.
    let mut all: Vec<(u32, u64)> = seen.states.iter().map(|(q, s)| (*q, s.board_time_us)).collect();
    all.sort_unstable();
    assert!(seen.states.windows(2).all(|w| w[1].0 > w[0].0), "increasing seq");
    assert!(all.windows(2).all(|w| w[1].1 > w[0].1), "increasing board time");

    // Drain until the board exits after its second of board time.
    seen.read_until(&mut port, |_| false);
    let status = wait_exit(&mut board);
    assert!(status.success(), "{status}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(json["board"]["ticks"], 1000);
    assert!(json["board"]["hellos_received"].as_u64().unwrap() >= 1);
    assert!(json["board"]["commands_ok"].as_u64().unwrap() >= 1);
    assert_eq!(json["board"]["rx"]["crc_errors"], 0);
    // Only a host too slow to read (the pseudo-terminal full, its unread input discarded)
    // can see a broken frame on a clean link.
    let flushes = json["link"]["pty_flushes"].as_u64().unwrap();
    assert!(seen.decoder.stats().rejected() <= flushes);
}

#[test]
fn no_corrupted_frame_reaches_the_host() {
    let log = temp("sent.csv");
    let report = temp("faults.json");
    let mut board = start(&[
        "--seconds",
        "1",
        "--seed",
        "9",
        "--corrupt-rate",
        "0.002",
        "--drop-rate",
        "0.05",
        "--duplicate-rate",
        "0.05",
        "--garbage-rate",
        "0.05",
        "--sent-log",
        log.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    let mut port = open(&board.pty);
    let mut seen = Seen::default();
    seen.read_until(&mut port, |_| false);
    assert!(wait_exit(&mut board).success());

    let text = std::fs::read_to_string(&log).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("seq,board_time_us,corrupted,dropped,p0,p1,p2,p3,p4,p5,p6,p7,kind")
    );
    // seq → the intact copies' (board time, positions).
    let mut intact: HashMap<u32, Vec<(u64, [i32; 8])>> = HashMap::new();
    let (mut corrupted, mut total) = (0, 0);
    for line in lines {
        let c: Vec<&str> = line.split(',').collect();
        total += 1;
        if c[12] != "state" {
            continue;
        }
        if c[2] == "1" {
            corrupted += 1;
        }
        if c[2] == "0" && c[3] == "0" {
            let mut p = [0i32; 8];
            for (m, v) in p.iter_mut().enumerate() {
                *v = c[4 + m].parse().unwrap();
            }
            intact.entry(c[0].parse().unwrap()).or_default().push((c[1].parse().unwrap(), p));
        }
    }
    assert!(total > 1000 && corrupted > 50, "{total} lines, {corrupted} corrupted");
    assert!(seen.states.len() > 500);
    for (seq, s) in &seen.states {
        let copies = intact
            .get(seq)
            .unwrap_or_else(|| panic!("frame {seq} reached the host but was not sent intact"));
        assert!(copies.contains(&(s.board_time_us, s.position_urad)));
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(json["board"]["frames_corrupted"].as_u64().unwrap() > 50);
}

#[test]
fn sigterm_writes_the_report_and_exits_zero() {
    let report = temp("sigterm.json");
    let mut board = start(&["--report", report.to_str().unwrap()]);
    let mut port = open(&board.pty);
    let mut seen = Seen::default();
    assert!(seen.read_until(&mut port, |s| s.states.len() >= 10));
    drop(port);
    // SAFETY: the pid is our own child's, which has not been waited for, so it is still ours.
    let rc = unsafe { libc::kill(board.child.id() as libc::pid_t, libc::SIGTERM) };
    assert_eq!(rc, 0);
    let status = wait_exit(&mut board);
    assert!(status.success(), "{status}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(json["board"]["ticks"].as_u64().unwrap() >= 10);
}

#[test]
fn port_opens_a_given_device() {
    // A pseudo-terminal pair stands in for a USB serial device: the board gets the slave's
    // path as --port, the test reads the master.
    let (mut master, slave) = TTYPort::pair().unwrap();
    master.set_timeout(Duration::from_millis(50)).unwrap();
    let path = slave.name().unwrap();
    let mut child = Process::new(env!("CARGO_BIN_EXE_proprio-fakeboard"))
        .arg("--robot")
        .arg(robot_toml())
        .args(["--port", &path, "--seconds", "0.5"])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut board = Board { child, _stdout: None, pty: path };
    let mut seen = Seen::default();
    assert!(seen.read_until(&mut master, |s| s.states.len() >= 50));
    assert!(wait_exit(&mut board).success());
    let mut out = String::new();
    stdout.read_to_string(&mut out).unwrap();
    assert!(out.is_empty(), "no PTY line with --port: {out:?}");
    drop(slave);
}

#[test]
fn help_lists_the_flags() {
    let out = Process::new(env!("CARGO_BIN_EXE_proprio-fakeboard")).arg("--help").output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for flag in [
        "--port",
        "--robot",
        "--seed",
        "--seconds",
        "--board-timeout-ms",
        "--encoder-bits",
        "--encoder-noise",
        "--velocity-noise",
        "--supply-v",
        "--sag-v-per-s",
        "--truth",
        "--truth-delay-ms",
        "--corrupt-rate",
        "--drop-rate",
        "--duplicate-rate",
        "--garbage-rate",
        "--stall-at-ms",
        "--stall-ms",
        "--protocol-version",
        "--report",
        "--sent-log",
        "--baud",
    ] {
        assert!(help.contains(flag), "--help mentions {flag}");
    }
}

#[test]
fn a_bad_flag_value_is_a_clear_error() {
    let out = Process::new(env!("CARGO_BIN_EXE_proprio-fakeboard"))
        .arg("--robot")
        .arg(robot_toml())
        .args(["--drop-rate", "1.5", "--seconds", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--drop-rate = 1.5 is out of range (allowed: 0 to 1)"), "{err}");
    assert!(out.stdout.is_empty(), "no PTY line for a board that never started");
}

#[test]
fn no_flag_value_makes_the_board_panic() {
    // Refused by clap (exit 2) or by the board's own check (exit 1), with the range; every
    // flag is tested through `proprio fakeboard` in the repository's tests/flags.rs.
    for (arg, allowed) in [
        ("--seconds=1e300", "allowed: 0 to 1000000"),
        ("--seconds=nan", "allowed: 0 to 1000000"),
        ("--substeps=0", "allowed: 1 to 1000"),
        ("--toe=nan,0", "allowed: -0.3 to 0.3"),
        ("--encoder-noise=inf", "allowed: 0 to 0.1 rad"),
        ("--truth=Kt=nan", "allowed: > 0 and <= 10"),
    ] {
        let out = Process::new(env!("CARGO_BIN_EXE_proprio-fakeboard"))
            .arg("--robot")
            .arg(robot_toml())
            .arg(arg)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(matches!(out.status.code(), Some(1) | Some(2)), "{arg}: {:?} {err}", out.status);
        assert!(!err.contains("panicked"), "{arg}: {err}");
        let flag = arg.split('=').next().unwrap();
        assert!(err.contains(flag) && err.contains(allowed), "{arg}: {err}");
    }
}
