//! The observer as a process: the simulated board in the free-swing world, the gateway,
//! `proprio trot` (the scheduled trot, publishing the behavior's status) and `proprio observer`,
//! each a process under the test's own prefix; the test listens to `residuals` (and to
//! `command`, to tell when the machine's scheduling rather than the observer moved the legs)
//! on the bus. The gateway answers at once (`--answer-wait-us 0`), so its commands act two
//! ticks after their state where observer.toml guesses one: the observer has to take the lag
//! from the gateway's link health.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, read_line_starting, realtime_slot, unique_prefix, Proc, TempDir};
use proprio_bus::{qos, Bus, Command as BusCommand, Residuals, Topic, Wake};
use serde_json::Value;
use std::collections::HashMap;
use std::process::Stdio;
use std::time::{Duration, Instant};

/// Board milliseconds of residuals to collect.
const BOARD_MS: u64 = 2000;
/// Residuals from this many board ms after the first one on count as settled (the trot starts
/// from rest; offline residuals are withheld for its first 200 ms).
const SETTLE_MS: u64 = 500;
/// Stale commands for this long (a state reaching the gateway this much later than a tick
/// after the one before, or a command this much after its state) are a scheduling
/// disturbance, ns.
const STALE_NS: u64 = 4_000_000;
/// Board ms after a disturbance that the legs count as off the schedule.
const RECOVER_MS: u64 = 100;

