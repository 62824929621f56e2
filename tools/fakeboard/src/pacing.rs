//! Host pacing, simulation only: the simulated world waits for a host that has fallen behind,
//! as PX4's software-in-the-loop *lockstep* waits for the flight stack's actuator outputs.
//!
//! Why: on the shared virtual machines proprio is developed and tested on, a process is
//! descheduled for tens of ms a few times a second, even at real-time priority with nothing
//! else running (docs/results.md §Multi-process runs). Most such stalls stop every
//! process at once; the board then stalls with the host and lets its clock slip, and nothing
//! happens that the robot would see. The rest stop one virtual CPU: the gateway, observer or behavior on it stops
//! while the simulated board on the other goes on, and the simulated robot falls under a stale
//! or zeroed command. That fall belongs to the machine running the simulation, not to the
//! robot: its own computer and board are not two virtual CPUs of a shared host.
//!
//! The rule: after each tick the board looks at the newest command the host published on the
//! bus (`Command::state_seq`, the state frame it was computed from). While that state is more
//! than [`PaceRule::after_ticks`] older than the newest state frame the board has sent, the
//! next tick waits — for at most [`PaceRule::max_hold_ns`] of wall time. Lags up to `after_ticks`
//! run in real time, as on the robot, the gateway's hold of the last command included; longer
//! ones pause the world and are counted. A host that stays behind beyond `max_hold_ns` (dead,
//! or not publishing) is not waited for again until it publishes a newer command, so a dead
//! host still meets the board's watchdog.
//!
//! Pure: the shell ([`crate::app`]) reads the bus and the clock and passes them in.

/// When the board waits for the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaceRule {
    /// Lag of the host's newest command behind the newest state sent that still runs in real
    /// time, ticks (board ms). The normal pipeline lags one.
    pub after_ticks: u64,
    /// Longest wait for one tick, ns of wall time.
    pub max_hold_ns: u64,
}

impl Default for PaceRule {
    /// 5 ms of lag run in real time (half the gateway's 10 ms command timeout, so the world
    /// never meets a timeout the machine caused); waits of up to 1 s (the longest stall
    /// measured here was 125 ms).
    fn default() -> Self {
        PaceRule { after_ticks: 5, max_hold_ns: 1_000_000_000 }
    }
}

/// What the board does about the next tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hold {
    /// Tick now.
    Go,
    /// Wait for a newer command, then ask again.
    Wait,
}

/// Counters of the pauses, for the board's report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaceCounters {
    /// Ticks that waited for the host.
    pub pauses: u64,
    /// Wall time spent waiting, µs.
    pub paused_us: u64,
    /// Longest single wait, µs.
    pub max_pause_us: u64,
    /// Waits that reached `max_hold_ns` and went on without the host.
    pub gave_up: u64,
}

/// The pacing state of one board: the rule, and the command it gave up waiting beyond.
#[derive(Debug, Clone)]
pub struct Pacing {
    rule: PaceRule,
    /// `state_seq` of the newest command when a wait last gave up: no waiting until a newer one.
    gave_up_on: Option<u64>,
    counters: PaceCounters,
}

impl Pacing {
    pub fn new(rule: PaceRule) -> Self {
        Pacing { rule, gave_up_on: None, counters: PaceCounters::default() }
    }

    /// Whether the next tick waits. `newest` is the `state_seq` of the host's newest command
    /// (`None`: none yet; 0: a command computed from no state, which the gateway does not
    /// judge by the board's clock either), `sent` the sequence number of the newest state
    /// frame put on the wire (`None`: none yet), `held_ns` how long this tick has waited so
    /// far.
    pub fn decide(&mut self, newest: Option<u64>, sent: Option<u64>, held_ns: u64) -> Hold {
        let (Some(newest), Some(sent)) = (newest.filter(|&n| n != 0), sent) else {
            return Hold::Go;
        };
        match self.gave_up_on {
            Some(seq) if seq >= newest => return Hold::Go,
            Some(_) => self.gave_up_on = None,
            None => {}
        }
        // A command from a state the board has not sent (a wrapped sequence number) is not lag.
        if sent.saturating_sub(newest) <= self.rule.after_ticks {
            return Hold::Go;
        }
        if held_ns >= self.rule.max_hold_ns {
            self.gave_up_on = Some(newest);
            self.counters.gave_up += 1;
            return Hold::Go;
        }
        Hold::Wait
    }

    /// The tick goes on after waiting `held_ns` (0: it did not wait).
    pub fn resumed(&mut self, held_ns: u64) {
        if held_ns > 0 {
            let us = held_ns / 1000;
            self.counters.pauses += 1;
            self.counters.paused_us += us;
            self.counters.max_pause_us = self.counters.max_pause_us.max(us);
        }
    }

    pub fn counters(&self) -> PaceCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn pacing() -> Pacing {
        Pacing::new(PaceRule { after_ticks: 5, max_hold_ns: 100 * MS })
    }

    #[test]
    fn a_host_within_the_lag_runs_in_real_time() {
        let mut p = pacing();
        assert_eq!(p.decide(None, Some(10), 0), Hold::Go, "no command yet");
        assert_eq!(p.decide(Some(9), None, 0), Hold::Go, "no state sent yet");
        assert_eq!(p.decide(Some(0), Some(100), 0), Hold::Go, "a command from no state");
        assert_eq!(p.decide(Some(99), Some(100), 0), Hold::Go, "the normal one tick");
        assert_eq!(p.decide(Some(95), Some(100), 0), Hold::Go, "five ticks");
        assert_eq!(p.decide(Some(101), Some(100), 0), Hold::Go, "ahead: not lag");
        p.resumed(0);
        assert_eq!(p.counters(), PaceCounters::default());
    }

    #[test]
    fn a_host_further_behind_is_waited_for_and_counted() {
        let mut p = pacing();
        assert_eq!(p.decide(Some(94), Some(100), 0), Hold::Wait);
        assert_eq!(p.decide(Some(94), Some(100), 30 * MS), Hold::Wait);
        assert_eq!(p.decide(Some(99), Some(100), 40 * MS), Hold::Go, "caught up");
        p.resumed(40 * MS);
        assert_eq!(p.decide(Some(90), Some(120), 0), Hold::Wait);
        p.resumed(2 * MS);
        let c = p.counters();
        assert_eq!((c.pauses, c.paused_us, c.max_pause_us, c.gave_up), (2, 42_000, 40_000, 0));
    }

    #[test]
    fn a_silent_host_is_given_up_on_until_it_publishes_again() {
        let mut p = pacing();
        assert_eq!(p.decide(Some(50), Some(100), 99 * MS), Hold::Wait);
        assert_eq!(p.decide(Some(50), Some(100), 100 * MS), Hold::Go, "the longest wait");
        // The board runs free while the host is silent: the watchdog sees it.
        for sent in 101..200 {
            assert_eq!(p.decide(Some(50), Some(sent), 0), Hold::Go);
        }
        assert_eq!(p.counters().gave_up, 1);
        // A newer command: waiting resumes.
        assert_eq!(p.decide(Some(150), Some(200), 0), Hold::Wait);
        assert_eq!(p.decide(Some(199), Some(200), 0), Hold::Go);
    }
}
