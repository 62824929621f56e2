//! The staircase as the legs feel it: the riser position and tread height of each step, hence
//! rise and run, estimated from proprioception alone (encoders through the leg kinematics, the
//! IMU's pitch, the momentum observer's toe loads), with no camera or map. Beyond the paper,
//! whose climb replays numbers tuned for one staircase; its premise (I) is that the legs "feel
//! the object".
//!
//! The sagittal model is the simulator's and the behavior's: a rigid body with its hips at
//! `±hip_x` from its centre, pitch positive nose up, toes given in the *level hip frame* (x
//! ahead of the hip along the ground, y up, origin on the hip axis).
//!
//! Four measurements, each in one place here:
//! - **Leg odometry** ([`Terrain::step`]): a standing, loaded toe that grips does not move in
//!   the world, so the body's centre moves by minus the motion of the toe relative to it (the
//!   toe in the level frame plus its hip's `±hip_x·cos(pitch)`). Of the toes that stood in
//!   this cycle and the last, those within [`GRIP_MARGIN`] of the least traction ratio |Fx|/Fz
//!   (the momentum observer's toe force) are averaged: a toe slides once that ratio reaches the friction
//!   coefficient, and on the stairs a front toe landed near a nosing slides back several
//!   centimetres while it carries load. In a trot's flight (no toe standing) the body keeps the
//!   mean velocity of the last supported cycles ([`CARRY_CYCLES`]), as a ballistic body does.
//! - **A riser contact** ([`Terrain::riser_contact`], a stair detection): the toe stopped by the
//!   riser face; the face stands one toe radius ahead of the toe's centre. A leg feels the
//!   riser of the step after the one its pair stands on, unless its toe is more than half a
//!   rise below that pair's tread: then the pair slid back off the nosing and met the riser of
//!   the tread it left.
//!   The face is where the front pair felt it; the rear pair's contacts, a tread and a half of
//!   odometry later, count only where the front pair felt none ([`Step::face`]).
//! - **A landing** ([`Terrain::landed`], a bound's end): the pair's toes stand on the next
//!   tread. Its height is the body's height, taken from the *other* pair (on ground already
//!   known: the floor is 0), plus the hip offset `±hip_x·sin(pitch)` and the toe's depth. A
//!   landing less than [`SAME_LEVEL_M`] above the pair's old tread is a bound that did not
//!   climb, not a new step.
//! - **A walk-up** ([`Terrain::walked_up`], in a trot): the rear pair's toes, both standing and
//!   loaded, as high as the next tread the front pair measured (within half its rise): a riser
//!   low enough for the trot's swing was climbed without a bound.
//!
//! Each quantity is the running mean of its measurements ([`Mean`]) with its standard error;
//! rise is the difference of consecutive tread heights, run of consecutive riser positions.
//! Nothing allocates after [`Terrain::new`] but [`Terrain::estimates`] (for reports): at most
//! [`MAX_STEPS`] steps are kept.

use proprio_model::{pitch_rotation, Vec2};
use serde::{Deserialize, Serialize};

/// Steps remembered (the survey's longest staircase has 12; higher ones are not estimated).
pub const MAX_STEPS: usize = 32;
/// The toe's radius, m (the simulated robot's, `contact.toe_radius`): the riser face is this
/// far ahead of the toe's centre at contact.
pub const TOE_RADIUS_M: f64 = 0.01;
/// A landing less than this above the pair's old tread stayed on it, m: well below the lowest
/// building riser (about 0.10 m), well above one landing's scatter (a centimetre).
pub const SAME_LEVEL_M: f64 = 0.04;
/// The spread assumed for a single measurement, m: its uncertainty while it is alone, and the
/// floor of the sample spread after (a few samples can agree by chance).
pub const PRIOR_SD_M: f64 = 0.02;
/// Standing toes whose traction ratio |Fx|/Fz is within this of the least are averaged in leg
/// odometry. Toes that all slide, as when the trot's start moves the front toes ahead and the
/// rear ones back, all stand at the friction coefficient, and their mean cancels; one slipping
/// toe among gripping ones stands far above them (on the simulated stairs a front toe landed
/// near a nosing slides back at 0.5-1.0 while the rear ones grip at 0.1-0.3). The least alone
/// moved the felt first riser 4.5 cm ahead on such a start; 0.03-0.2 did as well as 0.1 over
/// ten survey cases' 2 s windows.
pub const GRIP_MARGIN: f64 = 0.1;
/// A flight (no toe standing) carries the body's mean velocity over this many supported cycles
/// before it, 60 ms at the loop's 1 kHz: the body's horizontal velocity does not change in the
/// air. On the simulated tread trot, which flies for about 0.1 s twice a stride, the body's
/// displacement over 2 s windows of ten survey cases was within 1 cm of the truth in 50 % of
/// windows against 19 % with nothing carried (30 cycles 46 %, 100 34 %: the velocity of the
/// push's end, or of the whole stance, is not the flight's).
pub const CARRY_CYCLES: usize = 60;
/// A flight longer than this carries nothing further, s: the trot's flights last about 0.1 s,
/// and a body with no toe loaded for longer is lying on something, not flying.
pub const MAX_FLIGHT_S: f64 = 0.25;
/// Below this load a standing toe is not trusted, N: a toe meant to stand carries 10–30 N once
/// on the ground, and a few newtons while it touches down or lifts off.
pub const MIN_LOAD_N: f64 = 8.0;

