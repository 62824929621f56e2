//! The observer: per state sample, the leg observers of all four legs and the detection rules
//! (paper II.C–D, III.A–B; docs/model.md §Residuals, docs/design.md §Processes). A pure library:
//! [`Observer::step`] takes a state sample, the PWM command and the behavior's status and
//! returns the residuals; no I/O, no clock, no allocation after [`Observer::new`].
//!
//! - [`offline`] — the offline reference of the scheduled trot (II.C) and its background
//!   rebuild.
//! - [`online`] — the memoryless online observer, full or reduced model, horizon H (II.D).
//! - [`momentum`] — generalized-momentum estimate of the external joint torque and toe force.
//! - [`detect`] — stair, obstacle and touchdown rules with debounce.
//! - [`link_lag`] — the link's lag from a command's state to the board applying it, measured
//!   from the gateway's link health.
//! - [`config`] — `config/observer.toml`.
//! - [`ring`] — the fixed-size history rings.
//! - [`pairing`] — which command and behavior status go with each state, and the zero PWM of
//!   a board whose motors are off: the observer's inputs, decided alike by the observer
//!   process and the in-process runtime (`tools/lockstep`).
//! - [`app`] — the imperative shell run by `proprio-observer` and `proprio observer`: the
//!   bus read into the [`Pairing`], tracing, the report.
//! - [`report`] — the exit report ([`ObserverReport`]), written here and read by the
//!   supervisor.
//!
//! # Which PWM the observer uses
//! The motors are driven through the gateway, which clamps each command to the drivers' limit
//! `min(1, I_max·R/V)` (robot.toml `motor.I_max`) and the board applies it after the actuation
//! delay (robot.toml `actuation.delay_ms`), counted from the tick the board takes it in: one
//! tick after its state when the gateway answered that state with it, more when it answered
//! with an older command (the link's lag, [`link_lag`]). The observer is handed the command the
//! behavior published for this state sample (model frame, `online.pwm = "commanded"`) and
//! repeats both steps itself: it clamps the command at the measured voltage and runs it
//! through its own delay line, so that the PWM acting during sample k is the one commanded at
//! k − d, d the actuation delay plus the link's lag: observer.toml's `online.link_lag_ticks`
//! until the lag is measured, then the measured one ([`Observer::set_link_lag`]). With
//! `online.pwm = "applied"` the PWM given is taken as already acting (a simulator's truth). The
//! gateway's own `safety.max_pwm` cap is not known here; at its default of 1 it changes nothing.
//!
//! # Sample timing
//! Samples are 1 ms apart ([`SAMPLE_PERIOD_S`], the board's rate). A gap or repeat in
//! `State::seq` clears the online history and restarts the momentum observer, which are
//! valid again after H samples.

pub mod app;
pub mod config;
pub mod detect;
pub mod link_lag;
pub mod momentum;
pub mod offline;
pub mod online;
pub mod pairing;
pub mod report;
pub mod ring;

pub use config::{ObserverConfig, PwmSource};
pub use detect::{DetectSettings, Detector};
pub use link_lag::LinkLagEstimate;
pub use momentum::MomentumObserver;
pub use offline::{OfflineBuild, OfflineError, OfflineReference, OfflineSettings, Sample};
pub use online::{Applied, OnlineObserver, MAX_HORIZON};
pub use pairing::{Inputs, Pairing};
pub use report::ObserverReport;

use detect::DetectInputs;
use offline::MAX_DELAY_STEPS;
use proprio_bus::{leg_pair, set_leg_pair, BehaviorStatus, GaitId, LinkHealth, Residuals, State};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, GaitError, Gaits, TrotKind};
use proprio_model::motor::{clamp_pwm, pwm_limit};
use proprio_model::residual::Residual;
use proprio_model::{leg_to_level, DelayError, DelayLine, LegParams, LegState, Vec2};

/// Time between state samples, s.
pub const SAMPLE_PERIOD_S: f64 = 1e-3;

