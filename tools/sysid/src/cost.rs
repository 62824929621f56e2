//! The cost of paper II.B: "the total error per millisecond (per update) from all the
//! samples", the legs simulated with the model from the recorded PWM and supply voltage.
//!
//! **What is simulated.** The paper does not say how far each simulation runs. A single free
//! simulation of the whole recording from its first state is badly conditioned: the replayed
//! PWM is open loop (the PD that kept the real leg on its path is not in the loop), so a
//! small parameter error grows without bound, the cost saturates and becomes multimodal, and
//! one early mistake spoils every later sample. A one-step prediction is the other extreme:
//! over 1 ms the parameters move the position by a few µrad, below the 14-bit encoder's
//! 0.38 mrad quantum, so the cost is quantisation noise, and it barely sees the delay. Here
//! each prediction window starts at a *measured* state (θ, θ̇) and runs the full model
//! (paper eq. 1, motor model eqs. 2–4, the model's `DelayLine` for the fractional delay,
//! RK4) for `horizon_ms` (default 20 ms: many times the delay and the quantum, short against
//! the open-loop divergence) on the recorded input; the cost is the mean over every predicted
//! update of `(|θ̂0 − θ0| + |θ̂1 − θ1|)/2` (eq. 6's position residual), in rad. Windows are
//! spread evenly over every gap-free segment and all four legs.
//!
//! The physics is the model crate's (`proprio_model::step`, `DelayLine`): nothing is
//! reimplemented here.

use crate::data::Dataset;
use crate::params::Values;
use crate::SysidError;
use proprio_model::{step, DelayLine, Drive, Integrator, LegParams, LegState, ModelKind};

/// Longest delay the cost can represent, ms.
pub const MAX_DELAY_MS: f64 = 40.0;
/// Delay-line capacity, ticks.
const LINE: usize = 48;
/// The sample period, s.
pub const DT: f64 = 1e-3;

/// Where one prediction starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    pub segment: usize,
    pub leg: usize,
    pub start: usize,
}

/// The cost over a dataset.
#[derive(Debug, Clone)]
pub struct Cost<'a> {
    data: &'a Dataset,
    base: LegParams,
    windows: Vec<Window>,
    horizon: usize,
    substeps: u32,
    threads: usize,
    history: usize,
}

/// How the cost is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostOptions {
    pub horizon: usize,
    pub max_windows: usize,
    /// Samples skipped at the start of each segment.
    pub skip: usize,
    pub substeps: u32,
    pub threads: usize,
    /// Largest delay any candidate may have, ms (the upper bound).
    pub max_delay_ms: f64,
}

impl<'a> Cost<'a> {
    /// Prediction windows over `data` for legs with parameters `base` (the fitted ones are
    /// replaced per evaluation).
    pub fn new(data: &'a Dataset, base: LegParams, o: &CostOptions) -> Result<Self, SysidError> {
        if !(o.max_delay_ms >= 0.0 && o.max_delay_ms <= MAX_DELAY_MS) {
            return Err(SysidError::Settings(format!(
                "delay bound {} ms outside 0 to {MAX_DELAY_MS} ms",
                o.max_delay_ms
            )));
        }
        let history = (o.max_delay_ms / 1e3 / DT).floor() as usize + 2;
        let h = o.horizon.max(1);
        let mut all = Vec::new();
        for (si, seg) in data.segments.iter().enumerate() {
            let known = &seg.legs[0].pwm_in;
            // Prefix count of ticks without input.
            let mut unknown = vec![0usize; known.len() + 1];
            for (j, u) in known.iter().enumerate() {
                unknown[j + 1] = unknown[j] + usize::from(u.is_none());
            }
            let first = o.skip.max(history);
            for k in first..seg.len().saturating_sub(h) {
                if unknown[k + h] - unknown[k - history] == 0 {
                    all.push((si, k));
                }
            }
        }
        if all.is_empty() {
            return Err(SysidError::NoData(format!(
                "no gap-free stretch of {} ms with known PWM after skipping {} samples per segment",
                h + history,
                o.skip
            )));
        }
        // Every leg at each chosen start, the starts spread evenly.
        let stride = (4 * all.len()).div_ceil(o.max_windows.max(4)).max(1);
        let windows: Vec<Window> = all
            .iter()
            .step_by(stride)
            .flat_map(|&(segment, start)| (0..4).map(move |leg| Window { segment, leg, start }))
            .collect();
        let threads = if o.threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get()).min(8)
        } else {
            o.threads
        };
        Ok(Self { data, base, windows, horizon: h, substeps: o.substeps.max(1), threads, history })
    }

    pub fn windows(&self) -> &[Window] {
        &self.windows
    }

    /// Predicted updates per evaluation.
    pub fn updates(&self) -> usize {
        self.windows.len() * self.horizon
    }

    /// Mean position error per update, rad, at `v`. Parameters the model cannot use (a
    /// non-positive inertia, a delay outside the line) give `f64::INFINITY`.
    pub fn eval(&self, v: &Values) -> f64 {
        let p = v.leg_params(&self.base);
        let positive = [p.i1, p.i2, p.jr, p.kt, p.r].iter().all(|x| x.is_finite() && *x > 0.0);
        let line = match DelayLine::<LINE>::new(v.delay_ms * 1e-3, DT) {
            Ok(l) if positive && v.delay_ms * 1e-3 / DT + 2.0 <= self.history as f64 => l,
            _ => return f64::INFINITY,
        };
        let chunk = self.windows.len().div_ceil(self.threads.max(1));
        let total: f64 = if self.threads <= 1 {
            self.sum(&p, &line, &self.windows)
        } else {
            std::thread::scope(|s| {
                let handles: Vec<_> = self
                    .windows
                    .chunks(chunk)
                    .map(|w| s.spawn(move || self.sum(&p, &line, w)))
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap_or(f64::INFINITY)).sum()
            })
        };
        let cost = total / self.updates() as f64;
        if cost.is_finite() {
            cost
        } else {
            f64::INFINITY
        }
    }

    fn sum(&self, p: &LegParams, line: &DelayLine<LINE>, windows: &[Window]) -> f64 {
        windows.iter().map(|w| self.window(p, *line, w)).sum()
    }

    /// Summed error of one window.
    fn window(&self, p: &LegParams, mut line: DelayLine<LINE>, w: &Window) -> f64 {
        let seg = &self.data.segments[w.segment];
        let leg = &seg.legs[w.leg];
        let k = w.start;
        // Validated at construction: every input of the window and its history is known.
        let u = |j: usize| leg.pwm_in[j].unwrap_or_default();
        for j in k - self.history..k {
            line.push(u(j));
        }
        let dt = DT / f64::from(self.substeps);
        let mut s = LegState::new(leg.theta[k], leg.dtheta[k]);
        let mut err = 0.0;
        for j in k..k + self.horizon {
            let drive = Drive::pwm(line.push(u(j)), seg.voltage[j]).with_pitch(seg.pitch[j]);
            for _ in 0..self.substeps {
                s = step(p, ModelKind::Full, Integrator::Rk4, &s, &drive, dt);
            }
            err += 0.5 * (s.theta - leg.theta[j + 1]).abs().sum();
        }
        err
    }
}