/// A running mean and its standard error (Welford's algorithm).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Mean {
    /// Measurements so far.
    pub n: u32,
    /// Their mean (meaningless while `n == 0`).
    pub mean: f64,
    /// Sum of squared deviations from the mean.
    m2: f64,
}

impl Mean {
    /// Adds one measurement.
    pub fn add(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / f64::from(self.n);
        self.m2 += d * (x - self.mean);
    }

    /// The mean, if there is a measurement.
    pub fn value(&self) -> Option<f64> {
        (self.n > 0).then_some(self.mean)
    }

    /// Standard error of the mean, m: [`PRIOR_SD_M`] for one measurement, then the sample's
    /// spread (at least the prior's) over √n.
    pub fn sd(&self) -> Option<f64> {
        match self.n {
            0 => None,
            1 => Some(PRIOR_SD_M),
            n => {
                let var = self.m2 / f64::from(n - 1);
                Some(var.sqrt().max(PRIOR_SD_M) / f64::from(n).sqrt())
            }
        }
    }
}

/// What is known of one step: its riser's position and its tread's height.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Step {
    /// World x of the riser face as the front pair felt it, m from where the body's centre
    /// started.
    pub riser_x: Mean,
    /// The same as the rear pair felt it. The rear pair meets a riser a tread and a half of
    /// odometry after the front pair did, and the front pair's next riser came between: its
    /// contacts stand apart, and [`Step::face`] takes them only where the front pair felt none.
    #[serde(default)]
    pub rear_riser_x: Mean,
    /// Height of the tread above the floor the robot started on, m.
    pub tread_z: Mean,
}

impl Step {
    /// The riser face's estimate: the front pair's contacts, or the rear pair's where the
    /// front pair felt none (its contact missed, or a riser met after the rear pair slid back).
    pub fn face(&self) -> &Mean {
        if self.riser_x.n > 0 {
            &self.riser_x
        } else {
            &self.rear_riser_x
        }
    }
}

/// One step's estimate in the terms of a staircase, each with its standard error, m; `None`
/// where nothing was measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepEstimate {
    /// Step number, 1 for the first above the floor.
    pub step: usize,
    /// Its riser face, m ahead of where the body's centre started.
    pub riser_x: Option<f64>,
    pub riser_x_sd: Option<f64>,
    /// Its tread above the floor, m.
    pub tread_z: Option<f64>,
    pub tread_z_sd: Option<f64>,
    /// This tread above the one below, m.
    pub rise: Option<f64>,
    pub rise_sd: Option<f64>,
    /// From this riser to the next, m (the tread's depth).
    pub run: Option<f64>,
    pub run_sd: Option<f64>,
}

/// One cycle's proprioception.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proprioception {
    /// Time since the last cycle, s.
    pub dt: f64,
    /// Each toe in the level hip frame (measured, through the kinematics and the IMU), m.
    pub toes: [Vec2; 4],
    /// Body pitch, rad, nose up positive.
    pub pitch: f64,
    /// Which legs the gait means to stand.
    pub standing: [bool; 4],
    /// Each toe's vertical load (level frame, the ground pushing up positive), N.
    pub load: [f64; 4],
    /// Each toe's horizontal force (level frame, the ground pushing forward positive), N.
    pub traction: [f64; 4],
    /// Whether the gait is a trot, whose strides fly: a cycle with no toe standing is then a
    /// flight. In a bound, the pair that lifts off leaves the other on the ground with a few
    /// newtons, the body rocking over it, not flying.
    pub trotting: bool,
}

