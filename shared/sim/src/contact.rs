//! The contact law of docs/model.md §Simulated world: a spring-damper normal force and
//! regularised Coulomb friction, for the toes and the body outline alike.
//!
//! Friction is regularised by a stick spring rather than by velocity: each touching point has
//! an anchor where it first touched; while the spring-damper force toward the anchor stays
//! within the friction cone `μ·F_n` the point sticks (with an elastic give of `|F_t|/k_t`, a
//! fraction of a mm), beyond it the point slides with the Coulomb force `μ·F_n` opposing the
//! motion and the anchor is dragged along. That is the elasto-plastic equivalent of
//! `F_t = −μ·F_n·tanh(v_t/v_s)`: the same Coulomb force in sliding, but a standing robot that
//! pushes sideways stands still instead of creeping at the velocity the tanh needs to make the
//! force. (A stair-climbing robot whose supporting feet crept would slip off the treads for
//! the wrong reason.) Points without an anchor (the terrain's corners poking into the body
//! outline) use the tanh law itself.
//!
//! The forces are held over a substep while the leg and the body integrate, which is explicit
//! in the contact. A toe is light (its effective mass is about 0.1 kg, and less along some
//! directions of some postures), so a stiff spring or a strong damper could make the toe's
//! velocity overshoot and ring at the substep. Each point's mobility `w = nᵀ·W·n` (`W` maps an
//! impulse at the point to its change of velocity: the leg's `J·M⁻¹·Jᵀ` plus the body's mass
//! and inertia) bounds what the substep can resolve, and the law is capped there:
//! - damping `c ≤ 0.5/(w·dt)` (and the tanh slope `μ·F_n/v_s` likewise, widening `v_s`): a
//!   velocity is at most halved by its own force in one substep, never reversed;
//! - stiffness `k ≤ 0.25/(w·dt²)`: the contact's own period stays above 12 substeps.
//!
//! At the default 0.1 ms substep a toe's mobility is 5–11 kg⁻¹ (leg and body), so the caps are
//! at ≥ 450 N·s/m and ≥ 2·10⁶ N/m, far above the defaults: they only matter at coarse
//! substeps. A resting contact carries exactly `k·δ`.

use crate::terrain::Touch;
use proprio_model::{Mat2, Vec2};

/// Contact constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Toe radius, m.
    pub toe_radius: f64,
    /// Normal stiffness, N/m.
    pub stiffness: f64,
    /// Normal and tangential damping, N·s/m.
    pub damping: f64,
    /// Stiffness of the stick spring toward the anchor, N/m.
    pub tangential_stiffness: f64,
    /// Regularisation velocity `v_s` of the tanh law for points without an anchor, m/s.
    pub slip_velocity: f64,
}

impl ContactParams {
    /// The defaults and why:
    /// - stiffness 3·10⁴ N/m: the robot's 54 N on four toes sinks them 0.45 mm, on two toes
    ///   0.9 mm, and a landing at three times the weight per toe stays near 3 mm; the toe's
    ///   own contact mode (≈ 0.1 kg) rings at ≈ 90 Hz, over 100 substeps of 0.1 ms per period.
    /// - damping 150 N·s/m: the toe's contact mode is overdamped (the light toe does not
    ///   bounce); the body on four toes alone would keep a damping ratio near 0.4.
    /// - stick spring 3·10⁴ N/m: a foot pushing sideways with 10 N gives 0.3 mm before it
    ///   holds; same mode frequency as the normal spring.
    /// - v_s 5 mm/s for the tanh law.
    pub const DEFAULT: ContactParams = ContactParams {
        toe_radius: 0.01,
        stiffness: 3.0e4,
        damping: 150.0,
        tangential_stiffness: 3.0e4,
        slip_velocity: 0.005,
    };
}

