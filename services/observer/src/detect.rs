//! Detection rules (paper III.A–B, docs/model.md §Detection), driven by the behavior's status.
//!
//! - **Stair**: during the ground trot, a leg whose phase is inside the stair detection window
//!   (400–495 ms of the 800 ms cycle, the descending side short of touchdown) has an *offline*
//!   position residual above the threshold (0.05 rad). The same rule runs in the tread trot,
//!   with the window carried to the same part of its flight, for the next riser. Beyond the
//!   paper, the momentum observer's toe force (level frame) must push the toe back, by at least
//!   `min_force_n` and more than up (`−Fx ≥ backward_ratio·|Fz|`): a riser stops the toe's way forward, a tread met early (the
//!   body lower than the gait expects) stops its way down, and the residual alone cannot tell
//!   them apart late in the swing.
//! - **Stair, felt by force alone** (beyond the paper; the ground trot's front legs): in the same
//!   window, a toe pushed back by at least `force_alone_n` (and by `backward_ratio` more than
//!   up or down) whose residual is still at or under the threshold. A toe that meets the
//!   riser's foot as it lands is stopped a few millimetres short, and its residual never
//!   reaches the threshold; a toe met mid-swing is felt so a few ms before its residual
//!   rises. The event carries that sub-threshold residual, which is how a reader tells it from
//!   the paper's; the paper's rule has its own latch and still fires for the same contact.
//! - **Obstacle**: during a bound, a leg in its expected flight, before its touchdown window
//!   opens (`gait time < expected touchdown − lead`), has an *online* velocity residual above
//!   5 rad/s, and both its position and velocity residuals exceed those of the other swinging
//!   leg (the other leg of the same front or rear pair) by 0.03 rad and 5 rad/s. A disturbance
//!   common to both legs is therefore not an obstacle — unless (beyond the paper) both front
//!   legs' velocity residuals are over the threshold and each toe's estimated force pushes it back by
//!   at least `common_force_n` and more than up or down: an obstacle across both toes, which
//!   stops both at once and leaves no difference between them. Then each leg has its event. If
//!   the partner is not swinging its residuals count as zero.
//! - **Touchdown**: any gait, a leg with an expected touchdown `t_td`, inside the touchdown
//!   window `[t_td − lead, t_td + late]` of gait time, whose online residual reaches either
//!   touchdown threshold (position or velocity). The behavior keeps a swing's expected
//!   touchdown in its status until the next swing replaces it, so that the window can extend
//!   past it.
//!
//! Debounce: one contact gives one event. Each (leg, kind) latches when it fires and re-arms
//! only when its context ends — the leg's phase leaves the stair window; the swing ends (the
//! leg leaves its expected flight, or its expected touchdown changes, i.e. a new swing) — and
//! in any case no two events of one kind on one leg come closer than `min_interval`.
//!
//! Events queue in a fixed ring and are published one per sample (each carries its own time and
//! sequence), so two legs firing in the same sample are both seen.

use crate::ring::Ring;
use proprio_bus::{BehaviorStatus, Detection, DetectionKind, GaitId};
use proprio_gait::StairDetection;
use proprio_model::residual::Residual;
use proprio_model::Vec2;

/// Events waiting to be published.
pub const QUEUE_LEN: usize = 16;

/// Thresholds and windows of the rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectSettings {
    pub stair: StairDetection,
    pub obstacle_vel: f64,
    pub cross_leg_pos: f64,
    pub cross_leg_vel: f64,
    /// N
    pub common_force: f64,
    pub touchdown_pos: f64,
    pub touchdown_vel: f64,
    /// s
    pub touchdown_lead: f64,
    /// s
    pub touchdown_late: f64,
    /// s
    pub min_interval: f64,
}

/// One sample's worth of what the rules look at.
#[derive(Debug, Clone, Copy)]
pub struct DetectInputs<'a> {
    /// Board time of the sample, s.
    pub t_s: f64,
    pub seq: u64,
    pub status: &'a BehaviorStatus,
    /// Offline residuals, if meaningful for this sample.
    pub offline: Option<&'a [Residual; 4]>,
    /// Online residuals, if meaningful.
    pub online: Option<&'a [Residual; 4]>,
    /// Estimated external toe forces, level frame (x forward, z up), N.
    pub toe_force: [Vec2; 4],
}

#[derive(Debug, Clone, Copy)]
struct Latch {
    fired: bool,
    /// What identifies the context it fired in (bits of the expected touchdown).
    context: u64,
    last_t: f64,
}