/// The estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    hip_x: f64,
    /// Body centre's world x, m.
    x: f64,
    /// Each leg's toe x from the body centre in the last cycle, and whether it stood, loaded.
    last_q: [f64; 4],
    last_trusted: [bool; 4],
    /// The step each pair stands on (0: the floor): front, rear.
    on: [usize; 2],
    /// `steps[k - 1]` is step k.
    steps: [Step; MAX_STEPS],
    /// Riser contacts and landings taken into the steps so far.
    measurements: u64,
    /// The body's motion and the time of each of the last [`CARRY_CYCLES`] supported cycles
    /// (a ring, `recent_next` the oldest), m and s.
    recent: [(f64, f64); CARRY_CYCLES],
    recent_next: usize,
    /// How long no toe has stood, s.
    flight_s: f64,
}

/// 0 for the front pair (legs 0 and 1), 1 for the rear.
fn pair(leg: usize) -> usize {
    usize::from(leg >= 2)
}

impl Terrain {
    /// An estimator for a body with its hips `hip_x` m ahead of and behind its centre, on the
    /// floor at x = 0.
    pub fn new(hip_x: f64) -> Self {
        Self {
            hip_x,
            x: 0.0,
            last_q: [0.0; 4],
            last_trusted: [false; 4],
            on: [0; 2],
            steps: [Step::default(); MAX_STEPS],
            measurements: 0,
            recent: [(0.0, 0.0); CARRY_CYCLES],
            recent_next: 0,
            flight_s: 0.0,
        }
    }

    /// The hip of `leg` from the body centre, world frame.
    fn hip(&self, leg: usize, pitch: f64) -> Vec2 {
        let s = if leg < 2 { self.hip_x } else { -self.hip_x };
        // `R(pitch)·(s, 0)`, as its first column scaled: the same two products, no added zeros.
        pitch_rotation(pitch).column(0) * s
    }

    /// Height of the tread `leg`'s pair stands on, m.
    fn ground(&self, leg: usize) -> f64 {
        self.tread_height(self.on[pair(leg)]).unwrap_or(0.0)
    }

    /// Height of tread `k` (0: the floor), m; `None` while it was never measured.
    fn tread_height(&self, k: usize) -> Option<f64> {
        match k {
            0 => Some(0.0),
            k => self.steps.get(k - 1)?.tread_z.value(),
        }
    }

    /// One cycle of leg odometry: the body moves by minus the mean motion of the standing toes
    /// that grip best, those with a traction ratio |Fx|/Fz within [`GRIP_MARGIN`] of the least
    /// (a toe slides when that ratio reaches the friction coefficient, which is not known, so
    /// the toes furthest from it are trusted); with none standing in a trot, a flight, by the
    /// mean velocity of the last [`CARRY_CYCLES`] supported cycles, for at most
    /// [`MAX_FLIGHT_S`]. With none standing in a bound, not at all.
    pub fn step(&mut self, p: &Proprioception) {
        let trusted: [bool; 4] = std::array::from_fn(|l| p.standing[l] && p.load[l] >= MIN_LOAD_N);
        // Each toe from the body centre: a pitching body turns its hips about the centre.
        let q: [f64; 4] = std::array::from_fn(|l| p.toes[l].x + self.hip(l, p.pitch).x);
        let both: [bool; 4] = std::array::from_fn(|l| trusted[l] && self.last_trusted[l]);
        let ratio: [f64; 4] = std::array::from_fn(|l| p.traction[l].abs() / p.load[l]);
        let least = (0..4).filter(|&l| both[l]).map(|l| ratio[l]).fold(f64::INFINITY, f64::min);
        let (mut dx, mut n) = (0.0, 0u32);
        for l in (0..4).filter(|&l| both[l] && ratio[l] <= least + GRIP_MARGIN) {
            dx += self.last_q[l] - q[l];
            n += 1;
        }
        let grip = (n > 0).then(|| dx / f64::from(n));
        match grip {
            Some(dx) => {
                self.x += dx;
                self.flight_s = 0.0;
                self.recent[self.recent_next] = (dx, p.dt);
                self.recent_next = (self.recent_next + 1) % CARRY_CYCLES;
            }
            None => {
                self.flight_s += p.dt;
                if p.trotting && self.flight_s <= MAX_FLIGHT_S {
                    let (dx, dt) =
                        self.recent.iter().fold((0.0, 0.0), |(x, t), r| (x + r.0, t + r.1));
                    if dt > 0.0 {
                        self.x += dx / dt * p.dt;
                    }
                }
            }
        }
        self.last_q = q;
        self.last_trusted = trusted;
    }

