//! What a run is once its arguments are resolved ([`Plan`]), where it writes, the signal flag
//! that interrupts it, and its outcome from the world's truth.

use super::policy::Policy;
use crate::summary::Outcome;
use anyhow::bail;
use anyhow::Context;
use proprio_bus::Mode;
use proprio_sim::{Fall, Scenario};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// What a run is, once its arguments are resolved.
pub(super) struct Plan {
    pub scenario: Scenario,
    pub seed: u64,
    pub duration_s: f64,
    pub out: PathBuf,
    /// `proprio run`: the real board's serial port; no simulated board, no truth, and the run
    /// lasts `duration_s` of wall time (infinite: until Ctrl-C or the behavior is done).
    pub port: Option<PathBuf>,
    /// `proprio run`: how long the gateway has to exchange a hello with the board.
    pub link_timeout: Duration,
    /// What the supervisor does when a child dies (multi-process runs).
    pub policy: Policy,
    /// Held for the run: `out` is this run's alone.
    pub _lock: RunLock,
}

/// What a run leaves in its directory (docs/outputs.md): a directory holding one of them
/// holds another run.
const OUTPUTS: [&str; 7] = [
    "summary.json",
    "recording.mcap",
    "board.json",
    "gateway.json",
    "observer.json",
    "behavior.json",
    "truth.jsonl",
];

/// The lock file of a run directory.
pub(super) const LOCK_FILE: &str = "run.lock";

/// An exclusive `flock` on `DIR/run.lock`, held while a run writes `DIR`: released when the
/// run's process ends, however it ends, so a crashed run leaves no stale lock.
pub(super) struct RunLock(#[allow(dead_code)] File);

impl RunLock {
    /// Locks `dir`; refused, naming the directory and the process holding it, if another run
    /// holds it.
    pub fn take(dir: &Path) -> anyhow::Result<Self> {
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .with_context(|| format!("cannot open the lock file {}", path.display()))?;
        // SAFETY: flock(2) on a descriptor this function owns; the lock lives as long as it.
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let e = std::io::Error::last_os_error();
            if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let by = if holder.is_empty() { String::new() } else { format!(" ({holder})") };
                bail!("{} is in use by another run{by}", dir.display());
            }
            return Err(e).with_context(|| format!("cannot lock {}", path.display()));
        }
        // Who holds it, for the message of a run refused.
        file.set_len(0)
            .and_then(|()| file.write_all(format!("pid {}\n", std::process::id()).as_bytes()))
            .with_context(|| format!("cannot write the lock file {}", path.display()))?;
        Ok(Self(file))
    }
}

/// The output directory, locked for this run: `--out`, else a new `runs/<UTC timestamp>`
/// (`-2`, `-3`, … appended when that exists: two runs started in the same second get
/// directories of their own). An `--out` that holds another run's outputs is refused unless
/// `force`, which removes them first; one in use by a running run is refused always.
pub(super) fn out_dir(out: &Option<PathBuf>, force: bool) -> anyhow::Result<(PathBuf, RunLock)> {
    let Some(dir) = out else {
        let runs = PathBuf::from("runs");
        std::fs::create_dir_all(&runs)
            .with_context(|| format!("cannot create the directory {}", runs.display()))?;
        let stamp = utc_stamp(std::time::SystemTime::now());
        for n in 1..1000 {
            let dir = match n {
                1 => runs.join(&stamp),
                n => runs.join(format!("{stamp}-{n}")),
            };
            // Creating it is the claim: of two runs, only one creates a given directory.
            match std::fs::create_dir(&dir) {
                Ok(()) => {
                    let lock = RunLock::take(&dir)?;
                    return Ok((dir, lock));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(e)
                        .with_context(|| format!("cannot create the directory {}", dir.display()))
                }
            }
        }
        bail!("cannot find a free run directory for {stamp} in {}", runs.display());
    };
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    let lock = RunLock::take(dir)?;
    let held: Vec<&str> = OUTPUTS.into_iter().filter(|f| dir.join(f).exists()).collect();
    if !held.is_empty() {
        if !force {
            bail!(
                "{} holds another run ({}): choose another --out, or pass --force to replace it",
                dir.display(),
                held.join(", ")
            );
        }
        // Nothing of the old run may pass for this one's (a report this run's child never
        // wrote).
        for f in held {
            let path = dir.join(f);
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove {} (--force)", path.display()))?;
        }
    }
    Ok((dir.clone(), lock))
}

/// A flag raised by SIGINT or SIGTERM.
pub(super) fn stop_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("cannot install signal handler")?;
    }
    Ok(stop)
}

/// `YYYY-MM-DDTHH-MM-SSZ` (no colons, so that it is a portable directory name).
pub(crate) fn utc_stamp(t: std::time::SystemTime) -> String {
    let secs = t.duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}-{:02}-{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn stair_count(s: &Scenario) -> u32 {
    s.world.stairs.as_ref().map_or(0, |st| st.count)
}

/// The outcome of a run on `s` from the truth (stairs climbed, the fall) and the final mode.
pub(super) fn outcome(s: &Scenario, climbed: u32, fell: Option<Fall>, mode: Mode) -> Outcome {
    let count = stair_count(s);
    Outcome {
        stairs_climbed: climbed,
        stair_count: count,
        reached_top: count > 0 && climbed >= count,
        fell: fell.is_some(),
        fell_reason: fell.map(|f| f.to_string()),
        final_mode: mode,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn utc_stamps_are_civil_dates() {
        let t = |s: u64| utc_stamp(std::time::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(t(0), "1970-01-01T00-00-00Z");
        // 2024-02-29 12:34:56 UTC (a leap day).
        assert_eq!(t(1_709_210_096), "2024-02-29T12-34-56Z");
        assert_eq!(t(951_782_400), "2000-02-29T00-00-00Z");
    }
}
