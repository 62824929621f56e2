//! Every duration, gain, rate and count of every subcommand is checked (issue 14): a bad value
//! is refused with an error — clap's (exit 2) or the command's (exit 1), never a panic (101) —
//! that names the flag and what is allowed; a good value still runs.
//!
//! Negative values are passed as `--flag=-1`: `--flag -1` is refused by clap as an unknown
//! argument `-1` before any parser sees it.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{proprio, unique_prefix};
use std::path::PathBuf;
use std::process::Output;

/// The repository's root: the subcommands' default config paths (`config/...`) resolve there.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn run(args: &[String]) -> Output {
    proprio().current_dir(root()).args(args).output().unwrap()
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|a| (*a).to_owned()).collect()
}

/// `proprio <command> <flag>=<value>` for each of `values` is refused, without a panic, by an
/// error that names `flag` and contains `allowed`.
fn refused(command: &[&str], flag: &str, values: &[&str], allowed: &str) {
    for value in values {
        let mut args = strings(command);
        args.push(format!("{flag}={value}"));
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        assert!(
            matches!(code, Some(1) | Some(2)),
            "{args:?}: exit {code:?}, want 1 or 2 (not a panic or a run)\n{err}"
        );
        assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
        assert!(err.contains(flag), "{args:?}: the error does not name {flag}:\n{err}");
        assert!(
            err.contains(&format!("allowed: {allowed}")),
            "{args:?}: the error does not say `allowed: {allowed}`:\n{err}"
        );
    }
}

/// `proprio <args>` succeeds.
fn accepted(args: &[String]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: exit {:?}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The values no duration in seconds takes.
const BAD_SECONDS: [&str; 9] = ["nan", "NaN", "inf", "-inf", "-1", "0", "1e19", "1e300", "1000001"];
const SECONDS: &str = "> 0 and <= 1000000 s";

#[test]
fn every_service_refuses_a_bad_duration() {
    for command in [
        &["gateway"][..],
        &["observer"],
        &["behavior"],
        &["hold"],
        &["trot"],
        &["loopback"],
        &["run", "--port", "/dev/null"],
    ] {
        refused(command, "--seconds", &BAD_SECONDS, SECONDS);
    }
    // The simulated board counts board time: 0 s is a board that stops at once.
    refused(&["fakeboard"], "--seconds", &["nan", "inf", "-1", "1e19", "1e300"], "0 to 1000000");
}

#[test]
fn the_gateway_command_timeout_has_gateway_toml_s_range() {
    for value in ["nan", "-5", "0", "1e12", "inf", "0.5", "1000.5"] {
        let args = strings(&["gateway", &format!("--command-timeout-ms={value}")]);
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("--command-timeout-ms = ")
                && err.contains("is out of range (allowed: 1 to 1000)")
                && err.contains("safety.command_timeout_ms"),
            "{args:?}\n{err}"
        );
    }
}

#[test]
fn a_good_gateway_timeout_and_duration_still_run() {
    // No board: the gateway retries the missing port until --seconds, then exits 0.
    let prefix = unique_prefix("flags-gateway");
    accepted(&strings(&[
        "gateway",
        "--port",
        "/nonexistent/tty-proprio-flags",
        "--prefix",
        &prefix,
        "--command-timeout-ms",
        "25",
        "--seconds",
        "0.3",
    ]));
}

#[test]
fn the_observer_command_wait_is_bounded() {
    refused(
        &["observer"],
        "--command-wait-us",
        &["-1", "1000001", "1e19", "nan", "1.5"],
        "0 to 1000000",
    );
}

#[test]
fn hold_refuses_bad_gains_points_and_times() {
    let bad = ["nan", "inf", "-inf", "-1", "1e19"];
    refused(&["hold"], "--kp", &[&bad[..], &["101"]].concat(), "0 to 100");
    refused(&["hold"], "--kd", &[&bad[..], &["11"]].concat(), "0 to 10");
    refused(&["hold"], "--settle-s", &bad, "0 to 1000000");
    refused(&["hold"], "--toe", &["nan,-0.2", "0,inf", "1,-0.2", "0,1e300"], "-0.3 to 0.3");
}

#[test]
fn hold_still_runs_with_good_gains() {
    // Nobody publishes states: it holds nothing until --seconds and exits 0.
    let prefix = unique_prefix("flags-hold");
    accepted(&strings(&[
        "hold",
        "--prefix",
        &prefix,
        "--kp",
        "0.5",
        "--kd",
        "0",
        "--toe",
        "0.05,-0.18",
        "--seconds",
        "0.2",
    ]));
}

#[test]
fn loopback_refuses_bad_rates() {
    for flag in ["--corrupt-rate", "--drop-rate"] {
        refused(&["loopback"], flag, &["nan", "inf", "-1", "1.5", "1e19"], "0 to 1");
    }
}

