//! `config/gait.toml`: the numbers of docs/model.md §Gaits, typed and range-checked.
//!
//! The file is read with [`proprio_config::load`]; unknown keys are refused. Times are in ms at
//! the configured period; [`crate::Trot`] turns them into fractions of the cycle, so a trot run
//! at another period keeps its shape and its windows.

use proprio_config::{Check, Validate};
use serde::{Deserialize, Serialize};

/// The whole of `config/gait.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitConfig {
    /// Ground trot, towards the first stair.
    pub trot: TrotConfig,
    /// Trot on a stair tread, with the triangle rotated to the stair slope.
    pub tread_trot: TreadTrotConfig,
    /// PD gains of eq. 5 used by both trots.
    pub pd: PdConfig,
    /// Stair contact during the ground trot (paper III.A).
    pub stair_detection: StairDetectionConfig,
    /// The climbing behavior (paper III.B–E).
    pub climb: ClimbConfig,
}

/// One trot's triangle and timing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrotConfig {
    /// Apex depth below the hip, m.
    pub a: f64,
    /// Distance from the hip to a bottom corner, m.
    pub d: f64,
    /// Half the top angle of the triangle, degrees.
    pub beta_deg: f64,
    /// One stride, ms; a whole number so that the offline reference has one sample per ms.
    pub period_ms: f64,
    /// Bottom middle → back corner (stance), ms.
    pub stance_back_ms: f64,
    /// Back corner → apex (flight), ms.
    pub swing_up_ms: f64,
    /// Apex → front corner (flight, ends at touchdown), ms.
    pub swing_down_ms: f64,
    /// Front corner → bottom middle (stance), ms.
    pub stance_front_ms: f64,
}

/// The tread trot: a [`TrotConfig`] plus the stair slope the triangle is rotated to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreadTrotConfig {
    pub a: f64,
    pub d: f64,
    pub beta_deg: f64,
    pub period_ms: f64,
    pub stance_back_ms: f64,
    pub swing_up_ms: f64,
    pub swing_down_ms: f64,
    pub stance_front_ms: f64,
    /// Rotation of the triangle about the middle of its bottom edge, degrees, positive raising
    /// the front (a stair rising ahead, seen from a level body).
    pub slope_deg: f64,
}

impl TreadTrotConfig {
    /// The triangle and timing without the slope.
    pub fn shape(&self) -> TrotConfig {
        TrotConfig {
            a: self.a,
            d: self.d,
            beta_deg: self.beta_deg,
            period_ms: self.period_ms,
            stance_back_ms: self.stance_back_ms,
            swing_up_ms: self.swing_up_ms,
            swing_down_ms: self.swing_down_ms,
            stance_front_ms: self.stance_front_ms,
        }
    }
}

/// PD gains, PWM per rad and PWM per rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdConfig {
    pub kp: f64,
    pub kd: f64,
}

/// Where in the ground trot's cycle a stair contact is looked for, and how large a residual it
/// takes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StairDetectionConfig {
    /// Window start, ms into the ground trot's cycle at `trot.period_ms`.
    pub window_start_ms: f64,
    /// Window end (exclusive), ms.
    pub window_end_ms: f64,
    /// Offline position residual `r_θ` above which a stair is flagged, rad.
    pub threshold_rad: f64,
    /// The tread trot's window, ms into its cycle at `tread_trot.period_ms`: it may run up to
    /// just short of touchdown, the toe-direction test telling a riser from the tread.
    pub tread_window_start_ms: f64,
    pub tread_window_end_ms: f64,
    /// ...with the estimated toe force pushing the toe back at least this many times more than
    /// up: a riser, not the ground met early...
    pub backward_ratio: f64,
    /// ...and by at least this much, N (a riser stops a toe with a force; a swing slightly off
    /// its reference does not).
    pub min_force_n: f64,
    /// A toe pushed back this hard (and by `backward_ratio` more than up or down) flags a
    /// stair with its residual still under `threshold_rad`, N; 0: off.
    pub force_alone_n: f64,
}

