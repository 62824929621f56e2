//! Structural properties of the leg model that hold at every state (issue: model tests).

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_model::dynamics::{coriolis_matrix, coriolis_vector, energy, mass_matrix};
use proprio_model::integrate::acceleration;
use proprio_model::{
    inverse_kinematics, step, Drive, IkError, Integrator, LegKinematics, LegParams, LegState, Mat2,
    ModelKind, Vec2,
};
use proptest::prelude::*;

fn from_phi_psi(phi: f64, psi: f64) -> Vec2 {
    Vec2::new(phi + psi, phi - psi)
}

fn leg_angles() -> impl Strategy<Value = Vec2> {
    (-3.0f64..3.0, 0.02f64..3.12).prop_map(|(phi, psi)| from_phi_psi(phi, psi))
}

fn rates() -> impl Strategy<Value = Vec2> {
    (-20.0f64..20.0, -20.0f64..20.0).prop_map(|(a, b)| Vec2::new(a, b))
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_over_the_workspace() {
    let p = LegParams::TABLE_I;
    let n = 120;
    for a in 0..=n {
        for b in 1..n {
            let phi = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * a as f64 / n as f64;
            let psi = std::f64::consts::PI * b as f64 / n as f64;
            let m = mass_matrix(&p, &LegKinematics::new(&p, from_phi_psi(phi, psi)));
            assert!((m[(0, 1)] - m[(1, 0)]).abs() <= 1e-15 * m.norm(), "M not symmetric: {m}");
            let eig = m.symmetric_eigenvalues();
            assert!(eig.min() > 0.0, "M not positive definite at φ={phi}, ψ={psi}: {eig}");
        }
    }
}

proptest! {
    /// The Christoffel construction makes `Ṁ − 2C` skew-symmetric (Ṁ by central differences).
    #[test]
    fn mdot_minus_2c_is_skew_symmetric(th in leg_angles(), dth in rates()) {
        let p = LegParams::TABLE_I;
        let h = 1e-6;
        let mdot = (mass_matrix(&p, &LegKinematics::new(&p, th + h * dth))
            - mass_matrix(&p, &LegKinematics::new(&p, th - h * dth))) / (2.0 * h);
        let c = coriolis_matrix(&p, &LegKinematics::new(&p, th), dth);
        let s = mdot - 2.0 * c;
        let sym = s + s.transpose();
        prop_assert!(sym.norm() <= 1e-6 * mdot.norm().max(c.norm()).max(1e-9), "Ṁ−2C = {s}");
        // And not trivially: C is not zero in motion.
        prop_assert!(c.norm() > 0.0 || dth.norm() == 0.0);
    }

    /// The forward dynamics' `C·θ̇` from the velocity parts of the link accelerations is the
    /// Christoffel matrix times `θ̇`.
    #[test]
    fn coriolis_vector_is_the_christoffel_matrix_times_the_rates(th in leg_angles(), dth in rates()) {
        let p = LegParams::TABLE_I;
        let k = LegKinematics::new(&p, th);
        let want = coriolis_matrix(&p, &k, dth) * dth;
        let got = coriolis_vector(&p, &k, dth);
        prop_assert!((got - want).norm() <= 1e-12 * want.norm().max(1e-9), "{got} vs {want}");
    }

    /// The RK4 stages' kinematics, turned from the step's start, are the kinematics at the
    /// stage's angles to within rounding, near the start (the Taylor series) and far from it
    /// (the library's `sin_cos`).
    #[test]
    fn kinematics_near_a_base_are_the_kinematics_there(
        th in leg_angles(),
        d in (-0.12f64..0.12, -0.12f64..0.12).prop_map(|(a, b)| Vec2::new(a, b)),
    ) {
        let p = LegParams::TABLE_I;
        let base = LegKinematics::new(&p, th);
        let (got, want) = (LegKinematics::near(&p, th + d, &base), LegKinematics::new(&p, th + d));
        for (g, w) in [
            (got.sin_psi, want.sin_psi),
            (got.cos_psi, want.cos_psi),
            (got.u_phi.x, want.u_phi.x),
            (got.w_phi.x, want.w_phi.x),
        ] {
            prop_assert!((g - w).abs() <= 4.5e-16, "{g} vs {w} at {th} + {d}");
        }
        prop_assert!((got.toe - want.toe).norm() <= 1e-15);
        prop_assert!((got.dbeta[0] - want.dbeta[0]).norm() <= 1e-12 * want.dbeta[0].norm().max(1.0));
    }

    #[test]
    fn inverse_kinematics_inverts_forward_kinematics(th in leg_angles()) {
        let p = LegParams::TABLE_I;
        let toe = LegKinematics::new(&p, th).toe;
        let back = inverse_kinematics(&p, toe).unwrap();
        // Same configuration: φ and ψ agree, θ up to whole turns of φ.
        let k = LegKinematics::new(&p, back);
        prop_assert!((k.toe - toe).norm() < 1e-12, "toe {toe} → θ {back} → {}", k.toe);
        prop_assert!((k.psi - 0.5 * (th[0] - th[1])).abs() < 1e-9);
        let dphi = k.phi - 0.5 * (th[0] + th[1]);
        prop_assert!((dphi - (dphi / std::f64::consts::TAU).round() * std::f64::consts::TAU).abs() < 1e-9);
    }

    #[test]
    fn forward_kinematics_inverts_inverse_kinematics(x in -0.3f64..0.3, z in -0.3f64..0.3) {
        let p = LegParams::TABLE_I;
        let toe = Vec2::new(x, z);
        match inverse_kinematics(&p, toe) {
            Ok(th) => prop_assert!((LegKinematics::new(&p, th).toe - toe).norm() < 1e-12),
            Err(IkError::OutOfReach { r, .. }) => prop_assert!(!(0.1..=0.3).contains(&r)),
            Err(e) => prop_assert!(false, "{e}"),
        }
    }

    #[test]
    fn jacobian_matches_finite_differences(th in leg_angles()) {
        let p = LegParams::TABLE_I;
        let j = LegKinematics::new(&p, th).jacobian();
        let h = 1e-6;
        for c in 0..2 {
            let mut e = Vec2::zeros();
            e[c] = h;
            let fd = (LegKinematics::new(&p, th + e).toe - LegKinematics::new(&p, th - e).toe) / (2.0 * h);
            prop_assert!((j.column(c) - fd).norm() < 1e-8, "J col {c} {} vs {fd}", j.column(c));
        }
    }

    /// A toe force does exactly the work of its joint torques: `τ = Jᵀ F` (virtual work).
    #[test]
    fn toe_force_enters_as_j_transpose(th in leg_angles(), fx in -50.0f64..50.0, fz in -50.0f64..50.0) {
        let p = LegParams::TABLE_I.frictionless();
        let s = LegState::new(th, Vec2::zeros());
        let f = Vec2::new(fx, fz);
        let with = acceleration(&p, ModelKind::Full, &s, &Drive::torque(Vec2::zeros()).with_toe_force(f));
        let tau = LegKinematics::new(&p, th).jacobian().transpose() * f;
        let same = acceleration(&p, ModelKind::Full, &s, &Drive::torque(tau));
        prop_assert!((with.ddtheta - same.ddtheta).norm() <= 1e-9 * same.ddtheta.norm().max(1.0));
    }
}

fn total_energy(p: &LegParams, s: &LegState) -> f64 {
    energy(p, s, 0.0).total()
}

#[test]
fn energy_is_conserved_without_friction_or_actuation() {
    let p = LegParams::TABLE_I.frictionless();
    let dt = 1e-4;
    for start in [
        LegState::new(Vec2::new(1.2, -1.0), Vec2::new(0.5, -2.0)),
        LegState::new(Vec2::new(2.6, 0.4), Vec2::new(-4.0, 2.0)),
        LegState::new(Vec2::new(0.3, -0.2), Vec2::new(8.0, 8.0)),
    ] {
        let e0 = total_energy(&p, &start);
        let mut s = start;
        let mut moved = 0.0f64;
        for _ in 0..20_000 {
            s = step(&p, ModelKind::Full, Integrator::Rk4, &s, &Drive::torque(Vec2::zeros()), dt);
            moved = moved.max((s.theta - start.theta).norm());
            let e = total_energy(&p, &s);
            assert!(
                (e - e0).abs() <= 1e-6 * e0.abs(),
                "energy {e} drifted from {e0} (start {start:?})"
            );
        }
        assert!(moved > 0.5, "the leg barely moved ({moved} rad): the test would prove nothing");
    }
}

#[test]
fn energy_never_increases_with_friction() {
    let p = LegParams::TABLE_I;
    let dt = 1e-4;
    for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
        let mut s = LegState::new(Vec2::new(2.0, -0.6), Vec2::new(6.0, -3.0));
        let e0 = total_energy(&p, &s);
        let mut e_prev = e0;
        for _ in 0..30_000 {
            s = step(&p, ModelKind::Full, integrator, &s, &Drive::torque(Vec2::zeros()), dt);
            let e = total_energy(&p, &s);
            // Slack for the integrator's own truncation error only.
            let slack = if integrator == Integrator::Rk4 { 1e-12 } else { 1e-7 };
            assert!(e <= e_prev + slack, "{integrator:?}: energy rose from {e_prev} to {e}");
            e_prev = e;
        }
        assert!(e_prev < e0 - 0.05, "{integrator:?}: friction dissipated almost nothing");
        assert!(s.dtheta.norm() < 1e-3, "{integrator:?}: the leg should have come to rest: {s:?}");
    }
}

