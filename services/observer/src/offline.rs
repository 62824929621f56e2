//! The offline reference (paper II.C): the scheduled trot simulated for one leg in free air,
//! 1 ms steps, with the full dynamics (eq. 1), the PD law (eq. 5) on the gait's targets, the
//! motor model (eqs. 2–4) at a given supply voltage, the drivers' PWM limit and the actuation
//! delay, run period after period until it repeats. Its last period, kept as one sample per ms
//! by phase, is the expected state `θ̂, θ̂̇` that the measurements are compared with (eqs. 6–7).
//!
//! The four legs differ only by their phase offset, so one table serves them all: it is indexed
//! by the leg's phase, not by time.
//!
//! [`OfflineBuild`] runs the same simulation a bounded number of steps at a time, so that the
//! observer can rebuild a reference (voltage drift) in the background of its 1 kHz loop
//! without missing a cycle and without allocating: the build writes into a table handed to
//! it, and the finished table is swapped in.

use crate::config::Offline as OfflineConfig;
use crate::SAMPLE_PERIOD_S;
use proprio_gait::{Trot, TrotKind};
use proprio_model::motor::{clamp_pwm, pd, pwm_limit};
use proprio_model::residual::{residual, Residual};
use proprio_model::{
    step, DelayError, DelayLine, Drive, IkError, Integrator, LegParams, LegState, ModelKind, Vec2,
};

/// Longest actuation delay the observer's delay lines hold, in samples (robot.toml allows up to
/// 50 ms).
pub const MAX_DELAY_STEPS: usize = 64;

/// How the reference is simulated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfflineSettings {
    pub model: ModelKind,
    pub integrator: Integrator,
    /// Periodic when successive periods differ by less than this in θ, rad...
    pub pos_tol: f64,
    /// ...and this in θ̇, rad/s.
    pub vel_tol: f64,
    /// Give up after this many periods.
    pub max_periods: usize,
    /// The drivers' current limit, A: |PWM| is capped at `I_max·R/V` as the gateway does.
    pub i_max: f64,
}

impl OfflineSettings {
    pub fn from_config(c: &OfflineConfig, i_max: f64) -> Self {
        Self {
            model: c.model.into(),
            integrator: c.integrator.into(),
            pos_tol: c.periodic_pos_tol_rad,
            vel_tol: c.periodic_vel_tol_rad_s,
            max_periods: c.max_periods as usize,
            i_max,
        }
    }
}

/// Why a reference could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OfflineError {
    #[error("the trot's period {period_s} s is not a whole number of {dt_s} s samples")]
    Period { period_s: f64, dt_s: f64 },
    #[error("supply voltage {voltage} V is not a positive finite number")]
    Voltage { voltage: f64 },
    #[error("actuation delay: {0}")]
    Delay(#[from] DelayError),
    #[error("trot target unreachable: {0}")]
    Ik(#[from] IkError),
    #[error(
        "the offline simulation is not periodic after {periods} periods (last change \
         {pos_change:.3e} rad, {vel_change:.3e} rad/s)"
    )]
    NotPeriodic { periods: usize, pos_change: f64, vel_change: f64 },
    #[error("the offline simulation diverged (non-finite state) in period {period}")]
    Diverged { period: usize },
    #[error("table capacity {capacity} is smaller than the period's {needed} samples")]
    Capacity { capacity: usize, needed: usize },
}

/// One sample of the reference: the expected state and the PWM the PD law commanded from it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    pub state: LegState,
    pub pwm: Vec2,
}

/// The expected free-air state of a leg through one period of a trot, by phase.
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineReference {
    trot: Trot,
    voltage: f64,
    delay_s: f64,
    table: Vec<Sample>,
    periods: usize,
}

impl OfflineReference {
    /// Simulates `trot` at `voltage` (V) with actuation delay `delay_s` until periodic.
    /// Allocates the table (one sample per ms of the period).
    pub fn new(
        params: &LegParams,
        trot: &Trot,
        voltage: f64,
        delay_s: f64,
        settings: &OfflineSettings,
    ) -> Result<Self, OfflineError> {
        let n = samples_per_period(trot)?;
        Self::with_capacity(params, trot, voltage, delay_s, settings, n)
    }

