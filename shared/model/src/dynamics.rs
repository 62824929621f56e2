//! Leg dynamics, paper eq. 1: `M(θ)·θ̈ + C(θ, θ̇)·θ̇ + N(θ, θ̇) = τ + Jᵀ·F`, and the reduced
//! model of eq. 8, `M(θ)·θ̈ + G(θ) = τ + Jᵀ·F`.
//!
//! From the Lagrangian of docs/model.md §Full dynamics: the upper links and rotors turn about the
//! hip (`I_u = I1 + m1·(l1/2)² + Jr` each); each lower link i has its centre `c_i = (K_i + P)/2`
//! and angle `β_i`. So `M = diag(I_u) + Σ_i m2·J_ciᵀ·J_ci + I2·∇β_i·∇β_iᵀ`, the Hessian of
//! `T = ½·θ̇ᵀ·M·θ̇`; `C_jl = Σ_k Γ_jlk·θ̇_k` with the Christoffel symbols
//! `Γ_jlk = ½(∂M_jl/∂θk + ∂M_jk/∂θl − ∂M_lk/∂θj)`; `G = ∂V/∂θ` with
//! `V = −Σ_i (m1·g_b·c_ui + m2·g_b·c_li)`.

use crate::friction;
use crate::kinematics::{cross, LegCurvature, LegKinematics};
use crate::{gravity_in_leg_frame, LegParams, LegState, Mat2, Vec2};

/// Mass matrix `M(θ)`: symmetric positive definite.
pub fn mass_matrix(p: &LegParams, k: &LegKinematics) -> Mat2 {
    mass_matrix_with(p, k, &lower_com_jacobians(p, k))
}

/// The two lower links' centre Jacobians `J_ci`, which the mass matrix, the Coriolis vector
/// and gravity all use: a forward-dynamics evaluation computes them once.
#[inline]
fn lower_com_jacobians(p: &LegParams, k: &LegKinematics) -> [Mat2; 2] {
    [k.lower_com_jacobian(p, 0), k.lower_com_jacobian(p, 1)]
}

#[inline]
fn mass_matrix_with(p: &LegParams, k: &LegKinematics, jc: &[Mat2; 2]) -> Mat2 {
    let iu = p.upper_inertia_about_hip();
    let mut m = Mat2::new(iu, 0.0, 0.0, iu);
    for (i, jc) in jc.iter().enumerate() {
        m += p.m2 * jc.transpose() * jc + p.i2 * k.dbeta[i] * k.dbeta[i].transpose();
    }
    m
}

/// `∂M/∂θk` for k = 0, 1.
pub fn mass_matrix_derivative(p: &LegParams, k: &LegKinematics) -> [Mat2; 2] {
    let curv = LegCurvature::new(p, k);
    let mut dm = [Mat2::zeros(); 2];
    for i in 0..2 {
        let jc = k.lower_com_jacobian(p, i);
        for (kk, dmk) in dm.iter_mut().enumerate() {
            // Column j of ∂J_ci/∂θk is ∂²c_i/∂θj∂θk.
            let djc = Mat2::from_columns(&[
                curv.lower_com_hessian(p, k, i, 0, kk),
                curv.lower_com_hessian(p, k, i, 1, kk),
            ]);
            let dg = curv.ddbeta[i].column(kk).into_owned();
            let g = k.dbeta[i];
            *dmk += p.m2 * (djc.transpose() * jc + jc.transpose() * djc)
                + p.i2 * (dg * g.transpose() + g * dg.transpose());
        }
    }
    dm
}

/// Coriolis matrix `C(θ, θ̇)` from the Christoffel symbols of `M`, so that `Ṁ − 2C` is
/// skew-symmetric.
pub fn coriolis_matrix(p: &LegParams, k: &LegKinematics, dtheta: Vec2) -> Mat2 {
    coriolis_from_derivative(&mass_matrix_derivative(p, k), dtheta)
}

/// The Coriolis and centrifugal torques `C(θ, θ̇)·θ̇` of the forward dynamics, without the
/// matrix: for `T = ½·Σ_i (m2·|ċ_i|² + I2·β̇_i²) + ½·I_u·|θ̇|²`, Lagrange's equations give
/// `C·θ̇ = Σ_i m2·J_ciᵀ·(θ̇ᵀ·∇²c_i·θ̇) + I2·∇β_i·(θ̇ᵀ·∇²β_i·θ̇)` (the upper links turn about
/// the hip and add none). The quadratic forms are the velocity parts of the accelerations:
/// with `φ̇ = (θ̇0 + θ̇1)/2`, `ψ̇ = (θ̇0 − θ̇1)/2`, the toe's is
/// `P̈_v = (r''·ψ̇² − r·φ̇²)·u(φ) + 2·r'·ψ̇·φ̇·w(φ)`, a knee's `K̈_v,i = −l1·θ̇_i²·u(θ_i)`, and
/// `θ̇ᵀ·∇²β_i·θ̇ = (D_i × D̈_v,i)/l2²` (the term `Ḋ_i × Ḋ_i` vanishes). The same vector as
/// [`coriolis_matrix`]`·θ̇` (to rounding, tested), for a third of the work: the matrix needs
/// all of `∂M/∂θ`.
pub fn coriolis_vector(p: &LegParams, k: &LegKinematics, dtheta: Vec2) -> Vec2 {
    coriolis_vector_with(p, k, &lower_com_jacobians(p, k), dtheta)
}