    /// World x of `leg`'s toe at `toe` (level frame), m.
    fn toe_x(&self, leg: usize, toe: Vec2, pitch: f64) -> f64 {
        self.x + self.hip(leg, pitch).x + toe.x
    }

    /// A riser contact (stair detection) of `leg`, the toes at `toes` (level frame) with
    /// vertical loads `load`, N. A toe that meets a riser lower than half the rise below the
    /// tread its pair is believed on (its height from the other pair's, as for a landing) met
    /// that tread's own riser: the pair slid back off its nosing and stands a step lower. A
    /// brick on the tread is met above the tread, and a lower contact is not a brick's.
    pub fn riser_contact(&mut self, leg: usize, toes: &[Vec2; 4], load: &[f64; 4], pitch: f64) {
        let p = pair(leg);
        if self.below_tread(leg, toes, load, pitch) {
            self.on[p] -= 1;
        }
        let k = self.on[p] + 1;
        if k <= MAX_STEPS {
            let x = self.toe_x(leg, toes[leg], pitch) + TOE_RADIUS_M;
            let step = &mut self.steps[k - 1];
            if p == 0 {
                step.riser_x.add(x)
            } else {
                step.rear_riser_x.add(x)
            }
            self.measurements += 1;
        }
    }

    /// Whether `leg`'s toe at `toes[leg]` (level frame; the loads `load`, N, as for
    /// [`Self::riser_contact`]) stands more than half a rise below the tread its pair is
    /// believed on. False on the floor or while that tread's height is unknown.
    pub fn below_tread(&self, leg: usize, toes: &[Vec2; 4], load: &[f64; 4], pitch: f64) -> bool {
        let on = self.on[pair(leg)];
        if on == 0 {
            return false;
        }
        let below = self.tread_height(on - 1).unwrap_or(0.0);
        self.tread_height(on)
            .is_some_and(|tread| self.toe_z(leg, toes, load, pitch) < tread - 0.5 * (tread - below))
    }

    /// The front (`front`) or rear pair ended a bound, the toes at `toes` (level frame) with
    /// vertical loads `load`, N: the tread its toes stand on is measured against the other
    /// pair's. Returns the step the pair now stands on.
    pub fn landed(&mut self, front: bool, toes: &[Vec2; 4], load: &[f64; 4], pitch: f64) -> usize {
        let p = usize::from(!front);
        let z = self.pair_tread_z(front, toes, load, pitch);
        let k = self.on[p] + 1;
        if z - self.ground(2 * p) < SAME_LEVEL_M || k > MAX_STEPS {
            return self.on[p];
        }
        self.steps[k - 1].tread_z.add(z);
        self.measurements += 1;
        self.on[p] = k;
        k
    }

    /// In a trot, the rear pair's toes both standing (`standing`) and loaded at `toes`: if they
    /// stand on the next tread, as high as the front pair measured it when it landed there
    /// (within half the rise below it), the rear pair walked up its riser without a bound (a
    /// low riser that the trot's swing clears), and now stands on that tread. Returns whether
    /// it did. A brick on the tread (a few centimetres) stays well below half a rise.
    pub fn walked_up(
        &mut self,
        toes: &[Vec2; 4],
        load: &[f64; 4],
        standing: &[bool; 4],
        pitch: f64,
    ) -> bool {
        let k = self.on[1] + 1;
        if k > self.on[0] || ![2, 3].iter().all(|&l| standing[l] && load[l] >= MIN_LOAD_N) {
            return false;
        }
        let Some(next) = self.steps.get(k - 1).and_then(|s| s.tread_z.value()) else {
            return false;
        };
        let z = self.pair_tread_z(false, toes, load, pitch);
        let ground = self.ground(2);
        if next - ground < SAME_LEVEL_M || z < next - 0.5 * (next - ground) {
            return false;
        }
        self.steps[k - 1].tread_z.add(z);
        self.measurements += 1;
        self.on[1] = k;
        true
    }

    /// Height of the tread the front (`front`) or rear pair's toes at `toes` stand on, from
    /// the other pair's. Both of the pair's toes count, the bound having set them down (their
    /// load at the end of a settle is often a few newtons only, the pitched body resting on
    /// the other pair).
    fn pair_tread_z(&self, front: bool, toes: &[Vec2; 4], load: &[f64; 4], pitch: f64) -> f64 {
        let legs = if front { [0, 1] } else { [2, 3] };
        legs.iter().map(|&l| self.toe_z(l, toes, load, pitch)).sum::<f64>() / 2.0
    }

