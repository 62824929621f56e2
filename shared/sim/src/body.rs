//! The robot's body (docs/model.md §Frames and angles and §Simulated world): a planar rigid
//! body with position `(x, z)` of its centre and pitch `α` (nose-up positive), its outline for
//! collisions, and its semi-implicit Euler step.
//!
//! Body frame: x forward, z up, origin at the centre; the body's x axis in the world is
//! `(cos α, sin α)`, so a body-frame vector `p` is `R(α)·p` in the world with
//! `R = [[cos α, −sin α], [sin α, cos α]]` and world gravity `(0, −g)` reads
//! `Rᵀ·(0, −g) = (−g·sin α, −g·cos α)` in the body (and leg) frame, as docs/model.md says.
//!
//! The legs are light next to the body (each about 0.24 kg against 5.5 kg), so the body's
//! equations treat them as massless links: the ground force on a toe acts on the body at the
//! toe (a force and a moment about the centre), and the legs' own inertia does not react on the
//! body. `body.mass` in robot.toml is the whole robot, so the body carries all of the robot's
//! weight and the ground forces in stance are those of the real robot; the legs' weight acts
//! in their own dynamics (it is part of the motor torques), where it belongs.

use proprio_model::{Mat2, Vec2};

/// Pose and velocity of the body centre (truth).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct BodyState {
    /// World x of the centre, m.
    pub x: f64,
    /// World height of the centre, m.
    pub z: f64,
    /// Pitch α, rad, nose-up positive.
    pub pitch: f64,
    /// World velocity of the centre, m/s.
    pub vx: f64,
    pub vz: f64,
    /// Pitch rate, rad/s.
    pub pitch_rate: f64,
}

impl BodyState {
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.z)
    }

    pub fn velocity(&self) -> Vec2 {
        Vec2::new(self.vx, self.vz)
    }

    /// `R(α)`: body frame → world.
    pub fn rotation(&self) -> Mat2 {
        proprio_model::pitch_rotation(self.pitch)
    }

    /// World velocity of the body-fixed point at world offset `r` from the centre:
    /// `v + α̇·r⊥`, `r⊥ = (−r_z, r_x)`.
    pub fn point_velocity(&self, r: Vec2) -> Vec2 {
        self.velocity() + self.pitch_rate * Vec2::new(-r.y, r.x)
    }
}

/// Moment about the centre of a force `f` acting at world offset `r` (nose-up positive).
pub fn moment(r: Vec2, f: Vec2) -> f64 {
    r.x * f.y - r.y * f.x
}

/// Length of the body outline beyond the hips at each end, m.
const OUTLINE_OVERHANG: f64 = 0.03;
/// Height of the body outline, m (centred on the hips' axis).
pub const OUTLINE_HEIGHT: f64 = 0.08;
/// Sampled points along each long edge of the outline, corners included.
const EDGE_POINTS: usize = 7;
/// Points sampled on the outline: both long edges and the middle of each end.
pub const OUTLINE_POINTS: usize = 2 * EDGE_POINTS + 2;

/// The body's mass properties and outline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyModel {
    /// Whole-robot mass, kg.
    pub mass: f64,
    /// Pitch inertia about the centre, kg·m².
    pub inertia: f64,
    /// Hips at `(±hip_x, 0)` in the body frame, m.
    pub hip_x: f64,
    /// Half length and half height of the outline rectangle, m.
    pub half_length: f64,
    pub half_height: f64,
    /// Outline points in the body frame.
    pub outline: [Vec2; OUTLINE_POINTS],
}

impl BodyModel {
    /// The body of robot.toml's `[body]`: an outline `2·hip_x + 0.06` long and 0.08 high
    /// around the hips.
    pub fn new(mass: f64, inertia: f64, hip_x: f64) -> Self {
        let half_length = hip_x + OUTLINE_OVERHANG;
        let half_height = 0.5 * OUTLINE_HEIGHT;
        let mut outline = [Vec2::zeros(); OUTLINE_POINTS];
        for i in 0..EDGE_POINTS {
            let x = -half_length + 2.0 * half_length * i as f64 / (EDGE_POINTS - 1) as f64;
            outline[i] = Vec2::new(x, -half_height);
            outline[EDGE_POINTS + i] = Vec2::new(x, half_height);
        }
        outline[2 * EDGE_POINTS] = Vec2::new(half_length, 0.0);
        outline[2 * EDGE_POINTS + 1] = Vec2::new(-half_length, 0.0);
        Self { mass, inertia, hip_x, half_length, half_height, outline }
    }

    /// Hip of leg `leg` in the body frame (0 FL, 1 FR front; 2 RL, 3 RR rear).
    pub fn hip(&self, leg: usize) -> Vec2 {
        Vec2::new(if leg < 2 { self.hip_x } else { -self.hip_x }, 0.0)
    }

    /// For a world point `q` inside the outline rectangle, its depth below the nearest edge and
    /// that edge's outward normal in the world; `None` outside.
    pub fn inside(&self, body: &BodyState, q: Vec2) -> Option<(f64, Vec2)> {
        let rot = body.rotation();
        let local = rot.transpose() * (q - body.position());
        let dx = self.half_length - local.x.abs();
        let dz = self.half_height - local.y.abs();
        if dx <= 0.0 || dz <= 0.0 {
            return None;
        }
        let normal_body = if dx < dz {
            Vec2::new(local.x.signum(), 0.0)
        } else {
            Vec2::new(0.0, local.y.signum())
        };
        Some((dx.min(dz), rot * normal_body))
    }

    /// One semi-implicit Euler step: velocities from the net force and moment (gravity added
    /// here), then positions from the new velocities.
    pub fn step(&self, s: &mut BodyState, force: Vec2, moment: f64, g: f64, dt: f64) {
        s.vx += force.x / self.mass * dt;
        s.vz += (force.y / self.mass - g) * dt;
        s.pitch_rate += moment / self.inertia * dt;
        s.x += s.vx * dt;
        s.z += s.vz * dt;
        s.pitch += s.pitch_rate * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_follows_model_md() {
        let s = BodyState { pitch: 0.3, ..BodyState::default() };
        // Gravity in the body frame is (−g·sin α, −g·cos α).
        let gb = s.rotation().transpose() * Vec2::new(0.0, -9.81);
        let want = proprio_model::gravity_in_leg_frame(9.81, 0.3);
        assert!((gb - want).norm() < 1e-12);
        // Nose-up pitch lifts the front.
        assert!((s.rotation() * Vec2::new(1.0, 0.0)).y > 0.0);
        // An upward force at the front pitches nose-up.
        assert!(moment(Vec2::new(0.2, 0.0), Vec2::new(0.0, 1.0)) > 0.0);
    }

    #[test]
    fn outline_and_inside() {
        let b = BodyModel::new(5.5, 0.08, 0.21);
        assert!((b.half_length - 0.24).abs() < 1e-12);
        let s = BodyState { z: 0.2, ..BodyState::default() };
        let (depth, n) = b.inside(&s, Vec2::new(0.1, 0.2 - 0.035)).unwrap();
        assert!((depth - 0.005).abs() < 1e-12);
        assert_eq!(n, Vec2::new(0.0, -1.0));
        assert!(b.inside(&s, Vec2::new(0.1, 0.1)).is_none());
    }
}