#[inline]
fn coriolis_vector_with(p: &LegParams, k: &LegKinematics, jc: &[Mat2; 2], dtheta: Vec2) -> Vec2 {
    let dphi = 0.5 * (dtheta[0] + dtheta[1]);
    let dpsi = 0.5 * (dtheta[0] - dtheta[1]);
    let toe_v =
        (k.ddr * dpsi * dpsi - k.r * dphi * dphi) * k.u_phi + 2.0 * k.dr * dpsi * dphi * k.w_phi;
    let inv_l2sq = 1.0 / (p.l2 * p.l2);
    let mut c = Vec2::zeros();
    for i in 0..2 {
        let knee_v = -p.l1 * dtheta[i] * dtheta[i] * k.u_theta[i];
        let com_v = 0.5 * (knee_v + toe_v);
        let beta_v = cross(k.lower[i], toe_v - knee_v) * inv_l2sq;
        c += p.m2 * jc[i].transpose() * com_v + p.i2 * beta_v * k.dbeta[i];
    }
    c
}

fn coriolis_from_derivative(dm: &[Mat2; 2], dtheta: Vec2) -> Mat2 {
    let mut c = Mat2::zeros();
    for j in 0..2 {
        for l in 0..2 {
            for kk in 0..2 {
                let gamma = 0.5 * (dm[kk][(j, l)] + dm[l][(j, kk)] - dm[j][(l, kk)]);
                c[(j, l)] += gamma * dtheta[kk];
            }
        }
    }
    c
}

/// Gravity torque `G = ∂V/∂θ` for body pitch `pitch` (the gravity part of N).
pub fn gravity(p: &LegParams, k: &LegKinematics, pitch: f64) -> Vec2 {
    gravity_from(p, k, gravity_in_leg_frame(p.g, pitch))
}

/// The same for gravity `gb` already in the leg frame ([`gravity_in_leg_frame`]): an
/// integrator holds the pitch over a step and takes its sine and cosine once.
pub fn gravity_from(p: &LegParams, k: &LegKinematics, gb: Vec2) -> Vec2 {
    gravity_with(p, k, &lower_com_jacobians(p, k), gb)
}

#[inline]
fn gravity_with(p: &LegParams, k: &LegKinematics, jc: &[Mat2; 2], gb: Vec2) -> Vec2 {
    let mut g = Vec2::zeros();
    for (i, jc) in jc.iter().enumerate() {
        // Upper link i moves only with θ_i: ∂c_ui/∂θ_i = (l1/2)·w(θ_i).
        g[i] -= p.m1 * 0.5 * p.l1 * k.w_theta[i].dot(&gb);
        g -= p.m2 * jc.transpose() * gb;
    }
    g
}

/// Joint viscous friction at the two knees and the toe, as the generalized force `∂D/∂θ̇` of
/// the dissipation function `D = ½·b_j·[Σ_i (β̇_i − θ̇_i)² + (β̇_0 − β̇_1)²]`. Returns the
/// damping matrix `B_j` with `∂D/∂θ̇ = B_j·θ̇`.
#[inline]
pub fn joint_damping(p: &LegParams, k: &LegKinematics) -> Mat2 {
    let knee0 = k.dbeta[0] - Vec2::new(1.0, 0.0);
    let knee1 = k.dbeta[1] - Vec2::new(0.0, 1.0);
    let toe = k.dbeta[0] - k.dbeta[1];
    p.b_j * (knee0 * knee0.transpose() + knee1 * knee1.transpose() + toe * toe.transpose())
}

/// Kinetic and gravitational potential energy of the leg (hip at height 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    pub potential: f64,
}

