//! `proprio calibrate` against the simulated board over a pseudo-terminal: a board wired as
//! robot.toml's motor map says passes and its measured map is robot.toml's; each mis-wiring
//! of the scenario's `[wiring]` table (docs/scenarios.md) is refused with a non-zero exit that
//! names the motor. Each test has its own scratch directory (removed also when it fails) and
//! its own board; none uses the bus.

mod common;

use common::{config, proprio, read_line_starting, realtime_slot, Proc, TempDir};
use proprio_config::{MotorMap, RobotConfig};
use serde_json::Value;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::process::{ChildStdout, Output, Stdio};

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
    let mut cmd = proprio();
    cmd.arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--scenario")
        .arg(scenario)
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
        let out = proprio()
            .args(["calibrate", "--json", "--port", &b.pty])
            .arg("--robot")
            .arg(config("robot.toml"))
            .arg("--gateway-config")
            .arg(config("gateway.toml"))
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
    let help = proprio().args(["calibrate", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    assert!(
        text.contains("HELD IN THE AIR") || text.contains("HOLD THE ROBOT IN THE AIR"),
        "{text}"
    );
}
