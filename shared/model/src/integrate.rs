//! Fixed-step integration of one leg driven by PWM, supply voltage and an external toe force:
//! semi-implicit (symplectic) Euler and classic RK4, for the full or the reduced model.
//!
//! The PWM, voltage, toe force and pitch are held over the step (zero-order hold, as the
//! board applies them). Stick–slip (see [`crate::friction`]) adds two rules at the step's end:
//! a motor held by static friction keeps a rate of exactly zero, and a motor whose rate
//! changes sign inside the step is stopped there when static friction could hold it —
//! otherwise kinetic friction would make it chatter around zero. Stopping is an inelastic
//! impulse on that motor alone (see `stop_motors`), so it only ever removes energy.

use crate::dynamics::{forward_dynamics_in, forward_dynamics_reduced_in, mass_matrix, Accel};
use crate::friction::has_dry_friction;
use crate::kinematics::LegKinematics;
use crate::motor::motor_torque;
use crate::{gravity_in_leg_frame, LegParams, LegState, Vec2};

/// Which leg model to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ModelKind {
    /// Paper eq. 1: Coriolis, gravity, motor and joint friction.
    #[default]
    Full,
    /// Paper eq. 8: `M·θ̈ + G = τ`.
    Reduced,
}

/// Fixed-step integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// `θ̇' = θ̇ + θ̈·dt`, `θ' = θ + θ̇'·dt`: one evaluation per step, energy-stable.
    SemiImplicitEuler,
    /// Classic fourth-order Runge–Kutta: four evaluations per step.
    #[default]
    Rk4,
}

/// How the motors are driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Actuation {
    /// Through the motor model (eqs. 2–4): PWM acting on the two motors (after the actuation
    /// delay), in [−1, 1], at the measured supply voltage (V). Zero PWM still brakes the
    /// motors through their back-EMF.
    Pwm { pwm: Vec2, voltage: f64 },
    /// Motor torques imposed directly, N·m; `Torque(0)` is an open circuit (drivers off).
    Torque(Vec2),
}

impl Actuation {
    /// The motors' electromagnetic torque at rate `dtheta`.
    #[inline]
    pub fn torque(&self, p: &LegParams, dtheta: Vec2) -> Vec2 {
        match *self {
            Actuation::Pwm { pwm, voltage } => motor_torque(p, pwm, voltage, dtheta),
            Actuation::Torque(tau) => tau,
        }
    }
}

/// What drives the leg during a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    pub actuation: Actuation,
    /// External force on the toe in the leg frame, N.
    pub toe_force: Vec2,
    /// Body pitch, rad (nose-up positive).
    pub pitch: f64,
}

impl Drive {
    /// PWM at a supply voltage, no toe force, level body.
    pub fn pwm(pwm: Vec2, voltage: f64) -> Self {
        Self { actuation: Actuation::Pwm { pwm, voltage }, toe_force: Vec2::zeros(), pitch: 0.0 }
    }

    /// Imposed motor torques, no toe force, level body.
    pub fn torque(tau: Vec2) -> Self {
        Self { actuation: Actuation::Torque(tau), toe_force: Vec2::zeros(), pitch: 0.0 }
    }

    pub fn with_toe_force(mut self, toe_force: Vec2) -> Self {
        self.toe_force = toe_force;
        self
    }

    pub fn with_pitch(mut self, pitch: f64) -> Self {
        self.pitch = pitch;
        self
    }
}

/// `θ̈` of the chosen model at state `s` under `drive`.
pub fn acceleration(p: &LegParams, model: ModelKind, s: &LegState, drive: &Drive) -> Accel {
    let k = LegKinematics::new(p, s.theta);
    acceleration_in(p, model, &k, s, drive, gravity_in_leg_frame(p.g, drive.pitch))
}

