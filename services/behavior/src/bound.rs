//! One pair's bound (paper III.B, Fig. 6) and the obstacle recovery inside it (III.C), as toe
//! targets over the bound's own clock.
//!
//! Timeline, from the bound's start (each span a [`BoundConfig`] time):
//! gather → push → retract → swing → extend (touchdown expected at its end) → settle.
//! The bounding pair pushes off with PD towards the stroke's end plus a force along the leg
//! (`push_force`, N, through `τ = Jᵀ·F` and the motor model at the measured supply:
//! [`crate::legs::force_pwm`]) and any open-loop extension PWM (`push_pwm`, feed-forward),
//! retracts to about the minimum length, swings forward in the air and extends onto the next
//! tread; the supporting pair holds under its hips by force (the stance [`Impedance`] with
//! `support_push` N of normal force). The expected
//! flight of the bounding legs is from the end of the push to the end of the extension.
//!
//! An obstacle reported for a swinging leg ([`Bound::obstacle`]) replaces the rest of that
//! leg's swing with the recovery: retract to the minimum length and back from where the toe hit
//! (`back_off`), swing forward higher, step down onto the obstacle; the other diagonal's two legs
//! extend by `lift` meanwhile. One leg recovers at a time, unless both swinging legs hit at
//! once (within [`COMMON_HIT_S`]: an obstacle across both, which the observer reports for each);
//! then both recover and both supporting legs extend.

use crate::legs::{blend, Impedance, LegTarget};
use proprio_gait::{BoundConfig, Leg, RecoverConfig};
use proprio_model::motor::PdGains;
use proprio_model::Vec2;

/// Two obstacle reports on the two swinging legs this close together (s) are one obstacle
/// across both: the observer queues both in one cycle and publishes one per cycle; 10 ms
/// leaves room for a late cycle of the multi-process runs.
pub const COMMON_HIT_S: f64 = 0.01;

/// Which pair bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pair {
    Front,
    Rear,
}

impl Pair {
    pub fn contains(self, leg: Leg) -> bool {
        (leg.index() < 2) == (self == Pair::Front)
    }
}

/// A phase of the bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoundPhase {
    Gather,
    Push,
    Retract,
    Swing,
    Extend,
    Settle,
    Done,
}

/// Phase boundaries of a bound, s from its start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeline {
    pub push: f64,
    pub retract: f64,
    pub swing: f64,
    pub extend: f64,
    pub settle: f64,
    pub done: f64,
}

impl Timeline {
    pub fn of(c: &BoundConfig) -> Self {
        let push = c.gather_ms * 1e-3;
        let retract = push + c.push_ms * 1e-3;
        let swing = retract + c.retract_ms * 1e-3;
        let extend = swing + c.swing_ms * 1e-3;
        let settle = extend + c.extend_ms * 1e-3;
        let done = settle + c.settle_ms * 1e-3;
        Self { push, retract, swing, extend, settle, done }
    }

    pub fn phase(&self, t: f64) -> BoundPhase {
        match t {
            t if t < self.push => BoundPhase::Gather,
            t if t < self.retract => BoundPhase::Push,
            t if t < self.swing => BoundPhase::Retract,
            t if t < self.extend => BoundPhase::Swing,
            t if t < self.settle => BoundPhase::Extend,
            t if t < self.done => BoundPhase::Settle,
            _ => BoundPhase::Done,
        }
    }

    /// Expected flight of the bounding legs: after the push until touchdown.
    pub fn in_flight(&self, t: f64) -> bool {
        (self.retract..self.settle).contains(&t)
    }

    /// Expected touchdown, s from the bound's start.
    pub fn touchdown(&self) -> f64 {
        self.settle
    }
}

/// A recovery in progress on one leg.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Recovery {
    leg: Leg,
    /// Bound time it started, s.
    start: f64,
    /// The leg's target when it started.
    from: Vec2,
    /// Its toe (measured, level frame) when it started.
    hit: Vec2,
}