impl Default for ContactParams {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Share of a point's velocity its own damping or friction may remove in one substep.
const DAMPING_CAP: f64 = 0.5;
/// Largest `k·w·dt²`: (contact angular frequency × substep)².
const STIFFNESS_CAP: f64 = 0.25;

/// Spring and damper capped to what a substep `dt` resolves at mobility `w`.
fn capped(k: f64, c: f64, w: f64, dt: f64) -> (f64, f64) {
    if w > 0.0 {
        (k.min(STIFFNESS_CAP / (w * dt * dt)), c.min(DAMPING_CAP / (w * dt)))
    } else {
        (k, c)
    }
}

/// The force of one touch on a point (world frame, N) and its normal part (N, ≥ 0).
///
/// `x` and `v` are the point's position and velocity (the terrain is still), `mobility` its
/// 2×2 mobility `W` in the world frame, `mu` the friction coefficient, `dt` the substep.
/// `anchor` is the point's stick anchor (moved when the point slides), or `None` for the tanh
/// law.
#[allow(clippy::too_many_arguments)]
pub fn touch_force(
    p: &ContactParams,
    mu: f64,
    touch: &Touch,
    x: Vec2,
    v: Vec2,
    mobility: &Mat2,
    dt: f64,
    anchor: Option<&mut Vec2>,
) -> (Vec2, f64) {
    let n = touch.normal;
    let t = Vec2::new(n.y, -n.x);
    let w_n = n.dot(&(mobility * n)).max(0.0);
    let w_t = t.dot(&(mobility * t)).max(0.0);
    let (k, c) = capped(p.stiffness, p.damping, w_n, dt);
    // No adhesion: a separating contact's damping cannot pull.
    let f_n = (k * touch.depth - c * v.dot(&n)).max(0.0);
    let limit = mu * f_n;
    let v_t = v.dot(&t);
    let f_t = match anchor {
        Some(anchor) => {
            let (k_t, c_t) = capped(p.tangential_stiffness, p.damping, w_t, dt);
            let stretch = (x - *anchor).dot(&t);
            let trial = -k_t * stretch - c_t * v_t;
            if trial.abs() <= limit {
                trial
            } else {
                // Sliding: Coulomb, and the anchor follows to where the spring alone would
                // give that force.
                let f = limit.copysign(trial);
                *anchor += (stretch + f / k_t) * t;
                f
            }
        }
        None if limit > 0.0 => {
            let slip = p.slip_velocity.max(limit * w_t * dt / DAMPING_CAP);
            -limit * (v_t / slip).tanh()
        }
        None => 0.0,
    };
    (f_n * n + f_t * t, f_n)
}

/// Mobility of a point at world offset `r` from a free rigid body's centre: an impulse P there
/// changes the point's velocity by `(1/m + r⊥·r⊥ᵀ/I)·P` with `r⊥ = (−r_z, r_x)`.
pub fn body_mobility(mass: f64, inertia: f64, r: Vec2) -> Mat2 {
    let q = Vec2::new(-r.y, r.x);
    Mat2::identity() / mass + q * q.transpose() / inertia
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::ContactKind;

    const DT: f64 = 1e-4;

    fn floor_touch(depth: f64) -> Touch {
        Touch { depth, normal: Vec2::new(0.0, 1.0), kind: ContactKind::Floor }
    }

    fn force(v: Vec2, w: f64, anchor: Option<&mut Vec2>) -> (Vec2, f64) {
        let p = ContactParams::DEFAULT;
        let x = Vec2::new(0.0, 0.0);
        touch_force(&p, 0.8, &floor_touch(1e-3), x, v, &(Mat2::identity() * w), DT, anchor)
    }

    #[test]
    fn resting_contact_carries_k_delta() {
        let (f, f_n) = force(Vec2::zeros(), 10.0, Some(&mut Vec2::zeros()));
        assert_eq!(f_n, 30.0);
        assert_eq!(f, Vec2::new(0.0, 30.0));
    }

    #[test]
    fn stick_spring_holds_then_slides_at_mu_fn() {
        // Displaced 0.1 mm from the anchor: the spring pulls back, inside the cone.
        let mut anchor = Vec2::new(-1e-4, 0.0);
        let (f, _) = force(Vec2::zeros(), 10.0, Some(&mut anchor));
        assert!((f.x + 3.0).abs() < 1e-9);
        assert_eq!(anchor, Vec2::new(-1e-4, 0.0));
        // Sliding fast: Coulomb opposing the motion, the anchor dragged behind the point.
        let (f, f_n) = force(Vec2::new(0.5, -0.0), 10.0, Some(&mut anchor));
        assert!((f.x + 0.8 * f_n).abs() < 1e-12, "{f:?}");
        assert!((anchor.x + 0.8 * f_n / 3e4).abs() < 1e-12, "{anchor:?}");
    }

    #[test]
    fn tanh_law_opposes_sliding_and_is_bounded() {
        for v in [-2.0, -0.01, -1e-4, 1e-4, 0.003, 0.5] {
            let (f, f_n) = force(Vec2::new(v, 0.0), 10.0, None);
            assert!(f.x * v < 0.0, "v {v}: {f:?}");
            assert!(f.x.abs() <= 0.8 * f_n + 1e-12);
        }
    }

    #[test]
    fn a_mobile_point_is_never_reversed_by_its_own_friction() {
        for w in [1.0, 10.0, 100.0, 1e4] {
            for v in [-1.0, -0.01, 1e-4, 0.02] {
                for anchored in [false, true] {
                    let mut anchor = Vec2::zeros();
                    let a = anchored.then_some(&mut anchor);
                    let (f, _) = force(Vec2::new(v, 0.0), w, a);
                    let after = v + w * f.x * DT;
                    assert!(
                        after * v >= 0.0 && after.abs() <= v.abs(),
                        "w {w} v {v} anchored {anchored}: {after}"
                    );
                }
            }
        }
    }

    #[test]
    fn separating_contact_does_not_pull() {
        let (f, f_n) = force(Vec2::new(0.3, 2.0), 10.0, Some(&mut Vec2::zeros()));
        assert_eq!((f, f_n), (Vec2::zeros(), 0.0));
    }
}
