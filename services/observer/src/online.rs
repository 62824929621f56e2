//! The online observer (paper II.D): memoryless prediction of each leg's state.
//!
//! Each update it takes the state measured H samples ago and the PWM that really acted on the
//! motors since (after the actuation delay, see [`crate::Observer`]), integrates the leg model
//! (full, eq. 1, or reduced, eq. 8) over those H steps of 1 ms, and compares the prediction
//! with the measurement now (eqs. 6–7). Nothing carries over from one prediction to the next
//! but the measurements, so errors cannot accumulate through a sequence of bounds. The paper
//! ran H = 5 ms at 200 Hz on two legs; this runs all four legs and may update every sample.
//!
//! History lives in fixed rings of capacity [`MAX_HORIZON`]: nothing allocates.

use crate::ring::Ring;
use crate::SAMPLE_PERIOD_S;
use proprio_model::residual::{residual, Residual};
use proprio_model::{
    gravity_in_leg_frame, step_in, Drive, Integrator, LegKinematics, LegParams, LegState,
    ModelKind, Vec2,
};

/// Longest prediction horizon, samples.
pub const MAX_HORIZON: usize = 32;

/// What acted on the legs during one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Applied {
    /// PWM acting on each leg's motors (model frame).
    pub pwm: [Vec2; 4],
    /// Supply voltage, V.
    pub voltage: f64,
    /// Body pitch, rad.
    pub pitch: f64,
}

/// The online observer of the four legs.
#[derive(Debug, Clone)]
pub struct OnlineObserver {
    params: LegParams,
    model: ModelKind,
    integrator: Integrator,
    horizon: usize,
    every: usize,
    /// Measured states, newest first on `back(0)`.
    states: Ring<[LegState; 4], MAX_HORIZON>,
    /// What acted, with its gravity in the leg frame ([`gravity_in_leg_frame`] of its pitch):
    /// each sample's drive is integrated in `horizon` predictions of four legs, and its pitch's
    /// sine and cosine are taken once, here, not in every one of them.
    applied: Ring<(Applied, Vec2), MAX_HORIZON>,
    /// Samples since the history was last cleared.
    samples: u64,
    prediction: [LegState; 4],
    residual: [Residual; 4],
    valid: bool,
}

impl OnlineObserver {
    /// An observer predicting `horizon` samples ahead, updating every `every` samples. Both
    /// are clamped to `1..=MAX_HORIZON` and `1..`.
    pub fn new(
        params: LegParams,
        model: ModelKind,
        integrator: Integrator,
        horizon: usize,
        every: usize,
    ) -> Self {
        Self {
            params,
            model,
            integrator,
            horizon: horizon.clamp(1, MAX_HORIZON),
            every: every.max(1),
            states: Ring::new([LegState::default(); 4]),
            applied: Ring::new((Applied::default(), Vec2::zeros())),
            samples: 0,
            prediction: [LegState::default(); 4],
            residual: [Residual::default(); 4],
            valid: false,
        }
    }

    pub fn horizon(&self) -> usize {
        self.horizon
    }

    pub fn model(&self) -> ModelKind {
        self.model
    }

    /// Forgets the history (after a gap in the samples): valid again `horizon` samples later.
    pub fn reset(&mut self) {
        self.states.clear();
        self.applied.clear();
        self.samples = 0;
        self.valid = false;
    }

    /// Takes the sample measured now and what acts on the legs from now to the next sample.
    /// Returns true if the prediction and residuals were updated.
    pub fn step(&mut self, measured: &[LegState; 4], now: &Applied) -> bool {
        let due =
            self.states.len() >= self.horizon && self.samples.is_multiple_of(self.every as u64);
        if due {
            self.predict(measured);
        }
        self.states.push(*measured);
        self.applied.push((*now, gravity_in_leg_frame(self.params.g, now.pitch)));
        self.samples += 1;
        due
    }

    fn predict(&mut self, measured: &[LegState; 4]) {
        let h = self.horizon;
        // Both rings hold at least h entries here; back(h − 1) is the sample h steps ago.
        let Some(start) = self.states.back(h - 1) else { return };
        for (leg, start) in start.into_iter().enumerate() {
            let mut s = start;
            for age in (0..h).rev() {
                let Some((a, gb)) = self.applied.back(age) else { return };
                let drive = Drive::pwm(a.pwm[leg], a.voltage).with_pitch(a.pitch);
                // `proprio_model::step` with the sample's gravity taken once, bit for bit.
                let p = &self.params;
                let k = LegKinematics::new(p, s.theta);
                s = step_in(p, self.model, self.integrator, &k, &s, &drive, gb, SAMPLE_PERIOD_S);
            }
            self.prediction[leg] = s;
            self.residual[leg] = residual(&s, &measured[leg]);
        }
        self.valid = true;
    }

    /// The latest prediction of each leg's state (for the sample it was last updated at).
    pub fn prediction(&self) -> &[LegState; 4] {
        &self.prediction
    }

    /// The latest online residuals.
    pub fn residuals(&self) -> &[Residual; 4] {
        &self.residual
    }

    /// True once a prediction has been made since the last reset.
    pub fn is_valid(&self) -> bool {
        self.valid
    }
}