/// One bound of one pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    pub pair: Pair,
    config: BoundConfig,
    recover: RecoverConfig,
    timeline: Timeline,
    /// Every leg's target when the bound started (gather blends from these).
    from: [Vec2; 4],
    /// The bounding legs' stance depth, latched when the settle starts: where the toe stands
    /// then (a tread met before the full extension) plus `settle_preload`, at most
    /// `land_depth`, so that a landing on a tread higher than expected is not a kick.
    settle_depth: [Option<f64>; 4],
    /// Each bounding leg's recovery, by its side (`leg.index() % 2`).
    recovery: [Option<Recovery>; 2],
    /// Each bounding leg's touchdown x (level hip frame): `land_x` unless [`Bound::aim`]ed.
    land_x: [f64; 4],
}

impl Bound {
    pub fn new(pair: Pair, config: BoundConfig, recover: RecoverConfig, from: [Vec2; 4]) -> Self {
        Self {
            pair,
            config,
            recover,
            timeline: Timeline::of(&config),
            from,
            settle_depth: [None; 4],
            recovery: [None; 2],
            land_x: [config.land_x; 4],
        }
    }

    /// Aims `leg`'s touchdown at `x` (level hip frame), kept within `land_shift_max` of
    /// `land_x`; until its touchdown, the settle's start (a toe that has landed stays where it is).
    pub fn aim(&mut self, leg: Leg, x: f64, t: f64) {
        let c = &self.config;
        if self.pair.contains(leg) && t < self.timeline.settle {
            self.land_x[leg.index()] =
                x.clamp(c.land_x - c.land_shift_max, c.land_x + c.land_shift_max);
        }
    }

    /// Where `leg`'s touchdown is aimed, x in the level hip frame.
    pub fn land_x(&self, leg: Leg) -> f64 {
        self.land_x[leg.index()]
    }

    pub fn timeline(&self) -> &Timeline {
        &self.timeline
    }

    /// Watches the toes (level frame, measured) at bound time `t`: latches each bounding leg's
    /// stance depth when its settle starts.
    pub fn observe(&mut self, t: f64, toes: &[Vec2; 4]) {
        for leg in Leg::ALL {
            let l = leg.index();
            // A recovering leg settles when its step onto the obstacle is done.
            let (settle_from, most) = match self.recovery_of(leg) {
                Some(r) => (self.recovery_end(&r), self.recover.land_depth),
                None => (self.timeline.settle, self.config.land_depth),
            };
            if t >= settle_from && self.pair.contains(leg) && self.settle_depth[l].is_none() {
                self.settle_depth[l] = Some((-toes[l].y + self.config.settle_preload).min(most));
            }
        }
    }

    /// The recovery of `leg`, if it is recovering.
    fn recovery_of(&self, leg: Leg) -> Option<Recovery> {
        self.recovery[leg.index() % 2].filter(|r| r.leg == leg)
    }

    /// When the recovery's step onto the obstacle ends, s of bound time.
    fn recovery_end(&self, r: &Recovery) -> f64 {
        let c = &self.recover;
        r.start + (c.retract_ms + c.swing_ms + c.extend_ms) * 1e-3
    }

    /// The bound is over (a recovery extends it until its step is done and settled).
    pub fn done(&self, t: f64) -> bool {
        let settle = self.config.settle_ms * 1e-3;
        let end = self
            .recovery
            .iter()
            .flatten()
            .fold(self.timeline.done, |end, r| end.max(self.recovery_end(r) + settle));
        t >= end
    }

    /// An obstacle on `leg` at bound time `t`, its target `current` and its toe `hit`
    /// (measured, level frame): start its recovery if it is a swinging leg of this bound and
    /// none is under way, or if its partner's started within [`COMMON_HIT_S`] (both hit one
    /// obstacle). Returns whether it started.
    pub fn obstacle(&mut self, leg: Leg, t: f64, current: Vec2, hit: Vec2) -> bool {
        if !self.pair.contains(leg) || !self.timeline.in_flight(t) {
            return false;
        }
        let side = leg.index() % 2;
        let starts = match (self.recovery[side], self.recovery[1 - side]) {
            (None, None) => true,
            (None, Some(other)) => t - other.start <= COMMON_HIT_S,
            (Some(_), _) => false,
        };
        if starts {
            self.recovery[side] = Some(Recovery { leg, start: t, from: current, hit });
        }
        starts
    }

