//! A fixed-size latency histogram: 1 µs bins up to 1 ms, 16 µs bins up to about 66 ms, one
//! overflow bin, and the exact maximum. Recording is O(1) and never allocates, so it can sit on
//! the 1 kHz path; percentiles are read off the cumulative counts (to the bin's resolution).

use proprio_bus::LatencyStats;

const FINE_BINS: usize = 1024;
const COARSE_WIDTH_US: u64 = 16;
const COARSE_BINS: usize = 4096;
const BINS: usize = FINE_BINS + COARSE_BINS + 1;
/// The lower edge of the overflow bin, µs (66.56 ms): a percentile there means "at least this".
pub const OVERFLOW_US: f64 = (FINE_BINS as u64 + COARSE_BINS as u64 * COARSE_WIDTH_US) as f64;

#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    count: u64,
    max_us: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    pub fn new() -> Self {
        Self { counts: Box::new([0; BINS]), count: 0, max_us: 0.0 }
    }

    fn bin(us: u64) -> usize {
        if us < FINE_BINS as u64 {
            us as usize
        } else {
            (FINE_BINS + ((us - FINE_BINS as u64) / COARSE_WIDTH_US) as usize).min(BINS - 1)
        }
    }

    /// The value a bin stands for: its lower edge, µs.
    fn value(bin: usize) -> f64 {
        if bin < FINE_BINS {
            bin as f64
        } else {
            (FINE_BINS as u64 + (bin - FINE_BINS) as u64 * COARSE_WIDTH_US) as f64
        }
    }

    /// Records one latency in nanoseconds.
    pub fn record_ns(&mut self, ns: u64) {
        let us = ns / 1000;
        self.counts[Self::bin(us)] += 1;
        self.count += 1;
        self.max_us = self.max_us.max(ns as f64 / 1000.0);
    }

    pub fn count(&self) -> u64 {
        self.count
    }

    /// The smallest recorded value (to bin resolution) with at least `q` of the samples at or
    /// below it; 0 when empty.
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0;
        for (bin, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return Self::value(bin).min(self.max_us);
            }
        }
        self.max_us
    }

    pub fn stats(&self) -> LatencyStats {
        LatencyStats {
            p50: self.quantile_us(0.5),
            p99: self.quantile_us(0.99),
            p999: self.quantile_us(0.999),
            max: self.max_us,
            count: self.count,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for us in 1..=1000u64 {
            h.record_ns(us * 1000 + 500);
        }
        let s = h.stats();
        assert_eq!(s.count, 1000);
        assert_eq!(s.p50, 500.0);
        assert_eq!(s.p99, 990.0);
        assert_eq!(s.p999, 999.0);
        assert_eq!(s.max, 1000.5);
    }

    #[test]
    fn coarse_bins_and_overflow() {
        let mut h = Histogram::new();
        h.record_ns(5_000_000); // 5 ms
        h.record_ns(10_000_000_000); // 10 s: overflow bin, exact max
        assert_eq!(h.quantile_us(0.5), 4992.0);
        assert_eq!(h.stats().max, 10_000_000.0);
        assert_eq!(h.quantile_us(0.99), OVERFLOW_US);
        assert!(h.quantile_us(1.0) <= 10_000_000.0);
        assert_eq!(Histogram::new().stats(), LatencyStats::default());
    }
}
