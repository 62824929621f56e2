//! `proprio calibrate` against the simulated board over a pseudo-terminal: a board wired as
//! robot.toml's motor map says passes and its measured map is robot.toml's; each mis-wiring
//! of the scenario's `[wiring]` table (docs/scenarios.md) is refused with a non-zero exit that
//! names the motor. Each test has its own scratch directory (removed also when it fails) and
//! its own board; none uses the bus.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, read_line_starting, realtime_slot, Proc, TempDir};
use proprio_config::{MotorMap, RobotConfig};
use proprio_wire::{Decoder, Frame, Status};
use serde_json::Value;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{ChildStdout, Command, Output, Stdio};
use std::time::Duration;

/// The robot held in the air, every leg at rest hanging straight down (model angle zero, the
/// rest pose calibrate assumes by default), with `wiring` appended.
fn scenario(dir: &TempDir, wiring: &str) -> PathBuf {
    let path = dir.path("calibrate.toml");
    let text = format!(
        "[world]\nfixed_body = true\n[robot]\nstart_z = 1.0\ntoe_x = 0.0\ntoe_z = -0.3\n{wiring}"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// A simulated board on a pseudo-terminal; its stdout is kept open while it runs.
struct Board {
    _proc: Proc,
    _stdout: BufReader<ChildStdout>,
    pty: String,
}

fn board(scenario: &Path) -> Board {
    board_with(scenario, &[])
}

fn board_with(scenario: &Path, extra: &[&str]) -> Board {
    let mut cmd = proprio();
    cmd.arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--scenario")
        .arg(scenario)
        .args(extra)
        .stdout(Stdio::piped());
    let mut p = Proc::spawn("fakeboard", cmd);
    let (pty, rest) = read_line_starting(p.take_stdout(), "PTY ");
    Board { _proc: p, _stdout: rest, pty }
}

/// `proprio calibrate --json --out DIR/fragment.toml` against a fresh board of `wiring`. A run
/// the board's watchdog cut short (a VM stall longer than its 50 ms timeout, which this shared
/// machine has) judged nothing, and is run again, up to three times in all.
fn calibrate(dir: &TempDir, wiring: &str) -> (Output, Value) {
    let _slot = realtime_slot();
    let scenario = scenario(dir, wiring);
    for _ in 0..3 {
        let b = board(&scenario);
        let out = calibrate_cmd(&["--json", "--port", &b.pty])
            .arg("--out")
            .arg(dir.path("fragment.toml"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        if stderr.contains("watchdog latched") {
            eprintln!("a stall cut a pulse short; running again:\n{stderr}");
            continue;
        }
        let v: Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("no JSON ({e}); stderr:\n{stderr}"));
        return (out, v);
    }
    panic!("three runs in a row were cut short by the board's watchdog");
}

/// `proprio calibrate ARGS` with the repository's robot.toml and gateway.toml.
fn calibrate_cmd(args: &[&str]) -> Command {
    let mut cmd = proprio();
    cmd.arg("calibrate").args(args);
    cmd.arg("--robot").arg(config("robot.toml"));
    cmd.arg("--gateway-config").arg(config("gateway.toml"));
    cmd
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[derive(serde::Deserialize)]
struct Fragment {
    motor_map: Vec<MotorMap>,
}

#[test]
fn a_correctly_wired_board_passes_and_its_map_is_robot_toml() {
    let dir = TempDir::new("calibrate-ok");
    let (out, v) = calibrate(&dir, "");
    assert!(out.status.success(), "{}\n{v}", stderr(&out));
    assert_eq!(v["passed"], true, "{v}");
    assert!(v["stopped_at"].is_null(), "{v}");
    let motors = v["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 8);
    for m in motors {
        assert_eq!(m["pulse"]["verdict"], "ok", "{m}");
        let c = m["expected"]["channel"].as_u64().unwrap() as usize;
        let moved = m["pulse"]["excursion"][c].as_f64().unwrap();
        assert!(moved > 0.02, "channel {c} moved {moved} rad: {m}");
    }
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let text = std::fs::read_to_string(dir.path("fragment.toml")).unwrap();
    assert_eq!(text, v["fragment"].as_str().unwrap());
    let fragment: Fragment = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(fragment.motor_map.len(), robot.motor_map.len());
    for (got, want) in fragment.motor_map.iter().zip(&robot.motor_map) {
        assert_eq!(
            (got.channel, got.leg, got.joint, got.direction),
            (want.channel, want.leg, want.joint, want.direction),
            "{text}"
        );
        // 14-bit encoders (0.4 mrad a count) and 0.1 mrad noise at an exact rest pose.
        assert!((got.offset - want.offset).abs() < 0.005, "channel {}: {text}", got.channel);
    }
}

/// The failed motor's JSON entry, after checking the run failed naming `channel`.
fn failed_at(out: &Output, v: &Value, channel: u64, words: &str) -> Value {
    let e = stderr(out);
    assert!(!out.status.success(), "{e}\n{v}");
    assert_eq!(v["passed"], false, "{v}");
    assert!(e.contains(&format!("channel {channel} ")), "{e}");
    assert!(e.contains(words), "{e}");
    v["motors"][channel as usize].clone()
}

#[test]
fn a_flipped_motor_is_refused_by_name() {
    let dir = TempDir::new("calibrate-flipped");
    let (out, v) = calibrate(&dir, "[wiring]\nflipped = [2]\n");
    let m = failed_at(&out, &v, 2, "turned the wrong way");
    assert_eq!(v["stopped_at"], 2, "{v}");
    assert_eq!(m["pulse"]["verdict"], "wrong_direction", "{m}");
    assert!(m["pulse"]["moved_rad"].as_f64().unwrap() < -0.02, "{m}");
    // Nothing after it was driven, and no map is proposed for a board to be rewired.
    assert!(v["motors"][3]["pulse"].is_null(), "{v}");
    assert_eq!(v["fragment"], "", "{v}");
    assert!(!dir.path("fragment.toml").exists());
}

#[test]
fn a_swapped_pair_is_refused_naming_both_channels() {
    let dir = TempDir::new("calibrate-swapped");
    let (out, v) = calibrate(&dir, "[wiring]\nswapped = [4, 5]\n");
    let m = failed_at(&out, &v, 4, "drives another motor");
    assert!(stderr(&out).contains("channels 4 and 5"), "{}", stderr(&out));
    assert_eq!(v["stopped_at"], 4, "{v}");
    assert_eq!(m["pulse"]["verdict"], "wrong_motor", "{m}");
    assert_eq!(m["pulse"]["moved_channel"], 5, "{m}");
}

#[test]
fn an_offset_encoder_is_named_and_its_offset_measured() {
    let dir = TempDir::new("calibrate-offset");
    let (out, v) = calibrate(&dir, "[wiring]\nencoder_offset = [0, 0, 0, 0.3, 0, 0, 0, 0]\n");
    let m = failed_at(&out, &v, 3, "zero offset");
    // Every motor turned the right way: all were pulsed.
    assert!(v["stopped_at"].is_null(), "{v}");
    assert!(v["motors"].as_array().unwrap().iter().all(|m| m["pulse"]["verdict"] == "ok"), "{v}");
    let measured = m["offset"]["measured"].as_f64().unwrap();
    assert!((measured - 0.3).abs() < 0.005, "{m}");
    assert_eq!(m["offset"]["ok"], false, "{m}");
    let others_ok = v["motors"].as_array().unwrap().iter().filter(|m| m["offset"]["ok"] == true);
    assert_eq!(others_ok.count(), 7, "{v}");
    // The fragment carries the measured offset: the fix.
    let text = std::fs::read_to_string(dir.path("fragment.toml")).unwrap();
    let fragment: Fragment = toml::from_str(&text).unwrap();
    assert!((fragment.motor_map[3].offset - 0.3).abs() < 0.005, "{text}");
}

#[test]
fn a_loose_motor_is_refused_by_name() {
    let dir = TempDir::new("calibrate-loose");
    let (out, v) = calibrate(&dir, "[wiring]\ndisconnected = [6]\n");
    let m = failed_at(&out, &v, 6, "did not turn");
    assert_eq!(m["pulse"]["verdict"], "not_moving", "{m}");
}

#[test]
fn the_pulse_is_bounded_and_the_flag_named() {
    for (flag, value) in [("--pwm", "0.5"), ("--pwm", "0"), ("--pulse-ms", "1000")] {
        let out =
            proprio().args(["calibrate", "--port", "/dev/null", flag, value]).output().unwrap();
        let e = stderr(&out);
        assert!(!out.status.success(), "{e}");
        assert!(e.contains(flag) && e.contains("out of range"), "{e}");
    }
    // A fragment that could not be written is refused before the port is opened.
    let dir = TempDir::new("calibrate-out");
    for out in [dir.path("no-such-dir/map.toml"), dir.0.clone()] {
        let out = calibrate_cmd(&["--port", "/dev/null"]).arg("--out").arg(&out).output().unwrap();
        let e = stderr(&out);
        assert!(!out.status.success(), "{e}");
        assert!(e.contains("--out") && !e.contains("serial port"), "{e}");
    }
    let help = proprio().args(["calibrate", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(
        text.contains("HELD IN THE AIR") || text.contains("HOLD THE ROBOT IN THE AIR"),
        "{text}"
    );
}

/// Reads the board's state frames on `pty` (as a second host, after calibrate let go of it)
/// and returns the status of the last of `n`.
fn board_status_after(pty: &str, n: usize) -> Status {
    let mut port = serialport::new(pty, 3_000_000)
        .timeout(Duration::from_millis(100))
        .open_native()
        .unwrap_or_else(|e| panic!("cannot open {pty}: {e}"));
    let mut decoder = Decoder::new();
    let mut buf = [0u8; 512];
    let mut statuses = Vec::new();
    // Bounded by frames, not time: a board that stopped sending fails the read.
    let mut empty_reads = 0;
    while statuses.len() < n {
        match port.read(&mut buf) {
            Ok(k) => decoder.feed(&buf[..k], |frame, _| {
                if let Frame::State(s) = frame {
                    statuses.push(s.status);
                }
            }),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {
                empty_reads += 1;
                assert!(empty_reads < 100, "the board sent no state frames on {pty}");
                0
            }
            Err(e) => panic!("reading {pty}: {e}"),
        };
    }
    statuses[n - 1]
}

/// Interrupted during a pulse, calibrate switches the drivers off as it exits. The board's
/// watchdog is set to a minute, so that only calibrate's own frame can have disarmed it; a
/// calibrate killed outright (SIGKILL) in the same place leaves the board armed, which shows
/// that the check sees an armed board.
#[test]
fn an_interrupted_calibrate_leaves_the_board_disarmed() {
    let dir = TempDir::new("calibrate-interrupted");
    let _slot = realtime_slot();
    let scenario = scenario(&dir, "");
    for (signal, disarmed) in [(libc::SIGINT, true), (libc::SIGTERM, true), (libc::SIGKILL, false)]
    {
        let b = board_with(&scenario, &["--board-timeout-ms", "60000"]);
        // Long pulses: the signal lands while channel 2 is driven (420 ms armed from its first
        // armed command, which is written before calibrate says `pulsing channel 2`).
        let mut cmd = calibrate_cmd(&["--pulse-ms", "200", "--port", &b.pty]);
        cmd.stdout(Stdio::null()).stderr(Stdio::piped());
        let mut p = Proc::spawn("calibrate", cmd);
        let stderr = p.child.stderr.take().unwrap();
        let mut lines = BufReader::new(stderr).lines();
        let mut seen = String::new();
        loop {
            let line = lines.next().unwrap_or_else(|| panic!("calibrate ended:\n{seen}")).unwrap();
            seen.push_str(&line);
            seen.push('\n');
            if line.starts_with("pulsing channel 2 ") {
                break;
            }
        }
        p.signal(signal);
        let status = p.wait(Duration::from_secs(10)).expect("calibrate did not exit");
        let rest: Vec<String> = lines.map_while(Result::ok).collect();
        let all = format!("{seen}{}", rest.join("\n"));
        assert!(!status.success(), "{all}");
        if signal != libc::SIGKILL {
            assert!(all.contains("interrupted during the pulse of channel 2"), "{all}");
        }
        let board = board_status_after(&b.pty, 300);
        assert_eq!(
            board.contains(Status::ARMED),
            !disarmed,
            "signal {signal}: board status {board:?} after calibrate exited:\n{all}"
        );
    }
}

/// A port where no board answers: a clear error naming it, after the hello timeout.
#[test]
fn no_board_on_the_port_is_a_clear_error() {
    let (_master, slave) = serialport::TTYPort::pair().unwrap();
    let pty = serialport::SerialPort::name(&slave).unwrap();
    let out = calibrate_cmd(&["--port", &pty]).output().unwrap();
    let e = stderr(&out);
    assert!(!out.status.success(), "{e}");
    assert!(e.contains(&format!("no hello from a motor board on {pty}")), "{e}");
    assert!(!e.contains("pulsing"), "{e}");
}
