//! The leg model of docs/model.md: one Minitaur five-bar leg, driven by two coaxial direct-drive
//! motors at the hip.
//!
//! Every equation of docs/model.md stands in exactly one place here:
//!
//! | docs/model.md / paper                              | where                                  |
//! |----------------------------------------------------|----------------------------------------|
//! | link direction `u(a)`, knees, toe, `r`, `φ`, `ψ`   | [`kinematics::LegKinematics`]          |
//! | inverse kinematics                                 | [`kinematics::inverse_kinematics`]     |
//! | Jacobian `J = ∂P/∂θ`                               | [`kinematics::LegKinematics::jacobian`] |
//! | `M(θ)` (Hessian of T in θ̇), eq. 1                  | [`dynamics::mass_matrix`]              |
//! | `C(θ, θ̇)` from the Christoffel symbols              | [`dynamics::coriolis_matrix`]          |
//! | `C·θ̇` from the links' velocity accelerations       | [`dynamics::coriolis_vector`]          |
//! | `G = ∂V/∂θ`                                        | [`dynamics::gravity`]                  |
//! | joint viscous friction, dissipation function `D`   | [`dynamics::joint_damping`]            |
//! | motor friction (viscous, Coulomb, stiction)        | [`friction`]                           |
//! | forward dynamics `θ̈ = M⁻¹(τ + JᵀF − Cθ̇ − N)`       | [`dynamics::forward_dynamics`]         |
//! | reduced dynamics, eq. 8                            | [`dynamics::forward_dynamics_reduced`] |
//! | energy `T + V`                                     | [`dynamics::energy`]                   |
//! | motor model, eqs. 2–4                              | [`motor::motor_torque`]                |
//! | PD controller, eq. 5                               | [`motor::pd`]                          |
//! | driver current limit `I_max·R/V`                   | [`motor::pwm_limit`]                   |
//! | actuation delay `d`                                | [`delay::DelayLine`]                   |
//! | leg ↔ level frame rotation `R(α)`                 | [`frames`]                             |
//! | fixed-step integration                             | [`integrate`]                          |
//! | residuals, eqs. 6–7                                | [`residual`]                           |
//!
//! All per-step functions work on `nalgebra` fixed-size 2-vectors and 2×2 matrices in `f64` and
//! allocate nothing. The model is written in closed form (derivatives by hand, checked against
//! finite differences and an independent Lagrangian in the tests).

// The equations index motors, links and coordinates by number, as docs/model.md writes them.
#![allow(clippy::needless_range_loop)]

pub mod delay;
pub mod dynamics;
pub mod frames;
pub mod friction;
pub mod integrate;
pub mod kinematics;
pub mod motor;
pub mod params;
pub mod residual;

pub use delay::{DelayError, DelayLine};
pub use dynamics::{energy, forward_dynamics, forward_dynamics_reduced, Accel, Energy};
pub use frames::{leg_to_level, level_to_leg, pitch_rotation};
pub use integrate::{step, step_from, step_in, Actuation, Drive, Integrator, ModelKind};
pub use kinematics::{inverse_kinematics, IkError, LegKinematics};
pub use params::LegParams;

/// A 2-vector: `(θ0, θ1)`, a toe point `(x, z)`, a force, a PWM pair.
pub type Vec2 = nalgebra::Vector2<f64>;
/// A 2×2 matrix: `M`, `C`, `J`.
pub type Mat2 = nalgebra::Matrix2<f64>;

/// State of one leg in model angles (docs/model.md §Frames and angles).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegState {
    /// Motor angles `θ = (θ0, θ1)`, rad, from the downward vertical, positive toward +x.
    pub theta: Vec2,
    /// Motor rates `θ̇`, rad/s.
    pub dtheta: Vec2,
}

impl LegState {
    pub fn new(theta: Vec2, dtheta: Vec2) -> Self {
        Self { theta, dtheta }
    }
}

/// Gravity in the leg frame for body pitch `α` (nose-up positive): `g_b = (−g·sin α, −g·cos α)`.
pub fn gravity_in_leg_frame(g: f64, pitch: f64) -> Vec2 {
    Vec2::new(-g * pitch.sin(), -g * pitch.cos())
}
