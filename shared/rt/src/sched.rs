//! Real-time scheduling: `SCHED_FIFO` (sched(7)) for a 1 kHz process, so that it preempts
//! ordinary time-shared processes instead of waking late behind them.
//!
//! Asking needs `CAP_SYS_NICE` or an `RLIMIT_RTPRIO` (`ulimit -r`) at least the priority; a
//! process that did not get it runs on as before, which [`is_realtime`] tells. Which process
//! gets which priority is the supervisor's policy (`tools/proprio/src/realtime.rs`).

/// Sets `SCHED_FIFO` at `priority` (1–99) for the calling process. Only an async-signal-safe
/// syscall, for use between fork and exec too; its failure is seen by [`is_realtime`].
pub fn request(priority: i32) {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: sched_setscheduler(2) reads `param`, a valid local, and changes only the calling
    // process's scheduling; it is async-signal-safe and allocates nothing.
    unsafe {
        libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
    }
}

/// Whether process `pid` runs under `SCHED_FIFO` (`0`: the calling thread).
pub fn is_realtime(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else { return false };
    // SAFETY: sched_getscheduler(2) only reads the scheduling policy of `pid`.
    unsafe { libc::sched_getscheduler(pid) == libc::SCHED_FIFO }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_ordinary_process_is_not_realtime() {
        // The test runner itself is not started with real-time priority.
        assert!(!is_realtime(std::process::id()));
        assert!(!is_realtime(0));
        assert!(!is_realtime(u32::MAX));
    }
}
