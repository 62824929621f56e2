//! The link end to end over a pseudo-terminal: the simulated board, the gateway and a PD
//! holder as processes, each test under its own service prefix.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{config, proprio, read_line_starting, realtime_slot, unique_prefix, Proc, TempDir};
use proprio_bus::{set_leg_pair, Bus, Command as BusCommand, State as BusState, Topic, Wake};
use proprio_config::RobotConfig;
use proprio_model::motor::{pd, PdGains};
use proprio_model::{inverse_kinematics, Vec2};
use proprio_wire::Status;
use serde_json::Value;
use std::collections::HashMap;
use std::process::Stdio;
use std::time::{Duration, Instant};

fn robot() -> RobotConfig {
    proprio_config::load(config("robot.toml")).unwrap()
}

/// Starts `proprio fakeboard` with `extra` flags; returns it and the pty path.
fn board(extra: &[&str]) -> (Proc, String) {
    let mut cmd = proprio();
    cmd.arg("fakeboard")
        .arg("--robot")
        .arg(config("robot.toml"))
        .args(extra)
        .stdout(Stdio::piped());
    let mut p = Proc::spawn("fakeboard", cmd);
    let (path, _rest) = read_line_starting(p.take_stdout(), "PTY ");
    (p, path)
}

fn gateway(pty: &str, prefix: &str, extra: &[&str]) -> Proc {
    let mut cmd = proprio();
    cmd.args(["gateway", "--port", pty, "--prefix", prefix])
        .arg("--config")
        .arg(config("gateway.toml"))
        .arg("--robot")
        .arg(config("robot.toml"))
        .args(extra);
    Proc::spawn("gateway", cmd)
}

fn holder(prefix: &str) -> Proc {
    let mut cmd = proprio();
    cmd.args(["hold", "--prefix", prefix]).arg("--robot").arg(config("robot.toml"));
    Proc::spawn("hold", cmd)
}

