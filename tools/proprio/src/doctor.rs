//! `proprio doctor`: can this computer hold the 1 kHz loop? Each check reads one fact of the
//! machine, judges it and names the fix; the last one measures it: a 1 kHz timer at the
//! gateway's real-time priority, like cyclictest, judged against the loop's budget from
//! `gateway.toml` (the period, `command_timeout_ms`, the board's 50 ms watchdog).
//!
//! Verdicts: `ok` (fine for the robot), `warn` (works, with a risk named), `fail` (the robot's
//! loop will miss its budget, or a service cannot start), `info` (nothing to judge here).

use crate::realtime;
use anyhow::Context;
use clap::Args;
use proprio_config::cli;
use proprio_gateway::config::GatewayConfig;
use proprio_rt::clock::{monotonic_ns as now_ns, sleep_until_through_signals};
use serde::Serialize;
use std::ffi::CString;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The board's watchdog (docs/design.md; 50 ms on the simulated board): beyond it a silent
/// host latches the board's timeout.
const BOARD_WATCHDOG_MS: f64 = 50.0;
/// The control period, ms.
const PERIOD_MS: f64 = 1.0;
/// The worst lateness that still leaves the cycle most of its period for the compute (the
/// gateway's frame in → frame out is tens of µs; behavior and observer take a few hundred), ms.
const OK_LATE_MS: f64 = 0.5;
/// Free space in /dev/shm below which a run's iceoryx2 services may not fit.
const MIN_SHM_BYTES: u64 = 64 << 20;
/// CAP_SYS_NICE (capabilities(7)).
const CAP_SYS_NICE: u32 = 23;

#[derive(Args, Debug, Clone)]
pub struct DoctorArgs {
    /// Seconds of the 1 kHz timer measurement (0.1 to 3600).
    #[arg(long, default_value_t = 10.0, value_parser = cli::within(0.1, 3600.0))]
    pub seconds: f64,
    /// The motor board's serial port (default: gateway.toml's serial.port; /dev/proprio-board
    /// when the udev rule of deploy/udev made it).
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// Gateway settings: the loop's budget (command_timeout_ms) and the default port.
    #[arg(long, default_value = "config/gateway.toml")]
    pub gateway_config: PathBuf,
    /// Print the verdicts as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Exit with status 2 when any check fails.
    #[arg(long)]
    pub strict: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Ok,
    Warn,
    Fail,
    Info,
}

impl Verdict {
    fn label(self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Warn => "warn",
            Self::Fail => "FAIL",
            Self::Info => "info",
        }
    }
}

/// One line of the table.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub name: &'static str,
    pub verdict: Verdict,
    /// What was found.
    pub found: String,
    /// What to do about it (empty when nothing).
    pub fix: String,
}

fn check(name: &'static str, verdict: Verdict, found: String, fix: &str) -> Check {
    Check { name, verdict, found, fix: fix.to_owned() }
}

/// The timer measurement: lateness of each 1 ms wake-up behind its deadline, µs.
#[derive(Debug, Clone, Serialize)]
pub struct Lateness {
    /// Wake-ups measured.
    pub wakeups: u64,
    /// Deadlines that passed while the thread was still late for an earlier one (skipped).
    pub missed: u64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
    /// The SCHED_FIFO priority it ran at; `None`: ordinary time-sharing (not permitted).
    pub fifo_priority: Option<i32>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub checks: Vec<Check>,
    pub timer: Lateness,
    /// What the verdicts mean for the robot, in one paragraph.
    pub meaning: String,
}

