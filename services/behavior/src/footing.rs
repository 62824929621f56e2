//! Footing (beyond the paper): a standing leg reaches down for ground its toe did not find.
//!
//! The body is planar, and so is the paper's robot in the sagittal view: a foot that steps onto
//! an obstacle (paper III.C) holds its side of the body up by the obstacle's height, and its
//! partner, told the same depth below the same hip, then stands in the air. That leg carries no
//! load, and the momentum observer's toe force (paper II.D, `F = J⁻ᵀ r`) says so. While a leg
//! is meant to stand and its toe has carried less than `min_load_n` for `grace_ms`, its target goes deeper at
//! `reach_rate`, at most `max_extra`; once it carries the load the extra depth comes back at
//! `relax_rate`, so that it does not ratchet up over many steps. On even treads a standing toe
//! is loaded within a few ms of touchdown and the extra stays within millimetres.
//!
//! A leg keeps its extra through a swing (its partner's foot is still on the obstacle), but the
//! ground it lands on need not be the ground it reached for: a toe that hung unloaded at a
//! riser's face reached its whole `max_extra` and then stepped onto a brick, and that extension
//! threw the body up and back. So in a stance's first loaded cycle the extra is cut to how far
//! below its target without the extra the toe found the ground, plus `landing_margin`.

use proprio_gait::{FootingConfig, Leg};

/// Each leg's extra depth and how it changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footing {
    config: FootingConfig,
    /// Extra depth below each leg's target, m (≥ 0).
    extra: [f64; 4],
    /// How long each leg has stood unloaded, s.
    unloaded: [f64; 4],
    /// Whether each leg has carried its load since it last stopped standing.
    landed: [bool; 4],
}

impl Footing {
    pub fn new(config: FootingConfig) -> Self {
        Self { config, extra: [0.0; 4], unloaded: [0.0; 4], landed: [false; 4] }
    }

    /// One cycle of `dt` s: `standing[l]` says whether leg `l` is meant to stand, `load[l]` is
    /// its toe's estimated vertical load, N (level frame, the ground pushing up positive), and
    /// `found[l]` how far below its target without the extra depth its toe stands, m (negative:
    /// above it). A leg not meant to stand keeps its extra depth until it lands again.
    pub fn step(&mut self, dt: f64, standing: [bool; 4], load: [f64; 4], found: [f64; 4]) {
        let c = &self.config;
        for l in 0..4 {
            if !standing[l] {
                self.unloaded[l] = 0.0;
                self.landed[l] = false;
                continue;
            }
            let e = &mut self.extra[l];
            if !self.landed[l] && load[l] >= c.min_load_n {
                self.landed[l] = true;
                *e = e.min(found[l].max(0.0) + c.landing_margin);
            }
            if load[l] < c.min_load_n {
                self.unloaded[l] += dt;
                if self.unloaded[l] > c.grace_ms * 1e-3 {
                    *e = (*e + c.reach_rate * dt).min(c.max_extra);
                }
            } else {
                self.unloaded[l] = 0.0;
                *e = (*e - c.relax_rate * dt).max(0.0);
            }
        }
    }

    /// Brings every leg's extra back towards zero at the relax rate (off the stairs).
    pub fn relax(&mut self, dt: f64) {
        for e in &mut self.extra {
            *e = (*e - self.config.relax_rate * dt).max(0.0);
        }
    }

    /// Forgets `leg`'s extra (it is leaving for new ground: a bound).
    pub fn reset(&mut self, leg: Leg) {
        self.extra[leg.index()] = 0.0;
        self.unloaded[leg.index()] = 0.0;
        self.landed[leg.index()] = false;
    }

