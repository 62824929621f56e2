//! Host stalls in lockstep: the controller descheduled now and then, as on a busy machine.
//!
//! On the 2-core VMs this project is developed on, even a `SCHED_FIFO` 1 kHz sleep loop wakes
//! more than 5 ms late about five times a second (up to ~20 ms): the multi-process runs see
//! it as commands computed from old states and, past the gateway's timeout, zero PWM. This
//! wrapper makes that reproducible: with probability `rate` per cycle a stall of 2 to
//! `max_ms` cycles begins (uniform), during which the controller is not stepped at all and
//! returns its last command unchanged. The harness's gateway then answers with that command
//! as long as it is fresh, and with zero PWM after the command timeout, exactly as the
//! gateway process does. The board and the world run on: a stall of the controller only.
//!
//! Deterministic for a seed (the world's generator, [`proprio_sim::rng::Rng`], on its own
//! stream).

use crate::controller::Controller;
use proprio_bus::{Command, LinkHealth, State};
use proprio_sim::rng::Rng;

/// How often and how long the host stalls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostStalls {
    /// Probability per 1 ms cycle that a stall begins.
    pub rate: f64,
    /// Longest stall, ms (at least 2).
    pub max_ms: u64,
}

/// The generator stream of the stalls (the world's noise uses others).
const STREAM: u64 = 0x5741_4c4c;

/// A controller that stalls (see the module docs).
#[derive(Debug, Clone)]
pub struct Stalling<C> {
    pub inner: C,
    stalls: HostStalls,
    rng: Rng,
    /// Cycles left in the current stall.
    left: u64,
    last: Option<Command>,
    /// Stalls begun and cycles spent stalled.
    pub count: u64,
    pub cycles: u64,
}

impl<C: Controller> Stalling<C> {
    pub fn new(inner: C, stalls: HostStalls, seed: u64) -> Self {
        Self {
            inner,
            stalls,
            rng: Rng::new(seed, STREAM),
            left: 0,
            last: None,
            count: 0,
            cycles: 0,
        }
    }
}

impl<C: Controller> Controller for Stalling<C> {
    fn step(&mut self, state: &State, now_ns: u64) -> Command {
        if let (true, Some(last)) = (self.left > 0, self.last) {
            self.left -= 1;
            self.cycles += 1;
            return last;
        }
        let c = self.inner.step(state, now_ns);
        self.last = Some(c);
        // A stall begins after a cycle that ran (so two are never back to back).
        if self.rng.chance(self.stalls.rate) {
            self.left = 2 + self.rng.below(self.stalls.max_ms.max(2) - 1);
            self.count += 1;
        }
        c
    }

    fn link_health(&mut self, health: &LinkHealth) {
        self.inner.link_health(health);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counts its steps and stamps each command with the state it answered.
    struct Counter(u64);

    impl Controller for Counter {
        fn step(&mut self, s: &State, now_ns: u64) -> Command {
            self.0 += 1;
            Command { seq: self.0, state_seq: s.seq, computed_ns: now_ns, ..Command::default() }
        }
    }

    #[test]
    fn a_stalled_controller_is_not_stepped_and_repeats_its_last_command() {
        let stalls = HostStalls { rate: 0.02, max_ms: 8 };
        let mut c = Stalling::new(Counter(0), stalls, 7);
        let mut longest = 0;
        let mut run = 0;
        let mut previous: Option<Command> = None;
        for seq in 1..=100_000u64 {
            let s = State { seq, ..State::default() };
            let out = c.step(&s, seq * 1_000_000);
            if out.state_seq == seq {
                run = 0;
            } else {
                // Repeated, unchanged.
                assert_eq!(Some(out), previous);
                run += 1;
                longest = longest.max(run);
            }
            previous = Some(out);
        }
        assert_eq!(c.inner.0 + c.cycles, 100_000);
        assert_eq!(longest, 8);
        // 2..=8 cycles, 5 on average, begun at 2 % of the running cycles.
        let expect = 0.02 * c.inner.0 as f64;
        assert!((c.count as f64 - expect).abs() < 0.1 * expect, "{} vs {expect}", c.count);
        assert!((c.cycles as f64 / c.count as f64 - 5.0).abs() < 0.2);
        // Deterministic for a seed.
        let mut d = Stalling::new(Counter(0), stalls, 7);
        for seq in 1..=100_000u64 {
            d.step(&State { seq, ..State::default() }, 0);
        }
        assert_eq!((d.count, d.cycles), (c.count, c.cycles));
    }
}
