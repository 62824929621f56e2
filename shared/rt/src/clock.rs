//! The host clock of the 1 kHz loops: `CLOCK_MONOTONIC` nanoseconds, comparable across
//! processes, and sleeping to an absolute deadline on it, so that a loop never accumulates
//! drift (a relative sleep would add each cycle's work and wake-up latency to the period).
//!
//! `std::time::Instant` is opaque and cannot be compared across processes, so the stamps the
//! bus's payloads carry (a state's `received_ns`, a command's `computed_ns`) and the latencies
//! measured between the gateway, observer and behavior are raw `CLOCK_MONOTONIC` nanoseconds
//! ([`monotonic_ns`]): the same clock for every process on the machine, unaffected by
//! wall-clock steps.

use std::io;

/// Nanoseconds of the host's `CLOCK_MONOTONIC` (system-wide, comparable across processes).
///
/// Never fails on Linux; if the kernel ever refused the call this returns 0 rather than
/// panicking, which consumers see as an obviously bogus timestamp.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable `timespec` that lives for the whole call, and
    // CLOCK_MONOTONIC is a clock id every Linux kernel supports.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    // Monotonic time is never negative; the casts cannot lose information.
    (ts.tv_sec as u64).saturating_mul(1_000_000_000).saturating_add(ts.tv_nsec as u64)
}

/// Sleeps until `CLOCK_MONOTONIC` reaches `deadline_ns` (returns at once if it has). A signal
/// ends the sleep early, so that the caller's stop flag is seen within a cycle.
pub fn sleep_until(deadline_ns: u64) -> io::Result<()> {
    // clock_nanosleep returns the error number instead of setting errno.
    match nanosleep_until(deadline_ns) {
        0 | libc::EINTR => Ok(()),
        e => Err(io::Error::from_raw_os_error(e)),
    }
}

/// Sleeps until `CLOCK_MONOTONIC` reaches `deadline_ns`, sleeping on through signals; any
/// other failure returns at once (a measurement loop then sees the wake-up as late).
pub fn sleep_until_through_signals(deadline_ns: u64) {
    while nanosleep_until(deadline_ns) == libc::EINTR {}
}

/// clock_nanosleep(2) to the absolute `deadline_ns`: 0, or the error number.
fn nanosleep_until(deadline_ns: u64) -> i32 {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is a valid timespec that outlives the call; with TIMER_ABSTIME the
    // remaining-time pointer is ignored and may be null.
    unsafe {
        libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_ns_does_not_go_backwards() {
        let a = monotonic_ns();
        let b = monotonic_ns();
        assert!(a > 0);
        assert!(b >= a);
    }

    #[test]
    fn sleeping_reaches_the_deadline_and_a_past_one_returns_at_once() {
        let deadline = monotonic_ns() + 2_000_000;
        sleep_until(deadline).unwrap();
        assert!(monotonic_ns() >= deadline);
        let deadline = monotonic_ns() + 2_000_000;
        sleep_until_through_signals(deadline);
        assert!(monotonic_ns() >= deadline);
        let t = monotonic_ns();
        sleep_until(t.saturating_sub(1_000_000_000)).unwrap();
        assert!(monotonic_ns() - t < 500_000_000);
    }
}