impl Default for Latch {
    fn default() -> Self {
        Self { fired: false, context: 0, last_t: f64::NEG_INFINITY }
    }
}

impl Latch {
    /// Re-arms if the context ended or changed.
    fn update(&mut self, active: bool, context: u64) {
        if !active || context != self.context {
            self.fired = false;
            self.context = context;
        }
    }

    fn may_fire(&self, t: f64, min_interval: f64) -> bool {
        !self.fired && t - self.last_t >= min_interval
    }

    fn fire(&mut self, t: f64) {
        self.fired = true;
        self.last_t = t;
    }
}

const STAIR: usize = 0;
const OBSTACLE: usize = 1;
const TOUCHDOWN: usize = 2;

/// The rules with their latches and the queue of events to publish.
#[derive(Debug, Clone)]
pub struct Detector {
    settings: DetectSettings,
    latches: [[Latch; 3]; 4],
    /// Each leg's latch of the stair rule's force-alone path.
    felt: [Latch; 4],
    queue: Ring<Detection, QUEUE_LEN>,
    latest: Detection,
    published: u64,
    dropped: u64,
}

impl Detector {
    pub fn new(settings: DetectSettings) -> Self {
        Self {
            settings,
            latches: [[Latch::default(); 3]; 4],
            felt: [Latch::default(); 4],
            queue: Ring::new(Detection::default()),
            latest: Detection::default(),
            published: 0,
            dropped: 0,
        }
    }

    /// Applies the rules to one sample, queueing any events.
    pub fn step(&mut self, x: &DetectInputs<'_>) {
        let s = self.settings;
        let st = x.status;
        let gait = st.gait();
        for leg in 0..4 {
            let td = st.expected_touchdown(leg);
            let context = td.map_or(u64::MAX, f64::to_bits);
            let in_flight = st.is_in_expected_flight(leg);

            // Stair.
            let in_window = match gait {
                Some(GaitId::GroundTrot) => s.stair.window.contains(st.phase[leg]),
                Some(GaitId::TreadTrot) => s.stair.tread_window.contains(st.phase[leg]),
                _ => false,
            };
            self.latches[leg][STAIR].update(in_window, 0);
            self.felt[leg].update(in_window, 0);
            if let (true, Some(off)) = (in_window, x.offline) {
                let r = off[leg];
                let f = x.toe_force[leg];
                let pushed_back =
                    -f.x >= s.stair.backward_ratio * f.y.abs() && -f.x >= s.stair.min_force_n;
                let (stair, felt) = (&mut self.latches[leg][STAIR], &mut self.felt[leg]);
                if s.stair.residual_over(r.pos)
                    && pushed_back
                    && stair.may_fire(x.t_s, s.min_interval)
                {
                    stair.fire(x.t_s);
                    push(&mut self.queue, &mut self.dropped, x, leg, DetectionKind::Stair, r);
                } else if gait == Some(GaitId::GroundTrot)
                    && leg < 2
                    && s.stair.force_alone_n > 0.0
                    && !s.stair.residual_over(r.pos)
                    && -f.x >= s.stair.force_alone_n
                    && pushed_back
                    && !stair.fired
                    && felt.may_fire(x.t_s, s.min_interval)
                {
                    felt.fire(x.t_s);
                    push(&mut self.queue, &mut self.dropped, x, leg, DetectionKind::Stair, r);
                }
            }

            let Some(on) = x.online else {
                continue;
            };
            let r = on[leg];

            // Obstacle.
            let before_touchdown = td.is_none_or(|td| st.gait_time_s < td - s.touchdown_lead);
            let swinging = gait == Some(GaitId::Bound) && in_flight;
            let latch = &mut self.latches[leg][OBSTACLE];
            latch.update(swinging, context);
            if swinging && before_touchdown {
                let partner = leg ^ 1;
                let other = if st.is_in_expected_flight(partner) {
                    on[partner]
                } else {
                    Residual::default()
                };
                let pushed_back = |f: Vec2| -f.x >= s.common_force && -f.x > f.y.abs();
                let one =
                    r.pos - other.pos > s.cross_leg_pos && r.vel - other.vel > s.cross_leg_vel;
                // Both front legs stopped together, each toe pushed back: one obstacle across
                // both. (The rear pair's swing meets the nosing of the riser the front pair
                // felt, through centimetres of odometry drift: the behavior cannot tell it from
                // a brick, and recovering from it fell.)
                let both = leg < 2
                    && other.vel > s.obstacle_vel
                    && pushed_back(x.toe_force[leg])
                    && pushed_back(x.toe_force[partner]);
                let hit = r.vel > s.obstacle_vel && (one || both);
                if hit && latch.may_fire(x.t_s, s.min_interval) {
                    latch.fire(x.t_s);
                    push(&mut self.queue, &mut self.dropped, x, leg, DetectionKind::Obstacle, r);
                }
            }

            // Touchdown.
            let in_td_window = td.is_some_and(|td| {
                st.gait_time_s >= td - s.touchdown_lead && st.gait_time_s <= td + s.touchdown_late
            });
            let latch = &mut self.latches[leg][TOUCHDOWN];
            latch.update(td.is_some(), context);
            if in_td_window
                && (r.pos >= s.touchdown_pos || r.vel >= s.touchdown_vel)
                && latch.may_fire(x.t_s, s.min_interval)
            {
                latch.fire(x.t_s);
                push(&mut self.queue, &mut self.dropped, x, leg, DetectionKind::Touchdown, r);
            }
        }
    }

