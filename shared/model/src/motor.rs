//! Motor model (paper eqs. 2–4), PD controller (eq. 5) and the drivers' current limit.
//!
//! `τ = Kt·I`, `I = (0.95·V·PWM − V_emf)/R`, `V_emf = Kt·θ̇`; `PWM = Kp·(θd − θ) − Kd·θ̇`,
//! clamped to [−1, 1].

use crate::{LegParams, Vec2};

/// The 5 % voltage deduction built into the motor drivers (paper eq. 3).
pub const DRIVE_EFFICIENCY: f64 = 0.95;

/// Armature current, eqs. 3–4: `I = (0.95·V·PWM − Kt·θ̇)/R`, A.
#[inline]
pub fn motor_current(p: &LegParams, pwm: Vec2, voltage: f64, dtheta: Vec2) -> Vec2 {
    (DRIVE_EFFICIENCY * voltage * pwm - p.kt * dtheta) / p.r
}

/// Electromagnetic torque, eq. 2: `τ = Kt·I`, N·m.
#[inline]
pub fn motor_torque(p: &LegParams, pwm: Vec2, voltage: f64, dtheta: Vec2) -> Vec2 {
    p.kt * motor_current(p, pwm, voltage, dtheta)
}

/// PD gains in PWM per rad and PWM per rad/s (the authors' robot used Kp 0.9, Kd 0.01).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    pub kp: f64,
    pub kd: f64,
}

/// PD controller, eq. 5, per motor: `PWM = Kp·(θd − θ) − Kd·θ̇`, clamped to [−1, 1]. No
/// reference velocity, as in the paper.
pub fn pd(gains: PdGains, theta_d: Vec2, theta: Vec2, dtheta: Vec2) -> Vec2 {
    let raw = gains.kp * (theta_d - theta) - gains.kd * dtheta;
    raw.map(|x| clamp_pwm(x, 1.0))
}

/// Clamps a PWM value to `[−limit, limit]`; a NaN becomes 0 so that no undefined command ever
/// reaches a motor.
pub fn clamp_pwm(pwm: f64, limit: f64) -> f64 {
    if pwm.is_nan() {
        0.0
    } else {
        pwm.clamp(-limit, limit)
    }
}

/// The drivers' current limit as a PWM bound: `min(1, I_max·R/V)` (the robot's SDK caps
/// |PWM| this way). A non-positive voltage gives 0: nothing can be driven.
pub fn pwm_limit(i_max: f64, r: f64, voltage: f64) -> f64 {
    if voltage > 0.0 {
        (i_max * r / voltage).min(1.0)
    } else {
        0.0
    }
}
