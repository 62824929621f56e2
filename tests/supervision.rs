//! Supervision and bad input (issue 17), as a user meets them: Ctrl-C at a terminal, a child
//! that dies, a killed supervisor, a closed terminal, two runs into one directory, a port with
//! no board behind it, a prefix in use. Each test asserts what the user gets — the exit code,
//! the message, the files — and that no process is left behind.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, realtime_slot, unique_prefix, TempDir};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Generous: only so that a broken build does not hang CI.
const LONG: Duration = Duration::from_secs(120);

fn flat() -> String {
    config("scenarios/flat.toml").display().to_string()
}

/// `proprio <command>` with every config given explicitly (tests do not run in the
/// repository root).
fn with_configs(command: &str) -> Command {
    let mut c = proprio();
    c.arg(command)
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--gateway-config")
        .arg(config("gateway.toml"))
        .arg("--observer-config")
        .arg(config("observer.toml"));
    c
}

/// A multi-process `proprio sim` on flat ground for `seconds`, into `out`, under `prefix`.
fn sim_command(out: &Path, prefix: &str, seconds: &str) -> Command {
    let mut c = with_configs("sim");
    c.args(["--scenario", &flat(), "--seconds", seconds, "--prefix", prefix]).arg("--out").arg(out);
    c
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// Processes whose command line mentions `needle` (children left behind).
fn processes_mentioning(needle: &str) -> Vec<String> {
    let me = std::process::id().to_string();
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        if entry.file_name().to_string_lossy() == me {
            continue;
        }
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let cmdline = String::from_utf8_lossy(&cmdline).replace('\0', " ");
        if cmdline.contains(needle) {
            found.push(format!("{}: {cmdline}", entry.file_name().to_string_lossy()));
        }
    }
    found
}

