//! The supervision policy (issue 17 item 9), as a user meets it: a multi-process run whose
//! behavior and observer are SIGKILLed mid-run under `--restart`. Each test asserts what the
//! user gets — the exit code, the summary's `restarts`, the gateway's and the board's
//! counters, the recording, the bus — and that no process is left behind.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, realtime_slot, unique_prefix, TempDir};
use proprio_bus::Mode;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Generous: only so that a broken build does not hang CI.
const LONG: Duration = Duration::from_secs(120);

/// A multi-process `proprio sim` on flat ground for `seconds`, into `out`, under `prefix`,
/// with `extra` flags.
fn sim_command(out: &Path, prefix: &str, seconds: &str, extra: &[&str]) -> Command {
    let mut c = proprio();
    c.arg("sim")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--gateway-config")
        .arg(config("gateway.toml"))
        .arg("--observer-config")
        .arg(config("observer.toml"))
        .arg("--scenario")
        .arg(config("scenarios/flat.toml"))
        .args(["--seconds", seconds, "--prefix", prefix])
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// Pids of the processes whose command line has all of `needles`.
fn pids_with(needles: &[&str]) -> Vec<i32> {
    let me = std::process::id().to_string();
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name == me {
            continue;
        }
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        if needles.iter().all(|n| cmdline.contains(n)) {
            if let Ok(pid) = name.parse() {
                found.push(pid);
            }
        }
    }
    found
}

