//! Generalized-momentum observer of the external joint torque and the toe force (beyond the
//! paper, which did not estimate forces; after De Luca's momentum observer).
//!
//! With `p = M(θ)·θ̇` and eq. 1 plus an external torque, `ṗ = τ + Cᵀθ̇ − N + τ_ext` (using
//! `Ṁ = C + Cᵀ`). The residual
//! `r = K_O·(p − p(0) − ∫(τ + Cᵀθ̇ − N + r) dt)` obeys `ṙ = K_O·(τ_ext − r)`: a first-order
//! estimate of `τ_ext` with time constant `1/K_O`, needing no acceleration. The toe force is
//! `F = J⁻ᵀ·r` (from `τ = JᵀF`).
//!
//! - `τ`: motor torque (eqs. 2–4) from the PWM that acted (after the delay), the measured
//!   supply voltage and the measured rates.
//! - `N`: gravity `G` (at the measured body pitch), motor viscous friction `b_m·θ̇`, joint
//!   viscous friction at the knees and the toe `B_j·θ̇`, and motor Coulomb friction
//!   `τ_k·sign(θ̇)` for motors moving faster than the stick threshold. Static friction is left
//!   out: what holds a resting motor is not known from the state, so while a motor sticks up
//!   to `τ_s` (0.056 N·m) of its holding torque appears in `r`.
//! - The integral is taken by the trapezoid rule over each 1 ms sample with the PWM held, the
//!   `r` term by the left end point.
//! - Near a singular `J` (leg straight or folded, `|det J|` below a configured bound) the last
//!   force is held.

use crate::SAMPLE_PERIOD_S;
use proprio_model::dynamics::{coriolis_matrix, gravity_from, joint_damping, mass_matrix};
use proprio_model::motor::motor_torque;
use proprio_model::{gravity_in_leg_frame, LegKinematics, LegParams, LegState, Vec2};

#[derive(Debug, Clone, Copy, Default)]
struct LegMomentum {
    /// `p(0) + ∫(…) dt`.
    integral: Vec2,
    /// Integrand `τ + Cᵀθ̇ − N` at the last sample, with the PWM that acted after it.
    integrand: Vec2,
    /// That PWM.
    pwm: Vec2,
    /// External joint torque estimate, N·m.
    r: Vec2,
    /// Toe force estimate, N.
    force: Vec2,
    started: bool,
}

/// The momentum observer of the four legs.
#[derive(Debug, Clone)]
pub struct MomentumObserver {
    params: LegParams,
    gain: f64,
    min_det: f64,
    /// Supply voltage during the last interval, V.
    voltage: f64,
    legs: [LegMomentum; 4],
}

impl MomentumObserver {
    /// Gain `K_O` in 1/s; `min_det` the smallest `|det J|` (m²) at which `J⁻ᵀ` is trusted.
    pub fn new(params: LegParams, gain: f64, min_det: f64) -> Self {
        Self { params, gain, min_det, voltage: 0.0, legs: [LegMomentum::default(); 4] }
    }

    /// Starts over at the next sample (after a gap): `r` restarts from zero, the last toe force
    /// is kept until a new one is computed.
    pub fn reset(&mut self) {
        for leg in &mut self.legs {
            *leg = LegMomentum { force: leg.force, ..LegMomentum::default() };
        }
    }

    /// Takes the sample measured now and the PWM that acts from now to the next sample, at the
    /// supply `voltage` (V) and body `pitch` (rad) measured now.
    pub fn step(&mut self, measured: &[LegState; 4], pwm: &[Vec2; 4], voltage: f64, pitch: f64) {
        let p = self.params;
        let dt = SAMPLE_PERIOD_S;
        let last_voltage = self.voltage;
        // The pitch's gravity in the leg frame once for the four legs (`gravity(p, k, pitch)`
        // is `gravity_from` of it, bit for bit).
        let gb = gravity_in_leg_frame(p.g, pitch);
        for (leg, (s, &u)) in self.legs.iter_mut().zip(measured.iter().zip(pwm)) {
            let k = LegKinematics::new(&p, s.theta);
            let momentum = mass_matrix(&p, &k) * s.dtheta;
            let model = coriolis_matrix(&p, &k, s.dtheta).transpose() * s.dtheta
                - gravity_from(&p, &k, gb)
                - joint_damping(&p, &k) * s.dtheta
                - p.b_m * s.dtheta
                - s.dtheta.map(|w| {
                    if w.abs() >= p.stick_velocity {
                        p.tau_k * w.signum()
                    } else {
                        0.0
                    }
                });
            if leg.started {
                // The last interval's PWM acted up to now, at the voltage then.
                let end = motor_torque(&p, leg.pwm, last_voltage, s.dtheta) + model;
                leg.integral += dt * (0.5 * (leg.integrand + end) + leg.r);
                leg.r = self.gain * (momentum - leg.integral);
            } else {
                leg.integral = momentum;
                leg.r = Vec2::zeros();
                leg.started = true;
            }
            leg.integrand = motor_torque(&p, u, voltage, s.dtheta) + model;
            leg.pwm = u;

            // τ = Jᵀ·F, so F = J⁻ᵀ·r where J is invertible enough to trust.
            let jt = k.jacobian().transpose();
            if jt.determinant().abs() >= self.min_det {
                if let Some(inv) = jt.try_inverse() {
                    leg.force = inv * leg.r;
                }
            }
        }
        self.voltage = voltage;
    }

    /// Estimated external joint torques `τ_ext` per leg, N·m.
    pub fn joint_torque(&self) -> [Vec2; 4] {
        self.legs.map(|l| l.r)
    }

    /// Estimated external toe forces `(Fx, Fz)` per leg in the leg frame, N.
    pub fn toe_force(&self) -> [Vec2; 4] {
        self.legs.map(|l| l.force)
    }
}