impl TrotConfig {
    fn validate_as(&self, section: &str, c: &mut Check) {
        let key = |name: &str| format!("{section}.{name}");
        c.within(&key("a"), self.a, 0.01, 1.0);
        c.within(&key("d"), self.d, 0.01, 1.0);
        c.within(&key("beta_deg"), self.beta_deg, 0.1, 80.0);
        let bottom = self.d * self.beta_deg.to_radians().cos();
        if self.a.is_finite() && bottom.is_finite() && self.a >= bottom {
            c.fail(
                &key("a"),
                self.a,
                format!("< d·cos(beta_deg) ({bottom:.4}), apex above the bottom edge"),
            );
        }
        c.within(&key("period_ms"), self.period_ms, 20.0, 10_000.0);
        if self.period_ms.is_finite() && self.period_ms.fract() != 0.0 {
            c.fail(&key("period_ms"), self.period_ms, "a whole number of ms");
        }
        let segments = [
            ("stance_back_ms", self.stance_back_ms),
            ("swing_up_ms", self.swing_up_ms),
            ("swing_down_ms", self.swing_down_ms),
            ("stance_front_ms", self.stance_front_ms),
        ];
        for (name, ms) in segments {
            c.positive(&key(name), ms);
        }
        let sum: f64 = segments.iter().map(|(_, ms)| ms).sum();
        if sum.is_finite() && (sum - self.period_ms).abs() > 1e-9 * self.period_ms.abs().max(1.0) {
            c.fail(
                &key("stance_front_ms"),
                self.stance_front_ms,
                format!(
                    "segment times adding up to period_ms ({}), they add up to {sum}",
                    self.period_ms
                ),
            );
        }
    }
}

impl Validate for GaitConfig {
    fn validate(&self, c: &mut Check) {
        self.trot.validate_as("trot", c);
        self.tread_trot.shape().validate_as("tread_trot", c);
        c.within("tread_trot.slope_deg", self.tread_trot.slope_deg, -60.0, 60.0);
        c.within("pd.kp", self.pd.kp, 0.0, 100.0);
        c.within("pd.kd", self.pd.kd, 0.0, 10.0);

        let s = &self.stair_detection;
        let t = &self.trot;
        let (lift_off, touchdown) =
            (t.stance_back_ms, t.stance_back_ms + t.swing_up_ms + t.swing_down_ms);
        c.within("stair_detection.window_start_ms", s.window_start_ms, lift_off, touchdown);
        c.greater_than(
            "stair_detection.window_end_ms",
            s.window_end_ms,
            "stair_detection.window_start_ms",
            s.window_start_ms,
        );
        // The window must end inside the expected flight, or the floor is taken for the stair.
        c.within("stair_detection.window_end_ms", s.window_end_ms, lift_off, touchdown);
        c.within("stair_detection.threshold_rad", s.threshold_rad, 1e-6, 1.0);
        c.within("stair_detection.backward_ratio", s.backward_ratio, 0.0, 100.0);
        c.within("stair_detection.min_force_n", s.min_force_n, 0.0, 1000.0);
        c.within("stair_detection.force_alone_n", s.force_alone_n, 0.0, 1000.0);
        let t = &self.tread_trot;
        let (lift_off, touchdown) =
            (t.stance_back_ms, t.stance_back_ms + t.swing_up_ms + t.swing_down_ms);
        c.within(
            "stair_detection.tread_window_start_ms",
            s.tread_window_start_ms,
            lift_off,
            touchdown,
        );
        c.greater_than(
            "stair_detection.tread_window_end_ms",
            s.tread_window_end_ms,
            "stair_detection.tread_window_start_ms",
            s.tread_window_start_ms,
        );
        c.within("stair_detection.tread_window_end_ms", s.tread_window_end_ms, lift_off, touchdown);
        self.climb.validate(c);
    }
}

/// Toe depths and lengths the five-bar can reach, m (docs/model.md §Kinematics: 0.1 to 0.3).
const REACH: (f64, f64) = (0.1, 0.3);