#[test]
fn the_simulated_board_refuses_every_bad_setting() {
    let fb = ["fakeboard"];
    let floats = ["nan", "inf", "-1", "1e19"];
    for (flag, allowed) in [
        ("--encoder-noise", "0 to 0.1 rad"),
        ("--velocity-noise", "0 to 100 rad/s"),
        ("--supply-v", "0 to 60 V"),
        ("--sag-v-per-s", "0 to 60 V/s"),
        ("--truth-delay-ms", "0 to 50 ms"),
        ("--corrupt-rate", "0 to 1"),
        ("--drop-rate", "0 to 1"),
        ("--duplicate-rate", "0 to 1"),
        ("--garbage-rate", "0 to 1"),
    ] {
        refused(&fb, flag, &floats, allowed);
    }
    refused(&fb, "--truth", &["I1=nan", "Kt=inf", "R=-1", "m1=1e19"], "> 0 and <= 10");
    refused(&fb, "--truth", &["b_j=nan", "tau_s=-1"], "0 to 10");
    let ints = ["-1", "1e19", "nan", "1.5", "99999999999999999999"];
    refused(&fb, "--board-timeout-ms", &[&ints[..], &["0", "60001"]].concat(), "1 to 60000");
    refused(&fb, "--substeps", &[&ints[..], &["0", "1001"]].concat(), "1 to 1000");
    refused(&fb, "--encoder-bits", &[&ints[..], &["25"]].concat(), "0 to 24");
    refused(&fb, "--baud", &[&ints[..], &["0", "9599"]].concat(), "9600 to 100000000");
    refused(&["fakeboard", "--stall-ms", "10"], "--stall-at-ms", &ints, "0 to 86400000");
    refused(&["fakeboard", "--stall-at-ms", "10"], "--stall-ms", &ints, "0 to 3600000");
    let paced = ["fakeboard", "--pace-prefix", "proprio-flags"];
    refused(&paced, "--pace-after-ms", &[&ints[..], &["0", "1001"]].concat(), "1 to 1000");
    refused(&paced, "--pace-max-ms", &[&ints[..], &["0", "60001"]].concat(), "1 to 60000");
    refused(&fb, "--toe", &["nan,-0.2", "0,inf", "1,-0.2"], "-0.3 to 0.3");
}

#[test]
fn the_simulated_board_still_runs_with_good_settings() {
    let out = accepted(&strings(&[
        "fakeboard",
        "--seconds",
        "0.05",
        "--encoder-noise",
        "0.001",
        "--drop-rate",
        "0.1",
        "--substeps",
        "5",
        "--toe",
        "0.05,-0.18",
    ]));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("PTY "));
}

#[test]
fn sim_seconds_has_the_scenario_s_range_and_its_stalls_theirs() {
    for value in ["nan", "inf", "-1", "0", "1e19", "1e300", "86401"] {
        let args = strings(&["sim", &format!("--seconds={value}")]);
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("--seconds = ")
                && err.contains("(allowed: > 0 and <= 86400 s)")
                && err.contains("run.duration_s"),
            "{args:?}\n{err}"
        );
    }
    let sim = ["sim", "--in-process"];
    refused(&sim, "--host-stall-rate", &["nan", "inf", "-1", "0.6", "1e19"], "0 to 0.5");
    refused(&sim, "--host-stall-max-ms", &["0", "1", "1001", "-1", "1e19", "nan"], "2 to 1000");
}

#[test]
fn model_eval_refuses_non_finite_and_absurd_states() {
    let eval = ["model", "eval", "--theta", "1,-1"];
    refused(&eval, "--pitch", &["nan", "inf", "-inf", "1e19", "101"], "-100 to 100");
    refused(&["model", "eval"], "--theta", &["nan,0", "0,inf", "1e300,0"], "-100 to 100");
    refused(&eval, "--dtheta", &["inf,0", "0,nan", "1e19,0"], "-10000 to 10000");
}

#[test]
fn model_eval_still_evaluates_a_good_state() {
    let out = accepted(&strings(&["model", "eval", "--theta=1.2,-1", "--pitch=0.3", "--json"]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pitch"].as_f64(), Some(0.3));
    assert!(v["energy"].as_f64().is_some_and(f64::is_finite), "{v}");
}

#[test]
fn sysid_and_the_experiment_refuse_bad_counts() {
    let sysid = ["sysid", "no-such-recording.mcap"];
    refused(&sysid, "--starts", &["0", "65", "-1", "1e19", "nan"], "1 to 64");
    refused(&sysid, "--link-lag-ticks", &["9", "-1", "1.5"], "0 to 8");
    refused(&["experiment", "table2"], "--settle-cycles", &["0", "101", "-1", "nan"], "1 to 100");
}

#[test]
fn calibrate_refuses_a_pulse_beyond_its_bounds() {
    // Refused before the port (here not a serial port at all) is opened.
    let calibrate = ["calibrate", "--port", "/dev/null"];
    refused(
        &calibrate,
        "--pwm",
        &["0", "0.009", "0.21", "1", "-0.05", "nan", "inf"],
        "0.01 to 0.2",
    );
    refused(&calibrate, "--pulse-ms", &["0", "9", "201", "-1", "1.5", "1e19"], "10 to 200");
    let pi = std::f64::consts::PI;
    refused(&calibrate, "--rest-theta", &["4,0", "0,-3.2", "nan,0"], &format!("{} to {pi}", -pi));
}
