//! Real-time scheduling for the 1 kHz children of `proprio sim` and `proprio run`.
//!
//! Without it the services are time-shared with everything else on the machine: on the 2-core
//! VMs this project is developed on, a wake-up is then late by more than 5 ms a few hundred
//! times a minute, and each such stall trips the gateway's command timeout (zero PWM: the legs
//! go limp for a moment, fatal in a bound). With `SCHED_FIFO` (sched(7)) the board, gateway,
//! behavior and observer preempt ordinary processes. The priorities follow the loop's order
//! of dependence: the (simulated) board is the hardware and keeps its clock, the gateway
//! answers it, the behavior's command is what the gateway waits for, and the observer's
//! residuals are used a sample later anyway. All of them sleep between cycles, and the
//! kernel's real-time throttling (`sched_rt_runtime_us`) keeps a runaway from locking up the
//! machine.
//!
//! Asking needs `CAP_SYS_NICE` or an `RLIMIT_RTPRIO` (`ulimit -r`) at least the priority; a
//! child that did not get it runs on as before, and the supervisor warns once.

/// `SCHED_FIFO` priority of each child (1–99; higher preempts lower).
pub fn priority_of(name: &str) -> i32 {
    match name {
        "board" => 80,
        "gateway" => 70,
        "behavior" => 60,
        _ => 50,
    }
}

/// Sets `SCHED_FIFO` at `priority` for the calling process. Only an async-signal-safe
/// syscall, for use between fork and exec (its failure is seen by [`is_realtime`]).
pub fn request(priority: i32) {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: sched_setscheduler(2) reads `param`, a valid local, and changes only the calling
    // process's scheduling; it is async-signal-safe and allocates nothing.
    unsafe {
        libc::sched_setscheduler(0, libc::SCHED_FIFO, &param);
    }
}

/// Whether process `pid` runs under `SCHED_FIFO`.
pub fn is_realtime(pid: u32) -> bool {
    let Ok(pid) = i32::try_from(pid) else { return false };
    // SAFETY: sched_getscheduler(2) only reads the scheduling policy of `pid`.
    unsafe { libc::sched_getscheduler(pid) == libc::SCHED_FIFO }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_follow_the_loop_order() {
        let p: Vec<i32> = ["board", "gateway", "behavior", "observer"].map(priority_of).into();
        assert!(p.windows(2).all(|w| w[0] > w[1]), "{p:?}");
        assert!(p.iter().all(|&p| (1..=99).contains(&p)));
    }

    #[test]
    fn an_ordinary_process_is_not_realtime() {
        // The test runner itself is not started with real-time priority.
        assert!(!is_realtime(std::process::id()));
        assert!(!is_realtime(u32::MAX));
    }
}
