//! The host clock every process stamps messages with.
//!
//! `std::time::Instant` is opaque and cannot be compared across processes, so latencies measured
//! between the gateway, observer and behavior use raw `CLOCK_MONOTONIC` nanoseconds instead: the
//! same clock for every process on the machine, unaffected by wall-clock steps.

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
}