    /// Moves the oldest queued event, if any, to the published slot; returns the published
    /// event and the count of events published so far.
    pub fn publish(&mut self) -> (Detection, u64) {
        if let Some(d) = self.queue.pop_oldest() {
            self.latest = d;
            self.published += 1;
        }
        (self.latest, self.published)
    }

    /// Events lost because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

fn push(
    queue: &mut Ring<Detection, QUEUE_LEN>,
    dropped: &mut u64,
    x: &DetectInputs<'_>,
    leg: usize,
    kind: DetectionKind,
    r: Residual,
) {
    if queue.is_full() {
        *dropped += 1;
        return;
    }
    queue.push(Detection {
        t_s: x.t_s,
        r_pos: r.pos,
        r_vel: r.vel,
        seq: x.seq,
        leg: leg as u8,
        kind: kind.code(),
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use proprio_gait::PhaseWindow;

    fn settings() -> DetectSettings {
        DetectSettings {
            stair: StairDetection {
                window: PhaseWindow { start: 0.5, end: 0.58125 },
                tread_window: PhaseWindow { start: 0.5, end: 0.6083 },
                threshold_rad: 0.05,
                backward_ratio: 1.1,
                min_force_n: 5.0,
                force_alone_n: 0.0,
            },
            obstacle_vel: 5.0,
            cross_leg_pos: 0.03,
            cross_leg_vel: 5.0,
            common_force: 10.0,
            touchdown_pos: 0.02,
            touchdown_vel: 3.0,
            touchdown_lead: 0.02,
            touchdown_late: 0.15,
            min_interval: 0.05,
        }
    }

    fn bound(t: f64, td: f64) -> BehaviorStatus {
        let mut s =
            BehaviorStatus { gait: GaitId::Bound.code(), gait_time_s: t, ..Default::default() };
        for leg in [2, 3] {
            s.in_expected_flight[leg] = u8::from(t < td);
            s.expect_touchdown_s[leg] = td;
        }
        s
    }

    fn run(
        d: &mut Detector,
        t: f64,
        status: &BehaviorStatus,
        online: &[Residual; 4],
    ) -> Vec<Detection> {
        run_with_force(d, t, status, online, [Vec2::zeros(); 4])
    }

    fn run_with_force(
        d: &mut Detector,
        t: f64,
        status: &BehaviorStatus,
        online: &[Residual; 4],
        toe_force: [Vec2; 4],
    ) -> Vec<Detection> {
        d.step(&DetectInputs {
            t_s: t,
            seq: (t * 1e3) as u64,
            status,
            offline: None,
            online: Some(online),
            toe_force,
        });
        let mut out = Vec::new();
        loop {
            let before = d.published;
            let (det, n) = d.publish();
            if n == before {
                break;
            }
            out.push(det);
        }
        out
    }

    const HIT: Residual = Residual { pos: 0.05, vel: 12.0 };
    const QUIET: Residual = Residual { pos: 0.001, vel: 0.2 };

    #[test]
    fn obstacle_needs_the_margin_over_the_partner() {
        let mut d = Detector::new(settings());
        // Both rear legs hit alike: nothing.
        assert!(run(&mut d, 0.2, &bound(0.2, 0.35), &[QUIET, QUIET, HIT, HIT]).is_empty());
        // One by less than the margin: nothing.
        let near = Residual { pos: HIT.pos - 0.02, vel: HIT.vel - 6.0 };
        assert!(run(&mut d, 0.201, &bound(0.201, 0.35), &[QUIET, QUIET, near, HIT]).is_empty());
        let e = run(&mut d, 0.202, &bound(0.202, 0.35), &[QUIET, QUIET, QUIET, HIT]);
        assert_eq!(e.len(), 1);
        assert_eq!((e[0].leg, e[0].kind), (3, DetectionKind::Obstacle.code()));
        // Latched for the rest of the swing.
        assert!(run(&mut d, 0.3, &bound(0.3, 0.35), &[QUIET, QUIET, QUIET, HIT]).is_empty());
    }

    /// Both front toes stopped together and pushed back (a brick across both): an obstacle on
    /// each. Pushed up more than back (a tread met early), or the rear pair: none.
    #[test]
    fn a_common_hit_of_both_front_toes_pushed_back_is_an_obstacle_on_each() {
        let mut s = bound(0.2, 0.35);
        s.in_expected_flight = [1, 1, 0, 0];
        s.expect_touchdown_s = [0.35, 0.35, -1.0, -1.0];
        let both = [HIT, HIT, QUIET, QUIET];
        let back = Vec2::new(-17.0, 12.0);
        let up = Vec2::new(-12.0, 17.0);
        let mut d = Detector::new(settings());
        assert!(run_with_force(&mut d, 0.2, &s, &both, [back, up, back, back]).is_empty());
        let e =
            run_with_force(&mut d, 0.201, &s, &both, [back, back, Vec2::zeros(), Vec2::zeros()]);
        let got: Vec<_> = e.iter().map(|e| (e.leg, e.kind)).collect();
        assert_eq!(
            got,
            vec![(0, DetectionKind::Obstacle.code()), (1, DetectionKind::Obstacle.code())]
        );
        // Under the force threshold: none.
        let mut d = Detector::new(settings());
        let weak = Vec2::new(-9.0, 1.0);
        assert!(run_with_force(&mut d, 0.2, &s, &both, [weak, weak, weak, weak]).is_empty());
        // The rear pair's common hit stays none, pushed back or not.
        let mut d = Detector::new(settings());
        let rear = [QUIET, QUIET, HIT, HIT];
        assert!(run_with_force(&mut d, 0.2, &bound(0.2, 0.35), &rear, [back; 4]).is_empty());
    }

    #[test]
    fn a_front_leg_not_swinging_does_not_count_as_partner() {
        let mut d = Detector::new(settings());
        let mut s = bound(0.2, 0.35);
        s.in_expected_flight = [1, 0, 0, 0];
        s.expect_touchdown_s = [0.35, -1.0, -1.0, -1.0];
        // Leg 1 stands and has a large residual: leg 0 is compared with zero instead.
        let e = run(&mut d, 0.2, &s, &[HIT, HIT, QUIET, QUIET]);
        assert_eq!(e.iter().map(|e| e.leg).collect::<Vec<_>>(), vec![0]);
    }

    #[test]
    fn touchdown_window_and_rearming() {
        let mut d = Detector::new(settings());
        let td = 0.35;
        let both = [QUIET, QUIET, HIT, HIT];
        // Before the window opens a common hit is neither obstacle nor touchdown.
        assert!(run(&mut d, td - 0.021, &bound(td - 0.021, td), &both).is_empty());
        let e = run(&mut d, td - 0.019, &bound(td - 0.019, td), &both);
        assert_eq!(e.iter().map(|e| (e.leg, e.kind)).collect::<Vec<_>>(), vec![(2, 3), (3, 3)]);
        assert!(run(&mut d, td + 0.01, &bound(td + 0.01, td), &both).is_empty());
        // The next swing re-arms, but not within the minimum interval.
        let next = td + 0.02;
        assert!(run(&mut d, next, &bound(next, next), &both).is_empty());
        let later = td + 0.3;
        assert_eq!(run(&mut d, later, &bound(later, later), &both).len(), 2);
        // Closed after `late`.
        let mut d = Detector::new(settings());
        assert!(run(&mut d, td + 0.151, &bound(td + 0.151, td), &both).is_empty());
    }

    #[test]
    fn stair_only_in_the_trot_windows_and_only_when_pushed_back() {
        let mut d = Detector::new(settings());
        let off = [Residual { pos: 0.06, vel: 1.0 }; 4];
        let mut s = BehaviorStatus { gait: GaitId::GroundTrot.code(), ..Default::default() };
        s.phase = [0.49, 0.52, 0.59, 0.55];
        d.step(&DetectInputs {
            t_s: 1.0,
            seq: 1000,
            status: &s,
            offline: Some(&off),
            online: None,
            toe_force: [Vec2::new(-10.0, 2.0); 4],
        });
        let (e, n) = d.publish();
        assert_eq!((e.leg, e.kind, n), (1, DetectionKind::Stair.code(), 1));
        let (e, n) = d.publish();
        assert_eq!((e.leg, n), (3, 2));
        assert_eq!(d.publish().1, 2);
        // The tread trot has its own window; a toe force pushing up more than back is the
        // tread met early, not a riser.
        s.gait = GaitId::TreadTrot.code();
        s.phase = [0.52; 4];
        let mut d = Detector::new(settings());
        d.step(&DetectInputs { toe_force: [Vec2::new(-5.0, 8.0); 4], ..inputs(&s, &off) });
        assert_eq!(d.publish().1, 0);
        d.step(&DetectInputs { t_s: 1.1, ..inputs(&s, &off) });
        let (e, n) = d.publish();
        assert_eq!((e.leg, e.kind, n), (0, DetectionKind::Stair.code(), 1));
        // Pushed back, but too weakly to be a riser.
        let mut d = Detector::new(settings());
        d.step(&DetectInputs { toe_force: [Vec2::new(-4.0, 0.0); 4], ..inputs(&s, &off) });
        assert_eq!(d.publish().1, 0);
        s.phase = [0.7; 4];
        let mut d = Detector::new(settings());
        d.step(&inputs(&s, &off));
        assert_eq!(d.publish().1, 0, "outside the tread window");
    }

    #[test]
    fn stair_felt_by_force_alone_then_by_the_residual() {
        let mut d = Detector::new(DetectSettings {
            stair: StairDetection { force_alone_n: 8.0, ..settings().stair },
            ..settings()
        });
        let mut s = BehaviorStatus { gait: GaitId::GroundTrot.code(), ..Default::default() };
        s.phase = [0.55; 4];
        let low = [Residual { pos: 0.01, vel: 0.5 }; 4];
        // The riser's foot met as the toe lands: pushed back 9.8 N, 7.9 N up.
        let riser = [Vec2::new(-9.8, 7.9); 4];
        d.step(&DetectInputs { toe_force: riser, ..inputs(&s, &low) });
        let (e, n) = d.publish();
        assert_eq!((e.leg, e.kind, e.r_pos, n), (0, DetectionKind::Stair.code(), 0.01, 1));
        let (e, n) = d.publish();
        assert_eq!((e.leg, n), (1, 2), "front legs only");
        assert_eq!(d.publish().1, 2);
        // Once per window; the residual's own event still comes.
        d.step(&DetectInputs { t_s: 1.06, toe_force: riser, ..inputs(&s, &low) });
        assert_eq!(d.publish().1, 2);
        let high = [Residual { pos: 0.06, vel: 0.5 }; 4];
        d.step(&DetectInputs { t_s: 1.07, toe_force: riser, ..inputs(&s, &high) });
        let (e, n) = d.publish();
        assert_eq!((e.leg, e.r_pos, n), (0, 0.06, 3));
        // The floor pushes up more than back; too weak a push; the tread trot; off at 0.
        for (force, gait, alone) in [
            (Vec2::new(-9.0, 16.0), GaitId::GroundTrot, 8.0),
            (Vec2::new(-7.0, 1.0), GaitId::GroundTrot, 8.0),
            (Vec2::new(-9.8, 7.9), GaitId::TreadTrot, 8.0),
            (Vec2::new(-9.8, 7.9), GaitId::GroundTrot, 0.0),
        ] {
            let mut d = Detector::new(DetectSettings {
                stair: StairDetection { force_alone_n: alone, ..settings().stair },
                ..settings()
            });
            let s = BehaviorStatus { gait: gait.code(), phase: [0.55; 4], ..Default::default() };
            d.step(&DetectInputs { toe_force: [force; 4], ..inputs(&s, &low) });
            assert_eq!(d.publish().1, 0, "{force:?} {gait:?} {alone}");
        }
    }

    /// A sample at t = 1 s with the toes pushed straight back (a riser).
    fn inputs<'a>(s: &'a BehaviorStatus, off: &'a [Residual; 4]) -> DetectInputs<'a> {
        DetectInputs {
            t_s: 1.0,
            seq: 1000,
            status: s,
            offline: Some(off),
            online: None,
            toe_force: [Vec2::new(-10.0, 2.0); 4],
        }
    }
}