/// Motor torques that, at rest, leave exactly `net` on each motor (cancelling gravity).
fn torque_leaving(p: &LegParams, th: Vec2, net: Vec2) -> Vec2 {
    let s = LegState::new(th, Vec2::zeros());
    let frictionless = p.frictionless();
    // With no friction, M θ̈ = τ − G; recover G from the acceleration at τ = 0.
    let a = acceleration(&frictionless, ModelKind::Full, &s, &Drive::torque(Vec2::zeros())).ddtheta;
    let g = -(mass_matrix(p, &LegKinematics::new(p, th)) * a);
    net + g
}

#[test]
fn static_friction_holds_a_motor_below_tau_s() {
    let p = LegParams::TABLE_I;
    let th = Vec2::new(1.9, -0.7);
    for net in [Vec2::new(0.05, 0.0), Vec2::new(-0.05, 0.03), Vec2::new(0.0, -0.055)] {
        let tau = torque_leaving(&p, th, net);
        let mut s = LegState::new(th, Vec2::zeros());
        for _ in 0..1000 {
            s = step(&p, ModelKind::Full, Integrator::Rk4, &s, &Drive::torque(tau), 1e-3);
        }
        assert!((s.theta - th).norm() < 1e-12, "net {net}: moved to {}", s.theta);
        assert_eq!(s.dtheta, Vec2::zeros());
    }
    // Beyond τ_s it breaks loose, and moves the way it is pushed.
    let tau = torque_leaving(&p, th, Vec2::new(0.07, 0.0));
    let mut s = LegState::new(th, Vec2::zeros());
    for _ in 0..100 {
        s = step(&p, ModelKind::Full, Integrator::Rk4, &s, &Drive::torque(tau), 1e-3);
    }
    assert!(s.theta[0] > th[0] + 1e-3, "a torque above τ_s must move the motor: {}", s.theta);
}

