//! Leg-level control: a toe target in the level hip frame turned into motor-angle targets by
//! the model's inverse kinematics and tracked with PD (paper eq. 5), plus open-loop extension
//! PWM scaled to the supply (paper III.B, and its failure: bounds shrank as the battery sagged),
//! or a toe force mapped to PWM through the leg Jacobian and the motor model.
//!
//! The force path, two pure functions that [`leg_pwm`] composes and that a test can drive a
//! leg with directly:
//! - [`impedance_force`]: the spring-damper law `F = K·(p_target − p) − D·ṗ + (0, −push)`
//!   (level frame), the force the toe is to exert on what it stands on;
//! - [`force_pwm`]: `τ = Jᵀ·F` (the static map of the five-bar's Jacobian, docs/model.md §PD
//!   control) and eqs. 2–3 solved for PWM at the measured supply,
//!   `PWM = (R·τ/Kt + Kt·θ̇)/(0.95·V)`: the back-EMF is put back and the supply measured, so the
//!   force does not shrink as the battery sags or the motor speeds up.

use proprio_model::motor::{pd, PdGains};
use proprio_model::{
    inverse_kinematics, leg_to_level, level_to_leg, LegKinematics, LegParams, Vec2,
};

/// Toe lengths the targets are kept within, m: a little inside the five-bar's 0.1–0.3 so that
/// the inverse kinematics is never at its singular ends.
pub const REACH: (f64, f64) = (0.102, 0.298);

/// What one leg is told for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegTarget {
    /// Toe target in the level hip frame (x forward, z up), m.
    pub toe: Vec2,
    pub gains: PdGains,
    /// Open-loop extension PWM per motor at the nominal supply (positive pushes the toe away
    /// from the hip).
    pub extend_pwm: f64,
    /// Extension force along the leg, N: the toe pushes this hard away from its hip (down and
    /// back in a push-off) on top of the PD, through [`force_pwm`]. Unused with an impedance.
    pub extend_force: f64,
    /// Stance by force instead of PD (see [`Impedance`]); `gains` and `extend_pwm` are then
    /// unused.
    pub impedance: Option<Impedance>,
}

/// A stance leg as a spring-damper on the toe in the level hip frame: the virtual force
/// `F = K·(p_target − p) − D·ṗ + (0, −push)` on the toe, applied as motor torques `τ = Jᵀ F`
/// (docs/model.md §PD control) and turned into PWM through the motor model (eqs. 2–3). Unlike joint
/// PD, a horizontally soft spring (small `kx`) holds the body's height with a vertical force
/// wherever the toe stands, so that a leg planted ahead of its hip does not shove the body back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Impedance {
    /// Stiffness, N/m, and damping, N·s/m, along level x and z.
    pub kx: f64,
    pub kz: f64,
    pub dx: f64,
    pub dz: f64,
    /// Extra downward push of the toe, N (the paper's open-loop normal force). The PWM for it
    /// is computed at the measured supply, so it does not shrink as the battery sags.
    pub push: f64,
}

impl LegTarget {
    /// A target tracked in both directions, without open-loop PWM.
    pub fn at(toe: Vec2, gains: PdGains) -> Self {
        Self { toe, gains, extend_pwm: 0.0, extend_force: 0.0, impedance: None }
    }
}

/// The impedance law, level frame: the force the toe is to exert on what it stands on, from
/// the target `target`, the toe `p` and its velocity `v` (all level frame). The ground's
/// force on the toe is its opposite once the leg is at rest.
pub fn impedance_force(imp: &Impedance, target: Vec2, p: Vec2, v: Vec2) -> Vec2 {
    Vec2::new(
        imp.kx * (target.x - p.x) - imp.dx * v.x,
        imp.kz * (target.y - p.y) - imp.dz * v.y - imp.push,
    )
}

/// PWM that makes the toe of a leg at kinematics `k` and motor rates `dtheta` exert the force
/// `f_level` (level frame, N) at body `pitch` and measured supply `supply_v` (V): `τ = Jᵀ·F`,
/// then eqs. 2–3 solved for PWM, `τ = Kt·(0.95·V·PWM − Kt·θ̇)/R`. Not clamped (the caller
/// clamps the sum); a supply below 1 V counts as 1 V, so that nothing divides by zero.
pub fn force_pwm(
    params: &LegParams,
    k: &LegKinematics,
    f_level: Vec2,
    pitch: f64,
    supply_v: f64,
    dtheta: Vec2,
) -> Vec2 {
    let tau = k.jacobian().transpose() * level_to_leg(f_level, pitch);
    let v_eff = 0.95 * supply_v.max(1.0);
    tau.zip_map(&dtheta, |t, w| (t * params.r / params.kt + params.kt * w) / v_eff)
}

/// `p` with its length clamped into [`REACH`].
pub fn within_reach(p: Vec2) -> Vec2 {
    let r = p.norm();
    if r < 1e-9 {
        return Vec2::new(0.0, -REACH.0);
    }
    p * (r.clamp(REACH.0, REACH.1) / r)
}

