//! The link's lag as measured: how many board ticks after its state a command acts, read from
//! the gateway's link health (`LinkHealth::command_lag`, cumulative counts per lag) instead of
//! taken as a constant. The gateway answers state k with the command computed from it when that
//! command comes within its answer wait (`bus.answer_wait_us`), and the board applies the answer
//! at tick k + 1: a lag of 1. Answering at once with the newest command, computed from state
//! k − 1, gives 2. The observer's delay lines and offline references add this lag to robot.toml's
//! actuation delay ([`Observer::set_link_lag`](crate::Observer::set_link_lag)).
//!
//! Pure: fed each link-health reading as it arrives (the observer process from the bus, the
//! in-process runtime from its gateway core), it says when the lag most answers now have is
//! another one.

use proprio_bus::{CommandLag, LinkHealth, LAG_TICKS};

/// Fewest answers with a fresh command between two readings for their lag to be taken: half of
/// the 100 the gateway's 100 ms health period carries at 1 kHz, so that a reading cut short by
/// a stall or the run's start says nothing.
pub const MIN_ANSWERS: u64 = 50;

/// Follows the lag of the link's answers from one link-health reading to the next.
#[derive(Debug, Clone, Default)]
pub struct LinkLagEstimate {
    last: CommandLag,
    lag: Option<u32>,
}

impl LinkLagEstimate {
    pub fn new() -> Self {
        Self::default()
    }

    /// One link-health reading. Returns the lag, in ticks, of the answers since the previous
    /// reading when it is measured and differs from the one this returned last: at least
    /// [`MIN_ANSWERS`] states answered with a fresh command and more than half of them at that
    /// lag, 1 to `LAG_TICKS − 1` (a lag of 0 is a board that restarted its numbering). `None`
    /// keeps the lag in use: no change, or too few answers, or no lag the most of them had.
    pub fn update(&mut self, health: &LinkHealth) -> Option<u32> {
        let added = health.command_lag.since(&self.last);
        self.last = health.command_lag;
        if added.with_command() < MIN_ANSWERS {
            return None;
        }
        let (lag, share) = added.most_common()?;
        if !(share > 0.5 && (1..LAG_TICKS).contains(&lag)) {
            return None;
        }
        let lag = u32::try_from(lag).ok()?;
        if self.lag == Some(lag) {
            return None;
        }
        self.lag = Some(lag);
        Some(lag)
    }

    /// The lag measured last, if any.
    pub fn lag(&self) -> Option<u32> {
        self.lag
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn health(ticks: [u64; LAG_TICKS], none: u64) -> LinkHealth {
        LinkHealth { command_lag: CommandLag { ticks, beyond: 0, none }, ..LinkHealth::default() }
    }

    #[test]
    fn the_lag_most_answers_had_is_taken_once_and_again_when_it_changes() {
        let mut e = LinkLagEstimate::new();
        // The first 100 ms: answered at once, lag 2, a few late.
        assert_eq!(e.update(&health([0, 1, 95, 3, 1, 0, 0, 0], 1)), Some(2));
        // The same lag again: nothing to change.
        assert_eq!(e.update(&health([0, 2, 190, 6, 2, 0, 0, 0], 1)), None);
        // Same cycle from now on: the counts added since have lag 1.
        assert_eq!(e.update(&health([0, 99, 192, 6, 2, 0, 0, 0], 1)), Some(1));
        assert_eq!(e.lag(), Some(1));
    }

    #[test]
    fn too_few_answers_or_no_majority_keep_the_lag() {
        let mut e = LinkLagEstimate::new();
        assert_eq!(e.update(&health([0, 40, 0, 0, 0, 0, 0, 0], 60)), None);
        // Split between 1 and 2: no lag more than half had.
        assert_eq!(e.update(&health([0, 90, 50, 0, 0, 0, 0, 0], 60)), None);
        // Lag 0 (a board renumbering) is not a lag.
        assert_eq!(e.update(&health([100, 90, 50, 0, 0, 0, 0, 0], 60)), None);
        assert_eq!(e.lag(), None);
    }

    #[test]
    fn a_gateway_restart_counts_from_its_new_totals() {
        let mut e = LinkLagEstimate::new();
        assert_eq!(e.update(&health([0, 0, 900, 0, 0, 0, 0, 0], 0)), Some(2));
        assert_eq!(e.update(&health([0, 80, 0, 0, 0, 0, 0, 0], 0)), Some(1));
    }
}