#[test]
fn observer_publishes_residuals_at_the_board_rate_and_reports() {
    let _slot = realtime_slot();
    let prefix = unique_prefix("observer");
    let dir = TempDir::new("observer");
    let report = dir.path("observer.json");

    let mut cmd = proprio();
    cmd.arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--scenario")
        .arg(config("scenarios/free-swing.toml"))
        .stdout(Stdio::piped());
    let mut board = Proc::spawn("fakeboard", cmd);
    let (pty, _) = read_line_starting(board.take_stdout(), "PTY ");
    let bus = Bus::new(&prefix, Wake::Event).unwrap();
    let buffer = qos::MAX_SUBSCRIBER_BUFFER;
    let residuals = bus.subscriber_with_buffer::<Residuals>(Topic::Residuals, buffer).unwrap();
    let commands = bus.subscriber_with_buffer::<BusCommand>(Topic::Command, buffer).unwrap();

    let mut obs = proprio();
    obs.args(["observer", "--prefix", &prefix])
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--config")
        .arg(config("observer.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--report")
        .arg(&report);
    let mut obs = Proc::spawn("observer", obs);
    let mut trot = proprio();
    trot.args(["trot", "--prefix", &prefix, "--json"])
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .stdout(Stdio::piped());
    let mut trot = Proc::spawn("trot", trot);
    // The gateway last, once the others are up (the observer builds its offline references at
    // start), so that the trot starts on a quiet machine: on two cores a start-up burst makes
    // the simulated board late, its ticks then run on stale commands and the legs leave the
    // schedule. Not a timing assertion: a slower start only delays the first state.
    std::thread::sleep(Duration::from_millis(500));
    let mut gw = proprio();
    // A command source descheduled for a few ms on a busy two-core machine is the rule, not a
    // fault: the gateway holds its last command that long rather than zeroing the motors (5 ms
    // by default), which would drop the legs off the schedule.
    gw.args(["gateway", "--port", &pty, "--prefix", &prefix, "--command-timeout-ms", "25"])
        .args(["--answer-wait-us", "0"])
        .arg("--config")
        .arg(config("gateway.toml"))
        .arg("--robot")
        .arg(config("robot.toml"));
    let mut gw = Proc::spawn("gateway", gw);

    // Collect 2 s of board time. The deadline only keeps a broken run from hanging the test.
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut samples: Vec<Sample> = Vec::with_capacity(4096);
    let mut commanded: HashMap<u64, u64> = HashMap::new();
    let span = |s: &[Sample]| s.last().map_or(0, |l| l.seq - s[0].seq);
    while span(&samples) < BOARD_MS {
        assert!(
            Instant::now() < deadline,
            "{} residuals in 60 s: the loop is not running",
            samples.len()
        );
        commands
            .drain(|c| {
                commanded.insert(c.state_seq, c.computed_ns);
            })
            .unwrap();
        residuals.drain(|r| samples.push(Sample::of(&r))).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let span = span(&samples);

    // The observer first: without the trot's commands the legs would drop.
    assert!(obs.stop(Duration::from_secs(5)).success(), "observer");
    assert!(trot.stop(Duration::from_secs(5)).success(), "trot");
    let mut summary = String::new();
    std::io::Read::read_to_string(&mut trot.take_stdout(), &mut summary).unwrap();
    assert!(gw.stop(Duration::from_secs(5)).success(), "gateway");
    assert!(board.stop(Duration::from_secs(5)).success(), "board");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();

    // Where the machine, not the observer, made the legs leave the schedule: a state that
    // reached the gateway late (the board or the gateway was descheduled: the board's ticks
    // meanwhile ran on a stale command), or whose command came late or not at all (the trot
    // was). The legs take a while to get back onto the schedule.
    let first = samples[0].seq;
    let mut disturbed_at = Vec::new();
    for (i, x) in samples.iter().enumerate() {
        // Board ms the legs ran on a stale command: the gateway heard nothing for that long,
        // or the command came that late (a command the test did not see counts as late).
        let quiet_ns = if i > 0 { x.time_ns.saturating_sub(samples[i - 1].time_ns) } else { 0 };
        let command_ns = commanded.get(&x.seq).map_or(STALE_NS, |&c| c.saturating_sub(x.time_ns));
        if quiet_ns.saturating_sub(1_000_000).max(command_ns) >= STALE_NS {
            disturbed_at.push(x.seq);
        }
    }
    let clean = |seq: u64| !disturbed_at.iter().any(|&d| d <= seq && seq < d + RECOVER_MS);
    let settled: Vec<Sample> =
        samples.iter().copied().filter(|x| x.seq >= first + SETTLE_MS).collect();
    let valid = |f: fn(&Sample) -> bool| settled.iter().filter(|x| f(x)).count();
    let (offline_valid, online_valid) = (valid(|x| x.offline_valid), valid(|x| x.online_valid));
    let undisturbed: Vec<&Sample> =
        settled.iter().filter(|x| x.offline_valid && clean(x.seq)).collect();
    let offline_max = undisturbed.iter().map(|x| x.offline_max).fold(0.0, f64::max);
    let offline_max_all = settled.iter().map(|x| x.offline_max).fold(0.0, f64::max);
    eprintln!(
        "{} residuals over {span} board ms; settled {}: offline valid {offline_valid}, online \
         valid {online_valid}; {} states disturbed by scheduling, {} settled samples clear of \
         them: offline r_θ max {offline_max:.4} rad ({offline_max_all:.4} over all); trot {}",
        samples.len(),
        settled.len(),
        disturbed_at.len(),
        undisturbed.len(),
        summary.trim()
    );
    eprintln!("observer report: {r:#}");

    // About one per board ms (some may be lost to the test's own sleeps: 16 queued at most).
    assert!(samples.len() > 1000, "{} residuals over {span} board ms", samples.len());
    assert!(offline_valid > settled.len() / 2, "{offline_valid} of {} valid", settled.len());
    assert!(online_valid > settled.len() / 2, "{online_valid} of {}", settled.len());
    // In free swing with the shipped truth the legs follow the offline reference: nothing
    // near the stair threshold (0.05 rad, gait.toml; measured 0.02–0.03 rad, as in lockstep).
    // The residual threshold can only be judged on samples the machine did not disturb (a
    // command source descheduled past the command timeout really drops the legs); on a
    // machine too busy to leave half of them, that one check is reported, not failed.
    if undisturbed.len() > settled.len() / 2 {
        assert!(offline_max < 0.05, "offline r_θ reached {offline_max} rad in free swing");
    } else {
        eprintln!(
            "too busy to judge the residual threshold: {} of {} samples clean",
            undisturbed.len(),
            settled.len()
        );
    }

    let cycles = r["cycles"].as_u64().unwrap();
    assert!(cycles > 1000, "{r}");
    assert!(r["commands_matched"].as_u64().unwrap() > cycles / 2, "{r}");
    let stairs: Vec<&Value> = r["detections"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["kind"] == "stair" && clean(d["seq"].as_u64().unwrap()))
        .collect();
    assert!(stairs.is_empty(), "stairs in free air: {stairs:?}");
    assert!(r["compute_us"]["count"].as_u64().unwrap() == cycles);
    assert!(r["compute_us"]["p50"].as_f64().unwrap() > 0.0);
    // observer.toml's 1 at start; the 2 ticks the gateway measured from its first readings on
    // (answering at once, with the newest command it had before publishing the state, no
    // answer can lag 1: a 1 here would be the observer's, not the machine's).
    assert_eq!(r["link_lag_ticks"], 2, "{r}");
    assert!(r["link_lag_changes"].as_u64().unwrap() >= 1, "{r}");
}

/// What the test keeps of one residuals sample.
#[derive(Debug, Clone, Copy)]
struct Sample {
    seq: u64,
    /// When the gateway received the state, host ns.
    time_ns: u64,
    offline_valid: bool,
    online_valid: bool,
    /// Largest offline r_θ of the four legs, rad.
    offline_max: f64,
}

impl Sample {
    fn of(r: &Residuals) -> Self {
        Self {
            seq: r.seq,
            time_ns: r.time_ns,
            offline_valid: r.offline_valid == 1,
            online_valid: r.online_valid == 1,
            offline_max: r.offline_r_pos.iter().copied().fold(0.0, f64::max),
        }
    }
}