fn read_json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn legs_converge_to_the_held_pose() {
    let _slot = realtime_slot();
    // A stall of the VM longer than the board's 50 ms watchdog latches it (and the holder, by
    // design, does not re-arm after that): such a run cannot judge convergence, and is run
    // again, up to three times in all.
    let mut stalled = Vec::new();
    for _ in 0..3 {
        let out = proprio()
            .args(["loopback", "--seconds", "2.5", "--json"])
            .arg("--robot")
            .arg(config("robot.toml"))
            .arg("--gateway-config")
            .arg(config("gateway.toml"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let h = &v["holder"];
        if h["latched_after_armed"] == true {
            stalled.push(h.clone());
            continue;
        }
        assert!(h["states"].as_u64().unwrap() > 500, "{h}");
        let err = h["max_error_after_settle_rad"].as_f64().unwrap();
        assert!(err > 0.0 && err < 0.05, "holding error after 1 s: {err} rad ({h})");
        assert!(v["gateway"]["frames_ok"].as_u64().unwrap() > 500);
        assert_eq!(v["gateway"]["crc_errors"], 0);
        assert!(v["board"]["board"]["commands_ok"].as_u64().unwrap() > 500);
        return;
    }
    panic!("the board's watchdog latched in every run (the machine stalled the link): {stalled:?}");
}

/// One line of the board's sent log.
struct Sent {
    corrupted: bool,
    dropped: bool,
    state: bool,
    raw: [i32; 8],
}

fn sent_log(path: &std::path::Path) -> HashMap<u32, Vec<Sent>> {
    let mut by_seq: HashMap<u32, Vec<Sent>> = HashMap::new();
    for line in std::fs::read_to_string(path).unwrap().lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let raw: Vec<i32> = f[4..12].iter().map(|x| x.parse().unwrap()).collect();
        by_seq.entry(f[0].parse().unwrap()).or_default().push(Sent {
            corrupted: f[2] == "1",
            dropped: f[3] == "1",
            state: f[12] == "state",
            raw: raw.try_into().unwrap(),
        });
    }
    by_seq
}

#[test]
fn corrupted_frames_never_reach_the_bus_and_the_counters_add_up() {
    let _slot = realtime_slot();
    let prefix = unique_prefix("corrupt");
    let dir = TempDir::new("corrupt");
    let (log, board_report, gw_report) =
        (dir.path("sent.csv"), dir.path("board.json"), dir.path("gateway.json"));
    let (mut board, pty) = board(&[
        "--corrupt-rate",
        "0.01",
        "--drop-rate",
        "0.005",
        "--seed",
        "7",
        "--sent-log",
        log.to_str().unwrap(),
        "--report",
        board_report.to_str().unwrap(),
    ]);
    let bus = Bus::new(&prefix, Wake::Event).unwrap();
    let states = bus.subscriber_with_buffer::<BusState>(Topic::State, 16).unwrap();
    let mut gw = gateway(&pty, &prefix, &["--report", gw_report.to_str().unwrap()]);
    let mut _holder = holder(&prefix);

    let mut seen: Vec<BusState> = Vec::new();
    let end = Instant::now() + Duration::from_secs(4);
    // The queue holds 16 states: a drain more than 12 ms after the last may find the oldest
    // overwritten, when this machine deschedules the test (not the gateway) for that long.
    // The states such a drain returns are noted: only just before them may states be missing.
    let mut after_late_drain = std::collections::BTreeSet::new();
    let mut last_drain = Instant::now();
    while Instant::now() < end {
        let late = last_drain.elapsed() >= Duration::from_millis(12);
        states
            .drain(|s| {
                if late {
                    after_late_drain.insert(s.seq as u32);
                }
                seen.push(s)
            })
            .unwrap();
        last_drain = Instant::now();
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(gw.stop(Duration::from_secs(5)).success());
    states.drain(|s| seen.push(s)).unwrap();
    assert!(board.stop(Duration::from_secs(5)).success());
    assert!(seen.len() > 300, "only {} states reached the bus", seen.len());

    let log = sent_log(&log);
    let map = robot().hardware_map().unwrap();
    for s in &seen {
        let copies = &log[&(s.seq as u32)];
        let clean: Vec<&Sent> =
            copies.iter().filter(|c| c.state && !c.corrupted && !c.dropped).collect();
        assert!(
            !clean.is_empty(),
            "state {} reached the bus but the board sent it only corrupted or not at all",
            s.seq
        );
        let raw = clean[0].raw.map(|r| r as f64 * 1e-6);
        let (theta, _) = map.to_model(&raw, &[0.0; 8]);
        for (i, (got, sent)) in s.theta.iter().zip(theta).enumerate() {
            assert!((got - sent).abs() < 1e-12, "state {}: θ{i} {got} vs sent {sent}", s.seq);
        }
    }
    let mut published: Vec<u32> = seen.iter().map(|s| s.seq as u32).collect();
    published.sort_unstable();
    let n = published.len();
    published.dedup();
    assert_eq!(published.len(), n, "a state was published twice");

    // Over the window the gateway saw, every seq that no intact copy carried is a gap, and every
    // intact state is on the bus.
    let (first, last) = (published[0], *published.last().unwrap());
    let intact =
        |seq: u32| log.get(&seq).is_some_and(|c| c.iter().any(|c| !c.corrupted && !c.dropped));
    // The gateway counts gaps from the board hello it accepted (hellos share the counter).
    let hello = (0..first)
        .rev()
        .find(|q| intact(*q) && log[q].iter().any(|c| !c.state))
        .expect("an intact board hello");
    let lost = (hello + 1..=last).filter(|&q| !intact(q)).count() as u64;
    let intact_states =
        (first..=last).filter(|&q| intact(q) && log[&q].iter().any(|c| c.state)).count();
    let g = read_json(&gw_report);
    let b = read_json(&board_report);
    assert!(b["board"]["frames_corrupted"].as_u64().unwrap() > 100, "{b}");
    assert!(b["board"]["frames_dropped"].as_u64().unwrap() > 5, "{b}");
    let rejected: u64 = ["crc_errors", "malformed", "oversize", "unknown_kind"]
        .iter()
        .map(|k| g[k].as_u64().unwrap())
        .sum();
    assert!(rejected > 100, "{g}");
    if b["link"]["pty_flushes"] == 0 {
        assert_eq!(g["seq_gaps"].as_u64().unwrap(), lost, "gateway {g}");
        // Every state seen is intact (checked above), and every intact state is seen unless
        // the test's own queue overflowed before a late drain.
        assert!(n <= intact_states, "{n} published, {intact_states} intact states in the window");
        for q in (first..=last).filter(|&q| intact(q) && log[&q].iter().any(|c| c.state)) {
            if published.binary_search(&q).is_err() {
                let next = published.iter().find(|&&p| p > q);
                assert!(
                    next.is_some_and(|p| after_late_drain.contains(p)),
                    "intact state {q} never reached the bus though the reader kept up"
                );
            }
        }
    }
}

#[test]
fn stopped_gateway_latches_the_board_watchdog_until_rearmed() {
    let _slot = realtime_slot();
    let prefix = unique_prefix("latch");
    let (mut board, pty) = board(&["--seed", "3"]);
    let bus = Bus::new(&prefix, Wake::Event).unwrap();
    let states = bus.subscriber_with_buffer::<BusState>(Topic::State, 16).unwrap();
    let gw = gateway(&pty, &prefix, &[]);
    let mut holder = holder(&prefix);

    let status_of = |s: &BusState| Status(s.board_status);
    let armed = |s: &BusState| status_of(s).driving();
    let wait_for = |pred: &dyn Fn(&BusState) -> bool, within: Duration| -> Option<BusState> {
        let end = Instant::now() + within;
        while Instant::now() < end {
            let mut hit = None;
            states
                .drain(|s| {
                    if hit.is_none() && pred(&s) {
                        hit = Some(s)
                    }
                })
                .unwrap();
            if hit.is_some() {
                return hit;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        None
    };
    wait_for(&armed, Duration::from_secs(10)).expect("the holder never armed the board");
    std::thread::sleep(Duration::from_millis(300));

    gw.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(300)); // board_timeout is 50 ms
    gw.signal(libc::SIGCONT);
    let latched =
        wait_for(&|s| status_of(s).contains(Status::WATCHDOG_TIMEOUT), Duration::from_secs(5))
            .expect("the board did not latch its watchdog timeout");
    assert!(!status_of(&latched).contains(Status::ARMED));

    // The holder keeps commanding but does not re-arm: the latch holds, the motors stay off.
    let end = Instant::now() + Duration::from_millis(500);
    let mut after = 0;
    while Instant::now() < end {
        states
            .drain(|s| {
                assert!(
                    status_of(&s).contains(Status::WATCHDOG_TIMEOUT),
                    "latch cleared without a re-arm"
                );
                after += 1;
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(after > 50, "the gateway did not resume after SIGCONT ({after} states)");

    // A command source that re-arms clears it.
    holder.stop(Duration::from_secs(5));
    let commands = bus.publisher::<BusCommand>(Topic::Command).unwrap();
    let p = robot().leg_params();
    let target = inverse_kinematics(&p, Vec2::new(0.0, -0.2)).unwrap();
    let end = Instant::now() + Duration::from_secs(5);
    let mut rearmed = false;
    let mut seq = 0;
    while Instant::now() < end && !rearmed {
        if let Some(s) = states.wait(Duration::from_millis(20)).unwrap() {
            rearmed = armed(&s);
            let mut pwm = [0.0; 8];
            for leg in 0..4 {
                let out = pd(
                    PdGains { kp: 0.9, kd: 0.01 },
                    target,
                    Vec2::from(s.leg(leg).theta),
                    Vec2::from(s.leg(leg).dtheta),
                );
                set_leg_pair(&mut pwm, leg, out.into());
            }
            seq += 1;
            commands
                .send(BusCommand {
                    seq,
                    pwm,
                    arm: 1,
                    rearm: 1,
                    state_seq: s.seq,
                    computed_ns: proprio_rt::monotonic_ns(),
                })
                .unwrap();
        }
    }
    assert!(rearmed, "the board was not re-armed by a command with rearm");
    board.stop(Duration::from_secs(5));
}