    /// Whether the bounding pair's swing ended within the cycle before bound time `t` (the
    /// first 2 ms of the extension: one check whatever the cycle's jitter).
    pub fn swing_ended(&self, t: f64) -> bool {
        (self.timeline.extend..self.timeline.extend + 2e-3).contains(&t)
    }

    /// Expected flight of `leg` at `t`, and the touchdown it expects (bound time).
    pub fn expectation(&self, leg: Leg, t: f64) -> (bool, Option<f64>) {
        if !self.pair.contains(leg) {
            return (false, None);
        }
        match self.recovery_of(leg) {
            Some(r) => {
                let end = self.recovery_end(&r);
                (t < end, Some(end))
            }
            None => (self.timeline.in_flight(t), Some(self.timeline.touchdown())),
        }
    }

    /// Whether `leg` is meant to stand at bound time `t`: the supporting pair throughout, a
    /// bounding leg once its settle starts (a recovering one once its step is done).
    pub fn standing(&self, leg: Leg, t: f64) -> bool {
        if !self.pair.contains(leg) {
            return true;
        }
        match self.recovery_of(leg) {
            Some(r) => t >= self.recovery_end(&r),
            None => t >= self.timeline.settle,
        }
    }

    /// The target of `leg` at bound time `t`; `deeper` m is added to the depth of the
    /// supporting pair's targets (the posture correction; the bounding pair goes where its
    /// bound takes it).
    pub fn target(&self, leg: Leg, t: f64, deeper: f64) -> LegTarget {
        let mut target = self.target_at(leg, t);
        if !self.pair.contains(leg) {
            target.toe.y -= deeper;
        }
        // The recovering leg's partner is on the other diagonal too: it extends as well.
        for r in self.recovery.iter().flatten() {
            if r.leg.bound_partner() == leg && target.impedance.is_some() {
                target.toe.y -= self.recover.lift * ((t - r.start) / 0.05).clamp(0.0, 1.0);
            }
        }
        target
    }

    fn target_at(&self, leg: Leg, t: f64) -> LegTarget {
        let c = &self.config;
        let tl = &self.timeline;
        let gains = PdGains { kp: c.kp, kd: c.kd };
        let start = Vec2::new(c.start_x, -c.start_depth);
        let l = leg.index();
        if !self.pair.contains(leg) {
            // Supporting pair: down where it stood (moving it would drag its toes off a tread),
            // pushing for normal force once gathered; lifted when the other diagonal recovers.
            let mut toe = Vec2::new(self.from[l].x, -c.start_depth);
            for r in self.recovery.iter().flatten() {
                if other_diagonal(r.leg, leg) {
                    toe.y -= self.recover.lift * ((t - r.start) / 0.05).clamp(0.0, 1.0);
                }
            }
            let toe = blend(self.from[l], toe, t / tl.push);
            let impedance = self.stance(c.support_push);
            return LegTarget { toe, gains, extend_pwm: 0.0, extend_force: 0.0, impedance };
        }
        if let Some(r) = self.recovery_of(leg) {
            return self.recovery_target(&r, t, gains);
        }
        let retracted = Vec2::new(c.start_x, -c.retract_length);
        let swing = Vec2::new(c.swing_x, -c.swing_depth);
        let land = Vec2::new(self.land_x[l], -c.land_depth);
        let mut extend_force = 0.0;
        let (toe, extend_pwm) = match tl.phase(t) {
            BoundPhase::Gather => (blend(self.from[l], start, t / tl.push), 0.0),
            BoundPhase::Push => {
                extend_force = c.push_force;
                (Vec2::new(c.start_x, -c.push_length), c.push_pwm)
            }
            BoundPhase::Retract => (retracted, 0.0),
            BoundPhase::Swing => {
                (blend(retracted, swing, (t - tl.swing) / (tl.extend - tl.swing)), 0.0)
            }
            BoundPhase::Extend => {
                (blend(swing, land, (t - tl.extend) / (tl.settle - tl.extend)), 0.0)
            }
            BoundPhase::Settle | BoundPhase::Done => {
                let depth = self.settle_depth[l].unwrap_or(c.land_depth);
                let land = Vec2::new(self.land_x[l], -depth);
                return LegTarget { impedance: self.stance(0.0), ..LegTarget::at(land, gains) };
            }
        };
        LegTarget { toe, gains, extend_pwm, extend_force, impedance: None }
    }