impl Energy {
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// `T = ½·θ̇ᵀ·M·θ̇` and `V = −Σ_i (m1·g_b·c_ui + m2·g_b·c_li)`.
pub fn energy(p: &LegParams, s: &LegState, pitch: f64) -> Energy {
    let k = LegKinematics::new(p, s.theta);
    let kinetic = 0.5 * s.dtheta.dot(&(mass_matrix(p, &k) * s.dtheta));
    let gb = gravity_in_leg_frame(p.g, pitch);
    let potential = -(0..2)
        .map(|i| p.m1 * gb.dot(&k.upper_com(p, i)) + p.m2 * gb.dot(&k.lower_com(i)))
        .sum::<f64>();
    Energy { kinetic, potential }
}

/// The result of a forward-dynamics evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accel {
    /// `θ̈`, rad/s².
    pub ddtheta: Vec2,
    /// Motors held by static friction in this evaluation (their `θ̈` is 0).
    pub stuck: [bool; 2],
    /// For each motor, the torque static friction would have to supply to keep it at rest given
    /// the other motor's motion; the integrators stop a motor whose rate crosses zero only where
    /// `|hold| ≤ τ_s`.
    pub hold: Vec2,
}

/// Full forward dynamics, paper eq. 1: `θ̈ = M⁻¹(τ + Jᵀ·F − C·θ̇ − N)` with
/// `N = G + motor friction + joint friction`. `tau` is the motors' electromagnetic torque
/// (see [`crate::motor::motor_torque`]), `toe_force` the external force on the toe in the leg
/// frame, N.
pub fn forward_dynamics(
    p: &LegParams,
    s: &LegState,
    tau: Vec2,
    toe_force: Vec2,
    pitch: f64,
) -> Accel {
    let k = LegKinematics::new(p, s.theta);
    forward_dynamics_in(p, &k, s, tau, toe_force, gravity_in_leg_frame(p.g, pitch))
}

/// [`forward_dynamics`] with the kinematics `k` at `s.theta` and gravity `gb` in the leg frame
/// ([`gravity_in_leg_frame`]`(p.g, pitch)`) already computed: the same result bit for bit.
// Always inlined into the integrators' stages (see `integrate::acceleration_in`).
#[inline(always)]
pub fn forward_dynamics_in(
    p: &LegParams,
    k: &LegKinematics,
    s: &LegState,
    tau: Vec2,
    toe_force: Vec2,
    gb: Vec2,
) -> Accel {
    let jc = lower_com_jacobians(p, k);
    let m = mass_matrix_with(p, k, &jc);
    let c = coriolis_vector_with(p, k, &jc, s.dtheta);
    let n_smooth = gravity_with(p, k, &jc, gb)
        + joint_damping(p, k) * s.dtheta
        + friction::motor_viscous(p, s.dtheta);
    // Everything but the motors' Coulomb and static friction, which depends on it.
    let h = tau + k.jacobian().transpose() * toe_force - c - n_smooth;
    friction::resolve(p, &m, h, s.dtheta)
}

/// Reduced forward dynamics, paper eq. 8: `θ̈ = M⁻¹(τ + Jᵀ·F − G)`: no Coriolis, no friction.
pub fn forward_dynamics_reduced(
    p: &LegParams,
    s: &LegState,
    tau: Vec2,
    toe_force: Vec2,
    pitch: f64,
) -> Accel {
    let k = LegKinematics::new(p, s.theta);
    forward_dynamics_reduced_in(p, &k, tau, toe_force, gravity_in_leg_frame(p.g, pitch))
}

/// [`forward_dynamics_reduced`] with the kinematics `k` at the state's `θ` and gravity `gb` in
/// the leg frame already computed (the reduced model does not depend on `θ̇`): the same result
/// bit for bit.
pub fn forward_dynamics_reduced_in(
    p: &LegParams,
    k: &LegKinematics,
    tau: Vec2,
    toe_force: Vec2,
    gb: Vec2,
) -> Accel {
    let jc = lower_com_jacobians(p, k);
    let m = mass_matrix_with(p, k, &jc);
    let h = tau + k.jacobian().transpose() * toe_force - gravity_with(p, k, &jc, gb);
    Accel { ddtheta: solve_spd(&m, h), stuck: [false; 2], hold: h }
}

/// Solves `M·x = b` for the 2×2 mass matrix by Cramer's rule. `M` is positive definite for any
/// validated parameters (`I_u > 0` on the diagonal), so the determinant is positive.
#[inline]
pub fn solve_spd(m: &Mat2, b: Vec2) -> Vec2 {
    let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    // A product by `1/det`, not two divisions: `M` is ready before `b` in a model evaluation,
    // so the one division runs while `b` is still being computed instead of after it, off the
    // evaluation's latency chain (docs/results.md §The fourth round).
    let inv_det = 1.0 / det;
    Vec2::new(
        (m[(1, 1)] * b[0] - m[(0, 1)] * b[1]) * inv_det,
        (m[(0, 0)] * b[1] - m[(1, 0)] * b[0]) * inv_det,
    )
}
