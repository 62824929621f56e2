//! `proprio bench loop` end to end, with the binary cargo built: every row measured at least
//! the cycles asked, its percentiles in order, the ratios computed from the rows; bad flags
//! refused naming the flag. No wall-clock time is asserted (the test machines are shared).
//!
//! The command makes a unique iceoryx2 prefix per row itself (its pid and the time) and stops
//! its children on any exit; the test kills the command if it is dropped unfinished.

// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use serde_json::Value;
use std::io::Read;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn proprio(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_proprio"));
    c.current_dir(root()).args(args).env("RUST_LOG", "warn");
    c
}

/// A child killed (and reaped) when dropped, also when a test fails.
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            // SIGINT first: the bench then stops its own children.
            let _ = Command::new("kill").args(["-INT", &self.0.id().to_string()]).status();
            let end = Instant::now() + Duration::from_secs(10);
            while Instant::now() < end {
                if let Ok(Some(_)) = self.0.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// Runs `proprio <args>` to its end (at most `limit`): exit success, stdout, stderr.
fn run(args: &[&str], limit: Duration) -> (bool, String, String) {
    let child = proprio(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut running = Running(child);
    let mut out = running.0.stdout.take().unwrap();
    let mut err = running.0.stderr.take().unwrap();
    let out_thread = std::thread::spawn(move || {
        let mut s = String::new();
        out.read_to_string(&mut s).unwrap();
        s
    });
    let err_thread = std::thread::spawn(move || {
        let mut s = String::new();
        err.read_to_string(&mut s).unwrap();
        s
    });
    let end = Instant::now() + limit;
    let status = loop {
        if let Some(status) = running.0.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < end, "proprio {args:?} did not finish within {limit:?}");
        std::thread::sleep(Duration::from_millis(100));
    };
    (status.success(), out_thread.join().unwrap(), err_thread.join().unwrap())
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn every_row_is_measured_in_order_and_the_ratios_come_from_the_rows() {
    let (ok, out, err) =
        run(&["bench", "loop", "--cycles", "1000", "--json"], Duration::from_secs(600));
    assert!(ok, "proprio bench loop failed:\n{err}");
    let report: Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(report["cycles"], 1000);
    assert_eq!(report["pty_bytes"], serde_json::json!([132, 32]));
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1, "no --realtime: one run");
    let run = &runs[0];
    assert_eq!(run["realtime"], false);
    let rows = run["rows"].as_array().unwrap();
    let names: Vec<(String, Value)> =
        rows.iter().map(|r| (r["path"].as_str().unwrap().to_owned(), r["wake"].clone())).collect();
    let want = [
        ("iceoryx2", "event"),
        ("iceoryx2", "spin"),
        ("pty", ""),
        ("loop", "event"),
        ("loop", "spin"),
        ("loop_pipelined", "event"),
    ];
    assert_eq!(names.len(), want.len(), "{names:?}");
    for ((path, wake), (want_path, want_wake)) in names.iter().zip(want) {
        assert_eq!(path, want_path);
        match want_wake {
            "" => assert!(wake.is_null(), "{path}: {wake}"),
            w => assert_eq!(wake, w, "{path}"),
        }
    }
    for r in rows {
        let l = &r["latency_us"];
        let (p50, p99, p999, max) = (f(&l["p50"]), f(&l["p99"]), f(&l["p999"]), f(&l["max"]));
        assert!(l["count"].as_u64().unwrap() >= 1000, "{r}");
        assert!(0.0 <= p50 && p50 <= p99 && p99 <= p999 && p999 <= max, "{r}");
        assert!(r["missing"].as_u64().is_some(), "{r}");
    }
    let p99 = |path: &str, wake: Value| {
        let row = rows.iter().find(|r| r["path"] == path && r["wake"] == wake).unwrap();
        f(&row["latency_us"]["p99"])
    };
    let ratios = run["ratios"].as_array().unwrap();
    assert_eq!(ratios.len(), 2, "{ratios:?}");
    for q in ratios {
        let wake = q["wake"].clone();
        let expected =
            p99("loop", wake.clone()) / (p99("iceoryx2", wake.clone()) + p99("pty", Value::Null));
        assert!((f(&q["ratio"]) - expected).abs() <= 1e-9 * expected, "{q} vs {expected}");
        assert_eq!(q["goal_met"], expected <= 1.5, "{q}");
    }
    assert_eq!(run["answers_waited_out"].as_array().unwrap().len(), 2);
}

#[test]
fn bad_flags_are_refused_naming_the_flag() {
    for (args, flag) in [
        (&["--cycles", "0"][..], "--cycles"),
        (&["--cycles", "nan"], "--cycles"),
        (&["--cycles", "999"], "--cycles"),
        (&["--rate-hz", "-1"], "--rate-hz"),
        (&["--rate-hz", "nan"], "--rate-hz"),
        (&["--answer-wait-us", "0"], "--answer-wait-us"),
        (&["--cpu-board", "0"], "--realtime"),
    ] {
        let mut all = vec!["bench", "loop"];
        all.extend_from_slice(args);
        let (ok, out, err) = run(&all, Duration::from_secs(60));
        assert!(!ok, "{all:?} was accepted:\n{out}");
        assert!(err.contains(flag), "{all:?}: the error does not name {flag}:\n{err}");
        assert!(!err.contains("panicked"), "{all:?}:\n{err}");
        assert!(out.is_empty(), "{all:?} printed a result:\n{out}");
    }
}
