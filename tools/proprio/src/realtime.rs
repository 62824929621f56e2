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
//! child that did not get it runs on as before, and the supervisor warns once. This module is
//! the policy (which child gets which priority); the syscalls are `proprio_rt::sched`'s.

pub use proprio_rt::sched::{is_realtime, request};

/// `SCHED_FIFO` priority of each child (1–99; higher preempts lower).
pub fn priority_of(name: &str) -> i32 {
    match name {
        "board" => 80,
        "gateway" => 70,
        "behavior" => 60,
        _ => 50,
    }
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
}
