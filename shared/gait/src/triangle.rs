//! The trot's toe path: an isosceles triangle in the leg frame traversed at constant speed per
//! edge (docs/model.md §Gaits, paper II.C "pre-defined reference trajectory").
//!
//! Apex `(0, −a)`, bottom corners `(±d·sin β, −d·cos β)`. The cycle starts at the middle of the
//! bottom edge `M` and visits `M → back corner B → apex A → front corner F → M`; the first and
//! last legs are stance, the two sides the expected flight. A tread trot rotates the whole
//! path about `M` by the stair slope, so the stance line follows the stairs and mid-stance
//! stays under the hip.

use crate::config::TrotConfig;
use proprio_model::{Mat2, Vec2};

/// A phase interval `[start, end)` of the cycle, as fractions in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseWindow {
    pub start: f64,
    pub end: f64,
}

impl PhaseWindow {
    /// `start ≤ phase < end`.
    pub fn contains(&self, phase: f64) -> bool {
        self.start <= phase && phase < self.end
    }

    /// Length of the window, fraction of the cycle.
    pub fn len(&self) -> f64 {
        self.end - self.start
    }

    /// True for a window of zero length.
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// The path as waypoints and the phases at which each is reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrianglePath {
    /// `M, B, A, F, M` after the slope rotation.
    waypoints: [Vec2; 5],
    /// Phase at each waypoint: `0, lift-off, apex, touchdown, 1`.
    bounds: [f64; 5],
}

impl TrianglePath {
    /// The path of `shape` rotated by `slope` rad about the bottom middle (positive raises the
    /// front). `shape` is assumed validated (segment times positive, summing to the period).
    pub fn new(shape: &TrotConfig, slope: f64) -> Self {
        let beta = shape.beta_deg.to_radians();
        let (sb, cb) = beta.sin_cos();
        let (a, d) = (shape.a, shape.d);
        let middle = Vec2::new(0.0, -d * cb);
        let raw = [
            middle,
            Vec2::new(-d * sb, -d * cb),
            Vec2::new(0.0, -a),
            Vec2::new(d * sb, -d * cb),
            middle,
        ];
        let (ss, cs) = slope.sin_cos();
        let rot = Mat2::new(cs, -ss, ss, cs);
        let waypoints = raw.map(|p| middle + rot * (p - middle));

        let t = shape.period_ms;
        let b1 = shape.stance_back_ms / t;
        let b2 = b1 + shape.swing_up_ms / t;
        let b3 = b2 + shape.swing_down_ms / t;
        Self { waypoints, bounds: [0.0, b1, b2, b3, 1.0] }
    }

    /// The toe target at `phase` in `[0, 1)`: linear along the current edge. Phases outside
    /// are wrapped.
    pub fn toe(&self, phase: f64) -> Vec2 {
        let phase = wrap_phase(phase);
        // Four segments: a linear scan is cheaper than a search.
        let mut i = 0;
        while i < 3 && phase >= self.bounds[i + 1] {
            i += 1;
        }
        let (p0, p1) = (self.bounds[i], self.bounds[i + 1]);
        let u = (phase - p0) / (p1 - p0);
        self.waypoints[i] + u * (self.waypoints[i + 1] - self.waypoints[i])
    }

    /// The toe's velocity along the path at `phase`, m per unit of phase (divide by the period
    /// for m/s).
    pub fn toe_rate(&self, phase: f64) -> Vec2 {
        let phase = wrap_phase(phase);
        let mut i = 0;
        while i < 3 && phase >= self.bounds[i + 1] {
            i += 1;
        }
        (self.waypoints[i + 1] - self.waypoints[i]) / (self.bounds[i + 1] - self.bounds[i])
    }

    /// The bottom middle, where the cycle starts.
    pub fn bottom_middle(&self) -> Vec2 {
        self.waypoints[0]
    }

    /// The back corner, reached at lift-off.
    pub fn back_corner(&self) -> Vec2 {
        self.waypoints[1]
    }

    /// The apex.
    pub fn apex(&self) -> Vec2 {
        self.waypoints[2]
    }

    /// The front corner, reached at touchdown.
    pub fn front_corner(&self) -> Vec2 {
        self.waypoints[3]
    }

    /// The three corners `B, A, F` in path order.
    pub fn corners(&self) -> [Vec2; 3] {
        [self.waypoints[1], self.waypoints[2], self.waypoints[3]]
    }

    /// Phase of lift-off (back corner).
    pub fn lift_off(&self) -> f64 {
        self.bounds[1]
    }

    /// Phase at the apex.
    pub fn apex_phase(&self) -> f64 {
        self.bounds[2]
    }

    /// Phase of touchdown (front corner).
    pub fn touchdown(&self) -> f64 {
        self.bounds[3]
    }

    /// The expected flight, lift-off to touchdown.
    pub fn flight(&self) -> PhaseWindow {
        PhaseWindow { start: self.bounds[1], end: self.bounds[3] }
    }
}

/// `phase` reduced to `[0, 1)`.
pub fn wrap_phase(phase: f64) -> f64 {
    let p = phase.rem_euclid(1.0);
    // rem_euclid of a tiny negative number rounds to exactly 1.0.
    if p >= 1.0 {
        0.0
    } else {
        p
    }
}