pub fn run(args: &DoctorArgs) -> anyhow::Result<()> {
    let gateway: GatewayConfig = proprio_config::load(&args.gateway_config)?;
    let port = args.port.clone().unwrap_or_else(|| default_port(&gateway));
    if !args.json {
        eprintln!("measuring 1 kHz timer lateness for {} s ...", args.seconds);
    }
    let priority = realtime::priority_of("gateway");
    let timer = measure(Duration::from_secs_f64(args.seconds), priority)?;
    let mut checks = vec![
        kernel(),
        rtprio(priority),
        memlock(),
        governor(),
        isolated(),
        shm(Path::new("/dev/shm")),
        serial(&port),
    ];
    checks.push(judge_timer(&timer, &gateway));
    let meaning = meaning(&checks, &timer, &gateway);
    let report = Report { checks, timer, meaning };
    let mut out = std::io::stdout().lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        write_table(&mut out, &report)?;
    }
    if args.strict && report.checks.iter().any(|c| c.verdict == Verdict::Fail) {
        std::process::exit(2);
    }
    Ok(())
}

fn default_port(gateway: &GatewayConfig) -> PathBuf {
    let stable = Path::new("/dev/proprio-board");
    if stable.exists() {
        stable.to_owned()
    } else {
        PathBuf::from(&gateway.serial.port)
    }
}

fn write_table(out: &mut impl Write, r: &Report) -> std::io::Result<()> {
    let w_name = r.checks.iter().map(|c| c.name.len()).max().unwrap_or(0);
    writeln!(out, "{:<w_name$}  {:<7} found", "check", "verdict")?;
    for c in &r.checks {
        writeln!(out, "{:<w_name$}  {:<7} {}", c.name, c.verdict.label(), c.found)?;
        if !c.fix.is_empty() {
            writeln!(out, "{:<w_name$}  {:<7} fix: {}", "", "", c.fix)?;
        }
    }
    writeln!(out)?;
    writeln!(out, "{}", r.meaning)
}

fn read_trimmed(path: &str) -> Option<String> {
    std::fs::read_to_string(path).ok().map(|s| s.trim().to_owned())
}

/// The kernel's `uname -v` (its build string names the preemption model).
fn uname_version() -> String {
    // SAFETY: utsname is plain old data; uname(2) fills it and its strings are NUL-terminated.
    let mut u: libc::utsname = unsafe { std::mem::zeroed() };
    // SAFETY: `u` is a valid, writable utsname.
    if unsafe { libc::uname(&mut u) } != 0 {
        return String::new();
    }
    // SAFETY: uname(2) NUL-terminates `version` within its array.
    let v = unsafe { std::ffi::CStr::from_ptr(u.version.as_ptr()) };
    v.to_string_lossy().into_owned()
}

fn kernel() -> Check {
    let rt_flag = read_trimmed("/sys/kernel/realtime").as_deref() == Some("1");
    let version = uname_version();
    let fix = "boot a PREEMPT_RT kernel (Debian: linux-image-rt-amd64 or -rt-arm64; Ubuntu: \
               `pro enable realtime-kernel`; Raspberry Pi OS: a 6.12+ kernel built with \
               CONFIG_PREEMPT_RT)";
    if rt_flag || version.contains("PREEMPT_RT") {
        check("kernel", Verdict::Ok, format!("PREEMPT_RT ({version})"), "")
    } else if version.contains("PREEMPT") {
        let found = format!("preemptible but not PREEMPT_RT ({version})");
        check("kernel", Verdict::Warn, found, fix)
    } else {
        check("kernel", Verdict::Fail, format!("no kernel preemption ({version})"), fix)
    }
}

fn rlimit(resource: libc::__rlimit_resource_t) -> Option<(u64, u64)> {
    let mut r = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit(2) writes into `r`, a valid local.
    (unsafe { libc::getrlimit(resource, &mut r) } == 0).then_some((r.rlim_cur, r.rlim_max))
}

fn show_limit(v: u64) -> String {
    if v == libc::RLIM_INFINITY {
        "unlimited".into()
    } else {
        v.to_string()
    }
}

/// Whether this process has capability `cap` in its effective set (root usually does).
fn has_cap(cap: u32) -> bool {
    read_trimmed("/proc/self/status")
        .is_some_and(|status| proprio_rt::setup::has_capability(&status, cap))
}

