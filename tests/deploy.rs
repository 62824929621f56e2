//! Issue 18, on the robot's computer: the configuration found from any directory, `proprio
//! config dump`, `proprio doctor`, the systemd units of deploy/systemd and the e-stop
//! (`proprio stop`) in a multi-process run.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{proprio, unique_prefix, TempDir};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::Duration;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `proprio` run in `cwd`, with no configuration directory from the environment.
fn proprio_in(cwd: &Path) -> Command {
    let mut c = proprio();
    c.current_dir(cwd).env_remove("PROPRIO_CONFIG_DIR");
    c
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn last_error(out: &Output) -> String {
    stderr(out).lines().rfind(|l| l.starts_with("proprio: ")).unwrap_or("").to_owned()
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// Whether this machine has a system configuration, which comes before the built-in copies.
fn system_config() -> bool {
    Path::new("/etc/proprio/robot.toml").exists()
}

#[test]
fn sim_runs_from_a_directory_without_configuration() {
    let tmp = TempDir::new("deploy-anywhere");
    let out = proprio_in(&tmp.0)
        .args(["sim", "--in-process", "--seconds", "0.5", "--out"])
        .arg(tmp.path("run"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let summary = read_json(&tmp.path("run/summary.json"));
    assert_eq!(summary["ended_by"], "duration", "{summary}");
    if system_config() {
        assert!(stderr(&out).contains("configuration: /etc/proprio (the system directory)"));
        eprintln!("/etc/proprio/robot.toml exists here: the system directory was used, not the built-in copies");
    } else {
        assert!(stderr(&out).contains("configuration: the built-in copies"), "{}", stderr(&out));
        // The start-up line names the scenario actually read.
        assert!(stderr(&out).contains("<built-in>/scenarios/stairs.toml"), "{}", stderr(&out));
    }
}

#[test]
fn config_dump_writes_the_defaults_and_refuses_to_overwrite() {
    let tmp = TempDir::new("deploy-dump");
    let dir = tmp.path("etc");
    let out = proprio_in(&tmp.0).args(["config", "dump"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    for name in ["robot.toml", "gateway.toml", "scenarios/stairs.toml", "survey/default.toml"] {
        let dumped = std::fs::read_to_string(dir.join(name)).unwrap();
        let shipped = std::fs::read_to_string(repo().join("config").join(name)).unwrap();
        assert_eq!(dumped, shipped, "{name}");
        assert!(stdout(&out).contains(&format!("wrote {}", dir.join(name).display())));
    }
    let again = proprio_in(&tmp.0).args(["config", "dump"]).arg(&dir).output().unwrap();
    assert!(!again.status.success());
    let err = last_error(&again);
    assert!(err.contains("already holds") && err.contains("robot.toml") && err.contains("--force"));
    std::fs::write(dir.join("robot.toml"), "edited").unwrap();
    let forced = proprio_in(&tmp.0).args(["config", "dump", "--force"]).arg(&dir).output().unwrap();
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert_ne!(std::fs::read_to_string(dir.join("robot.toml")).unwrap(), "edited");
}

#[test]
fn a_configuration_directory_is_used_whole_and_messages_name_the_file_read() {
    let tmp = TempDir::new("deploy-dir");
    let dir = tmp.path("conf");
    let dump = proprio_in(&tmp.0).args(["config", "dump"]).arg(&dir).output().unwrap();
    assert!(dump.status.success(), "{}", stderr(&dump));
    let dir = std::fs::canonicalize(&dir).unwrap();

    // `config show` names the chosen directory and where each default path is read from.
    let show =
        proprio_in(&tmp.0).args(["config", "show", "--config-dir"]).arg(&dir).output().unwrap();
    let text = stdout(&show);
    assert!(text.starts_with(&format!("configuration: {} (from --config-dir)", dir.display())));
    assert!(text.contains(&dir.join("scenarios/stairs.toml").display().to_string()), "{text}");

    // A value out of range in the directory's file: the message names that file.
    let robot = dir.join("robot.toml");
    let text = std::fs::read_to_string(&robot).unwrap();
    let bad = text.replacen("R = 0.180", "R = -0.180", 1);
    assert_ne!(bad, text, "robot.toml has `R = 0.180`");
    std::fs::write(&robot, bad).unwrap();
    let sim = |cmd: &mut Command| {
        cmd.args(["sim", "--in-process", "--seconds", "0.2", "--out"]).arg(tmp.path("run"));
        cmd.output().unwrap()
    };
    let out = sim(proprio_in(&tmp.0).arg("--config-dir").arg(&dir));
    assert!(!out.status.success());
    let want = format!("proprio: {}: motor.R = -0.18 is out of range", robot.display());
    assert!(last_error(&out).starts_with(&want), "{}", stderr(&out));

    // A file the directory lacks is an error naming it and the directory's origin, also when
    // the directory comes from the environment, and not the built-in copy.
    std::fs::write(&robot, text).unwrap();
    std::fs::remove_file(dir.join("gait.toml")).unwrap();
    let out = sim(proprio_in(&tmp.0).env("PROPRIO_CONFIG_DIR", &dir));
    assert!(!out.status.success());
    let err = last_error(&out);
    assert!(err.starts_with(&format!("proprio: {}: cannot read", dir.join("gait.toml").display())));
    assert!(err.contains("from $PROPRIO_CONFIG_DIR") && err.contains("config dump"), "{err}");

    // --config-dir comes before the environment.
    let out = sim(proprio_in(&tmp.0)
        .env("PROPRIO_CONFIG_DIR", &dir)
        .arg("--config-dir")
        .arg(repo().join("config")));
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn a_configuration_directory_that_is_not_one_is_refused() {
    let tmp = TempDir::new("deploy-nodir");
    let missing = tmp.path("nope");
    let out = proprio_in(&tmp.0)
        .arg("--config-dir")
        .arg(&missing)
        .args(["config", "show"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let want = format!("proprio: --config-dir = {}: cannot use it", missing.display());
    assert!(last_error(&out).starts_with(&want), "{}", stderr(&out));
    std::fs::write(tmp.path("file"), "").unwrap();
    let out = proprio_in(&tmp.0)
        .env("PROPRIO_CONFIG_DIR", tmp.path("file"))
        .args(["config", "show"])
        .output()
        .unwrap();
    assert!(last_error(&out).ends_with(": not a directory"), "{}", stderr(&out));
}

fn rlimit(resource: libc::__rlimit_resource_t) -> u64 {
    let mut r = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit(2) writes into `r`, a valid local.
    assert_eq!(unsafe { libc::getrlimit(resource, &mut r) }, 0);
    r.rlim_cur
}

#[test]
fn doctor_tells_the_truth_about_this_machine() {
    let tmp = TempDir::new("deploy-doctor");
    let port = "/dev/proprio-test-no-such-port";
    let out = proprio_in(&tmp.0)
        .args(["doctor", "--json", "--seconds", "0.3", "--port", port])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report: Value = serde_json::from_slice(&out.stdout).unwrap();
    let checks = report["checks"].as_array().unwrap();
    let by_name = |name: &str| -> &Value {
        checks.iter().find(|c| c["name"] == name).unwrap_or_else(|| panic!("no {name}: {report}"))
    };
    let names: Vec<&str> = checks.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "kernel",
            "real-time priority",
            "locked memory",
            "CPU governor",
            "isolated CPUs",
            "/dev/shm",
            "serial port",
            "1 kHz timer"
        ]
    );
    for c in checks {
        let v = c["verdict"].as_str().unwrap();
        assert!(["ok", "warn", "fail", "info"].contains(&v), "{c}");
        assert!(v == "ok" || v == "info" || !c["fix"].as_str().unwrap().is_empty(), "{c}");
    }

    // The kernel: PREEMPT_RT exactly when the kernel says so.
    let rt = std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1");
    let uname = Command::new("uname").arg("-v").output().unwrap();
    let rt = rt || stdout(&uname).contains("PREEMPT_RT");
    assert_eq!(by_name("kernel")["verdict"] == "ok", rt, "{}", by_name("kernel"));
    // The limits it reports are this process's (inherited by the child).
    let soft = rlimit(libc::RLIMIT_RTPRIO);
    let shown = if soft == libc::RLIM_INFINITY { "unlimited".to_owned() } else { soft.to_string() };
    let found = by_name("real-time priority")["found"].as_str().unwrap();
    assert!(found.contains(&format!("RLIMIT_RTPRIO soft {shown} ")), "{found}");
    let isolated = std::fs::read_to_string("/sys/devices/system/cpu/isolated").unwrap_or_default();
    assert_eq!(by_name("isolated CPUs")["verdict"] == "ok", !isolated.trim().is_empty());
    // The port given, absent.
    let serial = by_name("serial port");
    assert_eq!(serial["verdict"], "warn");
    assert!(serial["found"].as_str().unwrap().starts_with(port), "{serial}");

    // The timer: every one of the 300 deadlines was either measured or missed, the quantiles
    // are ordered, and the verdict and the meaning agree with the worst lateness.
    let t = &report["timer"];
    assert_eq!(t["wakeups"].as_u64().unwrap() + t["missed"].as_u64().unwrap(), 300, "{t}");
    let q: Vec<f64> =
        ["p50_us", "p99_us", "p999_us", "max_us"].map(|k| t[k].as_f64().unwrap()).into();
    assert!(q.windows(2).all(|w| w[0] <= w[1]), "{t}");
    let timer = by_name("1 kHz timer")["verdict"].as_str().unwrap();
    let meaning = report["meaning"].as_str().unwrap();
    let max_ms = q[3] * 1e-3;
    if max_ms >= 10.0 {
        assert_eq!(timer, "fail", "{t}");
        assert!(
            meaning.starts_with("This computer cannot hold the robot's 1 kHz loop"),
            "{meaning}"
        );
    } else if max_ms >= 0.5 {
        assert_eq!(timer, "warn", "{t}");
    }
    assert!(meaning.contains("`proprio sim`"), "{meaning}");
}

#[test]
fn doctor_prints_a_table_with_fixes_and_checks_its_flags() {
    let tmp = TempDir::new("deploy-doctor-table");
    let out = proprio_in(&tmp.0)
        .args(["doctor", "--seconds", "0.1", "--port", "/dev/proprio-test-no-such-port"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.starts_with("check "), "{text}");
    for name in ["kernel", "real-time priority", "/dev/shm", "serial port", "1 kHz timer"] {
        assert!(text.lines().any(|l| l.starts_with(name)), "{name}: {text}");
    }
    // The absent port is at least a warning, so a fix is printed.
    assert!(text.contains("fix: connect the board"), "{text}");
    let bad = proprio_in(&tmp.0).args(["doctor", "--seconds", "0"]).output().unwrap();
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("0 is out of range (allowed: 0.1 to 3600)"), "{}", stderr(&bad));
}

/// `KEY=VALUE` lines of a unit file, in order (comments and sections left out).
fn unit_keys(path: &Path) -> Vec<(String, String)> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with('['))
        .map(|l| {
            let (k, v) = l.split_once('=').unwrap_or_else(|| panic!("{}: `{l}`", path.display()));
            (k.to_owned(), v.to_owned())
        })
        .collect()
}

fn value<'a>(keys: &'a [(String, String)], key: &str) -> Vec<&'a str> {
    keys.iter().filter(|(k, _)| k == key).map(|(_, v)| v.as_str()).collect()
}

const SERVICES: [(&str, &str); 3] = [
    // (unit, SCHED_FIFO priority: tools/proprio/src/realtime.rs's order)
    ("proprio-gateway.service", "70"),
    ("proprio-behavior.service", "60"),
    ("proprio-observer.service", "50"),
];

#[test]
fn systemd_units_have_the_real_time_limits_and_the_supervision_policy() {
    let dir = repo().join("deploy/systemd");
    for (unit, priority) in SERVICES {
        let keys = unit_keys(&dir.join(unit));
        let one = |k: &str| -> &str {
            let v = value(&keys, k);
            assert_eq!(v.len(), 1, "{unit}: {k} = {v:?}");
            v[0]
        };
        assert_eq!(one("CPUSchedulingPolicy"), "fifo", "{unit}");
        assert_eq!(one("CPUSchedulingPriority"), priority, "{unit}");
        assert!(one("LimitRTPRIO").parse::<u32>().unwrap() >= 80, "{unit}");
        assert_eq!(one("LimitMEMLOCK"), "infinity", "{unit}");
        assert!(!one("CPUAffinity").is_empty(), "{unit}");
        assert_eq!(one("Restart"), "no", "{unit}: the supervisor restarts nothing either");
        assert_eq!(one("PartOf"), "proprio.target", "{unit}");
        assert_eq!(one("KillSignal"), "SIGINT", "{unit}: the services' clean stop");
        assert_eq!(one("StandardOutput"), "journal", "{unit}");
        assert_eq!(one("StandardError"), "journal", "{unit}");
        assert_eq!(one("WantedBy"), "proprio.target", "{unit}");
        assert!(value(&keys, "PrivateTmp").is_empty(), "{unit}: iceoryx2 needs the shared /tmp");
        // ExecStart's command line is one the binary accepts.
        let exec = one("ExecStart");
        let mut words = exec.split_whitespace();
        assert_eq!(words.next(), Some("/usr/local/bin/proprio"), "{unit}");
        let args: Vec<&str> = words.collect();
        let help = proprio().args(&args).arg("--help").output().unwrap();
        assert!(help.status.success(), "{unit}: `{exec}`: {}", stderr(&help));
    }
    // The gateway is bound to the board's device, whose name the udev rule makes.
    let gateway = unit_keys(&dir.join("proprio-gateway.service"));
    assert_eq!(value(&gateway, "BindsTo"), [r"dev-proprio\x2dboard.device"]);
    assert!(value(&gateway, "ExecStart")[0].contains("--port /dev/proprio-board"));
    assert!(value(&gateway, "SupplementaryGroups").contains(&"dialout"));
    let rule = std::fs::read_to_string(repo().join("deploy/udev/99-proprio-board.rules")).unwrap();
    let rule = rule.lines().find(|l| !l.starts_with('#') && !l.trim().is_empty()).unwrap();
    assert!(rule.contains(r#"SYMLINK+="proprio-board""#) && rule.contains(r#"TAG+="systemd""#));
    // The target binds every service: one failing stops it, and PartOf stops the rest.
    let target = unit_keys(&dir.join("proprio.target"));
    for key in ["Wants", "BindsTo", "After"] {
        let mut units: Vec<&str> =
            value(&target, key).iter().flat_map(|v| v.split_whitespace()).collect();
        units.sort();
        let mut want: Vec<&str> = SERVICES.map(|(u, _)| u).into();
        want.sort();
        assert_eq!(units, want, "proprio.target {key}");
    }
}

#[test]
fn systemd_analyze_verifies_the_units() {
    let Ok(version) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!("skipped: systemd-analyze is not installed (the keys are checked by parsing)");
        return;
    };
    assert!(version.status.success());
    // The units name /usr/local/bin/proprio, which verify requires to exist: check copies
    // naming the binary under test.
    let tmp = TempDir::new("deploy-units");
    let mut files = Vec::new();
    for unit in SERVICES.map(|(u, _)| u).into_iter().chain(["proprio.target"]) {
        let text = std::fs::read_to_string(repo().join("deploy/systemd").join(unit)).unwrap();
        let text = text.replace("/usr/local/bin/proprio", env!("CARGO_BIN_EXE_proprio"));
        std::fs::write(tmp.path(unit), text).unwrap();
        files.push(tmp.path(unit));
    }
    let out =
        Command::new("systemd-analyze").args(["verify", "--man=no"]).args(&files).output().unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    // Unknown keys and bad values are only warnings to verify: none may name our units.
    let ours: Vec<&str> = err.lines().filter(|l| l.contains("proprio")).collect();
    assert!(ours.is_empty(), "{}", ours.join("\n"));
}

/// Issue 18.5: `proprio stop` from another terminal disarms the board of a running
/// multi-process `proprio sim`, the board confirms it, and the run's summary shows the drivers
/// held off from the e-stop to the end.
#[test]
fn proprio_stop_disarms_the_board_of_a_running_sim() {
    let _slot = common::realtime_slot();
    let tmp = TempDir::new("deploy-estop");
    let prefix = unique_prefix("estop");
    let mut sim = proprio_in(&repo());
    sim.args(["sim", "--scenario", "config/scenarios/free-swing.toml", "--seconds", "8"])
        .args(["--prefix", &prefix, "--out"])
        .arg(tmp.path("run"))
        .stdout(std::fs::File::create(tmp.path("stdout")).unwrap())
        .stderr(Stdio::piped());
    let mut sim = common::Proc::spawn("sim", sim);
    let err = sim.child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(err).lines() {
            let Ok(line) = line else { break };
            all.push_str(&line);
            all.push('\n');
            let _ = tx.send(line);
        }
        all
    });
    // The behavior drives the motors: the board is armed.
    let armed = rx
        .iter()
        .take_while(|_| sim.child.try_wait().unwrap().is_none())
        .any(|l| l.contains("[gateway]") && l.contains("fresh commands: driving the motors"));
    assert!(armed, "the run ended before the gateway drove the motors");

    let stop = proprio_in(&repo()).args(["stop", "--prefix", &prefix]).output().unwrap();
    assert!(stop.status.success(), "{}{}", stdout(&stop), stderr(&stop));
    let said = stdout(&stop);
    assert!(said.contains("e-stop sent to gateway pid"), "{said}");
    assert!(said.contains(&format!("board of prefix {prefix} disarmed: status 0x")), "{said}");

    let status = sim.wait(Duration::from_secs(60)).expect("the run ends after its --seconds");
    drop(rx);
    let log = reader.join().unwrap();
    let human = std::fs::read_to_string(tmp.path("stdout")).unwrap();
    assert!(status.success(), "{status}\n{human}\n{log}");
    assert!(log.contains("E-STOP (SIGUSR1)"), "{log}");
    let summary = read_json(&tmp.path("run/summary.json"));
    let estop = summary["link"]["gateway"]["estop_at_board_s"].as_f64().expect("estop recorded");
    let board = &summary["link"]["board"];
    let ticks = board["ticks"].as_u64().unwrap();
    let armed_ticks = board["armed_ticks"].as_u64().unwrap();
    assert!(armed_ticks > 0, "{board}");
    // Armed until the e-stop (and for the few ticks until the board applied it), never after.
    assert!(
        armed_ticks as f64 <= estop * 1e3 + 200.0,
        "armed {armed_ticks} ticks, e-stop at {estop} s"
    );
    assert!(
        (estop * 1e3) as u64 + 1000 < ticks,
        "the e-stop at {estop} s came too late to show the board staying disarmed ({ticks} ticks)"
    );
    assert!(human.contains("E-STOP: the gateway held the drivers off from"), "{human}");
}

#[test]
fn proprio_stop_without_a_gateway_says_so() {
    let tmp = TempDir::new("deploy-nostop");
    let prefix = unique_prefix("nostop");
    let out = proprio_in(&tmp.0).args(["stop", "--prefix", &prefix]).output().unwrap();
    assert!(!out.status.success());
    let err = last_error(&out);
    assert!(
        err.starts_with(&format!("proprio: no running gateway found under prefix {prefix}")),
        "{err}"
    );
    let bad = proprio_in(&tmp.0).args(["stop", "--timeout", "nan"]).output().unwrap();
    assert!(stderr(&bad).contains("is out of range (allowed: 0.1 to 60)"), "{}", stderr(&bad));
}
