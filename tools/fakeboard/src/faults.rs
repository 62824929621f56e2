//! Link faults the board injects into what it sends, all seeded: per-byte bit flips, dropped
//! and duplicated frames, bursts of garbage between frames, and a stall (nothing sent for a
//! while). The board counts every one (see [`crate::report::BoardCounters`]), so tests can
//! hold the host's link statistics against the truth.

use crate::config::{out_of_range, BoardError};
use proprio_sim::rng::Rng;

/// Longest garbage burst, bytes.
pub const MAX_GARBAGE: usize = 64;

/// A window of board time in which the board sends nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stall {
    /// Start, ms of board time.
    pub at_ms: u64,
    /// Length, ms.
    pub ms: u64,
}

/// Fault rates (probabilities, 0 to 1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultConfig {
    /// Per byte of every frame sent: flip one random bit.
    pub corrupt_rate: f64,
    /// Per frame: do not send it (its sequence number is still used up).
    pub drop_rate: f64,
    /// Per frame sent: send it twice.
    pub duplicate_rate: f64,
    /// Per tick: send a burst of 1 to [`MAX_GARBAGE`] random bytes before the frames.
    pub garbage_rate: f64,
    pub stall: Option<Stall>,
}

impl FaultConfig {
    pub(crate) fn validate(&self) -> Result<(), BoardError> {
        for (key, rate) in [
            ("corrupt_rate", self.corrupt_rate),
            ("drop_rate", self.drop_rate),
            ("duplicate_rate", self.duplicate_rate),
            ("garbage_rate", self.garbage_rate),
        ] {
            if !(rate.is_finite() && (0.0..=1.0).contains(&rate)) {
                return Err(out_of_range(key, rate, "0 to 1"));
            }
        }
        Ok(())
    }
}

/// The fault injector with its own random stream.
#[derive(Debug, Clone)]
pub struct Faults {
    config: FaultConfig,
    rng: Rng,
}

impl Faults {
    pub fn new(config: FaultConfig, rng: Rng) -> Self {
        Self { config, rng }
    }

    /// Whether the board sends nothing at `time_ms` of board time.
    pub fn stalled(&self, time_ms: u64) -> bool {
        self.config.stall.is_some_and(|s| time_ms >= s.at_ms && time_ms - s.at_ms < s.ms)
    }

    /// Maybe writes a garbage burst to the start of `out` (at least [`MAX_GARBAGE`] long);
    /// returns its length, 0 for none.
    pub fn garbage(&mut self, out: &mut [u8]) -> usize {
        // A zero rate draws nothing, so turning a fault off leaves the others' choices as they
        // were.
        if self.config.garbage_rate == 0.0 || !self.rng.chance(self.config.garbage_rate) {
            return 0;
        }
        let len = 1 + self.rng.below(MAX_GARBAGE as u64) as usize;
        for b in &mut out[..len] {
            *b = self.rng.next_u64() as u8;
        }
        len
    }

    /// Whether to drop the next frame.
    pub fn drop_frame(&mut self) -> bool {
        self.config.drop_rate > 0.0 && self.rng.chance(self.config.drop_rate)
    }

    /// Whether to send the next frame twice.
    pub fn duplicate_frame(&mut self) -> bool {
        self.config.duplicate_rate > 0.0 && self.rng.chance(self.config.duplicate_rate)
    }

    /// Flips one random bit in each byte of `bytes` chosen with the corruption rate (the
    /// delimiters included: a line does not know where frames are); returns how many.
    pub fn corrupt(&mut self, bytes: &mut [u8]) -> usize {
        if self.config.corrupt_rate == 0.0 {
            return 0;
        }
        let mut n = 0;
        for b in bytes {
            if self.rng.chance(self.config.corrupt_rate) {
                *b ^= 1 << self.rng.below(8);
                n += 1;
            }
        }
        n
    }
}
