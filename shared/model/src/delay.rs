//! The actuation delay `d` (docs/model.md §Actuation delay; Table I: 3 ms): a PWM computed at time
//! t acts on the motor from t + d.
//!
//! `d` need not be a whole number of steps: with `d = (n + f)·dt`, `0 ≤ f < 1`, the PWM applied
//! during step k is `(1 − f)·u[k − n] + f·u[k − n − 1]`. That is exactly the average over the
//! step of the zero-order-held command shifted by `d`, and since torque is linear in PWM it is
//! what a fixed-step integrator should see. For whole `d` it is the plain shift.
//! Fixed capacity `N` (const generic): no allocation, ever.

use crate::Vec2;

/// A delay that the line cannot represent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DelayError {
    /// Negative, NaN or infinite delay or step.
    Invalid { delay_s: f64, dt_s: f64 },
    /// The delay needs more history than the line holds.
    TooLong { delay_s: f64, max_s: f64 },
}

impl core::fmt::Display for DelayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            DelayError::Invalid { delay_s, dt_s } => {
                write!(f, "invalid actuation delay {delay_s} s at step {dt_s} s (need delay ≥ 0, step > 0)")
            }
            DelayError::TooLong { delay_s, max_s } => {
                write!(f, "actuation delay {delay_s} s exceeds the delay line's {max_s} s")
            }
        }
    }
}

impl std::error::Error for DelayError {}

/// A PWM delay line of capacity `N` steps.
#[derive(Debug, Clone, Copy)]
pub struct DelayLine<const N: usize> {
    buf: [Vec2; N],
    /// Index of the newest command.
    head: usize,
    whole: usize,
    frac: f64,
}

impl<const N: usize> DelayLine<N> {
    /// A line delaying by `delay_s` at step `dt_s`, holding zero PWM (motors off) until the
    /// first command has travelled through it.
    pub fn new(delay_s: f64, dt_s: f64) -> Result<Self, DelayError> {
        let (whole, frac) = Self::split(delay_s, dt_s)?;
        Ok(Self { buf: [Vec2::zeros(); N], head: 0, whole, frac })
    }

    /// The delay `delay_s` at step `dt_s` as whole steps and a fraction, if the line holds it.
    fn split(delay_s: f64, dt_s: f64) -> Result<(usize, f64), DelayError> {
        if !(delay_s.is_finite() && dt_s.is_finite() && delay_s >= 0.0 && dt_s > 0.0) {
            return Err(DelayError::Invalid { delay_s, dt_s });
        }
        let steps = delay_s / dt_s;
        // Rounding noise such as 0.003/0.001 = 2.9999999999999996 must still give 3 whole steps.
        let rounded = steps.round();
        let steps = if (steps - rounded).abs() < 1e-9 { rounded } else { steps };
        let whole = steps.floor();
        // u[k − n − 1] must still be in the buffer next to u[k].
        if whole + 2.0 > N as f64 {
            return Err(DelayError::TooLong { delay_s, max_s: (N as f64 - 2.0) * dt_s });
        }
        Ok((whole as usize, steps - whole))
    }

    /// Changes the delay to `delay_s` at step `dt_s`, keeping the history: from the next
    /// [`applied`](Self::applied) on, the PWM of the new delay ago acts (a link whose measured
    /// lag changed). On an error the line keeps its delay.
    pub fn set_delay(&mut self, delay_s: f64, dt_s: f64) -> Result<(), DelayError> {
        (self.whole, self.frac) = Self::split(delay_s, dt_s)?;
        Ok(())
    }

    /// The delay in steps, `n + f`.
    pub fn delay_steps(&self) -> f64 {
        self.whole as f64 + self.frac
    }

    /// Records the PWM computed at this step and returns the PWM that acts during it.
    pub fn push(&mut self, pwm: Vec2) -> Vec2 {
        self.head = (self.head + 1) % N;
        self.buf[self.head] = pwm;
        self.applied()
    }

    /// The PWM acting during the current step (after the last [`push`](Self::push)).
    pub fn applied(&self) -> Vec2 {
        let a = self.buf[(self.head + N - self.whole) % N];
        if self.frac == 0.0 {
            return a;
        }
        let b = self.buf[(self.head + N - self.whole - 1) % N];
        (1.0 - self.frac) * a + self.frac * b
    }

    /// Fills the history with `pwm`, as if it had been commanded for ever.
    pub fn fill(&mut self, pwm: Vec2) {
        self.buf = [pwm; N];
    }
}
