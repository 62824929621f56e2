//! What a run is once its arguments are resolved ([`Plan`]), where it writes, the signal flag
//! that interrupts it, and its outcome from the world's truth.

use crate::summary::Outcome;
use anyhow::Context;
use proprio_bus::Mode;
use proprio_sim::{Fall, Scenario};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// What a run is, once its arguments are resolved.
pub(super) struct Plan {
    pub scenario: Scenario,
    pub seed: u64,
    pub duration_s: f64,
    pub out: PathBuf,
    /// `proprio run`: the real board's serial port; no simulated board, no truth, and the run
    /// lasts `duration_s` of wall time (infinite: until Ctrl-C or the behavior is done).
    pub port: Option<PathBuf>,
}

/// The output directory: `--out`, else `runs/<UTC timestamp>`, made if missing.
pub(super) fn out_dir(out: &Option<PathBuf>) -> anyhow::Result<PathBuf> {
    let out = match out {
        Some(dir) => dir.clone(),
        None => PathBuf::from("runs").join(utc_stamp(std::time::SystemTime::now())),
    };
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    Ok(out)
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