    /// `leg`'s extra depth, m.
    pub fn extra(&self, leg: Leg) -> f64 {
        self.extra[leg.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONFIG: FootingConfig = FootingConfig {
        min_load_n: 8.0,
        grace_ms: 20.0,
        reach_rate: 0.3,
        relax_rate: 0.03,
        max_extra: 0.07,
        landing_margin: 0.01,
    };
    const AIR: [f64; 4] = [1.0; 4];

    #[test]
    fn an_unloaded_standing_leg_reaches_down_to_the_limit_and_a_loaded_one_comes_back() {
        let mut f = Footing::new(CONFIG);
        // Unloaded for the grace time first (a toe just touching down), then reaching.
        for _ in 0..120 {
            f.step(1e-3, [true, true, false, false], [0.0, 30.0, 0.0, 0.0], AIR);
        }
        // 100 ms of reaching at 0.3 m/s, give or take the step that crosses the grace time.
        let e = f.extra(Leg::FrontLeft);
        assert!((e - 0.03).abs() <= 0.3e-3 + 1e-12, "{e}");
        assert_eq!(f.extra(Leg::FrontRight), 0.0);
        // A leg that leaves the ground keeps what it has, whatever its load.
        f.step(1e-3, [false, true, false, false], [0.0, 30.0, 0.0, 0.0], AIR);
        assert_eq!(f.extra(Leg::FrontLeft), e);
        for _ in 0..1000 {
            f.step(1e-3, [true, false, false, false], [0.0; 4], AIR);
        }
        assert!((f.extra(Leg::FrontLeft) - CONFIG.max_extra).abs() < 1e-9);
        for _ in 0..1000 {
            f.step(1e-3, [true, false, false, false], [20.0, 0.0, 0.0, 0.0], AIR);
        }
        assert!((f.extra(Leg::FrontLeft) - (CONFIG.max_extra - 0.03)).abs() < 1e-9);
        f.relax(2.0);
        assert_eq!(f.extra(Leg::FrontLeft), 0.0);
        f.step(0.03, [true; 4], [0.0; 4], AIR);
        f.step(0.01, [true; 4], [0.0; 4], AIR);
        f.reset(Leg::RearRight);
        assert_eq!(f.extra(Leg::RearRight), 0.0);
        assert!(f.extra(Leg::RearLeft) > 0.0);
    }

    #[test]
    fn a_landing_cuts_the_extra_to_the_ground_the_toe_found() {
        let mut f = Footing::new(CONFIG);
        // Hung unloaded (at a riser's face) long enough to reach the whole extra.
        for _ in 0..1000 {
            f.step(1e-3, [true; 4], [0.0; 4], AIR);
        }
        assert_eq!(f.extra(Leg::FrontLeft), CONFIG.max_extra);
        // A swing: the extra is kept.
        f.step(1e-3, [false; 4], [0.0; 4], AIR);
        assert_eq!(f.extra(Leg::FrontLeft), CONFIG.max_extra);
        // Landed: the front-left toe on a brick 2 cm above its target without the extra, the
        // front-right on ground 3 cm below it, the rear-left where it reached (no cut), the
        // rear-right not loaded yet (no cut, and it keeps reaching).
        let found = [-0.02, 0.03, 1.0, -0.02];
        f.step(1e-3, [true; 4], [20.0, 20.0, 20.0, 0.0], found);
        // (A loaded cycle also relaxes the extra by relax_rate · dt.)
        let r = CONFIG.relax_rate * 1e-3;
        let near = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(near(f.extra(Leg::FrontLeft), CONFIG.landing_margin - r));
        assert!(near(f.extra(Leg::FrontRight), 0.03 + CONFIG.landing_margin - r));
        assert!(near(f.extra(Leg::RearLeft), CONFIG.max_extra - r));
        assert_eq!(f.extra(Leg::RearRight), CONFIG.max_extra);
        // Only the stance's first loaded cycle cuts: standing on, the extra relaxes as before.
        f.step(1e-3, [true; 4], [20.0; 4], [-0.05; 4]);
        assert!(near(f.extra(Leg::FrontLeft), CONFIG.landing_margin - 2.0 * r));
        assert!(near(f.extra(Leg::RearLeft), CONFIG.max_extra - 2.0 * r));
        // The rear-right's first loaded cycle came now.
        assert!(near(f.extra(Leg::RearRight), CONFIG.landing_margin - r));
    }
}