impl Validate for ClimbConfig {
    fn validate(&self, c: &mut Check) {
        c.within("climb.stand_depth", self.stand_depth, REACH.0, REACH.1);
        c.within("climb.stand_ms", self.stand_ms, 0.0, 60_000.0);
        c.within("climb.nominal_supply_v", self.nominal_supply_v, 1.0, 60.0);
        c.within("climb.tread_trot_min_ms", self.tread_trot_min_ms, 0.0, 60_000.0);
        c.greater_than(
            "climb.tread_trot_max_ms",
            self.tread_trot_max_ms,
            "climb.tread_trot_min_ms",
            self.tread_trot_min_ms,
        );
        c.within("climb.tread_trot_blend_ms", self.tread_trot_blend_ms, 0.0, 10_000.0);
        c.within("climb.tread_confirmations", self.tread_confirmations.into(), 1.0, 10.0);
        c.within("climb.level_pitch_deg", self.level_pitch_deg, 0.1, 45.0);
        c.within("climb.level_ms", self.level_ms, 0.0, 60_000.0);
        c.within("climb.pitch_max_deg", self.pitch_max_deg, 0.0, 59.0);
        c.within("climb.posture_gain", self.posture_gain, 0.0, 1.0);
        c.within("climb.posture_max", self.posture_max, 0.0, 0.1);
        c.within("climb.posture_tau_ms", self.posture_tau_ms, 1.0, 10_000.0);
        c.within("climb.rear_deeper", self.rear_deeper, 0.0, 0.1);
        c.within("climb.rear_deeper_tau_ms", self.rear_deeper_tau_ms, 0.0, 10_000.0);
        c.within("climb.rear_deeper_after_ms", self.rear_deeper_after_ms, 0.0, 60_000.0);
        c.within("climb.approach_reach", self.approach_reach, 0.0, 0.1);
        c.within("climb.nosing_margin", self.nosing_margin, 0.0, 0.2);
        c.within("climb.climb_attempts", f64::from(self.climb_attempts), 1.0, 100.0);
        c.within("climb.over_riser_min", self.over_riser_min, -0.1, 0.1);
        c.within("climb.refused_toe_x", self.refused_toe_x, -0.1, 0.1);
        c.within("climb.riser_behind_max", self.riser_behind_max, 0.0, 0.3);
        c.within("climb.riser_match", self.riser_match, 0.0, 0.3);
        c.within("climb.elevator_lift", self.elevator_lift, 0.0, 0.2);
        c.within("climb.elevator_ms", self.elevator_ms, 0.0, 10_000.0);
        c.within("climb.exit_cycles", self.exit_cycles, 0.0, 1000.0);
        self.bound_front.validate_as("climb.bound_front", c);
        self.bound_rear.validate_as("climb.bound_rear", c);
        let r = &self.recover;
        let key = |name: &str| format!("climb.recover.{name}");
        for (name, ms) in
            [("retract_ms", r.retract_ms), ("swing_ms", r.swing_ms), ("extend_ms", r.extend_ms)]
        {
            c.within(&key(name), ms, 1.0, 5000.0);
        }
        for (name, m) in [
            ("retract_length", r.retract_length),
            ("swing_depth", r.swing_depth),
            ("land_depth", r.land_depth),
        ] {
            c.within(&key(name), m, REACH.0, REACH.1);
        }
        for (name, m) in [("swing_x", r.swing_x), ("land_x", r.land_x)] {
            c.within(&key(name), m, -0.2, 0.2);
        }
        c.within(&key("lift"), r.lift, 0.0, 0.1);
        c.within(&key("back_off"), r.back_off, 0.0, 0.1);
        let f = &self.footing;
        c.within("climb.footing.min_load_n", f.min_load_n, 0.0, 500.0);
        c.within("climb.footing.grace_ms", f.grace_ms, 0.0, 10_000.0);
        c.within("climb.footing.reach_rate", f.reach_rate, 0.0, 5.0);
        c.within("climb.footing.relax_rate", f.relax_rate, 0.0, 5.0);
        c.within("climb.footing.max_extra", f.max_extra, 0.0, 0.15);
        c.within("climb.footing.landing_margin", f.landing_margin, 0.0, 0.15);
    }
}