fn rtprio(priority: i32) -> Check {
    let need = realtime::priority_of("board").max(priority) as u64;
    let fix = "run the services from the systemd units of deploy/systemd (LimitRTPRIO=90), or \
               add `USER - rtprio 90` to /etc/security/limits.d/proprio.conf and log in again";
    let Some((soft, hard)) = rlimit(libc::RLIMIT_RTPRIO) else {
        return check("real-time priority", Verdict::Fail, "getrlimit failed".into(), fix);
    };
    let found = format!("RLIMIT_RTPRIO soft {} hard {}", show_limit(soft), show_limit(hard));
    if has_cap(CAP_SYS_NICE) {
        check("real-time priority", Verdict::Ok, format!("CAP_SYS_NICE; {found}"), "")
    } else if soft >= need {
        check("real-time priority", Verdict::Ok, found, "")
    } else if hard >= need {
        let found = format!("{found}: `ulimit -r {need}` first (the services need {need})");
        check("real-time priority", Verdict::Warn, found, fix)
    } else {
        let found = format!("{found}: the services ask for up to {need} and will time-share");
        check("real-time priority", Verdict::Fail, found, fix)
    }
}

fn memlock() -> Check {
    let fix = "LimitMEMLOCK=infinity in the units (deploy/systemd), or `USER - memlock \
               unlimited` in /etc/security/limits.d/proprio.conf";
    let Some((soft, hard)) = rlimit(libc::RLIMIT_MEMLOCK) else {
        return check("locked memory", Verdict::Fail, "getrlimit failed".into(), fix);
    };
    let found = format!("RLIMIT_MEMLOCK soft {} hard {}", show_limit(soft), show_limit(hard));
    // A service's `--lock-memory` locks only with CAP_IPC_LOCK or no limit at all
    // (`proprio_rt::setup::lock_refusal`); 1 GiB is passed here as enough for the services'
    // memory, but `--lock-memory` still refuses under it.
    if soft == libc::RLIM_INFINITY || soft >= 1 << 30 || has_cap(proprio_rt::setup::CAP_IPC_LOCK) {
        check("locked memory", Verdict::Ok, found, "")
    } else {
        let found = format!("{found}: too little to lock the services' memory");
        check("locked memory", Verdict::Warn, found, fix)
    }
}

fn governor() -> Check {
    let mut govs: Vec<String> = Vec::new();
    if let Ok(entries) = std::fs::read_dir("/sys/devices/system/cpu") {
        let mut cpus: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                name.strip_prefix("cpu").is_some_and(|n| n.parse::<u32>().is_ok())
            })
            .collect();
        cpus.sort();
        for cpu in cpus {
            let file = cpu.join("cpufreq/scaling_governor");
            if let Ok(g) = std::fs::read_to_string(&file) {
                govs.push(format!(
                    "{}={}",
                    cpu.file_name().unwrap_or_default().to_string_lossy(),
                    g.trim()
                ));
            }
        }
    }
    let fix = "`cpupower frequency-set -g performance` (or the cpufrequtils / a systemd unit at \
               boot): a CPU clocking up from idle adds latency to every wake-up";
    if govs.is_empty() {
        let found = "no cpufreq (a VM, or no frequency driver): the host or firmware decides";
        return check("CPU governor", Verdict::Info, found.into(), "");
    }
    let all_performance = govs.iter().all(|g| g.ends_with("=performance"));
    let found = govs.join(", ");
    if all_performance {
        check("CPU governor", Verdict::Ok, found, "")
    } else {
        check("CPU governor", Verdict::Warn, found, fix)
    }
}

