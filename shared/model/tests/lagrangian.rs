//! An independent check of the closed-form dynamics at any state: the Lagrangian is written here
//! straight from docs/model.md's text (positions by `atan2` and link geometry, velocities by
//! central differences of positions), and M, G and C are recovered numerically from it.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_model::dynamics::{
    coriolis_matrix, energy, gravity, mass_matrix, mass_matrix_derivative,
};
use proprio_model::{gravity_in_leg_frame, LegKinematics, LegParams, LegState, Mat2, Vec2};
use proptest::prelude::*;

fn u(a: f64) -> Vec2 {
    Vec2::new(a.sin(), -a.cos())
}

/// Knees, toe and lower-link angles of docs/model.md §Kinematics, from θ alone.
struct Pose {
    knee: [Vec2; 2],
    toe: Vec2,
    beta: [f64; 2],
}

fn pose(p: &LegParams, th: Vec2) -> Pose {
    let phi = 0.5 * (th[0] + th[1]);
    let psi = 0.5 * (th[0] - th[1]);
    let r = p.l1 * psi.cos() + (p.l2 * p.l2 - p.l1 * p.l1 * psi.sin().powi(2)).sqrt();
    let toe = r * u(phi);
    let knee = [p.l1 * u(th[0]), p.l1 * u(th[1])];
    let beta = [0, 1].map(|i| (toe.y - knee[i].y).atan2(toe.x - knee[i].x));
    Pose { knee, toe, beta }
}

/// Kinetic energy T(θ, θ̇) (docs/model.md), velocities by central differences along θ̇.
fn kinetic(p: &LegParams, th: Vec2, dth: Vec2) -> f64 {
    let h = 1e-6;
    let (a, b) = (pose(p, th + h * dth), pose(p, th - h * dth));
    let mut t = 0.0;
    for i in 0..2 {
        t += 0.5 * (p.i1 + p.m1 * (p.l1 / 2.0).powi(2) + p.jr) * dth[i] * dth[i];
        let ca = 0.5 * (a.knee[i] + a.toe);
        let cb = 0.5 * (b.knee[i] + b.toe);
        let vc = (ca - cb) / (2.0 * h);
        let mut db = a.beta[i] - b.beta[i];
        db = (db + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        let dbeta = db / (2.0 * h);
        t += 0.5 * p.m2 * vc.norm_squared() + 0.5 * p.i2 * dbeta * dbeta;
    }
    t
}

fn potential(p: &LegParams, th: Vec2, pitch: f64) -> f64 {
    let gb = gravity_in_leg_frame(p.g, pitch);
    let q = pose(p, th);
    -(0..2)
        .map(|i| {
            p.m1 * gb.dot(&(0.5 * p.l1 * u(th[i]))) + p.m2 * gb.dot(&(0.5 * (q.knee[i] + q.toe)))
        })
        .sum::<f64>()
}

/// M by polarisation of the quadratic form T in θ̇.
fn numeric_mass(p: &LegParams, th: Vec2) -> Mat2 {
    let e = [Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
    let mut m = Mat2::zeros();
    for i in 0..2 {
        for j in 0..2 {
            m[(i, j)] = kinetic(p, th, e[i] + e[j]) - kinetic(p, th, e[i]) - kinetic(p, th, e[j]);
        }
    }
    m
}

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale
}

fn leg_angles() -> impl Strategy<Value = Vec2> {
    // φ anywhere, ψ over the whole of (0, π).
    (-3.0f64..3.0, 0.02f64..3.12).prop_map(|(phi, psi)| Vec2::new(phi + psi, phi - psi))
}

proptest! {
    #[test]
    fn mass_matrix_is_the_hessian_of_the_kinetic_energy(th in leg_angles()) {
        let p = LegParams::TABLE_I;
        let m = mass_matrix(&p, &LegKinematics::new(&p, th));
        let n = numeric_mass(&p, th);
        let scale = m.norm();
        for k in 0..4 {
            prop_assert!(rel(m[k], n[k], scale) < 1e-6, "M {m} vs numeric {n}");
        }
    }

    #[test]
    fn gravity_is_the_gradient_of_the_potential(th in leg_angles(), pitch in -0.8f64..0.8) {
        let p = LegParams::TABLE_I;
        let g = gravity(&p, &LegKinematics::new(&p, th), pitch);
        let h = 1e-6;
        for i in 0..2 {
            let mut e = Vec2::zeros();
            e[i] = h;
            let num = (potential(&p, th + e, pitch) - potential(&p, th - e, pitch)) / (2.0 * h);
            prop_assert!(rel(g[i], num, g.norm().max(1e-3)) < 1e-6, "G {g} vs numeric {num} at {i}");
        }
    }

    #[test]
    fn energy_matches_the_lagrangian(th in leg_angles(), dth in (-8.0f64..8.0, -8.0f64..8.0), pitch in -0.8f64..0.8) {
        let p = LegParams::TABLE_I;
        let dth = Vec2::new(dth.0, dth.1);
        let e = energy(&p, &LegState::new(th, dth), pitch);
        let t = kinetic(&p, th, dth);
        let v = potential(&p, th, pitch);
        prop_assert!(rel(e.kinetic, t, t.abs().max(1e-6)) < 1e-6);
        prop_assert!(rel(e.potential, v, v.abs().max(1e-6)) < 1e-9);
    }

    /// C from the Christoffel symbols of a numerically differentiated M.
    #[test]
    fn coriolis_matches_christoffel_symbols_of_numeric_dm(th in leg_angles(), dth in (-8.0f64..8.0, -8.0f64..8.0)) {
        let p = LegParams::TABLE_I;
        let dth = Vec2::new(dth.0, dth.1);
        let h = 1e-6;
        let dm: Vec<Mat2> = (0..2).map(|k| {
            let mut e = Vec2::zeros();
            e[k] = h;
            (mass_matrix(&p, &LegKinematics::new(&p, th + e)) - mass_matrix(&p, &LegKinematics::new(&p, th - e))) / (2.0 * h)
        }).collect();
        let analytic = mass_matrix_derivative(&p, &LegKinematics::new(&p, th));
        for k in 0..2 {
            prop_assert!((analytic[k] - dm[k]).norm() <= 1e-6 * dm[k].norm().max(1e-6));
        }
        let mut c = Mat2::zeros();
        for j in 0..2 {
            for l in 0..2 {
                for k in 0..2 {
                    c[(j, l)] += 0.5 * (dm[k][(j, l)] + dm[l][(j, k)] - dm[j][(l, k)]) * dth[k];
                }
            }
        }
        let got = coriolis_matrix(&p, &LegKinematics::new(&p, th), dth);
        prop_assert!((got - c).norm() <= 1e-6 * c.norm().max(1e-6), "C {got} vs {c}");
    }
}
