//! `config/observer.toml`: horizons, models, tolerances, gains and detection thresholds.
//!
//! Read with [`proprio_config::load`]; unknown keys are refused and every value is
//! range-checked. The stair rule's window and threshold are gait facts and live in
//! `config/gait.toml` `[stair_detection]`.

use crate::online::MAX_HORIZON;
use proprio_config::{Check, Validate};
use proprio_model::{Integrator, ModelKind};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverConfig {
    pub online: Online,
    pub offline: Offline,
    pub momentum: Momentum,
    pub obstacle: Obstacle,
    pub touchdown: Touchdown,
    pub debounce: Debounce,
}

/// Leg model, as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelChoice {
    Full,
    Reduced,
}

impl From<ModelChoice> for ModelKind {
    fn from(m: ModelChoice) -> Self {
        match m {
            ModelChoice::Full => ModelKind::Full,
            ModelChoice::Reduced => ModelKind::Reduced,
        }
    }
}

/// Integration scheme, as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorChoice {
    Rk4,
    SemiImplicitEuler,
}

impl From<IntegratorChoice> for Integrator {
    fn from(i: IntegratorChoice) -> Self {
        match i {
            IntegratorChoice::Rk4 => Integrator::Rk4,
            IntegratorChoice::SemiImplicitEuler => Integrator::SemiImplicitEuler,
        }
    }
}

/// What the PWM handed to [`crate::Observer::step`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PwmSource {
    /// The command computed from this state sample; the observer clamps it to the drivers'
    /// limit and delays it by robot.toml's actuation delay, as the board does.
    Commanded,
    /// The PWM acting on the motors during this sample (e.g. from a simulator's truth).
    Applied,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Online {
    /// Prediction horizon H, ms (whole, 1..=32).
    pub horizon_ms: f64,
    /// Compute every n samples, ms (whole).
    pub update_every_ms: f64,
    pub model: ModelChoice,
    pub integrator: IntegratorChoice,
    pub pwm: PwmSource,
    /// Board ticks from the state a command was computed from to the board applying it (0 to
    /// 8): added to robot.toml's actuation delay in the delay lines and the offline
    /// reference. The gateway measures it (`LinkHealth::command_lag`): 2 when it answers each
    /// state at once with the newest command, 1 when it waits for the state's own.
    pub link_lag_ticks: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Offline {
    pub model: ModelChoice,
    pub integrator: IntegratorChoice,
    /// Rebuild the reference when the supply differs from its voltage by more than this, V.
    pub voltage_tolerance_v: f64,
    /// Periodicity: successive periods within this in θ (rad)...
    pub periodic_pos_tol_rad: f64,
    /// ...and this in θ̇ (rad/s).
    pub periodic_vel_tol_rad_s: f64,
    /// Error if not periodic after this many periods.
    pub max_periods: u32,
    /// Model steps of a background rebuild per observer step.
    pub rebuild_steps_per_cycle: u32,
    /// Offline residuals are withheld for this long after a trot starts (gait time), while the
    /// legs settle from wherever they were onto the periodic motion, ms.
    pub settle_ms: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Momentum {
    /// Observer gain K_O, 1/s.
    pub gain_per_s: f64,
    /// Below this |det J| (m²) the toe force is held rather than computed.
    pub min_jacobian_det_m2: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    pub vel_threshold_rad_s: f64,
    pub cross_leg_pos_margin_rad: f64,
    pub cross_leg_vel_margin_rad_s: f64,
    /// Both swinging legs' velocity residuals over the threshold together, each toe pushed
    /// back by at least this (and more than up or down): an obstacle across both, N.
    pub common_force_n: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Touchdown {
    pub pos_threshold_rad: f64,
    pub vel_threshold_rad_s: f64,
    /// The touchdown window opens this long before the expected touchdown, ms.
    pub lead_ms: f64,
    /// ...and closes this long after it, ms.
    pub late_ms: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Debounce {
    /// Minimum time between two events of the same kind on the same leg, ms.
    pub min_interval_ms: f64,
}

impl Online {
    /// Horizon in samples.
    pub fn horizon_steps(&self) -> usize {
        self.horizon_ms as usize
    }

    /// Update period in samples.
    pub fn every_steps(&self) -> usize {
        self.update_every_ms as usize
    }
}

fn whole(c: &mut Check, key: &str, value: f64, lo: f64, hi: f64) {
    c.within(key, value, lo, hi);
    if value.is_finite() && value.fract() != 0.0 {
        c.fail(key, value, format!("a whole number of ms, {lo} to {hi}"));
    }
}

impl Validate for ObserverConfig {
    fn validate(&self, c: &mut Check) {
        whole(c, "online.horizon_ms", self.online.horizon_ms, 1.0, MAX_HORIZON as f64);
        whole(c, "online.update_every_ms", self.online.update_every_ms, 1.0, 1000.0);
        c.within("online.link_lag_ticks", f64::from(self.online.link_lag_ticks), 0.0, 8.0);
        let o = &self.offline;
        c.within("offline.voltage_tolerance_v", o.voltage_tolerance_v, 0.001, 10.0);
        c.within("offline.periodic_pos_tol_rad", o.periodic_pos_tol_rad, 1e-12, 0.1);
        c.within("offline.periodic_vel_tol_rad_s", o.periodic_vel_tol_rad_s, 1e-10, 10.0);
        c.within("offline.max_periods", o.max_periods as f64, 2.0, 10_000.0);
        c.within(
            "offline.rebuild_steps_per_cycle",
            o.rebuild_steps_per_cycle as f64,
            1.0,
            100_000.0,
        );
        c.within("offline.settle_ms", o.settle_ms, 0.0, 60_000.0);
        c.within("momentum.gain_per_s", self.momentum.gain_per_s, 0.1, 900.0);
        c.within("momentum.min_jacobian_det_m2", self.momentum.min_jacobian_det_m2, 0.0, 0.01);
        let b = &self.obstacle;
        c.within("obstacle.vel_threshold_rad_s", b.vel_threshold_rad_s, 0.0, 1000.0);
        c.within("obstacle.cross_leg_pos_margin_rad", b.cross_leg_pos_margin_rad, 0.0, 10.0);
        c.within("obstacle.cross_leg_vel_margin_rad_s", b.cross_leg_vel_margin_rad_s, 0.0, 1000.0);
        c.within("obstacle.common_force_n", b.common_force_n, 0.0, 1000.0);
        let t = &self.touchdown;
        c.within("touchdown.pos_threshold_rad", t.pos_threshold_rad, 1e-6, 10.0);
        c.within("touchdown.vel_threshold_rad_s", t.vel_threshold_rad_s, 1e-6, 1000.0);
        c.within("touchdown.lead_ms", t.lead_ms, 0.0, 1000.0);
        c.within("touchdown.late_ms", t.late_ms, 0.0, 5000.0);
        c.within("debounce.min_interval_ms", self.debounce.min_interval_ms, 0.0, 10_000.0);
    }
}