fn isolated() -> Check {
    let list = read_trimmed("/sys/devices/system/cpu/isolated").unwrap_or_default();
    if list.is_empty() {
        let fix = "isolate a core for the services: kernel parameters `isolcpus=1 nohz_full=1 \
                   rcu_nocbs=1`, then CPUAffinity=1 in the units (deploy/systemd)";
        check("isolated CPUs", Verdict::Warn, "none: the services share every core".into(), fix)
    } else {
        let found = format!("{list} (set CPUAffinity= of the units to these)");
        check("isolated CPUs", Verdict::Ok, found, "")
    }
}

fn shm(dir: &Path) -> Check {
    let fix = "make /dev/shm larger (fstab: `tmpfs /dev/shm tmpfs defaults,size=256M 0 0`) or \
               remove stale iox2_* files of dead runs";
    let Ok(c) = CString::new(dir.as_os_str().as_encoded_bytes()) else {
        return check("/dev/shm", Verdict::Fail, "bad path".into(), fix);
    };
    // SAFETY: statvfs is plain old data, filled by statvfs(3) below.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a NUL-terminated path and `s` a valid, writable statvfs.
    if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
        let e = std::io::Error::last_os_error();
        return check("/dev/shm", Verdict::Fail, format!("{}: {e}", dir.display()), fix);
    }
    let free = s.f_bavail as u64 * s.f_frsize as u64;
    let total = s.f_blocks as u64 * s.f_frsize as u64;
    let found = format!("{} MiB free of {} MiB", free >> 20, total >> 20);
    if free >= MIN_SHM_BYTES {
        check("/dev/shm", Verdict::Ok, found, "")
    } else {
        let found = format!(
            "{found}: below the {} MiB a run's iceoryx2 services need",
            MIN_SHM_BYTES >> 20
        );
        check("/dev/shm", Verdict::Fail, found, fix)
    }
}

fn serial(port: &Path) -> Check {
    let name = "serial port";
    let meta = match std::fs::metadata(port) {
        Ok(m) => m,
        Err(e) => {
            let found = format!("{}: {e} (no board connected?)", port.display());
            let fix = "connect the board; install deploy/udev/99-proprio-board.rules for a \
                       stable /dev/proprio-board, or pass --port";
            return check(name, Verdict::Warn, found, fix);
        }
    };
    let Ok(c) = CString::new(port.as_os_str().as_encoded_bytes()) else {
        return check(name, Verdict::Fail, "bad path".into(), "");
    };
    // SAFETY: access(2) only reads the NUL-terminated path.
    let ok = unsafe { libc::access(c.as_ptr(), libc::R_OK | libc::W_OK) } == 0;
    use std::os::unix::fs::MetadataExt;
    let group = group_name(meta.gid()).unwrap_or_else(|| meta.gid().to_string());
    if ok {
        check(name, Verdict::Ok, format!("{}: read and write (group {group})", port.display()), "")
    } else {
        let found = format!("{}: no read/write access (group {group})", port.display());
        let fix = format!("`sudo usermod -aG {group} $USER` and log in again");
        Check { name, verdict: Verdict::Fail, found, fix }
    }
}

fn group_name(gid: u32) -> Option<String> {
    let groups = std::fs::read_to_string("/etc/group").ok()?;
    groups.lines().find_map(|l| {
        let mut f = l.split(':');
        let name = f.next()?;
        let id: u32 = f.nth(1)?.parse().ok()?;
        (id == gid).then(|| name.to_owned())
    })
}

