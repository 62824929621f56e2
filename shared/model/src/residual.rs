//! Observer residuals, paper eqs. 6–7: the mean absolute difference of the two motors between
//! the expected state (offline reference or online prediction) and the measurement.

use crate::{LegState, Vec2};

/// `r_θ` (rad) and `r_θ̇` (rad/s) of one leg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Residual {
    pub pos: f64,
    pub vel: f64,
}

/// Mean absolute difference over the two motors, `(|a0 − b0| + |a1 − b1|)/2`.
pub fn mean_abs_diff(expected: Vec2, measured: Vec2) -> f64 {
    0.5 * ((expected[0] - measured[0]).abs() + (expected[1] - measured[1]).abs())
}

/// Eqs. 6–7 for one leg.
pub fn residual(expected: &LegState, measured: &LegState) -> Residual {
    Residual {
        pos: mean_abs_diff(expected.theta, measured.theta),
        vel: mean_abs_diff(expected.dtheta, measured.dtheta),
    }
}
