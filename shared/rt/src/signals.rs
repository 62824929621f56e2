//! Signal flags of a service's loop: a signal sets an `AtomicBool` (and does nothing else), and
//! the loop reads it between cycles.
//!
//! - [`stop_on_signals`] — SIGINT and SIGTERM: stop. Installed first thing, a signal during
//!   start-up is a clean stop too, not death by SIGINT.
//! - [`estop_on_sigusr1`] — SIGUSR1: the gateway's latched emergency stop (`proprio stop`).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// A flag that SIGINT and SIGTERM set from now on (read it with `Ordering::Relaxed`).
pub fn stop_on_signals() -> std::io::Result<Arc<AtomicBool>> {
    flag_on(&[signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM])
}

/// A flag that SIGUSR1 sets from now on (read it with `Ordering::Relaxed`); nothing clears it.
pub fn estop_on_sigusr1() -> std::io::Result<Arc<AtomicBool>> {
    flag_on(&[signal_hook::consts::SIGUSR1])
}

/// A new flag that each of `signals` sets.
fn flag_on(signals: &[std::ffi::c_int]) -> std::io::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for &sig in signals {
        signal_hook::flag::register(sig, Arc::clone(&flag))?;
    }
    Ok(flag)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::Ordering;

    #[test]
    fn sigterm_sets_the_flag() {
        let stop = stop_on_signals().unwrap();
        assert!(!stop.load(Ordering::Relaxed));
        signal_hook::low_level::raise(signal_hook::consts::SIGTERM).unwrap();
        assert!(stop.load(Ordering::Relaxed));
    }

    #[test]
    fn sigusr1_sets_the_estop_flag() {
        // (Whether it leaves a stop flag alone is not asserted: the test above raises SIGTERM in
        // the same process, concurrently.)
        let estop = estop_on_sigusr1().unwrap();
        assert!(!estop.load(Ordering::Relaxed));
        signal_hook::low_level::raise(signal_hook::consts::SIGUSR1).unwrap();
        assert!(estop.load(Ordering::Relaxed));
    }
}