/// The pid of the one process with all of `needles` that is not `not`, waiting for it.
fn pid_other_than(needles: &[&str], not: Option<i32>) -> i32 {
    let end = Instant::now() + LONG;
    loop {
        let found: Vec<i32> = pids_with(needles).into_iter().filter(|p| Some(*p) != not).collect();
        if let [one] = found.as_slice() {
            return *one;
        }
        assert!(Instant::now() < end, "no single process with {needles:?} (other than {not:?})");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until no process mentions `needle`; those left after `LONG`.
fn gone(needle: &str) -> Vec<i32> {
    let end = Instant::now() + LONG;
    loop {
        let left = pids_with(&[needle]);
        if left.is_empty() || Instant::now() > end {
            return left;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A started `proprio sim`, killed with everything under its prefix if the test fails first.
struct Run {
    child: Option<Child>,
    prefix: String,
}

impl Run {
    fn spawn(mut cmd: Command, prefix: &str) -> Self {
        let child = cmd.stdin(Stdio::null()).spawn().expect("cannot start proprio");
        Self { child: Some(child), prefix: prefix.to_owned() }
    }

    /// Waits for it to exit, with everything it wrote.
    fn output(mut self) -> std::process::Output {
        let child = self.child.take().unwrap();
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(child.wait_with_output());
        });
        rx.recv_timeout(LONG).expect("proprio did not exit").unwrap()
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        for pid in pids_with(&[&self.prefix]) {
            // SAFETY: kill(2) on a process whose command line names this test's own unique
            // prefix.
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
}

/// SIGKILL to `pid`, a child of this test's own run (found by its unique directory).
fn kill9(pid: i32) {
    // SAFETY: kill(2) on a process of this test's run, found by its unique directory.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0, "kill {pid}");
}

/// Waits until the process `pid` is gone (reaped by its supervisor).
fn reaped(pid: i32) {
    let end = Instant::now() + LONG;
    while Path::new(&format!("/proc/{pid}")).exists() {
        assert!(Instant::now() < end, "{pid} was not reaped");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Issue 17.9: `proprio sim --restart observer,behavior`. The behavior, then the observer, is
/// SIGKILLed mid-run: the gateway zeroes the PWM meanwhile (by its command timeout, before
/// the board's watchdog), each comes back — the behavior standing, driving from fresh states
/// — with its dead process's bus nodes reclaimed, and the run goes on to its end; the summary
/// lists both restarts.
#[test]
fn killed_behavior_and_observer_are_restarted_and_the_run_goes_on() {
    let _slot = realtime_slot();
    let dir = TempDir::new("restart");
    let prefix = unique_prefix("restart");
    // Without host pacing the simulated board runs on while the behavior is down, as a real
    // one does: only the gateway keeps it safe.
    let flags = ["--restart", "observer,behavior", "--no-host-pacing"];
    let run = Run::spawn(sim_command(&dir.0, &prefix, "12", &flags), &prefix);
    let d = dir.0.display().to_string();
    for child in ["proprio observer ", "proprio fakeboard ", "proprio gateway "] {
        pid_other_than(&[&d, child], None);
    }
    let behavior = pid_other_than(&[&d, "proprio behavior "], None);
    std::thread::sleep(Duration::from_secs(2));

    let mut killed = Vec::new();
    for (child, after) in [("proprio behavior ", behavior), ("proprio observer ", 0)] {
        let pid = if after != 0 { after } else { pid_other_than(&[&d, child], None) };
        kill9(pid);
        reaped(pid);
        let back = pid_other_than(&[&d, child], Some(pid));
        assert_ne!(back, pid);
        killed.push(pid);
        // It runs again for a while before the next death.
        std::thread::sleep(Duration::from_secs(2));
        if !Path::new(&format!("/proc/{back}")).exists() {
            // What the supervisor and the children said is why.
            let out = run.output();
            panic!("{child}died again:\n{}", String::from_utf8_lossy(&out.stderr));
        }
    }

    let out = run.output();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let s = read_json(&dir.path("summary.json"));
    assert_eq!(s["ended_by"], "duration", "{s}");
    assert!(s.get("failure").is_none(), "{s}");
    let restarts = s["restarts"].as_array().unwrap_or_else(|| panic!("no restarts: {s}"));
    let children: Vec<&str> = restarts.iter().map(|r| r["child"].as_str().unwrap()).collect();
    assert_eq!(children, ["behavior", "observer"], "{s}");
    for r in restarts {
        assert_eq!(r["signal"], 9, "{r}");
        assert!(r["exit_code"].is_null(), "{r}");
        assert_eq!(r["restarted"], true, "{r}");
        assert_eq!(r["backoff_ms"], 100, "the first restart of each waits the backoff: {r}");
        assert!(r["board_time_s"].as_f64().unwrap() > 1.0, "{r}");
    }
    let t0 = restarts[0]["board_time_s"].as_f64().unwrap();
    let t1 = restarts[1]["board_time_s"].as_f64().unwrap();
    assert!(t1 > t0, "in order: {s}");

    // The board was kept safe by the gateway: it zeroed the commands the dead behavior no
    // longer sent, and kept writing, so the board's watchdog never tripped; nothing fell.
    let gateway = &s["link"]["gateway"];
    assert!(gateway["commands_zeroed_by_timeout"].as_u64().unwrap() > 0, "{gateway}");
    // (A board powered up more than its 50 ms watchdog before the gateway connected, on a
    // loaded machine, has tripped once before any command: not the case checked here.)
    assert_eq!(s["link"]["board"]["watchdog_trips_armed"], 0, "{s}");
    assert_eq!(s["outcome"]["fell"], false, "{s}");
    assert!(s["sim_time_s"].as_f64().unwrap() > 11.9, "it ran to its end: {s}");

    // The last processes wrote their reports.
    for f in ["board.json", "gateway.json", "observer.json", "behavior.json"] {
        read_json(&dir.path(f));
    }

    // The dead processes' bus nodes were reclaimed: none is left dead.
    let dead = proprio_bus::dead_node_pids().unwrap();
    for pid in &killed {
        assert!(!dead.contains(pid), "the dead node of {pid} is still there: {dead:?}");
    }

    // The restarted behavior started over standing and drove from fresh states: its first
    // status (its seq counts from 1 again) is `Stand`, and its first command answers a state
    // newer than any the dead behavior had answered (the recorder may miss a new publisher's
    // first samples, so its first recorded one).
    let rec = proprio_recording::Recording::open(dir.path("recording.mcap")).unwrap();
    let restart_at = rec
        .commands
        .windows(2)
        .position(|w| w[1].1.seq < w[0].1.seq)
        .unwrap_or_else(|| panic!("no restart of the command sequence in the recording"));
    let (before, after) = (rec.commands[restart_at].1, rec.commands[restart_at + 1].1);
    assert!(after.state_seq > before.state_seq, "{before:?} then {after:?}");
    // Its first status recorded: numbered anew (the recorder may miss the one published with
    // its first recorded command as well, on a loaded machine).
    let first_status = rec
        .behavior
        .iter()
        .map(|(_, b)| b)
        .find(|b| b.seq <= after.seq && b.time_ns >= before.computed_ns)
        .expect("the new behavior's first status");
    assert_eq!(first_status.mode(), Some(Mode::Stand), "{first_status:?}");
    // And it went on to trot again.
    let last = rec.behavior.last().unwrap().1;
    assert_eq!(last.mode(), Some(Mode::Trot), "{last:?}");
    // The restarted observer published residuals again.
    let residuals_after = rec.residuals.iter().filter(|(t, _)| *t as f64 * 1e-9 > t1 + 0.5).count();
    assert!(residuals_after > 100, "{residuals_after} residuals after the observer's restart");

    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("behavior died (signal: 9"), "{stdout}");
    assert!(gone(&prefix).is_empty());
}

/// Issue 17.9: a child that dies more often than `--restart-max` allows ends the run as
/// `failed`, naming it, with the restarts it had listed; under the default (stop-all) its
/// first death does.
#[test]
fn a_child_past_its_restart_limit_fails_the_run() {
    let _slot = realtime_slot();
    for (flags, deaths) in [(&["--restart", "behavior", "--restart-max", "1"][..], 2), (&[][..], 1)]
    {
        let dir = TempDir::new("restart-limit");
        let prefix = unique_prefix("restart-limit");
        let run = Run::spawn(sim_command(&dir.0, &prefix, "60", flags), &prefix);
        let d = dir.0.display().to_string();
        for child in ["proprio observer ", "proprio fakeboard ", "proprio gateway "] {
            pid_other_than(&[&d, child], None);
        }
        let mut last = None;
        for _ in 0..deaths {
            let pid = pid_other_than(&[&d, "proprio behavior "], last);
            std::thread::sleep(Duration::from_millis(500));
            kill9(pid);
            reaped(pid);
            last = Some(pid);
        }
        let out = run.output();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(1), "{flags:?}: {stderr}");
        let s = read_json(&dir.path("summary.json"));
        assert_eq!(s["ended_by"], "failed", "{flags:?}: {s}");
        assert_eq!(s["failure"]["child"], "behavior", "{s}");
        assert_eq!(s["failure"]["signal"], 9, "{s}");
        let restarts = s["restarts"].as_array().unwrap();
        assert_eq!(restarts.len(), deaths - 1, "{flags:?}: {s}");
        assert!(gone(&prefix).is_empty());
    }
}

/// The policy's flags are range-checked, naming the flag, the value and what is allowed; a
/// service that cannot be restarted is refused by name.
#[test]
fn bad_restart_flags_are_refused_naming_what_is_allowed() {
    let dir = TempDir::new("restart-flags");
    for (flags, says) in [
        (&["--restart", "gateway"][..], "the gateway cannot be restarted"),
        (&["--restart", "observer,board"][..], "the board cannot be restarted"),
        (&["--restart", "planner"][..], "`planner` is not a restartable service"),
        (&["--restart-max", "0"][..], "0 is out of range (allowed: 1 to 100)"),
        (&["--restart-max", "101"][..], "101 is out of range (allowed: 1 to 100)"),
        (&["--restart-backoff-ms", "5"][..], "5 is out of range (allowed: 10 to 10000)"),
    ] {
        let prefix = unique_prefix("restart-flags");
        let out = sim_command(&dir.0, &prefix, "3", flags).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {stderr}");
        assert!(stderr.contains(says) && stderr.contains(flags[0]), "{flags:?}: {stderr}");
        assert!(!dir.path("summary.json").exists());
    }
    // In process nothing dies alone: --restart is refused there.
    let prefix = unique_prefix("restart-flags");
    let out = sim_command(&dir.0, &prefix, "1", &["--in-process", "--restart", "behavior"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--restart needs the multi-process"));
}

/// Issue 17.9: `proprio run`'s default policy restarts the behavior. Against a board on a
/// pseudo-terminal (the simulated one, started on its own as a real board would be), a
/// SIGKILL of the behavior does not end the run: it goes on to its `--seconds`, and the
/// summary lists the restart.
#[test]
fn proprio_run_restarts_the_behavior_by_default() {
    let _slot = realtime_slot();
    let dir = TempDir::new("run-restart");
    let prefix = unique_prefix("run-restart");
    let mut board = proprio();
    board
        .arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--scenario")
        .arg(config("scenarios/flat.toml"))
        .arg("--report")
        .arg(dir.path("board-alone.json"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    let mut board = common::Proc::spawn("fakeboard", board);
    let (pty, _stdout) = common::read_line_starting(board.take_stdout(), "PTY ");
    let out = dir.path("run");
    let mut run = proprio();
    run.arg("run")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--gateway-config")
        .arg(config("gateway.toml"))
        .arg("--observer-config")
        .arg(config("observer.toml"))
        .args(["--port", &pty, "--seconds", "6", "--prefix", &prefix])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let run = Run::spawn(run, &prefix);
    let d = out.display().to_string();
    pid_other_than(&[&d, "proprio gateway "], None);
    let behavior = pid_other_than(&[&d, "proprio behavior "], None);
    std::thread::sleep(Duration::from_secs(1));
    kill9(behavior);
    reaped(behavior);
    let back = pid_other_than(&[&d, "proprio behavior "], Some(behavior));
    assert_ne!(back, behavior);
    let result = run.output();
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert_eq!(result.status.code(), Some(0), "{stderr}");
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["ended_by"], "duration", "{s}");
    let restarts = s["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 1, "{s}");
    assert_eq!(restarts[0]["child"], "behavior", "{s}");
    assert_eq!(restarts[0]["restarted"], true, "{s}");
    assert!(s["link"]["gateway"]["commands_zeroed_by_timeout"].as_u64().unwrap() > 0, "{s}");
    drop(board);
    assert!(gone(&prefix).is_empty());
}