    /// Height of `leg`'s toe at `toes[leg]` above the starting floor, from the other pair's
    /// toes standing on their known tread.
    fn toe_z(&self, leg: usize, toes: &[Vec2; 4], load: &[f64; 4], pitch: f64) -> f64 {
        let others = if leg < 2 { [2, 3] } else { [0, 1] };
        // The other pair's loaded toes give the body's height (both, if neither is loaded:
        // the body rests on them whatever the estimate says).
        let any_loaded = others.iter().any(|&l| load[l] >= MIN_LOAD_N);
        let (sum, n) = others
            .into_iter()
            .filter(|&l| !any_loaded || load[l] >= MIN_LOAD_N)
            .map(|l| self.ground(l) - toes[l].y - self.hip(l, pitch).y)
            .fold((0.0, 0.0), |(s, n), z| (s + z, n + 1.0));
        sum / n + self.hip(leg, pitch).y + toes[leg].y
    }

    /// The step each pair stands on: front, rear (0 is the floor).
    pub fn standing_on(&self) -> [usize; 2] {
        self.on
    }

    /// The nearest a toe of `leg` may stand to the edge of the tread its pair stands on, as
    /// the least x of the toe in the level frame at body pitch `pitch`: `margin` m ahead of that
    /// tread's nosing (its riser's face, where the tread begins). `None` on the floor or while
    /// the tread's riser was never felt.
    pub fn nosing_limit(&self, leg: usize, pitch: f64, margin: f64) -> Option<f64> {
        let k = self.on[pair(leg)];
        let nosing = self.steps.get(k.checked_sub(1)?)?.face().value()?;
        Some(nosing + margin - self.x - self.hip(leg, pitch).x)
    }

    /// How far the toe of `leg` at `toe` (level frame) stands past the face of the riser its
    /// pair is to climb next, as felt, m (negative: short of it). `None` while that riser was
    /// never felt.
    pub fn past_next_riser(&self, leg: usize, toe: Vec2, pitch: f64) -> Option<f64> {
        Some(toe.x - self.next_riser_ahead(leg, pitch)?)
    }

    /// The felt face of the riser `leg`'s pair climbs next, as an x in the level hip frame of
    /// `leg` at body pitch `pitch`, m (negative: behind the hip). `None` while it was never
    /// felt.
    pub fn next_riser_ahead(&self, leg: usize, pitch: f64) -> Option<f64> {
        let face = self.steps.get(self.on[pair(leg)])?.face().value()?;
        Some(face - self.x - self.hip(leg, pitch).x)
    }

    /// Whether the toe of `leg` at `toe` (level frame) stands within `tolerance` m of where a toe
    /// touching the face of the riser its pair climbs next stands (one toe radius short of the
    /// face, as felt). False while that riser was never felt.
    pub fn at_next_riser(&self, leg: usize, toe: Vec2, pitch: f64, tolerance: f64) -> bool {
        self.past_next_riser(leg, toe, pitch)
            .is_some_and(|past| (past + TOE_RADIUS_M).abs() < tolerance)
    }

    /// Riser contacts and landings taken in so far: it changes exactly when an estimate does.
    pub fn measurements(&self) -> u64 {
        self.measurements
    }

    /// Step `k` (1-based) as measured, if `k` is within [`MAX_STEPS`].
    pub fn raw_step(&self, k: usize) -> Option<&Step> {
        self.steps.get(k.checked_sub(1)?)
    }

    /// The highest step anything was measured of (0 when none).
    pub fn known_steps(&self) -> usize {
        self.steps.iter().rposition(|s| s.face().n > 0 || s.tread_z.n > 0).map_or(0, |i| i + 1)
    }

    /// The body centre's world x from odometry, m.
    pub fn body_x(&self) -> f64 {
        self.x
    }

