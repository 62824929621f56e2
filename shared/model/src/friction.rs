//! Motor friction (docs/model.md §Full dynamics): viscous `b_m·θ̇_i`, kinetic Coulomb
//! `τ_k·sign(θ̇_i)` while moving, and static friction that holds a motor at rest
//! (`|θ̇_i| < stick_velocity`) until the torque needed to hold it exceeds `τ_s`.
//!
//! Stick–slip is resolved per evaluation as a small complementarity problem (Karnopp's model
//! with the two motors coupled through `M`): start with every resting motor stuck (`θ̈_i = 0`),
//! compute the torque that holds it, and release the one that needs most beyond `τ_s` — it
//! then slips with kinetic friction opposing the torque that broke it loose — until the held
//! set is consistent.

use crate::dynamics::solve_spd;
use crate::dynamics::Accel;
use crate::{LegParams, Mat2, Vec2};

/// Viscous part, `b_m·θ̇`.
#[inline]
pub fn motor_viscous(p: &LegParams, dtheta: Vec2) -> Vec2 {
    p.b_m * dtheta
}

/// Whether the model has any Coulomb or static friction at all.
#[inline]
pub fn has_dry_friction(p: &LegParams) -> bool {
    p.tau_k > 0.0 || p.tau_s > 0.0
}

/// Given `M` and `h` (all generalized forces except the motors' Coulomb and static friction),
/// returns `θ̈` with the stick–slip state of each motor.
#[inline]
pub fn resolve(p: &LegParams, m: &Mat2, h: Vec2, dtheta: Vec2) -> Accel {
    if !has_dry_friction(p) {
        return Accel { ddtheta: solve_spd(m, h), stuck: [false; 2], hold: h };
    }
    let mut stuck = [0, 1].map(|i| dtheta[i].abs() < p.stick_velocity);
    // Kinetic friction of moving motors; resting ones get theirs when released.
    let mut f = Vec2::new(kinetic(p, dtheta[0]), kinetic(p, dtheta[1]));
    if stuck == [false, false] {
        // Both motors moving, the common case: what the loop below returns on its first pass,
        // without it.
        let a = solve_spd(m, h - f);
        let hold = Vec2::new(h[0] - m[(0, 1)] * a[1], h[1] - m[(1, 0)] * a[0]);
        return Accel { ddtheta: a, stuck, hold };
    }
    // At most two releases: the loop ends within three passes.
    loop {
        let (a, hold) = solve_with_stuck(m, h, f, stuck);
        let excess = [0, 1].map(|i| if stuck[i] { hold[i].abs() - p.tau_s } else { f64::MIN });
        let worst = if excess[0] >= excess[1] { 0 } else { 1 };
        if excess[worst] > 0.0 {
            stuck[worst] = false;
            f[worst] = p.tau_k * hold[worst].signum();
            continue;
        }
        let hold = [0, 1].map(|i| if stuck[i] { hold[i] } else { h[i] - m[(i, 1 - i)] * a[1 - i] });
        return Accel { ddtheta: a, stuck, hold: Vec2::new(hold[0], hold[1]) };
    }
}

#[inline]
fn kinetic(p: &LegParams, rate: f64) -> f64 {
    if rate.abs() < p.stick_velocity {
        0.0
    } else {
        p.tau_k * rate.signum()
    }
}

/// `M·θ̈ = h − f` with `θ̈_i = 0` for stuck motors, whose `f_i` (the holding torque) is returned.
#[inline]
fn solve_with_stuck(m: &Mat2, h: Vec2, f: Vec2, stuck: [bool; 2]) -> (Vec2, Vec2) {
    match stuck {
        [false, false] => (solve_spd(m, h - f), f),
        [true, true] => (Vec2::zeros(), h),
        [true, false] | [false, true] => {
            let i = if stuck[0] { 0 } else { 1 };
            let j = 1 - i;
            let mut a = Vec2::zeros();
            a[j] = (h[j] - f[j]) / m[(j, j)];
            let mut hold = f;
            hold[i] = h[i] - m[(i, j)] * a[j];
            (a, hold)
        }
    }
}