/// Why an observer could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObserverError {
    #[error("gait: {0}")]
    Gait(#[from] GaitError),
    #[error("offline reference: {0}")]
    Offline(#[from] OfflineError),
    #[error("actuation delay: {0}")]
    Delay(#[from] DelayError),
}

/// The observer of the four legs.
#[derive(Debug)]
pub struct Observer {
    params: LegParams,
    pwm_source: PwmSource,
    i_max: f64,
    voltage: f64,
    /// robot.toml's actuation delay, s, and the link's lag in use, ticks.
    actuation_delay_s: f64,
    link_lag_ticks: u32,
    link_lag: LinkLagEstimate,
    delays: [DelayLine<MAX_DELAY_STEPS>; 4],
    online: OnlineObserver,
    momentum: MomentumObserver,
    offline: OfflineSet,
    detector: Detector,
    last_seq: Option<u64>,
    out: Residuals,
}

impl Observer {
    /// Builds the observer and the offline references of both trots at the nominal supply
    /// voltage (this simulates them to periodicity: tens of ms of computation).
    pub fn new(
        robot: &RobotConfig,
        config: &ObserverConfig,
        gait: &GaitConfig,
    ) -> Result<Self, ObserverError> {
        let params = robot.leg_params();
        let gaits = Gaits::new(gait, &params)?;
        // The command computed from a state acts the link's lag plus the actuation delay later.
        let delay_s = robot.delay_s() + f64::from(config.online.link_lag_ticks) * SAMPLE_PERIOD_S;
        let delay = DelayLine::new(delay_s, SAMPLE_PERIOD_S)?;
        let on = &config.online;
        let online = OnlineObserver::new(
            params,
            on.model.into(),
            on.integrator.into(),
            on.horizon_steps(),
            on.every_steps(),
        );
        let momentum = MomentumObserver::new(
            params,
            config.momentum.gain_per_s,
            config.momentum.min_jacobian_det_m2,
        );
        let settings = OfflineSettings::from_config(&config.offline, robot.motor.i_max);
        let voltage = robot.supply.nominal_voltage;
        let offline = OfflineSet::new(&params, gaits, delay_s, settings, &config.offline, voltage)?;
        let t = &config.touchdown;
        let detector = Detector::new(DetectSettings {
            stair: gaits.stair,
            obstacle_vel: config.obstacle.vel_threshold_rad_s,
            cross_leg_pos: config.obstacle.cross_leg_pos_margin_rad,
            cross_leg_vel: config.obstacle.cross_leg_vel_margin_rad_s,
            common_force: config.obstacle.common_force_n,
            touchdown_pos: t.pos_threshold_rad,
            touchdown_vel: t.vel_threshold_rad_s,
            touchdown_lead: t.lead_ms * 1e-3,
            touchdown_late: t.late_ms * 1e-3,
            min_interval: config.debounce.min_interval_ms * 1e-3,
        });
        Ok(Self {
            params,
            pwm_source: on.pwm,
            i_max: robot.motor.i_max,
            voltage,
            actuation_delay_s: robot.delay_s(),
            link_lag_ticks: config.online.link_lag_ticks,
            link_lag: LinkLagEstimate::new(),
            delays: [delay; 4],
            online,
            momentum,
            offline,
            detector,
            last_seq: None,
            out: Residuals::default(),
        })
    }

    /// One sample: `state` measured now, `pwm` the command computed from it (or the PWM acting
    /// now, see the crate docs), `status` the behavior's latest status. Allocates nothing: an
    /// offline rebuild, if one is due, advances a bounded number of steps in the buffers
    /// reserved by [`new`](Self::new).
    pub fn step(&mut self, state: &State, pwm: &[f64; 8], status: &BehaviorStatus) -> &Residuals {
        if self.last_seq.is_some_and(|last| state.seq != last.wrapping_add(1)) {
            self.online.reset();
            self.momentum.reset();
        }
        self.last_seq = Some(state.seq);

        // A voltage reading that cannot be right is replaced by the last one that could.
        if state.supply_v.is_finite() && state.supply_v > 0.0 {
            self.voltage = state.supply_v;
        }
        let voltage = self.voltage;
        let pitch =
            if state.imu_orientation[1].is_finite() { state.imu_orientation[1] } else { 0.0 };
        let measured: [LegState; 4] = std::array::from_fn(|l| {
            LegState::new(Vec2::from(state.leg(l).theta), Vec2::from(state.leg(l).dtheta))
        });
        let limit = pwm_limit(self.i_max, self.params.r, voltage);
        let applied: [Vec2; 4] = std::array::from_fn(|l| {
            let cmd = Vec2::from(leg_pair(pwm, l));
            match self.pwm_source {
                PwmSource::Commanded => self.delays[l].push(cmd.map(|u| clamp_pwm(u, limit))),
                PwmSource::Applied => cmd.map(|u| clamp_pwm(u, 1.0)),
            }
        });

        self.online.step(&measured, &Applied { pwm: applied, voltage, pitch });
        self.momentum.step(&measured, &applied, voltage, pitch);
        let offline = self.offline.step(&self.params, status, &measured, voltage);

        let online = self.online.is_valid().then(|| *self.online.residuals());
        self.detector.step(&DetectInputs {
            t_s: state.board_time_us as f64 * 1e-6,
            seq: state.seq,
            status,
            offline: offline.as_ref(),
            online: online.as_ref(),
            // The momentum observer's toe forces, turned into the level frame.
            toe_force: self.momentum.toe_force().map(|f| leg_to_level(f, pitch)),
        });
        let (detection, total) = self.detector.publish();

        let o = &mut self.out;
        o.seq = state.seq;
        o.time_ns = state.received_ns;
        let off = offline.unwrap_or_default();
        let on = online.unwrap_or_default();
        let prediction = self.online.prediction();
        let force = self.momentum.toe_force();
        for l in 0..4 {
            o.offline_r_pos[l] = off[l].pos;
            o.offline_r_vel[l] = off[l].vel;
            o.online_r_pos[l] = on[l].pos;
            o.online_r_vel[l] = on[l].vel;
            set_leg_pair(&mut o.prediction_theta, l, prediction[l].theta.into());
            set_leg_pair(&mut o.prediction_dtheta, l, prediction[l].dtheta.into());
            set_leg_pair(&mut o.toe_force, l, force[l].into());
        }
        o.detection = detection;
        o.detections_total = total;
        o.offline_valid = u8::from(offline.is_some());
        o.online_valid = u8::from(online.is_some());
        &self.out
    }

    /// Takes the link's lag as `ticks` from a command's state to the board applying it (a
    /// measured lag, [`LinkLagEstimate`]): the delay lines keep their history and act with the
    /// new delay from the next sample, the offline references are rebuilt with it in the
    /// background (the old ones serve until then). Returns whether the lag changed; a delay the
    /// lines cannot hold is an error and the lag stays.
    pub fn set_link_lag(&mut self, ticks: u32) -> Result<bool, ObserverError> {
        if ticks == self.link_lag_ticks {
            return Ok(false);
        }
        let delay_s = self.actuation_delay_s + f64::from(ticks) * SAMPLE_PERIOD_S;
        // Checked on a copy first so that an error leaves every line as it was.
        let mut delays = self.delays;
        for d in &mut delays {
            d.set_delay(delay_s, SAMPLE_PERIOD_S)?;
        }
        self.delays = delays;
        self.offline.set_delay(delay_s);
        self.link_lag_ticks = ticks;
        Ok(true)
    }

    /// One link-health reading of the gateway (the process's `link` topic, the lockstep
    /// harness's gateway core): when the lag most of its answers had is a new one
    /// ([`LinkLagEstimate`]), the observer takes it ([`set_link_lag`](Self::set_link_lag)).
    /// Returns the lag taken, if one was.
    pub fn link_health(&mut self, health: &LinkHealth) -> Result<Option<u32>, ObserverError> {
        match self.link_lag.update(health) {
            Some(ticks) => Ok(self.set_link_lag(ticks)?.then_some(ticks)),
            None => Ok(None),
        }
    }

    /// The link's lag in use, ticks: observer.toml's until [`set_link_lag`](Self::set_link_lag).
    pub fn link_lag_ticks(&self) -> u32 {
        self.link_lag_ticks
    }

    /// The residuals of the last sample.
    pub fn residuals(&self) -> &Residuals {
        &self.out
    }

    /// The offline reference of a trot as currently used.
    pub fn offline_reference(&self, kind: TrotKind) -> &OfflineReference {
        &self.offline.refs[kind_index(kind)]
    }

    /// True while an offline rebuild is running in the background.
    pub fn rebuilding(&self) -> bool {
        self.offline.build.is_some()
    }

    /// Offline references rebuilt since start.
    pub fn rebuilds(&self) -> u64 {
        self.offline.rebuilds
    }

    /// Why the last rebuild failed, if it did (the previous reference stays in use).
    pub fn last_rebuild_error(&self) -> Option<&OfflineError> {
        self.offline.failed.as_ref().map(|(_, _, e)| e)
    }

    pub fn online(&self) -> &OnlineObserver {
        &self.online
    }

    pub fn momentum(&self) -> &MomentumObserver {
        &self.momentum
    }

    /// Detections lost because more than the queue's worth fired at once.
    pub fn dropped_detections(&self) -> u64 {
        self.detector.dropped()
    }
}

fn kind_index(kind: TrotKind) -> usize {
    match kind {
        TrotKind::Ground => 0,
        TrotKind::Tread => 1,
    }
}

/// The references of both trots and the background rebuild.
#[derive(Debug)]
struct OfflineSet {
    gaits: Gaits,
    delay_s: f64,
    settings: OfflineSettings,
    voltage_tolerance: f64,
    budget: usize,
    settle_s: f64,
    refs: [OfflineReference; 2],
    build: Option<OfflineBuild>,
    /// The table the next build writes into (capacity for the longer trot).
    spare: Vec<Sample>,
    /// The trot and voltage of the last failed rebuild and why: not retried at that voltage.
    failed: Option<(TrotKind, f64, OfflineError)>,
    rebuilds: u64,
}

impl OfflineSet {
    fn new(
        params: &LegParams,
        gaits: Gaits,
        delay_s: f64,
        settings: OfflineSettings,
        config: &config::Offline,
        voltage: f64,
    ) -> Result<Self, OfflineError> {
        let samples = |k: TrotKind| gaits.trot(k).steps_per_period(SAMPLE_PERIOD_S).unwrap_or(0);
        let capacity = samples(TrotKind::Ground).max(samples(TrotKind::Tread));
        let build = |k: TrotKind| {
            OfflineReference::with_capacity(
                params,
                gaits.trot(k),
                voltage,
                delay_s,
                &settings,
                capacity,
            )
        };
        let refs = [build(TrotKind::Ground)?, build(TrotKind::Tread)?];
        Ok(Self {
            gaits,
            delay_s,
            settings,
            voltage_tolerance: config.voltage_tolerance_v,
            budget: config.rebuild_steps_per_cycle as usize,
            settle_s: config.settle_ms * 1e-3,
            refs,
            build: None,
            spare: Vec::with_capacity(capacity),
            failed: None,
            rebuilds: 0,
        })
    }

    /// Starts or advances a rebuild as needed and returns the offline residuals, if the status
    /// says a trot is running, settled, with the gains its reference was built for.
    ///
    /// The reference is the leg following the trot's own triangle. The behavior may move that
    /// triangle — turn it by the body's pitch (the tread trot stays level with the treads) or
    /// shift it to hold the body's pitch — and publishes the targets it used
    /// (`BehaviorStatus::target_theta`); the difference to the triangle's own targets at that
    /// phase is taken off the measured angles before the comparison. For a constant offset
    /// this is exact to first order (the PD tracks the moved targets the same way), and for
    /// the unmoved ground trot it is zero.
    fn step(
        &mut self,
        params: &LegParams,
        status: &BehaviorStatus,
        measured: &[LegState; 4],
        voltage: f64,
    ) -> Option<[Residual; 4]> {
        let kind = match status.gait() {
            Some(GaitId::GroundTrot) => Some(TrotKind::Ground),
            Some(GaitId::TreadTrot) => Some(TrotKind::Tread),
            _ => None,
        };
        if let Some(kind) = kind {
            self.start_if_needed(params, kind, voltage);
        }
        self.advance();

        let reference = &self.refs[kind_index(kind?)];
        if status.gait_time_s < self.settle_s {
            return None;
        }
        let gains = reference.trot().gains();
        let same = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(1.0);
        if !(same(status.kp, gains.kp) && same(status.kd, gains.kd)) {
            return None;
        }
        let trot = *reference.trot();
        Some(std::array::from_fn(|l| {
            let m = &measured[l];
            let published = Vec2::from(leg_pair(&status.target_theta, l));
            let offset = match trot.theta_at_phase(params, status.phase[l]) {
                Ok(own) if published.iter().all(|x| x.is_finite()) => published - own,
                _ => Vec2::zeros(),
            };
            reference.residual(status.phase[l], &LegState::new(m.theta - offset, m.dtheta))
        }))
    }

    fn start_if_needed(&mut self, params: &LegParams, kind: TrotKind, voltage: f64) {
        let reference = &self.refs[kind_index(kind)];
        let trot = self.gaits.trot(kind);
        if self.build.is_some()
            || !reference.needs_recompute(trot, voltage, self.delay_s, self.voltage_tolerance)
        {
            return;
        }
        if let Some((k, v, _)) = &self.failed {
            if *k == kind && (voltage - v).abs() <= self.voltage_tolerance {
                return;
            }
        }
        let table = std::mem::take(&mut self.spare);
        match OfflineBuild::start(params, trot, voltage, self.delay_s, &self.settings, table) {
            Ok(build) => self.build = Some(build),
            // Cannot happen: the period, delay and targets passed at construction and the
            // voltage is always a positive reading. Were it to, the table would be lost and
            // the next build would allocate a new one.
            Err(e) => self.failed = Some((kind, voltage, e)),
        }
    }

    /// The references are to be simulated with `delay_s` from now on: a build with another
    /// delay is given up (its table kept for the next), and each trot's reference is rebuilt
    /// when that trot next runs.
    fn set_delay(&mut self, delay_s: f64) {
        self.delay_s = delay_s;
        self.failed = None;
        if let Some(build) = self.build.take() {
            self.spare = build.into_table();
        }
    }

    fn advance(&mut self) {
        let Some(build) = self.build.as_mut() else { return };
        match build.advance(self.budget) {
            Ok(false) => {}
            Ok(true) => {
                let Some(build) = self.build.take() else { return };
                let kind = build.trot().kind();
                let mut fresh = build.finish();
                self.refs[kind_index(kind)].replace_with(&mut fresh);
                self.spare = fresh.take_table();
                self.rebuilds += 1;
                self.failed = None;
            }
            Err(e) => {
                let Some(build) = self.build.take() else { return };
                self.failed = Some((build.trot().kind(), build.voltage(), e));
                self.spare = build.into_table();
            }
        }
    }
}