/// A 1 kHz loop on its own thread for `length`, at SCHED_FIFO `priority` when permitted:
/// the lateness of each wake-up behind its absolute deadline.
pub fn measure(length: Duration, priority: i32) -> anyhow::Result<Lateness> {
    let period_ns = (PERIOD_MS * 1e6) as u64;
    let cycles = (length.as_secs_f64() * 1e3).round().max(1.0) as u64;
    let thread = std::thread::Builder::new().name("doctor-timer".into());
    let handle = thread
        .spawn(move || {
            realtime::request(priority);
            let fifo = realtime::is_realtime(0);
            let mut late_us = Vec::with_capacity(cycles as usize);
            let mut missed = 0u64;
            let start = now_ns() + period_ns;
            let mut k = 0u64;
            while k < cycles {
                let deadline = start + k * period_ns;
                sleep_until_through_signals(deadline);
                let late = now_ns().saturating_sub(deadline);
                late_us.push(late as f64 * 1e-3);
                // Deadlines that passed meanwhile are not slept for again: they were missed.
                let skip = (late / period_ns).min(cycles - k - 1);
                missed += skip;
                k += 1 + skip;
            }
            (late_us, missed, fifo)
        })
        .context("cannot start the timer thread")?;
    let (mut late, missed, fifo) =
        handle.join().map_err(|_| anyhow::anyhow!("the timer thread panicked"))?;
    late.sort_by(f64::total_cmp);
    let q = |p: f64| late[((late.len() - 1) as f64 * p).round() as usize];
    Ok(Lateness {
        wakeups: late.len() as u64,
        missed,
        p50_us: q(0.5),
        p99_us: q(0.99),
        p999_us: q(0.999),
        max_us: *late.last().unwrap_or(&0.0),
        fifo_priority: fifo.then_some(priority),
    })
}

fn judge_timer(t: &Lateness, gateway: &GatewayConfig) -> Check {
    let timeout = gateway.safety.command_timeout_ms;
    let at = match t.fifo_priority {
        Some(p) => format!("SCHED_FIFO {p}"),
        None => "time-shared (SCHED_FIFO not permitted)".into(),
    };
    let found = format!(
        "{} wake-ups at {at}: late p50 {:.0} µs, p99 {:.0} µs, p99.9 {:.0} µs, max {:.1} ms; {} \
         deadlines missed",
        t.wakeups,
        t.p50_us,
        t.p99_us,
        t.p999_us,
        t.max_us * 1e-3,
        t.missed
    );
    let max_ms = t.max_us * 1e-3;
    let fix = "a PREEMPT_RT kernel, real-time priority, an isolated core, the performance \
               governor (the checks above); on a VM nothing in the guest removes the host's stalls";
    let verdict = if max_ms < OK_LATE_MS && t.p999_us < 0.2e3 {
        Verdict::Ok
    } else if max_ms < timeout {
        Verdict::Warn
    } else {
        Verdict::Fail
    };
    let fix = if verdict == Verdict::Ok { "" } else { fix };
    check("1 kHz timer", verdict, found, fix)
}