    /// The stance spring-damper with `push` N of extra normal force.
    fn stance(&self, push: f64) -> Option<Impedance> {
        let c = &self.config;
        Some(Impedance { kx: c.stance_kx, kz: c.stance_kz, dx: c.stance_dx, dz: c.stance_dz, push })
    }

    fn recovery_target(&self, r: &Recovery, t: f64, gains: PdGains) -> LegTarget {
        let c = &self.recover;
        let t = t - r.start;
        let (t1, t2, t3) = (
            c.retract_ms * 1e-3,
            (c.retract_ms + c.swing_ms) * 1e-3,
            (c.retract_ms + c.swing_ms + c.extend_ms) * 1e-3,
        );
        // Back from the face first: a retract that kept the swing's x pressed the toe into the
        // obstacle and pushed the body back, nose up, over its planted rear toes.
        let retracted = Vec2::new(r.from.x.min(r.hit.x - c.back_off), -c.retract_length);
        let swing = Vec2::new(c.swing_x, -c.swing_depth);
        let land = Vec2::new(c.land_x, -c.land_depth);
        let toe = if t < t1 {
            blend(r.from, retracted, t / t1)
        } else if t < t2 {
            blend(retracted, swing, (t - t1) / (t2 - t1))
        } else if t < t3 {
            blend(swing, land, (t - t2) / (t3 - t2))
        } else {
            let depth = self.settle_depth[r.leg.index()].unwrap_or(c.land_depth);
            let land = Vec2::new(c.land_x, -depth);
            return LegTarget { impedance: self.stance(0.0), ..LegTarget::at(land, gains) };
        };
        LegTarget::at(toe, gains)
    }
}