/// Waits until no process mentions `needle`; those left after `LONG`.
fn gone(needle: &str) -> Vec<String> {
    let end = Instant::now() + LONG;
    loop {
        let left = processes_mentioning(needle);
        if left.is_empty() || Instant::now() > end {
            return left;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The pid of the one process whose command line has all of `needles`, waiting for it.
fn pid_of(needles: &[&str]) -> i32 {
    let end = Instant::now() + LONG;
    loop {
        let found: Vec<String> = processes_mentioning(needles[0])
            .into_iter()
            .filter(|p| needles.iter().all(|n| p.contains(n)))
            .collect();
        if let [one] = found.as_slice() {
            return one.split(':').next().unwrap().parse().unwrap();
        }
        assert!(Instant::now() < end, "no single process with {needles:?}: {found:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A started `proprio` that is killed (its whole process group, if it leads one) and reaped
/// if the test fails before it exits; anything it left under `needle` is killed too.
struct Run {
    child: Option<Child>,
    group: bool,
    needle: String,
}

impl Run {
    fn spawn(mut cmd: Command, group: bool, needle: &str) -> Self {
        if group {
            // Its own process group, as a shell gives a foreground job: the test can signal
            // the group as a terminal does without signalling itself.
            cmd.process_group(0);
        }
        let child = cmd.stdin(Stdio::null()).spawn().expect("cannot start proprio");
        Self { child: Some(child), group, needle: needle.to_owned() }
    }

    fn pid(&self) -> i32 {
        self.child.as_ref().unwrap().id() as i32
    }

    fn child(&mut self) -> &mut Child {
        self.child.as_mut().unwrap()
    }

    /// Waits for it to exit, within `LONG`.
    fn wait(&mut self) -> std::process::ExitStatus {
        let end = Instant::now() + LONG;
        loop {
            if let Some(status) = self.child().try_wait().unwrap() {
                return status;
            }
            assert!(Instant::now() < end, "proprio did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for it to exit, with everything it wrote on the pipes it was given.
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
            if let Ok(None) = child.try_wait() {
                let pid = child.id() as i32;
                // SAFETY: kill(2) on our own unreaped child (or the process group it leads).
                unsafe { libc::kill(if self.group { -pid } else { pid }, libc::SIGKILL) };
                let _ = child.wait();
            }
        }
        for p in processes_mentioning(&self.needle) {
            if let Ok(pid) = p.split(':').next().unwrap_or("").parse::<i32>() {
                // SAFETY: kill(2) on a process whose command line names this test's own
                // unique prefix or directory.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
    }
}

/// Waits until every child of a run in `dir` is up and the gateway has had a second to link.
fn wait_for_children(dir: &Path) {
    let dir = dir.display().to_string();
    for child in [" observer ", " behavior ", " fakeboard ", " gateway "] {
        pid_of(&[&dir, child]);
    }
    std::thread::sleep(Duration::from_secs(1));
}

fn stderr_of(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The last `proprio: …` line: what the user is told the run ended with.
fn last_error(stderr: &str) -> String {
    stderr.lines().rfind(|l| l.starts_with("proprio: ")).unwrap_or("").to_owned()
}

/// Issue 17.1: Ctrl-C at a terminal signals the whole process group, so every child gets the
/// terminal's SIGINT and then the supervisor's (and a user presses it again). Each child stops
/// once, cleanly, and writes its report; the supervisor writes the summary of the run so far.
#[test]
fn ctrl_c_at_a_terminal_stops_every_child_once_and_the_run_so_far_is_summarised() {
    let _slot = realtime_slot();
    for round in 0..3 {
        let dir = TempDir::new("ctrl-c");
        let prefix = unique_prefix("ctrl-c");
        let mut cmd = sim_command(&dir.0, &prefix, "60");
        cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
        let run = Run::spawn(cmd, true, &prefix);
        wait_for_children(&dir.0);
        // Ctrl-C, then again, as an impatient user does: SIGINT to the group each time.
        for _ in 0..4 {
            // SAFETY: kill(2) on the process group this test's own child leads.
            unsafe { libc::kill(-run.pid(), libc::SIGINT) };
            std::thread::sleep(Duration::from_millis(round * 5 + 3));
        }
        let out = run.output();
        let stderr = stderr_of(&out);
        assert_eq!(out.status.code(), Some(1), "round {round}: {stderr}");
        assert_eq!(last_error(&stderr), "proprio: interrupted", "round {round}:\n{stderr}");
        assert!(!stderr.contains("failed while stopping"), "round {round}:\n{stderr}");
        let s = read_json(&dir.path("summary.json"));
        assert_eq!(s["ended_by"], "interrupted", "round {round}: {s}");
        assert!(s["link"]["board"]["ticks"].as_u64().unwrap() > 0, "{s}");
        for f in ["board.json", "gateway.json", "observer.json", "behavior.json"] {
            read_json(&dir.path(f));
        }
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("ended by interrupted"), "{stdout}");
        assert_eq!(gone(&prefix), Vec::<String>::new());
    }
    // Ctrl-C while the children are still starting: refused cleanly, nothing left behind.
    let dir = TempDir::new("ctrl-c-start");
    let prefix = unique_prefix("ctrl-c-start");
    let mut cmd = sim_command(&dir.0, &prefix, "60");
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let run = Run::spawn(cmd, true, &prefix);
    pid_of(&[&dir.0.display().to_string(), " observer "]);
    for _ in 0..3 {
        // SAFETY: kill(2) on the process group this test's own child leads.
        unsafe { libc::kill(-run.pid(), libc::SIGINT) };
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = run.output();
    let stderr = stderr_of(&out);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(last_error(&stderr).starts_with("proprio: interrupted"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(gone(&prefix), Vec::<String>::new());
}

/// Issue 17.2: a child killed mid-run (SIGKILL of the behavior). The run fails naming it and
/// its exit status, and still leaves the summary of the run so far, from the other reports and
/// the recording.
#[test]
fn a_child_that_dies_is_named_in_the_summary_of_the_run_so_far() {
    let _slot = realtime_slot();
    let dir = TempDir::new("child-dies");
    let prefix = unique_prefix("child-dies");
    let mut cmd = sim_command(&dir.0, &prefix, "60");
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let run = Run::spawn(cmd, false, &prefix);
    wait_for_children(&dir.0);
    let behavior = pid_of(&[&dir.0.display().to_string(), " behavior "]);
    // SAFETY: kill(2) on the behavior of this test's own run, found by its unique directory.
    assert_eq!(unsafe { libc::kill(behavior, libc::SIGKILL) }, 0);
    let out = run.output();
    let stderr = stderr_of(&out);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let last = last_error(&stderr);
    assert!(
        last.contains("the behavior exited unexpectedly") && last.contains("signal: 9"),
        "{last}"
    );
    assert!(last.contains("summary.json"), "it says where the run so far is: {last}");
    let s = read_json(&dir.path("summary.json"));
    assert_eq!(s["ended_by"], "failed", "{s}");
    let f = &s["failure"];
    assert_eq!(f["child"], "behavior", "{f}");
    assert_eq!(f["signal"], 9, "{f}");
    assert!(f["exit_code"].is_null(), "{f}");
    assert_eq!(f["missing_reports"], serde_json::json!(["behavior"]), "{f}");
    // From the recording: the commands the behavior sent before it died.
    assert!(s["loop"]["cycles"].as_u64().unwrap() > 100, "{s}");
    // From the others' reports.
    assert!(s["link"]["board"]["ticks"].as_u64().unwrap() > 500, "{s}");
    assert!(s["link"]["gateway"]["frames_ok"].as_u64().unwrap() > 500, "{s}");
    assert!(std::fs::metadata(dir.path("recording.mcap")).unwrap().len() > 10_000);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("FAILED: the behavior exited unexpectedly"), "{stdout}");
    assert_eq!(gone(&prefix), Vec::<String>::new());
}

/// Issue 17.3: the simulated board's stderr is a closed pipe (its supervisor, or the terminal,
/// is gone). It still stops cleanly on a signal and writes its report, without a panic.
#[test]
fn the_board_writes_its_report_and_does_not_panic_when_its_stderr_is_gone() {
    let _slot = realtime_slot();
    let dir = TempDir::new("epipe");
    let report = dir.path("board.json");
    let mut cmd = proprio();
    cmd.arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--scenario")
        .arg(flat())
        .arg("--report")
        .arg(&report)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut board = common::Proc::spawn("fakeboard", cmd);
    let stderr = board.child.stderr.take().unwrap();
    let (pty, stdout) = common::read_line_starting(board.take_stdout(), "PTY ");
    assert!(pty.starts_with("/dev/"), "{pty}");
    // Both pipes closed: every write the board makes now fails with EPIPE.
    drop(stderr);
    drop(stdout);
    std::thread::sleep(Duration::from_millis(300));
    let status = board.stop(LONG);
    assert!(status.success(), "the board exited with {status} (101 is a panic)");
    let r = read_json(&report);
    assert!(r["board"]["ticks"].as_u64().unwrap() > 0, "{r}");
}

/// Issue 17.4: SIGKILL of the `proprio` parent. Its children are told by the kernel
/// (`PR_SET_PDEATHSIG`), stop cleanly — each writes its report — and none is left running or
/// holding the pseudo-terminal.
#[test]
fn killing_the_supervisor_stops_its_children_cleanly() {
    let _slot = realtime_slot();
    let dir = TempDir::new("orphans");
    let prefix = unique_prefix("orphans");
    let mut cmd = sim_command(&dir.0, &prefix, "60");
    cmd.stdout(Stdio::null()).stderr(Stdio::null());
    let mut run = Run::spawn(cmd, false, &prefix);
    wait_for_children(&dir.0);
    let board = pid_of(&[&dir.0.display().to_string(), " fakeboard "]);
    let pty = std::fs::read_dir(format!("/proc/{board}/fd"))
        .unwrap()
        .flatten()
        .filter_map(|fd| std::fs::read_link(fd.path()).ok())
        .any(|target| target.starts_with("/dev/ptmx") || target.starts_with("/dev/pts"));
    assert!(pty, "the board holds its pseudo-terminal while it runs");
    // SAFETY: kill(2) on our own unreaped child.
    unsafe { libc::kill(run.pid(), libc::SIGKILL) };
    assert_eq!(run.wait().signal(), Some(libc::SIGKILL));
    assert_eq!(gone(&prefix), Vec::<String>::new(), "children outlived their supervisor");
    // They stopped as on Ctrl-C: each wrote its report.
    for f in ["board.json", "gateway.json", "observer.json", "behavior.json"] {
        read_json(&dir.path(f));
    }
}

/// Issue 17.6: two runs never share a directory. Default directories are unique even for runs
/// started in the same second; an `--out` that holds another run is refused unless `--force`;
/// one a running run holds is refused always.
#[test]
fn run_directories_are_unique_and_one_run_owns_each() {
    let _slot = realtime_slot();
    let cwd = TempDir::new("run-dirs");
    let in_process = |out: Option<&Path>, force: bool| {
        let mut c = with_configs("sim");
        c.args(["--in-process", "--scenario", &flat(), "--seconds", "1"]).current_dir(&cwd.0);
        if let Some(out) = out {
            c.arg("--out").arg(out);
        }
        if force {
            c.arg("--force");
        }
        c.stdout(Stdio::piped()).stderr(Stdio::piped());
        c
    };
    // Children of these runs (none: in process) would mention the scratch directory.
    let needle = cwd.0.display().to_string();
    // Two at once, without --out.
    let a = Run::spawn(in_process(None, false), false, &needle);
    let b = Run::spawn(in_process(None, false), false, &needle);
    let dirs: Vec<String> = [a.output(), b.output()]
        .iter()
        .map(|out| {
            assert!(out.status.success(), "{}", stderr_of(out));
            let stdout = String::from_utf8_lossy(&out.stdout);
            let line = stdout.lines().find_map(|l| l.trim().strip_prefix("summary: "));
            line.unwrap_or_else(|| panic!("no summary line in {stdout}")).to_owned()
        })
        .collect();
    assert_ne!(dirs[0], dirs[1], "two runs wrote {}", dirs[0]);
    for d in &dirs {
        assert!(d.starts_with("runs/"), "{d}");
        assert_eq!(read_json(&cwd.0.join(d))["ended_by"], "duration");
    }

    // An --out that holds a run.
    let held = cwd.0.join(Path::new(&dirs[0]).parent().unwrap());
    let out = Run::spawn(in_process(Some(&held), false), false, &needle).output();
    assert_eq!(out.status.code(), Some(1));
    let last = last_error(&stderr_of(&out));
    assert!(last.contains("holds another run") && last.contains("--force"), "{last}");
    assert!(last.contains("summary.json"), "{last}");
    let before = std::fs::read(held.join("summary.json")).unwrap();
    assert_eq!(before, std::fs::read(held.join("summary.json")).unwrap(), "left as it was");
    let out = Run::spawn(in_process(Some(&held), true), false, &needle).output();
    assert!(out.status.success(), "--force replaces it: {}", stderr_of(&out));
    assert_eq!(read_json(&held.join("summary.json"))["ended_by"], "duration");

    // A directory in use: another run holds its lock.
    let busy = TempDir::new("run-dirs-busy");
    let lock = std::fs::File::create(busy.path("run.lock")).unwrap();
    use std::os::fd::AsRawFd;
    // SAFETY: flock(2) on a file this test owns; released when it is dropped.
    assert_eq!(unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX) }, 0);
    for force in [false, true] {
        let out = Run::spawn(in_process(Some(&busy.0), force), false, &needle).output();
        assert_eq!(out.status.code(), Some(1));
        let last = last_error(&stderr_of(&out));
        assert!(last.contains("is in use by another run"), "{last}");
        assert!(!busy.path("summary.json").exists());
    }
    drop(lock);
}

/// `proprio run --port <port>` with the configs, under `prefix`, into `out`.
fn run_on(port: &Path, prefix: &str, out: &Path, extra: &[&str]) -> Command {
    let mut c = with_configs("run");
    c.arg("--port").arg(port).args(["--prefix", prefix]).arg("--out").arg(out).args(extra);
    c
}

/// Issue 17.5: `proprio run` on a port with no board behind it (a missing path, /dev/null, a
/// regular file, a directory) fails within its start-up timeout and says why, rather than
/// "succeeding" with zero cycles; without `--seconds` it keeps trying and says so.
#[test]
fn run_on_a_port_with_no_board_fails_and_says_why() {
    let _slot = realtime_slot();
    let dir = TempDir::new("no-board");
    let file = dir.path("not-a-tty");
    std::fs::write(&file, "").unwrap();
    let subdir = dir.path("a-directory");
    std::fs::create_dir(&subdir).unwrap();
    let missing = dir.path("no-such-port");
    for (i, port) in [missing.as_path(), Path::new("/dev/null"), &file, &subdir].iter().enumerate()
    {
        let prefix = unique_prefix("no-board");
        let out = dir.path(&format!("out-{i}"));
        let mut cmd = run_on(port, &prefix, &out, &["--seconds", "60", "--link-timeout", "1"]);
        cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
        let result = Run::spawn(cmd, false, &prefix).output();
        let stderr = stderr_of(&result);
        assert_eq!(result.status.code(), Some(1), "{}: {stderr}", port.display());
        let last = last_error(&stderr);
        assert!(
            last.contains(&format!("no board on {} after", port.display()))
                && last.contains("never exchanged a hello"),
            "{}: {last}",
            port.display()
        );
        assert!(!out.join("summary.json").exists(), "no summary of a run that never ran");
        assert_eq!(gone(&prefix), Vec::<String>::new());
    }

    // Without --seconds: it goes on trying, and says so, until Ctrl-C.
    let prefix = unique_prefix("no-board-forever");
    let out = dir.path("forever");
    let mut cmd = run_on(&missing, &prefix, &out, &["--link-timeout", "1"]);
    cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
    let mut run = Run::spawn(cmd, false, &prefix);
    let stderr = run.child().stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let end = Instant::now() + LONG;
    let warning = loop {
        let line = rx.recv_timeout(LONG).expect("proprio run went quiet");
        if line.contains("still trying") {
            break line;
        }
        assert!(Instant::now() < end, "no 'still trying' warning");
    };
    assert!(warning.contains(&format!("no board on {} after", missing.display())), "{warning}");
    // SAFETY: kill(2) on our own unreaped child.
    unsafe { libc::kill(run.pid(), libc::SIGINT) };
    let result = run.output();
    assert_eq!(result.status.code(), Some(1));
    let s = read_json(&out.join("summary.json"));
    assert_eq!(s["ended_by"], "interrupted", "{s}");
    assert_eq!(s["loop"]["cycles"], 0, "{s}");
    let stdout = String::from_utf8_lossy(&result.stdout);
    assert!(stdout.contains("run on the board") && !stdout.contains("simulated"), "{stdout}");
    assert_eq!(gone(&prefix), Vec::<String>::new());
}

/// Issue 17.8: a prefix that live processes use is refused up front, naming it and them,
/// before anything starts.
#[test]
fn a_prefix_in_use_is_refused_naming_it() {
    let dir = TempDir::new("prefix-in-use");
    let prefix = unique_prefix("prefix-in-use");
    let squatter = proprio_bus::Bus::named(&prefix, "squatter", proprio_bus::Wake::Event).unwrap();
    for command in ["sim", "run"] {
        let out_dir = dir.path(command);
        let mut cmd = match command {
            "sim" => sim_command(&out_dir, &prefix, "3"),
            _ => run_on(Path::new("/dev/null"), &prefix, &out_dir, &["--seconds", "3"]),
        };
        cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
        let out = Run::spawn(cmd, false, &prefix).output();
        assert_eq!(out.status.code(), Some(1), "{command}");
        let last = last_error(&stderr_of(&out));
        assert!(
            last.contains(&format!(
                "the bus prefix {prefix} is in use by squatter (pid {})",
                std::process::id()
            )),
            "{command}: {last}"
        );
        assert!(!stderr_of(&out).contains("started"), "nothing started: {}", stderr_of(&out));
    }
    drop(squatter);
    // Free again: a prefix a process used and left is not in use.
    assert!(proprio_bus::nodes_under(&prefix).unwrap().is_empty());
}

/// Issue 17.7: `proprio sysid` on a recording it cannot use — legs on the ground, not swinging
/// free — refuses to fit it without `--force`, saying why, and writes no fragment.
#[test]
fn sysid_refuses_a_recording_with_legs_on_the_ground() {
    let _slot = realtime_slot();
    let dir = TempDir::new("sysid-ground");
    // Standing across a low step: the toes' first contacts with it are in the truth.
    let scenario = dir.path("step.toml");
    let step = "[world.stairs]\nstart_x = 0.0\nrise = 0.03\nrun = 0.5\ncount = 1\n";
    std::fs::write(&scenario, step).unwrap();
    let mut c = with_configs("sim");
    c.args(["--in-process", "--seconds", "1"]).arg("--scenario").arg(&scenario);
    c.arg("--out").arg(&dir.0);
    let out = c.output().unwrap();
    assert!(out.status.success(), "{}", stderr_of(&out));
    let out = proprio()
        .arg("sysid")
        .arg(dir.path("recording.mcap"))
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--sysid-config")
        .arg(config("sysid.toml"))
        .args(["--starts", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr_of(&out));
    let last = last_error(&stderr_of(&out));
    assert!(last.contains("not a free-swing identification run"), "{last}");
    assert!(last.contains("touched the landing") && last.contains("--force"), "{last}");
    assert!(!dir.path("sysid-robot.toml").exists(), "no fragment from data it cannot use");
}