fn meaning(checks: &[Check], t: &Lateness, gateway: &GatewayConfig) -> String {
    let timeout = gateway.safety.command_timeout_ms;
    let max_ms = t.max_us * 1e-3;
    let named = |v: Verdict| -> Vec<&str> {
        checks.iter().filter(|c| c.verdict == v).map(|c| c.name).collect()
    };
    let (failed, warned) = (named(Verdict::Fail), named(Verdict::Warn));
    let timing = if max_ms >= BOARD_WATCHDOG_MS {
        format!(
            "This computer cannot hold the robot's 1 kHz loop: a wake-up came {max_ms:.1} ms \
             late, beyond the board's {BOARD_WATCHDOG_MS} ms watchdog. On the robot the gateway \
             would send zero PWM after {timeout} ms without a fresh command and the board would \
             latch its timeout: the legs go limp mid-stride, and a bound or a climb falls."
        )
    } else if max_ms >= timeout {
        format!(
            "This computer cannot hold the robot's 1 kHz loop: a wake-up came {max_ms:.1} ms \
             late, beyond the gateway's {timeout} ms command timeout (gateway.toml). On the robot \
             the gateway would send zero PWM for such a stall: the legs go limp for a moment, \
             which a stand survives and a bound or a climb may not."
        )
    } else if max_ms >= PERIOD_MS {
        format!(
            "The 1 kHz loop misses cycles here (worst wake-up {max_ms:.1} ms late) but stays \
             within the gateway's {timeout} ms command timeout: the robot keeps its last command \
             through such stalls; the control is a little worse, not unsafe."
        )
    } else if max_ms >= OK_LATE_MS {
        format!(
            "The 1 kHz loop holds here, narrowly: the worst wake-up came {:.0} µs late, which \
             leaves the cycle little of its 1 ms for the compute.",
            t.max_us
        )
    } else {
        format!(
            "This computer held the 1 kHz loop over the measurement (worst wake-up {:.0} µs \
             late); a longer one (--seconds) under the robot's load is the real test.",
            t.max_us
        )
    };
    let sim = " `proprio sim` and `--in-process` work regardless: the simulated board waits for \
               a lagging host (host pacing) and lockstep needs no clock.";
    let list = |what: &str, names: &[&str]| {
        if names.is_empty() {
            String::new()
        } else {
            format!(" {what}: {}.", names.join(", "))
        }
    };
    let (failed, warned) = (list("Failed", &failed), list("To fix for the robot", &warned));
    format!("{timing}{failed}{warned}{sim}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gateway() -> GatewayConfig {
        let text = include_str!("../../../config/gateway.toml");
        proprio_config::parse(Path::new("gateway.toml"), text).unwrap()
    }

    fn lateness(max_us: f64, p999_us: f64) -> Lateness {
        Lateness {
            wakeups: 1000,
            missed: 0,
            p50_us: 10.0,
            p99_us: p999_us,
            p999_us,
            max_us,
            fifo_priority: None,
        }
    }

    #[test]
    fn the_timer_is_judged_against_the_period_and_the_command_timeout() {
        let g = gateway();
        assert_eq!(judge_timer(&lateness(150.0, 80.0), &g).verdict, Verdict::Ok);
        assert_eq!(judge_timer(&lateness(900.0, 400.0), &g).verdict, Verdict::Warn);
        assert_eq!(judge_timer(&lateness(600.0, 100.0), &g).verdict, Verdict::Warn);
        assert_eq!(judge_timer(&lateness(4000.0, 300.0), &g).verdict, Verdict::Warn);
        let timeout_us = g.safety.command_timeout_ms * 1e3;
        assert_eq!(judge_timer(&lateness(timeout_us, 300.0), &g).verdict, Verdict::Fail);
        let m = meaning(&[], &lateness(60_000.0, 300.0), &g);
        assert!(m.contains("cannot hold") && m.contains("watchdog"), "{m}");
        let m = meaning(&[], &lateness(150.0, 80.0), &g);
        assert!(m.starts_with("This computer held"), "{m}");
        let k = check("kernel", Verdict::Warn, String::new(), "");
        let m = meaning(&[k], &lateness(150.0, 80.0), &g);
        assert!(m.contains("To fix for the robot: kernel."), "{m}");
    }

    #[test]
    fn every_deadline_is_either_measured_or_missed() {
        let t = measure(Duration::from_millis(200), 1).unwrap();
        assert_eq!(t.wakeups + t.missed, 200);
        assert!(t.p50_us <= t.p99_us && t.p99_us <= t.p999_us && t.p999_us <= t.max_us);
    }

    #[test]
    fn a_missing_serial_port_is_named() {
        let c = serial(Path::new("/dev/proprio-no-such-port"));
        assert_eq!(c.verdict, Verdict::Warn);
        assert!(c.found.starts_with("/dev/proprio-no-such-port: "), "{}", c.found);
    }

    #[test]
    fn shm_of_a_missing_directory_fails() {
        let c = shm(Path::new("/proprio/no/such/dir"));
        assert_eq!(c.verdict, Verdict::Fail);
        assert!(c.found.contains("/proprio/no/such/dir"));
        assert_ne!(shm(Path::new("/dev/shm")).found, "");
    }
}