impl BoundConfig {
    fn validate_as(&self, section: &str, c: &mut Check) {
        let key = |name: &str| format!("{section}.{name}");
        for (name, ms) in [
            ("gather_ms", self.gather_ms),
            ("push_ms", self.push_ms),
            ("retract_ms", self.retract_ms),
            ("swing_ms", self.swing_ms),
            ("extend_ms", self.extend_ms),
            ("settle_ms", self.settle_ms),
        ] {
            c.within(&key(name), ms, 1.0, 5000.0);
        }
        for (name, m) in [
            ("start_depth", self.start_depth),
            ("push_length", self.push_length),
            ("retract_length", self.retract_length),
            ("swing_depth", self.swing_depth),
            ("land_depth", self.land_depth),
        ] {
            c.within(&key(name), m, REACH.0, REACH.1);
        }
        for (name, m) in
            [("start_x", self.start_x), ("swing_x", self.swing_x), ("land_x", self.land_x)]
        {
            c.within(&key(name), m, -0.2, 0.2);
        }
        c.within(&key("land_run_fraction"), self.land_run_fraction, 0.0, 1.0);
        c.within(&key("land_shift_max"), self.land_shift_max, 0.0, 0.2);
        c.within(&key("push_pwm"), self.push_pwm, 0.0, 1.0);
        c.within(&key("push_force"), self.push_force, 0.0, 200.0);
        c.within(&key("push_rise_gain"), self.push_rise_gain, 0.0, 2.0);
        c.within(&key("push_rise_from"), self.push_rise_from, 0.0, 0.5);
        c.within(&key("push_length_max"), self.push_length_max, self.push_length, REACH.1);
        c.within(&key("settle_preload"), self.settle_preload, 0.0, 0.1);
        c.within(&key("support_push"), self.support_push, 0.0, 200.0);
        c.within(&key("stance_kx"), self.stance_kx, 0.0, 20_000.0);
        c.within(&key("stance_kz"), self.stance_kz, 0.0, 20_000.0);
        c.within(&key("stance_dx"), self.stance_dx, 0.0, 1000.0);
        c.within(&key("stance_dz"), self.stance_dz, 0.0, 1000.0);
        c.within(&key("kp"), self.kp, 0.0, 100.0);
        c.within(&key("kd"), self.kd, 0.0, 10.0);
    }
}

