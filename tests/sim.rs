//! `proprio sim` end to end: a short multi-process run (board on a pseudo-terminal, gateway,
//! observer and behavior as processes), the same in lockstep, and a failing child.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, realtime_slot, unique_prefix, TempDir};
use proprio_bus::iceoryx2::prelude::*;
use proprio_bus::{service_name, Topic};
use serde_json::Value;
use std::path::Path;
use std::process::Output;
use std::time::Duration;

/// `proprio sim` with every config given explicitly (tests do not run in the repository root).
fn sim_command(out: &Path, extra: &[&str]) -> std::process::Command {
    let mut c = proprio();
    c.arg("sim")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--gateway-config")
        .arg(config("gateway.toml"))
        .arg("--out")
        .arg(out)
        .args(extra);
    c
}

/// [`sim_command`] run to its end.
fn sim(out: &Path, extra: &[&str]) -> Output {
    sim_command(out, extra).output().unwrap()
}

fn flat() -> String {
    config("scenarios/flat.toml").display().to_string()
}

fn observer_config() -> String {
    config("observer.toml").display().to_string()
}

fn summary(dir: &TempDir) -> Value {
    let text = std::fs::read_to_string(dir.path("summary.json")).expect("no summary.json");
    serde_json::from_str(&text).expect("summary.json is not JSON")
}

/// Every field of the summary is there, with the type it is documented to have.
fn check_shape(s: &Value) {
    for key in ["scenario", "runner", "ended_by"] {
        assert!(s[key].is_string(), "{key}: {s}");
    }
    assert!(s["seed"].is_u64() && s["sim_time_s"].is_f64(), "{s}");
    let o = &s["outcome"];
    for key in ["stairs_climbed", "stair_count"] {
        assert!(o[key].is_u64(), "outcome.{key}: {o}");
    }
    assert!(o["reached_top"].is_boolean() && o["fell"].is_boolean(), "{o}");
    assert!(o["fell_reason"].is_null() || o["fell_reason"].is_string(), "{o}");
    assert!(o["final_mode"].is_string(), "{o}");
    for d in s["detections"].as_array().expect("detections") {
        assert!(d["t"].is_f64() && d["leg"].as_u64().unwrap() < 4, "{d}");
        let kind = d["kind"].as_str().unwrap();
        assert!(["stair", "obstacle", "touchdown"].contains(&kind), "{d}");
        assert!(d.get("r_pos").is_some() && d.get("r_vel").is_some(), "{d}");
    }
    for t in s["truth"].as_array().expect("truth") {
        assert!(t["t"].is_f64() && t["leg"].as_u64().unwrap() < 4 && t["kind"].is_string(), "{t}");
    }
    let changes = s["mode_changes"].as_array().expect("mode_changes");
    for c in changes {
        for key in ["from", "to", "reason"] {
            assert!(c[key].is_string(), "{c}");
        }
        assert!(c["t"].is_f64() && (c["leg"].is_null() || c["leg"].as_u64().unwrap() < 4), "{c}");
    }
    // Every run starts standing and then trots.
    assert_eq!(
        changes.first().map(|c| (&c["from"], &c["to"])),
        Some((&"stand".into(), &"trot".into())),
        "{changes:?}"
    );
    let l = &s["loop"];
    assert!(l["cycles"].is_u64() && l["missed_deadlines"].is_u64(), "{l}");
    let f = &l["frame_in_to_out_us"];
    for key in ["p50", "p99", "p999", "max"] {
        assert!(f[key].as_f64().unwrap() > 0.0, "{f}");
    }
    assert!(
        f["p50"].as_f64() <= f["p99"].as_f64() && f["p99"].as_f64() <= f["max"].as_f64(),
        "{f}"
    );
    let g = &s["link"]["gateway"];
    for key in
        ["frames_ok", "crc_errors", "malformed", "commands_sent", "commands_zeroed_by_timeout"]
    {
        assert!(g[key].is_u64(), "link.gateway.{key}: {g}");
    }
    assert!(s["link"]["board"]["ticks"].is_u64(), "{}", s["link"]);
}