/// True if `leg` is on the other diagonal from `hit` (FL+RR and FR+RL are the diagonals).
fn other_diagonal(hit: Leg, leg: Leg) -> bool {
    (hit.trot_offset() - leg.trot_offset()).abs() > 0.25
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_gait::{BoundConfig, GaitConfig};

    fn gait() -> GaitConfig {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/gait.toml");
        proprio_config::load(path).unwrap()
    }

    /// A front bound in its swing with `back_off`, and the time 10 ms into the swing.
    fn swinging(back_off: f64) -> (Bound, RecoverConfig, f64) {
        let g = gait();
        let recover = RecoverConfig { back_off, ..g.climb.recover };
        let bound = Bound::new(Pair::Front, g.climb.bound_front, recover, [Vec2::zeros(); 4]);
        let t = bound.timeline().swing + 0.01;
        (bound, recover, t)
    }

    #[test]
    fn a_recovering_toe_backs_off_the_face_it_hit_before_it_swings() {
        let (mut bound, recover, t) = swinging(0.04);
        // The swing aimed 15 cm ahead; the toe met the obstacle's face 7 cm ahead of its hip.
        let (aim, hit) = (Vec2::new(0.15, -0.11), Vec2::new(0.07, -0.12));
        assert!(bound.obstacle(Leg::FrontRight, t, aim, hit));
        let retracted = bound.target(Leg::FrontRight, t + recover.retract_ms * 1e-3 - 1e-6, 0.0);
        assert!((retracted.toe.x - (0.07 - 0.04)).abs() < 1e-3, "{:?}", retracted.toe);
        assert!((retracted.toe.y + recover.retract_length).abs() < 1e-3, "{:?}", retracted.toe);
        // Then it swings forward over the obstacle, and its partner goes on with the bound.
        let swung = bound.target(
            Leg::FrontRight,
            t + (recover.retract_ms + recover.swing_ms) * 1e-3 - 1e-6,
            0.0,
        );
        assert!((swung.toe.x - recover.swing_x).abs() < 1e-3, "{:?}", swung.toe);
        assert!(!bound.obstacle(Leg::FrontLeft, t + 0.01, aim, hit), "one recovery at a time");
        assert!(!bound.obstacle(Leg::FrontRight, t, aim, hit), "one recovery per leg");
    }

    #[test]
    fn both_swinging_legs_hit_at_once_both_recover_and_both_supporting_legs_extend() {
        let (mut bound, recover, t) = swinging(0.04);
        let (aim, hit) = (Vec2::new(0.15, -0.11), Vec2::new(0.07, -0.12));
        let before = bound.target(Leg::RearLeft, t, 0.0).toe.y;
        assert!(bound.obstacle(Leg::FrontRight, t, aim, hit));
        assert!(bound.obstacle(Leg::FrontLeft, t + 0.001, aim, hit));
        let step = (recover.retract_ms + recover.swing_ms + recover.extend_ms) * 1e-3;
        for (leg, start) in [(Leg::FrontRight, t), (Leg::FrontLeft, t + 0.001)] {
            let retracted = bound.target(leg, start + recover.retract_ms * 1e-3 - 1e-6, 0.0);
            assert!((retracted.toe.x - 0.03).abs() < 1e-3, "{leg:?}: {:?}", retracted.toe);
            assert!(bound.expectation(leg, start + 0.05).0, "{leg:?} in flight");
            let done = start + step;
            assert!(!bound.standing(leg, done - 1e-4) && bound.standing(leg, done), "{leg:?}");
        }
        let done = t + 0.001 + step;
        for leg in [Leg::RearLeft, Leg::RearRight] {
            let lifted = bound.target(leg, t + 0.06, 0.0).toe.y;
            assert!((before - lifted - recover.lift).abs() < 1e-6, "{leg:?}: {before} {lifted}");
        }
        assert!(!bound.done(done) && bound.done(done + bound.config.settle_ms * 1e-3));
    }

    #[test]
    fn an_aimed_touchdown_is_clamped_and_kept_once_landed() {
        let g = gait();
        let config = BoundConfig { land_shift_max: 0.05, ..g.climb.bound_front };
        let mut bound = Bound::new(Pair::Front, config, g.climb.recover, [Vec2::zeros(); 4]);
        let tl = *bound.timeline();
        let mid_extend = (tl.extend + tl.settle) / 2.0;
        bound.aim(Leg::FrontLeft, config.land_x - 0.03, mid_extend);
        bound.aim(Leg::FrontRight, config.land_x + 0.2, mid_extend);
        bound.aim(Leg::RearLeft, 0.0, mid_extend);
        assert!((bound.land_x(Leg::FrontLeft) - (config.land_x - 0.03)).abs() < 1e-12);
        assert!((bound.land_x(Leg::FrontRight) - (config.land_x + 0.05)).abs() < 1e-12);
        assert_eq!(bound.land_x(Leg::RearLeft), config.land_x, "a supporting leg is not aimed");
        // The extension heads for the aim; after touchdown the aim no longer moves.
        let end = bound.target(Leg::FrontLeft, tl.settle - 1e-6, 0.0).toe.x;
        assert!((end - (config.land_x - 0.03)).abs() < 1e-3, "{end}");
        bound.aim(Leg::FrontLeft, config.land_x, tl.settle + 0.01);
        assert!((bound.land_x(Leg::FrontLeft) - (config.land_x - 0.03)).abs() < 1e-12);
        let settled = bound.target(Leg::FrontLeft, tl.settle + 0.1, 0.0).toe.x;
        assert!((settled - (config.land_x - 0.03)).abs() < 1e-12, "{settled}");
    }

    #[test]
    fn without_back_off_the_retract_is_never_ahead_of_the_toe() {
        let (mut bound, recover, t) = swinging(0.0);
        assert!(bound.obstacle(Leg::FrontLeft, t, Vec2::new(0.15, -0.11), Vec2::new(0.07, -0.12)));
        let end = t + recover.retract_ms * 1e-3 - 1e-6;
        assert!((bound.target(Leg::FrontLeft, end, 0.0).toe.x - 0.07).abs() < 1e-3);
    }
}