    /// Step `k` (1-based) in terms of rise and run, if anything is known of it.
    pub fn estimate(&self, k: usize) -> Option<StepEstimate> {
        let s = self.steps.get(k.checked_sub(1)?)?;
        if s.face().n == 0 && s.tread_z.n == 0 {
            return None;
        }
        let both = |a: &Mean, b: Option<&Mean>, f: fn(f64, f64) -> f64| match b {
            Some(b) => a.value().zip(b.value()).map(|(x, y)| (f(x, y), a.sd(), b.sd())),
            None => None,
        };
        let floor = Mean { n: 1, mean: 0.0, m2: 0.0 };
        let below = if k == 1 { Some(&floor) } else { Some(&self.steps[k - 2].tread_z) };
        let rise = both(&s.tread_z, below, |z, zb| z - zb);
        // The floor's height is known exactly: only this tread's error counts for step 1.
        let rise_sd =
            rise.and_then(|(_, a, b)| if k == 1 { a } else { a.zip(b).map(|(a, b)| a.hypot(b)) });
        let run = both(s.face(), self.steps.get(k).map(Step::face), |x, xn| xn - x);
        Some(StepEstimate {
            step: k,
            riser_x: s.face().value(),
            riser_x_sd: s.face().sd(),
            tread_z: s.tread_z.value(),
            tread_z_sd: s.tread_z.sd(),
            rise: rise.map(|r| r.0),
            rise_sd,
            run: run.map(|r| r.0),
            run_sd: run.and_then(|(_, a, b)| a.zip(b).map(|(a, b)| a.hypot(b))),
        })
    }