/// The climbing behavior's numbers (paper III.B–E): everything the behavior uses beyond the
/// two trots. Toe points are in the *level* hip frame (x forward, z up, rotated from the leg
/// frame by the measured pitch), so that they mean the same on a pitched body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClimbConfig {
    /// Standing before the trot: toe depth below the hip, m, and for how long, ms.
    pub stand_depth: f64,
    pub stand_ms: f64,
    /// Supply the open-loop PWM values are tuned at, V: they are scaled by nominal/measured.
    pub nominal_supply_v: f64,
    /// The front pair's bound onto the next tread.
    pub bound_front: BoundConfig,
    /// The rear pair's bound.
    pub bound_rear: BoundConfig,
    /// Stepping over an obstacle met in a bound's swing (paper III.C).
    pub recover: RecoverConfig,
    /// Standing legs reaching down for ground their toes did not find.
    pub footing: FootingConfig,
    /// Trot on the tread between bounds (paper III.D): at most this long, ms, before the next
    /// front bound; a stair contact of a front leg ends it sooner.
    pub tread_trot_max_ms: f64,
    /// ...and at least this long, ms (the legs settle on the tread first).
    pub tread_trot_min_ms: f64,
    /// The toes move from where the bound left them onto the triangle over this long, ms.
    pub tread_trot_blend_ms: f64,
    /// Stair detections of one pair, each within 1.5 tread-trot periods of the last, that
    /// make a riser contact in the tread trot (a tread met early looks like one once).
    pub tread_confirmations: u32,
    /// The ground trot towards the stairs carries the front toes' triangle this far ahead of
    /// their hips and the rear toes' this far behind (level frame, m; the diagonal pairs'
    /// support stays under the body's centre), so that a swinging front toe meets a riser
    /// before the body's front, which overhangs the front hips, does.
    pub approach_reach: f64,
    /// On a tread, a toe is kept at least this far ahead of the tread's nosing as felt (the
    /// riser contact that found it, by leg odometry; m): the tread trot's triangle, centred on
    /// a hip that stands near the nosing after a bound, would otherwise set it down over the
    /// edge. Only the swing is placed so (a standing toe held off the edge pushes the body
    /// back, the odometry following it); 0 turns the placement off.
    pub nosing_margin: f64,
    /// Front bounds for a riser contact that in a row land back on the tread they left before
    /// the climb stands and refuses the riser (mode `refused`).
    pub climb_attempts: u32,
    /// At the end of a front bound's swing, both front toes less than this past the face of
    /// the riser they met (as felt, by leg odometry; m) were held by it: the riser is above
    /// the swing, the bound is given up and the climb refuses it (mode `refused`).
    pub over_riser_min: f64,
    /// Refused, the robot stands with every toe this far ahead of its hip (m): the front toes
    /// are at the riser's face, and the body's front, ahead of the front hips, stays off it.
    pub refused_toe_x: f64,
    /// The pitch limiter on the stairs: above `pitch_max_deg` the front toes stand shallower and
    /// the rear toes deeper by `posture_gain` m per rad over it, at most `posture_max` m,
    /// low-passed with `posture_tau_ms`.
    pub pitch_max_deg: f64,
    pub posture_gain: f64,
    pub posture_max: f64,
    pub posture_tau_ms: f64,
    /// While the front pair is two treads ahead of the rear (tread trot and supporting), the
    /// rear toes stand this much deeper, m, so that the back of the pitched body clears the
    /// riser the rear legs are about to climb.
    pub rear_deeper: f64,
    /// ...blended in and out with this time constant, ms (0: a step), as the pitch limiter's
    /// correction is: a 4 cm step of the standing rear toes kicks the body's pitch.
    pub rear_deeper_tau_ms: f64,
    /// ...and also once the tread trot with the front pair one tread ahead has gone this long,
    /// ms, without a riser contact: the front pair is on the top (or a long tread), and the rear
    /// pair meets its riser before the front bounds again.
    pub rear_deeper_after_ms: f64,
    /// A stair contact in the tread trot with the toe more than this far behind its hip
    /// (level frame, m) starts no bound: a riser is met ahead of the hip, and a toe stopped
    /// behind it struck something on the tread (the brick's face).
    pub riser_behind_max: f64,
    /// ...unless the toe stopped within this of the face of the riser its pair climbs next as
    /// felt (`proprio_terrain`), m: that is the riser, wherever the hip (the rear pair meets
    /// the riser the front pair felt with its hips over it, the body pitched by the climb).
    pub riser_match: f64,
    /// The elevator reflex (beyond the paper; the stumble reaction of animals' and legged
    /// robots' swing legs): after such a contact, that leg's tread-trot swings go
    /// `elevator_lift` m higher for `elevator_ms`, so that the toe steps over what stopped it.
    pub elevator_lift: f64,
    pub elevator_ms: f64,
    /// Top reached (paper III.E): |pitch| below this after a bound cycle, degrees.
    pub level_pitch_deg: f64,
    /// ...or below it without a break for this long in the tread trot (after
    /// `tread_trot_min_ms`), ms: on the stairs the pairs stand at least a rise apart, which
    /// pitches the body, so a level body that stays level stands on the top.
    pub level_ms: f64,
    /// Then trot on for this many ground-trot cycles and stand.
    pub exit_cycles: f64,
}