    /// As [`new`](Self::new), with room for `capacity` samples so that the table can later
    /// take a rebuild of another trot without growing.
    pub fn with_capacity(
        params: &LegParams,
        trot: &Trot,
        voltage: f64,
        delay_s: f64,
        settings: &OfflineSettings,
        capacity: usize,
    ) -> Result<Self, OfflineError> {
        let table = Vec::with_capacity(capacity.max(samples_per_period(trot)?));
        let mut build = OfflineBuild::start(params, trot, voltage, delay_s, settings, table)?;
        while !build.advance(usize::MAX)? {}
        Ok(build.finish())
    }

    /// The trot this is the reference of.
    pub fn trot(&self) -> &Trot {
        &self.trot
    }

    /// Supply voltage it was simulated at, V.
    pub fn voltage(&self) -> f64 {
        self.voltage
    }

    /// The delay from a command's state to its action it was simulated with, s.
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// Samples per period.
    pub fn len(&self) -> usize {
        self.table.len()
    }

    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    /// Periods simulated until periodic.
    pub fn periods(&self) -> usize {
        self.periods
    }

    /// The samples, from phase 0 in steps of 1/len.
    pub fn samples(&self) -> &[Sample] {
        &self.table
    }

    /// The expected sample at `phase` in `[0, 1)` (wrapped otherwise), linear between samples.
    pub fn expected_sample(&self, phase: f64) -> Sample {
        let n = self.table.len();
        let x = proprio_gait::wrap_phase(phase) * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let f = x - i as f64;
        let (a, b) = (self.table[i], self.table[(i + 1) % n]);
        Sample {
            state: LegState::new(
                a.state.theta + f * (b.state.theta - a.state.theta),
                a.state.dtheta + f * (b.state.dtheta - a.state.dtheta),
            ),
            pwm: a.pwm + f * (b.pwm - a.pwm),
        }
    }

    /// The expected state `θ̂, θ̂̇` at `phase`.
    pub fn expected(&self, phase: f64) -> LegState {
        self.expected_sample(phase).state
    }

    /// Residuals of a measurement at `phase`, eqs. 6–7.
    pub fn residual(&self, phase: f64, measured: &LegState) -> Residual {
        residual(&self.expected(phase), measured)
    }

    /// True if this reference does not describe `trot` at `voltage` with `delay_s`: another
    /// trot (path, period or gains), a supply farther than `tolerance_v` from the one simulated,
    /// or another delay (the link's measured lag changed).
    pub fn needs_recompute(
        &self,
        trot: &Trot,
        voltage: f64,
        delay_s: f64,
        tolerance_v: f64,
    ) -> bool {
        *trot != self.trot
            || (voltage.is_finite() && (voltage - self.voltage).abs() > tolerance_v)
            || (delay_s - self.delay_s).abs() > 1e-9
    }

    pub fn kind(&self) -> TrotKind {
        self.trot.kind()
    }

    /// Exchanges the tables (and everything else) with a finished build's: no allocation.
    pub(crate) fn replace_with(&mut self, other: &mut OfflineReference) {
        std::mem::swap(self, other);
    }

    /// Hands the table over for reuse.
    pub(crate) fn take_table(&mut self) -> Vec<Sample> {
        std::mem::take(&mut self.table)
    }
}

fn samples_per_period(trot: &Trot) -> Result<usize, OfflineError> {
    trot.steps_per_period(SAMPLE_PERIOD_S)
        .ok_or(OfflineError::Period { period_s: trot.period_s(), dt_s: SAMPLE_PERIOD_S })
}

/// An offline simulation in progress.
#[derive(Debug, Clone)]
pub struct OfflineBuild {
    params: LegParams,
    trot: Trot,
    voltage: f64,
    delay_s: f64,
    settings: OfflineSettings,
    limit: f64,
    delay: DelayLine<MAX_DELAY_STEPS>,
    state: LegState,
    table: Vec<Sample>,
    /// Index of the next sample within the period, and the period being simulated.
    k: usize,
    period: usize,
    /// Largest change from the previous period seen so far in this one.
    change: (f64, f64),
    done: bool,
}

