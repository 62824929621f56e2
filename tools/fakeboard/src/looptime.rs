//! The loop's latency as the board sees it (`--loop-timing`, for `proprio bench loop`): from a
//! state frame put on the wire to the command frame *computed from that state* decoded — the
//! whole runtime loop, serial link, gateway, bus and command source.
//!
//! A wire command does not say which state it was computed from, so the bench's command source
//! stamps it: every motor's duty is [`stamp_duty`] of the state's sequence number (one of
//! [`CODES`] small values, far below any PWM limit), and the board reads the code back from
//! the raw PWM ([`code_of`]). Zero PWM (the gateway's stale or disarming commands) carries no
//! code and is not an answer. A command answering a state already answered, or one older than
//! the newest state of its code, is not counted again; a command more than [`CODES`] ms
//! late would be taken for a newer state's (the stalls seen on the development VMs are tens
//! of ms).
//!
//! Pure: the shell stamps the times (the binary's host clock) and keeps the table of send
//! times ([`SentTimes`]) the tick loop writes and the reader thread reads.

use std::sync::atomic::{AtomicU64, Ordering};

use proprio_bus::LatencyStats;
use proprio_rt::Histogram;
use serde::{Deserialize, Serialize};

/// Distinct stamps: a state's code is its sequence number modulo this.
pub const CODES: u64 = 256;
/// Duty of one code step: about 3.3 PWM counts, so that rounding to counts keeps codes apart.
pub const DUTY_STEP: f64 = 1e-4;
/// PWM counts of a duty cycle of 1 (`proprio_wire::Command`).
const FULL_SCALE: f64 = 32767.0;

/// The duty every motor is commanded with in answer to state `state_seq`: from `DUTY_STEP`
/// to `CODES · DUTY_STEP` (0.0256), never zero.
pub fn stamp_duty(state_seq: u64) -> f64 {
    ((state_seq % CODES) + 1) as f64 * DUTY_STEP
}

/// The code of a command's raw PWM counts: `None` when it carries none (zero, or motors that
/// disagree, or out of range). Signs are ignored: the motor map may flip a motor.
pub fn code_of(pwm: &[i16; 8]) -> Option<u64> {
    let step = |p: i16| (f64::from(p).abs() / FULL_SCALE / DUTY_STEP).round() as u64;
    let first = step(pwm[0]);
    if first == 0 || first > CODES || pwm.iter().any(|&p| step(p) != first) {
        return None;
    }
    Some(first - 1)
}

/// The send time of the newest state of each code: written by the tick loop, read by the
/// reader thread. Each slot is its sequence number (+1; 0 is empty) and its time, ns.
#[derive(Debug)]
pub struct SentTimes {
    seq: Box<[AtomicU64]>,
    at_ns: Box<[AtomicU64]>,
}

impl Default for SentTimes {
    fn default() -> Self {
        let slots = || (0..CODES).map(|_| AtomicU64::new(0)).collect::<Box<[_]>>();
        Self { seq: slots(), at_ns: slots() }
    }
}

impl SentTimes {
    fn slot(seq: u64) -> usize {
        (seq % CODES) as usize
    }

    /// State `seq` went on the wire at `at_ns`.
    pub fn sent(&self, seq: u64, at_ns: u64) {
        let i = Self::slot(seq);
        // The sequence number last, released: a reader that sees it sees its time.
        self.at_ns[i].store(at_ns, Ordering::Relaxed);
        self.seq[i].store(seq + 1, Ordering::Release);
    }

    /// The newest state sent with `code`: its sequence number and send time.
    pub fn newest(&self, code: u64) -> Option<(u64, u64)> {
        let i = Self::slot(code);
        let seq = self.seq[i].load(Ordering::Acquire).checked_sub(1)?;
        Some((seq, self.at_ns[i].load(Ordering::Relaxed)))
    }
}

/// The timing of the answers seen so far (owned by the reader thread).
#[derive(Debug, Clone)]
pub struct LoopTimer {
    hist: Histogram,
    /// Per code, the sequence number (+1) of the state last answered.
    answered_seq: Vec<u64>,
    /// The first state answered: the measurement starts there.
    first: Option<u64>,
    answered: u64,
}