/// One pair's bound: push off, retract to minimum length, swing forward, touch down, settle
/// (paper III.B, Fig. 6). Phase times in ms, toe points in the level hip frame, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundConfig {
    /// All four toes move from the gait they were in to the bound's start posture.
    pub gather_ms: f64,
    /// Start posture of the bounding pair's toes (x ahead of the hip, depth below it).
    pub start_x: f64,
    pub start_depth: f64,
    /// Push off: the bounding legs extend to `push_length` with PD, plus `push_force` N along
    /// the leg (hip to toe: down, and back once the toe is behind the hip) mapped to PWM by
    /// `τ = Jᵀ·F` and the motor model at the measured supply, plus `push_pwm` open-loop
    /// extension PWM per motor (scaled by nominal over measured supply): the paper's push, kept
    /// as a feed-forward term.
    pub push_ms: f64,
    pub push_length: f64,
    pub push_pwm: f64,
    pub push_force: f64,
    /// A taller step needs a longer stroke: for each m of the felt rise of the step the pair
    /// climbs (else of the last step felt) above `push_rise_from`, `push_rise_gain` m more
    /// stroke, at most `push_length_max` (0: the stroke is `push_length` whatever the rise).
    pub push_rise_gain: f64,
    pub push_rise_from: f64,
    pub push_length_max: f64,
    /// Retract to `retract_length` (about the minimum, 0.1 m).
    pub retract_ms: f64,
    pub retract_length: f64,
    /// Swing forward to `(swing_x, −swing_depth)`.
    pub swing_ms: f64,
    pub swing_x: f64,
    pub swing_depth: f64,
    /// Extend to `(land_x, −land_depth)`; touchdown expected at the end of it.
    pub extend_ms: f64,
    pub land_x: f64,
    pub land_depth: f64,
    /// With `land_run_fraction` above 0, the touchdown is aimed that fraction of the felt run
    /// past the felt face of the tread landed on (0.5: its middle), in each cycle of the
    /// extension from the body's odometry, and `land_x` is the cautious default before a run was felt; the aim
    /// stays within `land_shift_max` m of `land_x`. 0: always `land_x`.
    pub land_run_fraction: f64,
    pub land_shift_max: f64,
    /// Settle on the new tread before the next phase, standing `settle_preload` m deeper than
    /// where the toe met it (at most `land_depth`).
    pub settle_ms: f64,
    pub settle_preload: f64,
    /// The supporting pair stands by force (a spring-damper on the toe, level frame): extra
    /// downward push for normal force (paper III.B), N per leg.
    pub support_push: f64,
    /// Stance spring-damper of the supporting pair and of the bounding pair once landed:
    /// stiffness N/m and damping N·s/m along level x (soft: the body travels over the toe)
    /// and z.
    pub stance_kx: f64,
    pub stance_kz: f64,
    pub stance_dx: f64,
    pub stance_dz: f64,
    /// PD gains of the bounding legs during the bound.
    pub kp: f64,
    pub kd: f64,
}

impl BoundConfig {
    /// The push's stroke for a step of felt rise `rise` (m; `None`: nothing felt yet).
    pub fn push_length_for(&self, rise: Option<f64>) -> f64 {
        let over = rise.map_or(0.0, |r| (r - self.push_rise_from).max(0.0));
        (self.push_length + self.push_rise_gain * over).min(self.push_length_max)
    }
}

/// Footing (beyond the paper): a leg meant to stand whose toe has carried less than
/// `min_load_n` (the momentum observer's estimate, level frame) for longer than `grace_ms`
/// reaches deeper at `reach_rate` m/s, at most `max_extra` m below its target; once loaded it
/// comes back at `relax_rate` m/s. A foot on an obstacle holds its side of the body up, and
/// its partner would otherwise stand in the air. In a stance's first loaded cycle the extra is
/// cut to how far below its target without it the toe found the ground, plus `landing_margin`
/// m: what a leg reached for before a swing is not the ground it lands on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FootingConfig {
    pub min_load_n: f64,
    pub grace_ms: f64,
    pub reach_rate: f64,
    pub relax_rate: f64,
    pub max_extra: f64,
    pub landing_margin: f64,
}

/// Obstacle recovery: the leg that hit retracts and swings over it while the other diagonal
/// extends to lift the body (paper III.C).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoverConfig {
    /// Retract the leg that hit, ms, to `retract_length`, m...
    pub retract_ms: f64,
    pub retract_length: f64,
    /// ...and `back_off` m behind where its toe was when it hit (measured), so that it leaves
    /// the obstacle's face before it swings forward over it.
    pub back_off: f64,
    /// Swing it forward and higher, to `(swing_x, −swing_depth)`, ms.
    pub swing_ms: f64,
    pub swing_x: f64,
    pub swing_depth: f64,
    /// Step down onto the obstacle at `(land_x, −land_depth)`, ms.
    pub extend_ms: f64,
    pub land_x: f64,
    pub land_depth: f64,
    /// The other diagonal's extension while it does, m deeper than its target.
    pub lift: f64,
}
