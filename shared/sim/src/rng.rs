//! The world's seeded noise source (docs/model.md §Simulated world: sensors are noisy, so
//! residuals are never zero by construction): xoshiro256++ seeded through SplitMix64, Gaussian
//! samples by the Box–Muller transform.
//!
//! xoshiro256++ and SplitMix64 are from D. Blackman and S. Vigna, "Scrambled linear
//! pseudorandom number generators", ACM TOMS 47(4), 2021 (reference code at
//! <https://prng.di.unimi.it/>); SplitMix64 itself is from G. Steele, D. Lea and C. Flood,
//! "Fast splittable pseudorandom number generators", OOPSLA 2014.
//!
//! Written out rather than taken from a crate so that a seed means the same numbers for ever:
//! a recorded scenario replays bit for bit whatever crate versions the workspace moves to.

/// A small, fast, seedable generator (xoshiro256++). Not for cryptography.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
    /// The second Box–Muller sample, kept for the next call.
    spare: Option<f64>,
}

/// SplitMix64: spreads one 64-bit seed over the generator's 256 bits of state.
fn splitmix64(x: &mut u64) -> u64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// The generator for stream `stream` of `seed`. Each consumer takes its own stream, so
    /// that turning one noise source off does not shift the numbers another one draws.
    pub fn new(seed: u64, stream: u64) -> Self {
        // Mixing the stream number through SplitMix first keeps streams 0, 1, 2… of one seed
        // as unrelated as streams of different seeds.
        let mut x = seed ^ splitmix64(&mut stream.wrapping_mul(0xD1B5_4A32_D192_ED03));
        let s = [splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x), splitmix64(&mut x)];
        Self { s, spare: None }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1), 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// True with probability `p` (p ≤ 0 never, p ≥ 1 always).
    pub fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Uniform integer in `[0, n)`; `n` must be positive. Lemire's multiply-shift: the bias is
    /// below n/2⁶⁴, far under anything a test could see.
    pub fn below(&mut self, n: u64) -> u64 {
        ((u128::from(self.next_u64()) * u128::from(n)) >> 64) as u64
    }

    /// A standard normal sample.
    pub fn gaussian(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // 1 − U is in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// A normal sample with standard deviation `sigma`; exactly 0 without drawing when
    /// `sigma` is 0, so a noise-free channel leaves the stream untouched.
    pub fn normal(&mut self, sigma: f64) -> f64 {
        if sigma == 0.0 {
            0.0
        } else {
            sigma * self.gaussian()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first(seed: u64, stream: u64) -> [u64; 8] {
        let mut r = Rng::new(seed, stream);
        std::array::from_fn(|_| r.next_u64())
    }

    #[test]
    fn same_seed_same_stream_different_seed_or_stream_differs() {
        assert_eq!(first(7, 0), first(7, 0));
        assert_ne!(first(7, 0), first(8, 0));
        assert_ne!(first(7, 0), first(7, 1));
    }

    #[test]
    fn gaussian_has_unit_variance() {
        let mut r = Rng::new(1, 2);
        let n = 100_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let z = r.gaussian();
            sum += z;
            sq += z * z;
        }
        let mean = sum / n as f64;
        let var = sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.015, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn chance_and_below_have_the_right_rates() {
        let mut r = Rng::new(1, 2);
        let n = 100_000;
        let hits = (0..n).filter(|_| r.chance(0.25)).count();
        assert!((hits as f64 / n as f64 - 0.25).abs() < 0.005, "{hits}");
        assert!((0..n).all(|_| r.below(64) < 64));
        assert!(!r.chance(0.0) && r.chance(1.0));
    }
}