impl Default for LoopTimer {
    fn default() -> Self {
        Self::new()
    }
}

impl LoopTimer {
    pub fn new() -> Self {
        Self {
            hist: Histogram::new(),
            answered_seq: vec![0; CODES as usize],
            first: None,
            answered: 0,
        }
    }

    /// A command with raw PWM `pwm` was decoded at `now_ns`; `sent` tells the send times.
    /// Returns the latency recorded, ns, if it answered a state not answered before.
    pub fn command(&mut self, pwm: &[i16; 8], now_ns: u64, sent: &SentTimes) -> Option<u64> {
        let code = code_of(pwm)?;
        let (seq, at_ns) = sent.newest(code)?;
        let slot = (code % CODES) as usize;
        if self.answered_seq[slot] == seq + 1 || now_ns < at_ns {
            return None;
        }
        self.answered_seq[slot] = seq + 1;
        self.first.get_or_insert(seq);
        self.answered += 1;
        let ns = now_ns - at_ns;
        self.hist.record_ns(ns);
        Some(ns)
    }

    /// States answered so far.
    pub fn answered(&self) -> u64 {
        self.answered
    }

    /// The result, `newest_sent` being the newest state's sequence number at the end (the
    /// newest itself is left out of the count: its answer may still be on its way).
    pub fn timing(&self, newest_sent: Option<u64>) -> LoopTiming {
        let window = match (self.first, newest_sent) {
            (Some(first), Some(last)) => last.saturating_sub(first),
            _ => 0,
        };
        LoopTiming {
            latency_us: self.hist.stats(),
            answered: self.answered,
            missing: window.saturating_sub(self.answered),
        }
    }
}

/// The board's `--loop-timing` result, in its report.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopTiming {
    /// State frame on the wire → the command computed from it decoded, µs.
    pub latency_us: LatencyStats,
    /// States answered.
    pub answered: u64,
    /// States sent from the first answered one on (the newest left out) that no command
    /// answered.
    pub missing: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pwm_of(seq: u64, flip: bool) -> [i16; 8] {
        let counts = (stamp_duty(seq) * FULL_SCALE).round() as i16;
        std::array::from_fn(|m| if flip && m % 2 == 1 { -counts } else { counts })
    }

    #[test]
    fn every_code_reads_back_through_the_pwm_counts() {
        for seq in 0..2 * CODES {
            assert_eq!(code_of(&pwm_of(seq, seq % 3 == 0)), Some(seq % CODES), "{seq}");
            assert!(stamp_duty(seq) > 0.0 && stamp_duty(seq) <= 0.0256 + 1e-12);
        }
        assert_eq!(code_of(&[0; 8]), None, "zero PWM carries no code");
        let mut mixed = pwm_of(5, false);
        mixed[7] = pwm_of(6, false)[7];
        assert_eq!(code_of(&mixed), None, "motors that disagree");
        assert_eq!(code_of(&[i16::MAX; 8]), None, "out of range");
    }

    #[test]
    fn each_state_is_answered_once_and_the_rest_are_missing() {
        let sent = SentTimes::default();
        let mut t = LoopTimer::new();
        assert_eq!(t.command(&pwm_of(3, false), 1_000, &sent), None, "nothing sent yet");
        for seq in 10..20 {
            sent.sent(seq, seq * 1_000_000);
        }
        // 10 answered after 150 µs, twice (counted once); 11 not at all; 12 after 2 ms.
        assert_eq!(t.command(&pwm_of(10, false), 10_150_000, &sent), Some(150_000));
        assert_eq!(t.command(&pwm_of(10, true), 10_300_000, &sent), None);
        assert_eq!(t.command(&pwm_of(12, false), 14_000_000, &sent), Some(2_000_000));
        assert_eq!(t.command(&[0; 8], 14_100_000, &sent), None);
        let r = t.timing(Some(19));
        assert_eq!((r.answered, r.missing, r.latency_us.count), (2, 7, 2));
        assert_eq!(r.latency_us.p50, 150.0);
        assert_eq!(r.latency_us.max, 2000.0);
        assert_eq!(LoopTimer::new().timing(None), LoopTiming::default());
    }
}