/// PWM for one leg: PD towards the target's motor angles plus the open-loop extension scaled
/// by `supply_scale` (nominal / measured supply). Also returns the motor-angle target and the
/// toe target (level frame; the inverse kinematics takes it within reach, the spring of an
/// [`Impedance`] pulls towards it as given).
pub fn leg_pwm(
    params: &LegParams,
    target: &LegTarget,
    pitch: f64,
    supply: Supply,
    theta: Vec2,
    dtheta: Vec2,
) -> (Vec2, Vec2, Vec2) {
    let k = LegKinematics::new(params, theta);
    let level = target.toe;
    let toe = within_reach(level_to_leg(level, pitch));
    // Within reach by construction; should the solve still fail, hold the angles.
    let theta_d = inverse_kinematics(params, toe).unwrap_or(theta);
    let u = match &target.impedance {
        None => {
            let mut u = pd(target.gains, theta_d, theta, dtheta);
            // Extension is ψ = (θ0 − θ1)/2 decreasing: θ0 down, θ1 up.
            let ff = target.extend_pwm * supply.scale;
            u[0] -= ff;
            u[1] += ff;
            if target.extend_force != 0.0 {
                // Along the leg as it stands (hip to toe), so that the force extends it.
                let along = leg_to_level(k.toe, pitch);
                let n = along.norm();
                if n > 1e-9 {
                    let f = along * (target.extend_force / n);
                    u += force_pwm(params, &k, f, pitch, supply.measured, dtheta);
                }
            }
            u
        }
        Some(imp) => {
            let p = leg_to_level(k.toe, pitch);
            let v = leg_to_level(k.jacobian() * dtheta, pitch);
            let f = impedance_force(imp, level, p, v);
            force_pwm(params, &k, f, pitch, supply.measured, dtheta)
        }
    };
    (u.map(|x| x.clamp(-1.0, 1.0)), theta_d, level)
}

/// The supply as the open-loop terms see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supply {
    /// Measured supply, V.
    pub measured: f64,
    /// Nominal over measured: the factor on open-loop PWM.
    pub scale: f64,
}

/// Linear blend from `a` to `b`, `s` clamped to [0, 1].
pub fn blend(a: Vec2, b: Vec2, s: f64) -> Vec2 {
    a + (b - a) * s.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> LegParams {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/robot.toml");
        proprio_config::load::<proprio_config::RobotConfig>(path).unwrap().leg_params()
    }

    /// The force along the leg that 0.25 PWM of open-loop extension makes at stall, 16 V, toes
    /// under the hip at `depth`: what `push_force` replaces (config/gait.toml).
    fn open_loop_push_force(p: &LegParams, depth: f64) -> f64 {
        let theta = inverse_kinematics(p, Vec2::new(0.0, -depth)).unwrap();
        let k = LegKinematics::new(p, theta);
        let along = k.toe / k.toe.norm();
        // PWM per N of force along the leg, on the extending motor θ1.
        let per_newton = force_pwm(p, &k, along, 0.0, 16.0, Vec2::zeros())[1];
        0.25 / per_newton
    }

    #[test]
    fn the_open_loop_push_is_37_to_56_newtons_along_the_leg() {
        let p = params();
        let f: Vec<f64> =
            [0.20, 0.24, 0.27, 0.28].iter().map(|&d| open_loop_push_force(&p, d)).collect();
        eprintln!("0.25 PWM at stall along the leg at 0.20 / 0.24 / 0.27 / 0.28 m: {f:?} N");
        assert!(f.windows(2).all(|w| w[1] > w[0]), "stiffer towards the straight leg: {f:?}");
        // Measured: 36.6 / 37.6 / 47.1 / 55.7 N.
        assert!(f[0] > 33.0 && f[3] < 60.0, "{f:?}");
    }

    #[test]
    fn a_force_along_the_leg_extends_it_and_does_not_shrink_with_the_supply() {
        let p = params();
        let theta = inverse_kinematics(&p, Vec2::new(0.0, -0.24)).unwrap();
        let k = LegKinematics::new(&p, theta);
        let f = Vec2::new(0.0, -40.0);
        let at = |v: f64| force_pwm(&p, &k, f, 0.0, v, Vec2::zeros());
        let (u16, u14) = (at(16.0), at(14.0));
        // Extension is θ0 down, θ1 up, symmetric under the hip.
        assert!(u16[0] < 0.0 && u16[1] > 0.0 && (u16[0] + u16[1]).abs() < 1e-9, "{u16:?}");
        // The same torque from the lower supply: PWM·V is constant.
        assert!((u14[1] * 14.0 - u16[1] * 16.0).abs() < 1e-12);
        // Back-EMF put back: an extending motor needs more PWM for the same force.
        let moving = force_pwm(&p, &k, f, 0.0, 16.0, Vec2::new(-5.0, 5.0));
        assert!(moving[1] > u16[1] && moving[0] < u16[0], "{moving:?}");
    }

    #[test]
    fn reach_is_clamped() {
        assert!((within_reach(Vec2::new(0.0, -0.5)).norm() - REACH.1).abs() < 1e-12);
        assert!((within_reach(Vec2::new(0.01, 0.0)).norm() - REACH.0).abs() < 1e-12);
    }
}
