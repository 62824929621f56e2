//! The one rotation between a body-fixed frame and the level frame (docs/model.md §Frames and
//! angles): `R(α) = [[cos α, −sin α], [sin α, cos α]]` for body pitch `α`, positive nose-up.
//!
//! The leg frame of every leg and the simulator's body frame are fixed to the body; the level hip
//! frame and the world are not pitched. Every turn of a point, velocity or force between the two
//! goes through here, so that the sign convention is written once.
//!
//! The vector forms are `Mat2 * Vec2` products on purpose: nalgebra computes them as
//! `(c·x + (−s)·y, s·x + c·y)`, the operations the hand-written copies these replace did, so
//! a result is bit-identical to theirs (lockstep runs are compared bit for bit).

use crate::{Mat2, Vec2};

/// `R(α)`: turns a vector of the body (leg) frame of a body pitched `pitch` into the level
/// frame.
pub fn pitch_rotation(pitch: f64) -> Mat2 {
    let (s, c) = pitch.sin_cos();
    Mat2::new(c, -s, s, c)
}

/// The leg-frame vector `p` in the level hip frame: `R(pitch)·p`.
pub fn leg_to_level(p: Vec2, pitch: f64) -> Vec2 {
    pitch_rotation(pitch) * p
}

/// The level-frame vector `p` in the leg frame of a body pitched `pitch`: `Rᵀ(pitch)·p`.
pub fn level_to_leg(p: Vec2, pitch: f64) -> Vec2 {
    let (s, c) = pitch.sin_cos();
    Mat2::new(c, s, -s, c) * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_and_leg_frames_are_inverse_rotations() {
        let p = Vec2::new(0.05, -0.2);
        let q = level_to_leg(p, 0.4);
        assert!((leg_to_level(q, 0.4) - p).norm() < 1e-15);
        // Nose up: a point straight below the hip lies behind it in the leg frame.
        assert!(level_to_leg(Vec2::new(0.0, -0.2), 0.3).x < 0.0);
        assert_eq!(pitch_rotation(0.3).transpose() * p, level_to_leg(p, 0.3));
    }

    #[test]
    fn the_products_are_the_hand_written_components_bit_for_bit() {
        for pitch in [-0.7, -0.1, 0.0, 0.05, 0.3, 1.2] {
            for p in [Vec2::new(0.05, -0.2), Vec2::new(-3.1, 40.0), Vec2::new(1e-9, 7.0)] {
                let (s, c) = f64::sin_cos(pitch);
                let by_hand = Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y);
                assert_eq!(leg_to_level(p, pitch).map(f64::to_bits), by_hand.map(f64::to_bits));
                let back = Vec2::new(c * p.x + s * p.y, c * p.y - s * p.x);
                assert_eq!(level_to_leg(p, pitch).map(f64::to_bits), back.map(f64::to_bits));
            }
        }
    }
}