    /// Every step something is known of, lowest first (for reports; allocates).
    pub fn estimates(&self) -> Vec<StepEstimate> {
        (1..=MAX_STEPS).map_while(|k| self.estimate(k)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_and_their_errors() {
        let mut m = Mean::default();
        assert_eq!(m.value(), None);
        assert_eq!(m.sd(), None);
        m.add(1.0);
        assert_eq!(m.sd(), Some(PRIOR_SD_M));
        m.add(3.0);
        assert_eq!(m.value(), Some(2.0));
        // Sample sd √2, over √2.
        assert!((m.sd().unwrap() - 1.0).abs() < 1e-12);
    }

    /// A body walking at 0.3 m/s on toes that stand still in the world.
    #[test]
    fn odometry_follows_standing_toes_and_landings_measure_treads() {
        let hip_x = 0.21;
        let mut t = Terrain::new(hip_x);
        let dt = 1e-3;
        let walk = |t: &mut Terrain, from: f64, load: [f64; 4]| {
            for i in 1..=1000 {
                let x = from + 0.3 * dt * f64::from(i);
                let toes = [Vec2::new(0.1 - x, -0.22); 4];
                let p = Proprioception {
                    dt,
                    toes,
                    pitch: 0.0,
                    standing: [true; 4],
                    load,
                    traction: [0.0; 4],
                    trotting: true,
                };
                t.step(&p);
            }
        };
        walk(&mut t, 0.0, [20.0; 4]);
        // The first cycle has no last toe: 999 cycles of motion.
        assert!((t.body_x() - 0.2997).abs() < 1e-9, "{}", t.body_x());
        // Unloaded toes count for nothing: a flight, carried at the walk's velocity for
        // MAX_FLIGHT_S (to within a cycle) and no further.
        walk(&mut t, 0.3, [0.0; 4]);
        let carried = 0.2997 + 0.3 * MAX_FLIGHT_S;
        assert!((t.body_x() - carried).abs() <= 0.3 * dt + 1e-9, "{}", t.body_x());
        t.x = 0.2997;
        // A front toe stopped 0.05 ahead of its hip: the riser is there plus the toe radius.
        t.riser_contact(0, &[Vec2::new(0.05, -0.15); 4], &[20.0; 4], 0.0);
        let e = t.estimate(1).unwrap();
        let riser = t.body_x() + hip_x + 0.05 + TOE_RADIUS_M;
        assert!((e.riser_x.unwrap() - riser).abs() < 1e-9);
        assert_eq!((e.rise, e.run), (None, None));
        // The front pair lands 0.15 up, the body pitched so that the front hips are higher,
        // the rear toes 0.22 below their hips on the floor.
        let pitch = (0.15f64 / (2.0 * hip_x)).asin();
        let front_hip_z = 0.22 + 2.0 * hip_x * pitch.sin();
        let front = Vec2::new(0.1, 0.15 - front_hip_z);
        let toes = [front, front, Vec2::new(0.1, -0.22), Vec2::new(0.1, -0.22)];
        assert_eq!(t.landed(true, &toes, &[20.0; 4], pitch), 1);
        let e = t.estimate(1).unwrap();
        assert!((e.rise.unwrap() - 0.15).abs() < 1e-9, "{e:?}");
        assert_eq!(e.rise_sd, Some(PRIOR_SD_M));
        // The same landing again stays on that tread, and a rear landing on the floor is none.
        assert_eq!(t.landed(true, &toes, &[0.0; 4], pitch), 1);
        assert_eq!(t.landed(false, &toes, &[20.0; 4], pitch), 0);
        assert_eq!(t.standing_on(), [1, 0]);
        // The front toes stand on tread 1: at least 3 cm past its nosing; the rear on the floor.
        let limit = t.nosing_limit(0, pitch, 0.03).unwrap();
        assert!((t.toe_x(0, Vec2::new(limit, 0.0), pitch) - riser - 0.03).abs() < 1e-9);
        assert_eq!(t.nosing_limit(2, pitch, 0.03), None);
        // The rear pair's next riser is step 1's: a rear toe 0.02 past its face.
        let past = t.past_next_riser(2, Vec2::new(riser + 0.02 - t.body_x() + hip_x, 0.0), 0.0);
        assert!((past.unwrap() - 0.02).abs() < 1e-9, "{past:?}");
        // The same face in the rear hip's level frame.
        let ahead = t.next_riser_ahead(2, 0.0).unwrap();
        assert!((ahead - (riser - t.body_x() + hip_x)).abs() < 1e-9, "{ahead}");
        // Step 2's riser is not felt yet.
        assert_eq!(t.past_next_riser(0, Vec2::new(0.0, 0.0), 0.0), None);
        assert_eq!(t.next_riser_ahead(0, 0.0), None);
        // A riser and a tread taken; the landings that climbed nothing are no measurement.
        assert_eq!((t.measurements(), t.known_steps()), (2, 1));
        // The next riser 0.26 further gives the first step's run: the front toe meets it
        // 2 cm above tread 1 (the rear toes on the floor, level).
        t.x += 0.26;
        let level = [Vec2::new(0.05, -0.05), Vec2::new(0.05, -0.05), toes[2], toes[3]];
        t.riser_contact(1, &level, &[20.0; 4], 0.0);
        assert_eq!(t.standing_on(), [1, 0]);
        let e = t.estimate(1).unwrap();
        assert!((e.run.unwrap() - 0.26).abs() < 1e-9, "{e:?}");
        assert_eq!(t.estimates().len(), 2);
        assert_eq!((t.measurements(), t.known_steps()), (3, 2));
        assert_eq!(t.raw_step(2).map(|s| s.riser_x.n), Some(1));
        assert_eq!(t.raw_step(0), None);
    }

    #[test]
    fn odometry_trusts_the_toe_that_grips_and_carries_the_velocity_through_a_flight() {
        let hip_x = 0.21;
        let mut t = Terrain::new(hip_x);
        let (dt, v) = (1e-3, 0.3);
        // The body walks at v on toes 0 and 3; toe 3 slides back 0.2 m/s in the world while
        // the ground pushes it forward with 12 N on 20 N of load, toe 0 grips with 2 N.
        let mut slid = 0.0;
        for i in 0..200 {
            let x = v * dt * f64::from(i);
            slid += 0.2 * dt;
            let mut toes = [Vec2::new(0.1 - x, -0.22); 4];
            toes[3].x = 0.1 - x - slid;
            let p = Proprioception {
                dt,
                toes,
                pitch: 0.0,
                standing: [true, false, false, true],
                load: [20.0; 4],
                traction: [-2.0, 0.0, 0.0, 12.0],
                trotting: true,
            };
            t.step(&p);
        }
        let walked = v * dt * 199.0;
        assert!((t.body_x() - walked).abs() < 1e-9, "{}", t.body_x());
        // A flight of 0.1 s: the toes unloaded, the body carried on at v.
        let flight = |t: &mut Terrain, ms: u32, trotting: bool| {
            for _ in 0..ms {
                let p = Proprioception {
                    dt,
                    toes: [Vec2::new(0.0, -0.2); 4],
                    pitch: 0.0,
                    standing: [true; 4],
                    load: [1.0; 4],
                    traction: [0.0; 4],
                    trotting,
                };
                t.step(&p);
            }
        };
        flight(&mut t, 100, true);
        assert!((t.body_x() - walked - 0.1 * v).abs() < 1e-9, "{}", t.body_x());
        // Lying on something: no further than MAX_FLIGHT_S carries it.
        flight(&mut t, 1000, true);
        // (To within the one cycle that the sum of the cycles' times rounds about.)
        let carried = MAX_FLIGHT_S * v;
        assert!((t.body_x() - walked - carried).abs() <= v * dt + 1e-9, "{}", t.body_x());
        // In a bound, no toe standing is not a flight: nothing is carried.
        let before = t.body_x();
        t.step(&Proprioception {
            dt,
            toes: [Vec2::new(0.1, -0.22); 4],
            pitch: 0.0,
            standing: [true; 4],
            load: [20.0; 4],
            traction: [0.0; 4],
            trotting: true,
        });
        flight(&mut t, 50, false);
        assert_eq!(t.body_x(), before);
    }

    #[test]
    fn a_rear_pair_standing_as_high_as_the_next_tread_walked_up_and_one_on_a_brick_did_not() {
        let mut t = Terrain::new(0.21);
        // Level body; the front pair lands 0.12 m up (toes 0.12 m below their hips, the rear
        // toes 0.24 m below theirs on the floor).
        let toes = |front: f64, rear: f64| {
            [
                Vec2::new(0.0, -front),
                Vec2::new(0.0, -front),
                Vec2::new(0.0, -rear),
                Vec2::new(0.0, -rear),
            ]
        };
        assert_eq!(t.landed(true, &toes(0.12, 0.24), &[20.0; 4], 0.0), 1);
        let standing = [true; 4];
        // The rear toes 3 cm up (a brick): still on the floor.
        assert!(!t.walked_up(&toes(0.12, 0.21), &[20.0; 4], &standing, 0.0));
        // Level with the front's tread, but one rear toe unloaded or in the air: not trusted.
        let mut light = [20.0; 4];
        light[3] = 2.0;
        assert!(!t.walked_up(&toes(0.12, 0.12), &light, &standing, 0.0));
        let mut swinging = standing;
        swinging[2] = false;
        assert!(!t.walked_up(&toes(0.12, 0.12), &[20.0; 4], &swinging, 0.0));
        assert_eq!(t.standing_on(), [1, 0]);
        // Within half the rise below it, both standing and loaded: the rear pair is on tread 1.
        assert!(t.walked_up(&toes(0.12, 0.135), &[20.0; 4], &standing, 0.0));
        assert_eq!(t.standing_on(), [1, 1]);
        let z = t.raw_step(1).unwrap().tread_z;
        assert_eq!(z.n, 2);
        // Not past the front pair: nothing more to walk up to.
        assert!(!t.walked_up(&toes(0.12, 0.0), &[20.0; 4], &standing, 0.0));
    }

    /// A rear pair believed on tread 1 whose toe meets a riser 8 cm below that tread slid
    /// back off its nosing: it stands on the floor again and the contact is tread 1's riser.
    /// One met above the tread (a brick on it) changes nothing.
    #[test]
    fn a_riser_met_below_the_tread_a_pair_is_believed_on_puts_it_a_step_lower() {
        let hip_x = 0.21;
        let mut t = Terrain::new(hip_x);
        t.steps[0].riser_x.add(0.5);
        t.steps[0].tread_z.add(0.15);
        t.steps[1].riser_x.add(0.76);
        t.steps[1].tread_z.add(0.30);
        t.on = [2, 1];
        // The front toes stand 0.22 below their hips on tread 2, the body level.
        let front = Vec2::new(0.0, -0.22);
        // A rear toe 0.05 above tread 1: a brick's face; the contact is riser 2's.
        let brick = [front, front, Vec2::new(0.05, 0.15 + 0.05 - 0.52), Vec2::new(0.0, -0.22)];
        t.riser_contact(2, &brick, &[20.0; 4], 0.0);
        assert_eq!(t.standing_on(), [2, 1]);
        assert_eq!(t.raw_step(2).map(|s| (s.riser_x.n, s.rear_riser_x.n)), Some((1, 1)));
        // A rear toe 0.07 above the floor, the rear pair off tread 1: riser 1's contact.
        let low = [front, front, Vec2::new(0.05, 0.07 - 0.52), Vec2::new(0.0, -0.22)];
        t.riser_contact(2, &low, &[20.0; 4], 0.0);
        assert_eq!(t.standing_on(), [2, 0]);
        assert_eq!(t.raw_step(1).map(|s| (s.riser_x.n, s.rear_riser_x.n)), Some((1, 1)));
        assert_eq!(t.raw_step(2).map(|s| (s.riser_x.n, s.rear_riser_x.n)), Some((1, 1)));
        // The front pair's contacts are the face; the rear pair's only where the front felt none.
        assert_eq!(t.raw_step(1).map(|s| s.face().value()), Some(Some(0.5)));
        t.steps[2].rear_riser_x.add(1.0);
        assert_eq!(t.raw_step(3).map(|s| s.face().value()), Some(Some(1.0)));
    }
}