/// [`acceleration`] with the drive's gravity `gb` in the leg frame already computed: the pitch
/// is held over a step, so [`step`] takes its sine and cosine once, not at every evaluation.
/// The kinematics `k` are those at `s.theta`.
// Always inlined: the RK4 stages then keep the kinematics in registers instead of writing
// them out and reading them back, and the per-step constants are computed once per step.
#[inline(always)]
fn acceleration_in(
    p: &LegParams,
    model: ModelKind,
    k: &LegKinematics,
    s: &LegState,
    drive: &Drive,
    gb: Vec2,
) -> Accel {
    let tau = drive.actuation.torque(p, s.dtheta);
    match model {
        ModelKind::Full => forward_dynamics_in(p, k, s, tau, drive.toe_force, gb),
        ModelKind::Reduced => forward_dynamics_reduced_in(p, k, tau, drive.toe_force, gb),
    }
}

/// Advances the leg by one step `dt`.
pub fn step(
    p: &LegParams,
    model: ModelKind,
    integrator: Integrator,
    s: &LegState,
    drive: &Drive,
    dt: f64,
) -> LegState {
    step_from(p, model, integrator, &LegKinematics::new(p, s.theta), s, drive, dt)
}

/// [`step`] for a caller that already has the leg's kinematics at the start of the step (the
/// simulated world computes them for the contact search): the same result bit for bit,
/// without computing them again. `k` should be [`LegKinematics::new`] at `s.theta` for link
/// lengths of `p`; kinematics at another `θ` are not used (they are computed afresh).
pub fn step_from(
    p: &LegParams,
    model: ModelKind,
    integrator: Integrator,
    k: &LegKinematics,
    s: &LegState,
    drive: &Drive,
    dt: f64,
) -> LegState {
    step_in(p, model, integrator, k, s, drive, gravity_in_leg_frame(p.g, drive.pitch), dt)
}

/// [`step_from`] for a caller that also has the drive's gravity in the leg frame,
/// `gb = `[`gravity_in_leg_frame`]`(p.g, drive.pitch)`: the online observer integrates each
/// sample's drive in several predictions, and takes its pitch's sine and cosine once. The same
/// result bit for bit; `drive.pitch` is not used.
#[allow(clippy::too_many_arguments)]
pub fn step_in(
    p: &LegParams,
    model: ModelKind,
    integrator: Integrator,
    k: &LegKinematics,
    s: &LegState,
    drive: &Drive,
    gb: Vec2,
    dt: f64,
) -> LegState {
    let own;
    let k = if k.theta == s.theta {
        k
    } else {
        own = LegKinematics::new(p, s.theta);
        &own
    };
    let (s, first) = begin(p, model, k, s, drive, gb);
    let next = match integrator {
        Integrator::SemiImplicitEuler => {
            let dtheta = s.dtheta + first.ddtheta * dt;
            LegState::new(s.theta + dtheta * dt, dtheta)
        }
        Integrator::Rk4 => rk4(p, model, k, &s, drive, dt, gb, first.ddtheta),
    };
    end(p, model, &s, &first, next)
}

/// The start of a step: the first evaluation, at kinematics `k` (those at `s.theta`); a held
/// motor creeping below the stick threshold is held at exactly zero, and the evaluation
/// repeated. Returns the state the step starts from and its evaluation.
#[inline(always)]
fn begin(
    p: &LegParams,
    model: ModelKind,
    k: &LegKinematics,
    s: &LegState,
    drive: &Drive,
    gb: Vec2,
) -> (LegState, Accel) {
    let mut first = acceleration_in(p, model, k, s, drive, gb);
    let mut start = *s;
    let s = &mut start;
    if first.stuck.iter().zip(s.dtheta.iter()).any(|(&stuck, &rate)| stuck && rate != 0.0) {
        // That moves only the rates, so `k` still holds.
        stop_motors(p, Some(k), s, first.stuck);
        first = acceleration_in(p, model, k, s, drive, gb);
    }
    (start, first)
}

/// The end of a step from `s` (evaluated as `first`) to `next`: a motor whose rate crossed
/// zero is stopped where static friction could hold it.
#[inline(always)]
fn end(p: &LegParams, model: ModelKind, s: &LegState, first: &Accel, next: LegState) -> LegState {
    let mut next = next;
    if model == ModelKind::Full && has_dry_friction(p) {
        let stop = [0, 1].map(|i| {
            let crossed = s.dtheta[i] != 0.0 && next.dtheta[i].signum() != s.dtheta[i].signum();
            crossed && !first.stuck[i] && first.hold[i].abs() <= p.tau_s
        });
        stop_motors(p, None, &mut next, stop);
    }
    next
}