impl OfflineBuild {
    /// Prepares a simulation of `trot` at `voltage` into `table` (cleared; it must have the
    /// capacity for one period or this allocates), from rest at the first target. The PD law
    /// pulls the leg onto the periodic motion within about 100 ms, so it is periodic to 1e-6 rad
    /// after three periods (starting from a previous reference's state does no better).
    pub fn start(
        params: &LegParams,
        trot: &Trot,
        voltage: f64,
        delay_s: f64,
        settings: &OfflineSettings,
        mut table: Vec<Sample>,
    ) -> Result<Self, OfflineError> {
        let n = samples_per_period(trot)?;
        if !(voltage.is_finite() && voltage > 0.0) {
            return Err(OfflineError::Voltage { voltage });
        }
        let delay = DelayLine::new(delay_s, SAMPLE_PERIOD_S)?;
        let state = LegState::new(trot.theta_at_phase(params, 0.0)?, Vec2::zeros());
        table.clear();
        table.resize(n, Sample::default());
        Ok(Self {
            params: *params,
            trot: *trot,
            voltage,
            delay_s,
            settings: *settings,
            limit: pwm_limit(settings.i_max, params.r, voltage),
            delay,
            state,
            table,
            k: 0,
            period: 0,
            change: (0.0, 0.0),
            done: false,
        })
    }

    /// The trot being simulated.
    pub fn trot(&self) -> &Trot {
        &self.trot
    }

    pub fn voltage(&self) -> f64 {
        self.voltage
    }

    /// Runs at most `max_steps` model steps; true once periodic.
    pub fn advance(&mut self, max_steps: usize) -> Result<bool, OfflineError> {
        let n = self.table.len();
        let gains = self.trot.gains();
        for _ in 0..max_steps {
            if self.done {
                break;
            }
            let s = self.state;
            let theta_d = self.trot.theta_at_phase(&self.params, self.k as f64 / n as f64)?;
            let cmd = pd(gains, theta_d, s.theta, s.dtheta).map(|u| clamp_pwm(u, self.limit));
            let applied = self.delay.push(cmd);

            let old = self.table[self.k];
            let dpos = (s.theta - old.state.theta).abs().max();
            let dvel = (s.dtheta - old.state.dtheta).abs().max();
            self.change = (self.change.0.max(dpos), self.change.1.max(dvel));
            self.table[self.k] = Sample { state: s, pwm: cmd };

            let drive = Drive::pwm(applied, self.voltage);
            self.state = step(
                &self.params,
                self.settings.model,
                self.settings.integrator,
                &s,
                &drive,
                SAMPLE_PERIOD_S,
            );
            if !(self.state.theta.iter().chain(self.state.dtheta.iter()).all(|x| x.is_finite())) {
                return Err(OfflineError::Diverged { period: self.period });
            }

            self.k += 1;
            if self.k == n {
                self.end_period()?;
            }
        }
        Ok(self.done)
    }

    fn end_period(&mut self) -> Result<(), OfflineError> {
        // Period 0 is compared with an empty table: it cannot tell periodicity.
        let (pos, vel) = self.change;
        if self.period >= 1 && pos < self.settings.pos_tol && vel < self.settings.vel_tol {
            self.done = true;
            return Ok(());
        }
        self.period += 1;
        if self.period >= self.settings.max_periods {
            return Err(OfflineError::NotPeriodic {
                periods: self.period,
                pos_change: pos,
                vel_change: vel,
            });
        }
        self.k = 0;
        self.change = (0.0, 0.0);
        Ok(())
    }

    /// True once periodic.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Gives up the build, handing its table back for reuse.
    pub fn into_table(self) -> Vec<Sample> {
        self.table
    }