#[test]
fn reduced_model_has_no_coriolis_or_friction() {
    let p = LegParams::TABLE_I;
    let s = LegState::new(Vec2::new(1.2, -1.0), Vec2::new(5.0, -7.0));
    let drive = Drive::torque(Vec2::new(0.1, -0.2));
    let reduced = acceleration(&p, ModelKind::Reduced, &s, &drive).ddtheta;
    let at_rest = acceleration(
        &p.frictionless(),
        ModelKind::Full,
        &LegState::new(s.theta, Vec2::zeros()),
        &drive,
    )
    .ddtheta;
    assert!((reduced - at_rest).norm() < 1e-9 * at_rest.norm());
    let full = acceleration(&p, ModelKind::Full, &s, &drive).ddtheta;
    assert!((full - reduced).norm() > 1.0, "the full model's velocity terms should matter here");
}

#[test]
fn integrators_converge_to_the_same_motion() {
    let p = LegParams::TABLE_I;
    let start = LegState::new(Vec2::new(1.2, -1.0), Vec2::new(0.5, -2.0));
    let drive = Drive::pwm(Vec2::new(0.2, -0.1), 16.0);
    let run = |integrator, dt: f64| {
        let mut s = start;
        for _ in 0..(0.2 / dt).round() as usize {
            s = step(&p, ModelKind::Full, integrator, &s, &drive, dt);
        }
        s
    };
    let reference = run(Integrator::Rk4, 1e-5);
    let coarse = run(Integrator::Rk4, 1e-3);
    let euler = run(Integrator::SemiImplicitEuler, 1e-5);
    assert!(
        (coarse.theta - reference.theta).norm() < 1e-4,
        "RK4 1 ms: {coarse:?} vs {reference:?}"
    );
    assert!(
        (euler.theta - reference.theta).norm() < 1e-3,
        "Euler 10 µs: {euler:?} vs {reference:?}"
    );
    assert!((reference.theta - start.theta).norm() > 0.1, "the leg should have moved");
}

#[test]
fn mass_matrix_is_symmetric_exactly_as_a_matrix() {
    let p = LegParams::TABLE_I;
    let m: Mat2 = mass_matrix(&p, &LegKinematics::new(&p, Vec2::new(0.4, -2.0)));
    assert_eq!(m, m.transpose());
}