/// Stops the motors in `stop` by an impulse on their own coordinates only: the other motor's
/// generalized momentum `(M·θ̇)_j` is kept, so `θ̇_j += M_ji/M_jj·θ̇_i`. An inelastic stop like
/// this never adds energy (zeroing `θ̇_i` alone could, through the coupling `M_01`).
/// `k`, if given, are the kinematics at `s.theta` (the stop moves only the rates).
fn stop_motors(p: &LegParams, k: Option<&LegKinematics>, s: &mut LegState, stop: [bool; 2]) {
    match stop {
        [false, false] => {}
        [true, true] => s.dtheta = Vec2::zeros(),
        _ => {
            let i = if stop[0] { 0 } else { 1 };
            let j = 1 - i;
            if s.dtheta[i] != 0.0 {
                let m = match k {
                    Some(k) => mass_matrix(p, k),
                    None => mass_matrix(p, &LegKinematics::new(p, s.theta)),
                };
                s.dtheta[j] += m[(j, i)] / m[(j, j)] * s.dtheta[i];
                s.dtheta[i] = 0.0;
            }
        }
    }
}

/// RK4 from `s`, whose kinematics are `k` and acceleration `a1`.
#[allow(clippy::too_many_arguments)]
fn rk4(
    p: &LegParams,
    model: ModelKind,
    k: &LegKinematics,
    s: &LegState,
    drive: &Drive,
    dt: f64,
    gb: Vec2,
    a1: Vec2,
) -> LegState {
    let (q1, v1) = (s.dtheta, a1);
    let (q2, v2) = rk4_stage(p, model, drive, gb, k, s, a1, 0.5 * dt, q1, v1);
    let (q3, v3) = rk4_stage(p, model, drive, gb, k, s, a1, 0.5 * dt, q2, v2);
    let (q4, v4) = rk4_stage(p, model, drive, gb, k, s, a1, dt, q3, v3);
    rk4_sum(s, dt, &[q1, q2, q3, q4], &[v1, v2, v3, v4])
}

/// One RK4 stage from the step's start `s` (whose kinematics are `k0` and acceleration `a1`)
/// with the previous stage's rate `q` and acceleration `v`, `h` = dt/2 or dt: the state
/// `(θ + h·q, θ̇ + h·v)` and its acceleration. The stage's kinematics are `k0` turned through
/// the stage's small change of angle ([`LegKinematics::near`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rk4_stage(
    p: &LegParams,
    model: ModelKind,
    drive: &Drive,
    gb: Vec2,
    k0: &LegKinematics,
    s: &LegState,
    a1: Vec2,
    h: f64,
    q: Vec2,
    v: Vec2,
) -> (Vec2, Vec2) {
    let dth = s.dtheta + h * v;
    let th = s.theta + h * q;
    let same = |a: Vec2, b: Vec2| a.map(f64::to_bits) == b.map(f64::to_bits);
    // A stage at the step's start state, bit for bit (a leg held at rest by static friction:
    // zero rates and zero accelerations), is the first evaluation again; the model is a pure
    // function of the state, so its result is `a1` exactly.
    let a = if same(th, s.theta) && same(dth, s.dtheta) {
        a1
    } else {
        let k = LegKinematics::near(p, th, k0);
        acceleration_in(p, model, &k, &LegState::new(th, dth), drive, gb).ddtheta
    };
    (dth, a)
}

/// RK4's weighted sum of the four stages' rates `q` and accelerations `v`.
#[inline(always)]
fn rk4_sum(s: &LegState, dt: f64, q: &[Vec2; 4], v: &[Vec2; 4]) -> LegState {
    LegState::new(
        s.theta + dt / 6.0 * (q[0] + 2.0 * q[1] + 2.0 * q[2] + q[3]),
        s.dtheta + dt / 6.0 * (v[0] + 2.0 * v[1] + 2.0 * v[2] + v[3]),
    )
}