    /// The finished reference (call once [`advance`](Self::advance) returned true).
    pub fn finish(self) -> OfflineReference {
        OfflineReference {
            trot: self.trot,
            voltage: self.voltage,
            delay_s: self.delay_s,
            table: self.table,
            periods: self.period + 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{IntegratorChoice, ModelChoice};
    use proprio_gait::GaitConfig;

    fn trot() -> (LegParams, Trot) {
        let gait: GaitConfig = proprio_config::parse(
            std::path::Path::new("gait.toml"),
            include_str!("../../../config/gait.toml"),
        )
        .unwrap();
        let p = LegParams::TABLE_I;
        (p, Trot::ground(&gait, &p).unwrap())
    }

    fn settings() -> OfflineSettings {
        OfflineSettings::from_config(
            &OfflineConfig {
                model: ModelChoice::Full,
                integrator: IntegratorChoice::Rk4,
                voltage_tolerance_v: 0.25,
                periodic_pos_tol_rad: 1e-6,
                periodic_vel_tol_rad_s: 1e-4,
                max_periods: 40,
                rebuild_steps_per_cycle: 40,
                settle_ms: 200.0,
            },
            60.0,
        )
    }

    #[test]
    fn periodic_table_indexed_by_phase() {
        let (p, trot) = trot();
        let r = OfflineReference::new(&p, &trot, 16.0, 0.003, &settings()).unwrap();
        assert_eq!(r.len(), 800);
        assert!(r.periods() >= 2 && r.periods() < 40, "{}", r.periods());
        let k = 123;
        assert_eq!(r.expected(k as f64 / 800.0), r.samples()[k].state);
        let mid = r.expected((k as f64 + 0.5) / 800.0);
        let (a, b) = (r.samples()[k].state, r.samples()[k + 1].state);
        assert!((mid.theta - 0.5 * (a.theta + b.theta)).norm() < 1e-12);
        // Wraps from the last sample to the first.
        let wrap = r.expected(799.5 / 800.0);
        let (a, b) = (r.samples()[799].state, r.samples()[0].state);
        assert!((wrap.theta - 0.5 * (a.theta + b.theta)).norm() < 1e-12);
        // The leg follows its target but not exactly: at the apex, after the quick lift, the
        // PD (Kp 0.9) lags by a fraction of a radian.
        let lag = (r.samples()[400].state.theta - trot.theta_at_phase(&p, 0.5).unwrap()).norm();
        assert!(lag > 1e-3 && lag < 0.6, "{lag}");
    }

    #[test]
    fn recompute_when_the_gait_the_supply_or_the_delay_changes() {
        let (p, trot) = trot();
        let r = OfflineReference::new(&p, &trot, 16.0, 0.003, &settings()).unwrap();
        assert_eq!(r.delay_s(), 0.003);
        assert!(!r.needs_recompute(&trot, 16.2, 0.003, 0.25));
        assert!(r.needs_recompute(&trot, 15.7, 0.003, 0.25));
        assert!(r.needs_recompute(&trot.with_period(0.6).unwrap(), 16.0, 0.003, 0.25));
        assert!(r.needs_recompute(&trot, 16.0, 0.004, 0.25));
        // A reading that is not a number keeps the reference.
        assert!(!r.needs_recompute(&trot, f64::NAN, 0.003, 0.25));
    }

    #[test]
    fn stepwise_build_equals_one_go_and_sees_the_supply() {
        let (p, trot) = trot();
        let s = settings();
        let at16 = OfflineReference::new(&p, &trot, 16.0, 0.003, &s).unwrap();
        let at15 = OfflineReference::new(&p, &trot, 15.0, 0.003, &s).unwrap();
        let mut build = OfflineBuild::start(&p, &trot, 15.0, 0.003, &s, Vec::new()).unwrap();
        let mut calls = 0;
        while !build.advance(40).unwrap() {
            calls += 1;
        }
        let stepwise = build.finish();
        assert_eq!(stepwise, at15);
        assert_eq!(calls + 1, at15.periods() * 800 / 40);
        // A volt less is visible in the reference.
        let d = at16
            .samples()
            .iter()
            .zip(at15.samples())
            .map(|(a, b)| (a.state.theta - b.state.theta).abs().max());
        assert!(d.fold(0.0, f64::max) > 1e-3);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let (p, trot) = trot();
        let s = settings();
        let odd = trot.with_period(0.8005).unwrap();
        assert!(matches!(
            OfflineReference::new(&p, &odd, 16.0, 0.003, &s),
            Err(OfflineError::Period { .. })
        ));
        assert!(matches!(
            OfflineReference::new(&p, &trot, 0.0, 0.003, &s),
            Err(OfflineError::Voltage { .. })
        ));
        assert!(matches!(
            OfflineReference::new(&p, &trot, 16.0, 0.5, &s),
            Err(OfflineError::Delay(_))
        ));
        let strict = OfflineSettings { pos_tol: 1e-30, vel_tol: 1e-30, max_periods: 3, ..s };
        assert!(matches!(
            OfflineReference::new(&p, &trot, 16.0, 0.003, &strict),
            Err(OfflineError::NotPeriodic { periods: 3, .. })
        ));
    }
}