fn service_exists(prefix: &str, topic: Topic) -> bool {
    let name = ServiceName::new(&service_name(prefix, topic).unwrap()).unwrap();
    ipc::Service::does_exist(&name, &Config::default(), MessagingPattern::PublishSubscribe).unwrap()
}

/// Processes whose command line mentions `needle` (children left behind).
fn processes_mentioning(needle: &str) -> Vec<String> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        if cmdline.contains(needle) {
            found.push(format!("{}: {cmdline}", entry.file_name().to_string_lossy()));
        }
    }
    found
}

#[test]
fn multi_process_run_on_flat_ground_writes_its_summary() {
    let _slot = realtime_slot();
    let dir = TempDir::new("sim-mp");
    let prefix = unique_prefix("sim-mp");
    let out = sim(
        &dir.0,
        &[
            "--scenario",
            &flat(),
            "--seconds",
            "3",
            "--prefix",
            &prefix,
            "--observer-config",
            &observer_config(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // The children's tracing is streamed, each line named.
    for name in ["[board]", "[gateway]", "[observer]", "[behavior]"] {
        assert!(stderr.contains(name), "no {name} lines in:\n{stderr}");
    }
    assert!(stderr.contains("mode change"), "{stderr}");
    let s = summary(&dir);
    check_shape(&s);
    assert_eq!(s["runner"], "multi-process");
    assert_eq!(s["ended_by"], "duration", "{s}");
    assert_eq!(s["seed"], 3, "flat.toml's seed");
    let t = s["sim_time_s"].as_f64().unwrap();
    assert!((t - 3.0).abs() < 0.01, "sim_time_s {t}");
    assert_eq!(s["link"]["board"]["ticks"], 3000);
    // 1 kHz once the behavior is up (it starts while the board already ticks).
    let cycles = s["loop"]["cycles"].as_u64().unwrap();
    assert!((1500..=3000).contains(&cycles), "cycles {cycles}");
    assert!(s["link"]["gateway"]["frames_ok"].as_u64().unwrap() >= cycles, "{s}");
    assert_eq!(s["outcome"]["fell"], false, "{s}");
    assert_eq!(s["outcome"]["stairs_climbed"], 0);
    assert_eq!(s["outcome"]["reached_top"], false, "no stairs on flat ground");
    // The services' own reports and the recording are left beside the summary.
    for f in ["board.json", "gateway.json", "observer.json", "behavior.json", "truth.jsonl"] {
        assert!(dir.path(f).exists(), "{f}");
    }
    assert!(std::fs::metadata(dir.path("recording.mcap")).unwrap().len() > 1000);
    // The human summary.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("stairs climbed 0/0") && stdout.contains("did not fall"), "{stdout}");
    // Every process has left the bus.
    for topic in Topic::ALL {
        assert!(!service_exists(&prefix, topic), "{topic:?} of {prefix} is still there");
    }
    assert!(processes_mentioning(&prefix).is_empty(), "{:?}", processes_mentioning(&prefix));
}

/// A robot that starts pitched beyond what it can hold falls within a tenth of a second: the
/// board says so on its status channel and the run ends by the fall, long before its seconds.
#[test]
fn a_fall_reported_by_the_board_ends_a_multi_process_run() {
    let _slot = realtime_slot();
    let dir = TempDir::new("sim-fall");
    let prefix = unique_prefix("sim-fall");
    let scenario = dir.path("fall.toml");
    std::fs::write(&scenario, "[robot]\nstart_z = 0.4\nstart_pitch = 1.0\n").unwrap();
    let out = sim(
        &dir.0,
        &[
            "--scenario",
            scenario.to_str().unwrap(),
            "--seconds",
            "20",
            "--prefix",
            &prefix,
            "--observer-config",
            &observer_config(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let s = summary(&dir);
    assert_eq!(s["runner"], "multi-process");
    assert_eq!(s["ended_by"], "fell", "{s}");
    assert_eq!(s["outcome"]["fell"], true, "{s}");
    let reason = s["outcome"]["fell_reason"].as_str().unwrap();
    assert!(reason.starts_with("pitch ") && reason.ends_with(" s"), "{reason}");
    assert!(s["sim_time_s"].as_f64().unwrap() < 5.0, "{s}");
    assert!(processes_mentioning(&prefix).is_empty(), "{:?}", processes_mentioning(&prefix));
}

/// How long the behavior process is stopped: well inside the board's 1 s longest hold.
const STOP: Duration = Duration::from_millis(400);

/// SIGCONTs a stopped process when dropped, so a failing test leaves nothing stopped.
struct Stopped(i32);

impl Stopped {
    fn new(pid: i32) -> Self {
        // SAFETY: kill(2) on a pid this test found under its own unique prefix.
        assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0, "cannot stop {pid}");
        Stopped(pid)
    }
}

impl Drop for Stopped {
    fn drop(&mut self) {
        // SAFETY: as in `new`.
        unsafe { libc::kill(self.0, libc::SIGCONT) };
    }
}

/// The pid of the one process whose command line has all of `needles`, waiting for it.
fn pid_of(needles: &[&str], within: Duration) -> i32 {
    let end = std::time::Instant::now() + within;
    loop {
        let found: Vec<String> = processes_mentioning(needles[0])
            .into_iter()
            .filter(|p| needles.iter().all(|n| p.contains(n)))
            .collect();
        if let [one] = found.as_slice() {
            return one.split(':').next().unwrap().parse().unwrap();
        }
        assert!(std::time::Instant::now() < end, "no single process with {needles:?}: {found:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A multi-process run on flat ground whose behavior process is stopped (SIGSTOP) for
/// `STOP` once the board ticks: the board's counters and the gateway's, after checking that
/// the summary carries the pacing.
fn run_with_a_stopped_behavior(extra: &[&str]) -> (Value, Value) {
    let dir = TempDir::new("sim-pace");
    let prefix = unique_prefix("sim-pace");
    let (observer, flat) = (observer_config(), flat());
    let mut args = vec!["--observer-config", &observer, "--scenario", &flat];
    args.extend(["--seconds", "3", "--prefix", &prefix]);
    args.extend_from_slice(extra);
    let child = sim_command(&dir.0, &args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    /// Interrupts and reaps `proprio sim` if the test fails before it exits.
    struct Reap(Option<std::process::Child>);
    impl Drop for Reap {
        fn drop(&mut self) {
            if let Some(mut child) = self.0.take() {
                // SAFETY: SIGINT to our own unreaped child; `proprio sim` stops its children.
                unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
                let _ = child.wait();
            }
        }
    }
    let mut child = Reap(Some(child));
    // Every child's command line names its report in the run's own directory.
    let run_dir = dir.0.display().to_string();
    let behavior = pid_of(&[&run_dir, " behavior "], Duration::from_secs(60));
    // The board starts once the behavior is ready; give the gateway a second to link up.
    pid_of(&[&run_dir, " fakeboard "], Duration::from_secs(60));
    std::thread::sleep(Duration::from_secs(1));
    {
        let _stopped = Stopped::new(behavior);
        std::thread::sleep(STOP);
    }
    let out = child.0.take().unwrap().wait_with_output().unwrap();
    assert!(out.status.success(), "proprio sim failed: {}", out.status);
    let board: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path("board.json")).unwrap()).unwrap();
    let s = summary(&dir);
    assert_eq!(s["link"]["board"]["host_pacing"], board["board"]["host_pacing"]);
    assert!(s["link"]["board"]["clock_slips"].is_u64(), "{s}");
    let held = String::from_utf8_lossy(&out.stdout).contains("the world waited for the host");
    assert_eq!(held, board["board"]["host_pacing"]["pauses"] != 0, "the human summary says so");
    (board["board"].clone(), s["link"]["gateway"].clone())
}

#[test]
fn the_simulated_world_waits_for_a_stopped_host_unless_told_not_to() {
    let _slot = realtime_slot();
    // Paced (the default): the board holds its tick while the behavior is stopped, so no
    // command goes stale by the board's clock and the world does not move under none.
    let (board, gateway) = run_with_a_stopped_behavior(&[]);
    let p = &board["host_pacing"];
    assert!(p["pauses"].as_u64().unwrap() >= 1, "{board}");
    let max = p["max_pause_us"].as_u64().unwrap();
    // The board holds once the lag passes 5 ms.
    assert!(max >= 300_000, "the longest hold {max} µs should cover the 400 ms stop: {board}");
    assert_eq!(p["gave_up"], 0, "{board}");
    assert_eq!(board["ticks"], 3000, "the run still lasts 3 s of board time");
    let zeroed = gateway["commands_zeroed_by_timeout"].as_u64().unwrap();
    // Only the replies before the behavior's first command (the board starts first).
    assert!(zeroed < 20, "{zeroed} commands zeroed: {gateway}");

    // Free-running: the world goes on under a command that goes stale after 10 ms (fewer
    // ticks than the stop's 400 ms only if the machine stalls the board as well).
    let (board, gateway) = run_with_a_stopped_behavior(&["--no-host-pacing"]);
    assert_eq!(board["host_pacing"]["pauses"], 0, "{board}");
    let zeroed = gateway["commands_zeroed_by_timeout"].as_u64().unwrap();
    assert!(zeroed >= 100, "only {zeroed} commands zeroed in a 400 ms stop: {gateway}");
}

#[test]
fn in_process_run_is_deterministic_and_writes_its_summary() {
    // Not real time, but busy: it would starve a real-time test of the CPU.
    let _slot = realtime_slot();
    let run = |name: &str| {
        let dir = TempDir::new(name);
        let out = sim(
            &dir.0,
            &[
                "--in-process",
                "--scenario",
                &flat(),
                "--seconds",
                "3",
                "--seed",
                "11",
                "--observer-config",
                &observer_config(),
            ],
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(std::fs::metadata(dir.path("recording.mcap")).unwrap().len() > 1000);
        (summary(&dir), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (a, stderr) = run("sim-ip-a");
    check_shape(&a);
    assert_eq!(a["runner"], "in-process");
    assert_eq!(a["seed"], 11);
    assert_eq!(a["ended_by"], "duration");
    assert!((a["sim_time_s"].as_f64().unwrap() - 3.0).abs() < 1e-9, "{}", a["sim_time_s"]);
    // One cycle per millisecond (the first state frame follows the board's hello).
    let cycles = a["loop"]["cycles"].as_u64().unwrap();
    assert!((2990..=3000).contains(&cycles), "cycles {cycles}");
    assert_eq!(a["loop"]["frame_in_to_out_us"]["count"].as_u64(), Some(cycles));
    assert!(a["loop"]["missed_deadlines"].as_u64().unwrap() <= cycles);
    assert_eq!(a["outcome"]["fell"], false, "{a}");
    assert_eq!(a["link"]["board"]["ticks"], 3000);
    assert!(stderr.contains("mode change"), "{stderr}");
    // The same scenario and seed: the same run (timing aside).
    let (b, _) = run("sim-ip-b");
    for key in ["sim_time_s", "outcome", "detections", "truth", "mode_changes"] {
        assert_eq!(a[key], b[key], "{key} differs between two runs of one seed");
    }
    assert_eq!(a["link"]["board"], b["link"]["board"]);
}

#[test]
fn in_process_host_stalls_are_simulated_and_reported() {
    let _slot = realtime_slot();
    let dir = TempDir::new("sim-stalls");
    let args = |rate: &str| {
        vec![
            "--in-process".to_string(),
            "--scenario".into(),
            flat(),
            "--seconds".into(),
            "3".into(),
            "--seed".into(),
            "5".into(),
            "--observer-config".into(),
            observer_config(),
            "--host-stall-rate".into(),
            rate.into(),
            "--host-stall-max-ms".into(),
            "12".into(),
        ]
    };
    let a: Vec<String> = args("0.01");
    let out = sim(&dir.0, &a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = summary(&dir);
    check_shape(&s);
    let st = &s["loop"]["host_stalls"];
    assert_eq!((st["rate"].as_f64(), st["max_ms"].as_u64()), (Some(0.01), Some(12)), "{st}");
    let (stalls, cycles) = (st["stalls"].as_u64().unwrap(), st["stalled_cycles"].as_u64().unwrap());
    // About 1 % of ~2500 running cycles, each 2–12 cycles long.
    assert!((10..=60).contains(&stalls), "{stalls} stalls");
    assert!((2 * stalls..=12 * stalls).contains(&cycles), "{cycles} cycles in {stalls} stalls");
    // Stalls longer than the 10 ms command timeout: the gateway zeroed commands, as the process
    // does.
    assert!(s["link"]["gateway"]["commands_zeroed_by_timeout"].as_u64().unwrap() > 0, "{s}");
    // Only in process, and within range.
    let dir = TempDir::new("sim-stalls-refused");
    for (extra, why) in [
        (vec!["--host-stall-rate", "0.01"], "needs --in-process"),
        (vec!["--in-process", "--host-stall-rate", "0.9"], "allowed: 0 to 0.5"),
    ] {
        let out = sim(&dir.0, &extra);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{err}");
    }
}

#[test]
fn a_failing_child_is_named_and_nothing_is_left_behind() {
    let _slot = realtime_slot();
    let dir = TempDir::new("sim-fail");
    let prefix = unique_prefix("sim-fail");
    let bad = dir.path("observer.toml");
    std::fs::write(&bad, "[online]\nno_such_key = 1\n").unwrap();
    let out = sim(
        &dir.0,
        &[
            "--scenario",
            &flat(),
            "--seconds",
            "20",
            "--prefix",
            &prefix,
            "--observer-config",
            &bad.display().to_string(),
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    let last = stderr.lines().rfind(|l| l.starts_with("proprio: ")).unwrap_or("");
    assert!(last.contains("the observer exited unexpectedly"), "last line {last:?} of:\n{stderr}");
    // The observer said why (its error names the key), streamed under its name.
    assert!(
        stderr.lines().any(|l| l.starts_with("[observer]") && l.contains("no_such_key")),
        "{stderr}"
    );
    assert!(!dir.path("summary.json").exists());
    assert!(processes_mentioning(&prefix).is_empty(), "{:?}", processes_mentioning(&prefix));
    assert!(processes_mentioning(&dir.0.display().to_string()).is_empty());
    assert!(!service_exists(&prefix, Topic::State));

    // A scenario that is not there: refused before anything starts, naming the file.
    let out = sim(&dir.0, &["--scenario", "/nonexistent/stairs.toml"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("/nonexistent/stairs.toml"), "{stderr}");
}

/// `proprio run` against a board on a pseudo-terminal (the simulated one, standing in for a
/// real board): the services run, record and summarise without the board's truth.
#[test]
fn run_drives_a_board_on_a_port_and_records() {
    let _slot = realtime_slot();
    let dir = TempDir::new("run-port");
    let mut cmd = proprio();
    cmd.arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--scenario")
        .arg(flat())
        .stdout(std::process::Stdio::piped());
    let mut board = common::Proc::spawn("fakeboard", cmd);
    let (pty, _stdout) = common::read_line_starting(board.take_stdout(), "PTY ");
    let prefix = unique_prefix("run-port");
    let out = proprio()
        .args(["run", "--port", &pty, "--seconds", "3", "--prefix", &prefix])
        .arg("--out")
        .arg(&dir.0)
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--observer-config")
        .arg(observer_config())
        .arg("--gateway-config")
        .arg(config("gateway.toml"))
        .output()
        .unwrap();
    board.stop(Duration::from_secs(5));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = summary(&dir);
    assert_eq!(s["runner"], "multi-process");
    assert_eq!(s["ended_by"], "duration");
    assert!(s["truth"].as_array().unwrap().is_empty(), "no truth without the simulated board");
    assert!(s["link"]["board"].is_null());
    let cycles = s["loop"]["cycles"].as_u64().unwrap();
    assert!(cycles > 1000, "{cycles} cycles in 3 s");
    let modes: Vec<_> =
        s["mode_changes"].as_array().unwrap().iter().map(|m| m["to"].clone()).collect();
    assert_eq!(modes.first().map(|m| m.as_str()), Some(Some("trot")), "{modes:?}");
    let recording = dir.path("recording.mcap");
    assert!(std::fs::metadata(&recording).unwrap().len() > 10_000);
    for topic in [Topic::State, Topic::Command] {
        assert!(!service_exists(&prefix, topic), "{topic:?} left behind");
    }
}
