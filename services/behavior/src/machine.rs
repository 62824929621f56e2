//! The mode state machine (see the crate docs) and the status it publishes.

use crate::bound::{Bound, BoundPhase, Pair};
use crate::footing::Footing;
use crate::legs::{leg_pwm, LegTarget, Supply};
use proprio_bus::{
    leg_pair, observer::NO_TOUCHDOWN, set_leg_pair, BehaviorStatus, Command, DetectionKind, GaitId,
    Mode, Residuals, State, TerrainEstimate, TERRAIN_STEPS,
};
use proprio_config::RobotConfig;
use proprio_gait::{
    ClimbConfig, GaitConfig, GaitError, Gaits, Leg, RampError, SpeedRamp, StairDetection, Trot,
};
use proprio_model::{leg_to_level, LegKinematics, LegParams, Vec2};
use proprio_terrain::{Proprioception, StepEstimate, Terrain};
use proprio_wire::Status;

/// What the behavior is asked to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Task {
    /// Trot to the stairs and climb them (paper III).
    Climb,
    /// Body held in the air, legs tracing the ground trot's triangle while the speed ramps
    /// linearly from `from_strides_per_s` to `to_strides_per_s` over `ramp_s` (paper II.B:
    /// the identification data).
    FreeSwingRamp { from_strides_per_s: f64, to_strides_per_s: f64, ramp_s: f64 },
}

/// Why the mode changed: the machine's fixed set of reasons. Its text
/// ([`Display`](std::fmt::Display)) and its JSON form (reports, `summary.json`) are the same
/// words, e.g. `"stair contact"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum ChangeReason {
    /// Standing time over: trot.
    #[serde(rename = "stood")]
    Stood,
    /// A stair detection (in the tread trot, confirmed): the pair bounds.
    #[serde(rename = "stair contact")]
    StairContact,
    /// An obstacle detection in a bound's swing: that leg steps over it.
    #[serde(rename = "obstacle")]
    Obstacle,
    /// The front bound is over.
    #[serde(rename = "front pair up")]
    FrontPairUp,
    /// The rear bound is over.
    #[serde(rename = "rear pair up")]
    RearPairUp,
    /// The pitch stayed level through a bound cycle: the stairs are behind.
    #[serde(rename = "pitch level after a bound cycle")]
    PitchLevelAfterBound,
    /// The tread trot met no riser for its longest time and the body is level: the top.
    #[serde(rename = "no riser ahead and the pitch level")]
    NoRiserAhead,
    /// The tread trot's longest time passed without a confirmed riser, the body not level:
    /// the front pair bounds anyway.
    #[serde(rename = "tread trot time")]
    TreadTrotTime,
    /// The exit distance is trotted: done.
    #[serde(rename = "exit distance trotted")]
    ExitDistanceTrotted,
    /// Front bounds started by a riser contact landed back on the tread they left
    /// `climb_attempts` times in a row: the riser is out of reach.
    #[serde(rename = "riser out of reach")]
    RiserOutOfReach,
}

impl ChangeReason {
    /// Every reason.
    pub const ALL: [ChangeReason; 10] = [
        ChangeReason::Stood,
        ChangeReason::StairContact,
        ChangeReason::Obstacle,
        ChangeReason::FrontPairUp,
        ChangeReason::RearPairUp,
        ChangeReason::PitchLevelAfterBound,
        ChangeReason::NoRiserAhead,
        ChangeReason::TreadTrotTime,
        ChangeReason::ExitDistanceTrotted,
        ChangeReason::RiserOutOfReach,
    ];

    /// The reason in words, as traced and written.
    pub const fn text(self) -> &'static str {
        match self {
            ChangeReason::Stood => "stood",
            ChangeReason::StairContact => "stair contact",
            ChangeReason::Obstacle => "obstacle",
            ChangeReason::FrontPairUp => "front pair up",
            ChangeReason::RearPairUp => "rear pair up",
            ChangeReason::PitchLevelAfterBound => "pitch level after a bound cycle",
            ChangeReason::NoRiserAhead => "no riser ahead and the pitch level",
            ChangeReason::TreadTrotTime => "tread trot time",
            ChangeReason::ExitDistanceTrotted => "exit distance trotted",
            ChangeReason::RiserOutOfReach => "riser out of reach",
        }
    }
}

impl std::fmt::Display for ChangeReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.text())
    }
}

/// A mode change and why (traced at info level by the shell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeChange {
    /// Behavior time of the change, s since its first state.
    pub t_s: f64,
    pub from: Mode,
    pub to: Mode,
    pub reason: ChangeReason,
    /// The leg whose detection caused it, if one did.
    pub leg: Option<Leg>,
}

/// What one control cycle produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    pub command: Command,
    /// Numbered like the command (`status.seq == command.seq`), for the observer's pairing.
    pub status: BehaviorStatus,
    pub change: Option<ModeChange>,
    /// The staircase as felt, when a measurement changed it in this cycle (published on
    /// `<prefix>/terrain`).
    pub terrain: Option<TerrainEstimate>,
}

/// Why a behavior could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BehaviorError {
    #[error("gait: {0}")]
    Gait(#[from] GaitError),
    #[error("task: {0}")]
    Ramp(#[from] RampError),
}

/// The behavior's state machine.
#[derive(Debug, Clone)]
pub struct Behavior {
    params: LegParams,
    climb: ClimbConfig,
    ground: Trot,
    /// The stair rule (`[stair_detection]`): which of its events are the paper's.
    stair: StairDetection,
    tread: Trot,
    /// The free-swing ramp, for [`Task::FreeSwingRamp`].
    ramp: Option<SpeedRamp>,
    mode: Mode,
    /// Board time of the first state, µs.
    t0_us: Option<u64>,
    /// Behavior time the current mode (and its gait clock) started, s.
    mode_start: f64,
    bound: Option<Bound>,
    /// Each leg's last toe target, level hip frame: where the next gait blends from.
    last_toe: [Vec2; 4],
    /// Each toe's target when the last bound ended (level frame): the tread trot blends from it.
    bound_end: [Vec2; 4],
    /// Posture correction, m: how much deeper the rear toes and shallower the front toes stand
    /// (low-passed), to keep the pitch below `climb.pitch_max_deg` on the stairs.
    posture: f64,
    /// How much deeper the rear toes stand for the back of the body (`climb.rear_deeper`,
    /// low-passed), m.
    rear_extra: f64,
    /// Stair detections of the front and rear pair in this tread trot: count and time of the
    /// last.
    confirmations: [(u32, f64); 2],
    /// Detections seen so far (the observer's running count).
    detections_seen: u64,
    seq: u64,
    armed_seen: bool,
    bounds_done: u32,
    /// Front bounds for a riser contact in a row that climbed nothing, and whether the bound
    /// under way is one.
    failed_climbs: u32,
    climbing_bound: bool,
    pending: Option<ModeChange>,
    footing: Footing,
    /// Which legs were meant to stand in the last cycle (what the footing adapts).
    standing: [bool; 4],
    /// Behavior time of the last cycle, s.
    last_t: f64,
    /// Behavior time until which each leg's tread-trot swings go higher (the elevator
    /// reflex), s.
    elevate_until: [f64; 4],
    /// Behavior time since which the pitch has been level without a break in this mode, s.
    level_since: Option<f64>,
    /// The staircase as felt so far.
    terrain: Terrain,
    /// Each toe's vertical load in the last cycle (level frame), N.
    load: [f64; 4],
    /// Each toe's target height in the last cycle without the footing's extra depth (level
    /// frame), m: how far below it the toe found the ground is what the footing keeps.
    nominal_y: [f64; 4],
    /// Which legs were not in an expected flight in the last cycle: the toes on the ground,
    /// a bound's pushing pair included (what the odometry trusts, when loaded).
    grounded: [bool; 4],
    /// The terrain's measurement count last published, and the messages so far.
    terrain_published: u64,
    terrain_seq: u64,
}

impl Behavior {
    /// The behavior for `robot` (its nominal leg gives the inverse kinematics) with the gaits of
    /// `gait`.
    pub fn new(robot: &RobotConfig, gait: &GaitConfig, task: Task) -> Result<Self, BehaviorError> {
        let params = robot.leg_params();
        let stand = Vec2::new(0.0, -gait.climb.stand_depth);
        let Gaits { ground, tread, stair } = Gaits::new(gait, &params)?;
        let ramp = match task {
            Task::Climb => None,
            Task::FreeSwingRamp { from_strides_per_s, to_strides_per_s, ramp_s } => {
                Some(SpeedRamp::new(&ground, from_strides_per_s, to_strides_per_s, ramp_s)?)
            }
        };
        Ok(Self {
            params,
            climb: gait.climb,
            stair,
            ground,
            tread,
            ramp,
            mode: Mode::Stand,
            t0_us: None,
            mode_start: 0.0,
            bound: None,
            last_toe: [stand; 4],
            posture: 0.0,
            rear_extra: 0.0,
            bound_end: [stand; 4],
            confirmations: [(0, f64::NEG_INFINITY); 2],
            detections_seen: 0,
            seq: 0,
            armed_seen: false,
            bounds_done: 0,
            failed_climbs: 0,
            climbing_bound: false,
            pending: None,
            footing: Footing::new(gait.climb.footing),
            standing: [false; 4],
            last_t: 0.0,
            elevate_until: [f64::NEG_INFINITY; 4],
            level_since: None,
            terrain: Terrain::new(robot.body.hip_x),
            load: [0.0; 4],
            nominal_y: [-gait.climb.stand_depth; 4],
            grounded: [true; 4],
            terrain_published: 0,
            terrain_seq: 0,
        })
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The footing's extra depths.
    pub fn footing(&self) -> &Footing {
        &self.footing
    }

    /// The staircase as felt so far ([`proprio_terrain`]).
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// Bound cycles (front and rear) completed.
    pub fn bounds_done(&self) -> u32 {
        self.bounds_done
    }

    fn change(&mut self, t: f64, to: Mode, reason: ChangeReason, leg: Option<Leg>) {
        self.pending = Some(ModeChange { t_s: t, from: self.mode, to, reason, leg });
        self.mode = to;
        self.mode_start = t;
        self.level_since = None;
    }

    /// One control cycle: the command computed from `state` at host time `now_ns`, using the
    /// newest `residuals` the observer published (from an earlier state).
    pub fn step(&mut self, state: &State, residuals: &Residuals, now_ns: u64) -> Output {
        let board = Status(state.board_status);
        if board.driving() {
            self.armed_seen = true;
        }
        let t0 = *self.t0_us.get_or_insert(state.board_time_us);
        let t = state.board_time_us.saturating_sub(t0) as f64 * 1e-6;
        let pitch = state.imu_orientation[1];
        let detection = (residuals.detections_total > self.detections_seen)
            .then_some(residuals.detection)
            .filter(|d| d.t_s.is_finite());
        self.detections_seen = self.detections_seen.max(residuals.detections_total);
        let toes: [Vec2; 4] = std::array::from_fn(|l| {
            let th = Vec2::from(state.leg(l).theta);
            leg_to_level(LegKinematics::new(&self.params, th).toe, pitch)
        });
        let force: [Vec2; 4] = std::array::from_fn(|l| {
            leg_to_level(Vec2::from(leg_pair(&residuals.toe_force, l)), pitch)
        });
        self.load = force.map(|f| f.y);
        self.terrain.step(&Proprioception {
            dt: (t - self.last_t).clamp(0.0, 0.01),
            toes,
            pitch,
            standing: self.grounded,
            load: self.load,
            traction: force.map(|f| f.x),
            trotting: matches!(self.mode, Mode::Trot | Mode::TreadTrot | Mode::Exit),
        });
        if self.mode == Mode::TreadTrot {
            self.terrain.walked_up(&toes, &self.load, &self.grounded, pitch);
        }
        self.transitions(t, pitch, detection, &toes);
        self.update_posture(pitch, t - self.mode_start);
        self.update_footing(t, &toes);

        self.seq += 1;
        let mut status = BehaviorStatus {
            seq: self.seq,
            time_ns: now_ns,
            supply_v: state.supply_v,
            mode: self.mode.code(),
            expect_touchdown_s: [NO_TOUCHDOWN; 4],
            ..BehaviorStatus::default()
        };
        let mut command = Command {
            seq: self.seq,
            pwm: [0.0; 8],
            arm: 1,
            // Until the board first reports itself armed, and whenever its watchdog has latched
            // since: the latch means the commands stopped reaching the board (a stalled link or
            // host), and this one is fresh. Stopping for good is the operator's (SIGINT stops
            // the behavior, and the board's watchdog then holds the motors off).
            rearm: u8::from(!self.armed_seen || board.contains(Status::WATCHDOG_TIMEOUT)),
            state_seq: state.seq,
            computed_ns: now_ns,
        };
        let supply = Supply {
            measured: state.supply_v,
            scale: if state.supply_v > 1.0 {
                self.climb.nominal_supply_v / state.supply_v
            } else {
                1.0
            },
        };
        let gait_t = t - self.mode_start;
        status.gait_time_s = gait_t;
        if let Some(bound) = &mut self.bound {
            bound.observe(gait_t, &toes);
        }
        for leg in Leg::ALL {
            let target = self.target(leg, gait_t, pitch, &mut status);
            let l = leg.index();
            self.standing[l] = match self.mode {
                Mode::TreadTrot => status.in_expected_flight[l] == 0,
                Mode::BoundFront | Mode::BoundRear | Mode::Recover => {
                    self.bound.as_ref().is_some_and(|b| b.standing(leg, gait_t))
                }
                _ => false,
            };
            self.grounded[l] = status.in_expected_flight[l] == 0;
            let motors = state.leg(l);
            let (theta, dtheta) = (Vec2::from(motors.theta), Vec2::from(motors.dtheta));
            let (u, theta_d, toe) = leg_pwm(&self.params, &target, pitch, supply, theta, dtheta);
            set_leg_pair(&mut command.pwm, l, u.into());
            set_leg_pair(&mut status.target_theta, l, theta_d.into());
            status.kp = target.gains.kp;
            status.kd = target.gains.kd;
            self.last_toe[l] = toe;
            self.nominal_y[l] = target.toe.y + self.footing.extra(leg);
        }
        let terrain = self.terrain_message(state.board_time_us, now_ns);
        Output { command, status, change: self.pending.take(), terrain }
    }

    /// The terrain's bus message, if a measurement changed it since the last one.
    fn terrain_message(&mut self, board_time_us: u64, now_ns: u64) -> Option<TerrainEstimate> {
        let n = self.terrain.measurements();
        if n == self.terrain_published {
            return None;
        }
        self.terrain_published = n;
        self.terrain_seq += 1;
        let [front, rear] = self.terrain.standing_on();
        let steps = self.terrain.known_steps().min(TERRAIN_STEPS);
        let mut m = TerrainEstimate {
            seq: self.terrain_seq,
            time_ns: now_ns,
            board_time_us,
            measurements: n,
            body_x: self.terrain.body_x(),
            standing_on: [front, rear].map(|k| u32::try_from(k).unwrap_or(u32::MAX)),
            steps: steps as u32,
            ..TerrainEstimate::default()
        };
        for i in 0..steps {
            let Some(s) = self.terrain.raw_step(i + 1) else { break };
            let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
            m.riser_x[i] = nan(s.face().value());
            m.riser_x_sd[i] = nan(s.face().sd());
            m.tread_z[i] = nan(s.tread_z.value());
            m.tread_z_sd[i] = nan(s.tread_z.sd());
        }
        Some(m)
    }

    /// The mode transitions at behavior time `t`, given the measured `toes` (level hip frame).
    fn transitions(
        &mut self,
        t: f64,
        pitch: f64,
        detection: Option<proprio_bus::Detection>,
        toes: &[Vec2; 4],
    ) {
        let c = self.climb;
        let gait_t = t - self.mode_start;
        let det = detection.and_then(|d| {
            Some((DetectionKind::from_code(d.kind)?, Leg::from_index(d.leg.into())?))
        });
        match self.mode {
            Mode::Stand if gait_t >= c.stand_ms * 1e-3 => {
                self.change(t, Mode::Trot, ChangeReason::Stood, None);
            }
            Mode::Trot if self.ramp.is_some() => {}
            Mode::Trot => {
                if let Some((DetectionKind::Stair, leg)) = det {
                    self.terrain.riser_contact(leg.index(), toes, &self.load, pitch);
                    // A riser felt by the toe's force alone (the event's residual at or under
                    // the threshold) is known to the terrain, but the bound waits for the
                    // paper's residual event: of the same contact a few ms later, or, for a
                    // toe that met the riser's foot as it landed, of the partner's swing, the
                    // hips then nearer the riser. Bounding on the force alone took the survey's
                    // bare climbs from 248 to 241 of 320 (docs/results.md §The riser felt as
                    // the toe lands).
                    let swung = detection.is_some_and(|d| self.stair.residual_over(d.r_pos));
                    if leg.index() < 2 && swung {
                        self.start_bound(t, Pair::Front, ChangeReason::StairContact, Some(leg));
                    }
                }
            }
            // A riser above the swing: at the swing's end both front toes are still short of
            // its face (held by it) — extending them there would push the body over its rear
            // toes. Given up before the extension: standing in front of the riser. Judged at
            // the first riser only, where the odometry since the riser contact is a second
            // old: there, held toes stood within 5 mm of the face and those of every bound
            // that climbed at least 18 mm past it (docs/climb.md §Refusal); higher up the
            // odometry's drift is centimetres.
            Mode::BoundFront
                if self.terrain.standing_on()[0] == 0
                    && self.bound.is_some_and(|b| b.swing_ended(gait_t))
                    && [0, 1].into_iter().all(|l| {
                        self.terrain
                            .past_next_riser(l, toes[l], pitch)
                            .is_some_and(|past| past < c.over_riser_min)
                    }) =>
            {
                self.end_bound();
                // The front toes are held by the riser's face: off it first, as the recovery
                // backs off an obstacle, before the stand (standing up from the face pushed the
                // body back, nose-up, over its rear toes).
                for (end, toe) in self.bound_end.iter_mut().zip(toes).take(2) {
                    *end = Vec2::new(toe.x - c.recover.back_off, toe.y);
                }
                self.change(t, Mode::Refused, ChangeReason::RiserOutOfReach, None);
            }
            Mode::BoundFront | Mode::BoundRear | Mode::Recover => {
                let Some(mut bound) = self.bound else { return };
                if let Some((DetectionKind::Obstacle, leg)) = det {
                    let (l, current) = (leg.index(), self.last_toe[leg.index()]);
                    // A toe stopped at the felt face of the riser its pair is climbing met
                    // that riser (its nosing, in the swing), not something on a tread: the
                    // bound goes on (and at the first riser the refusal above judges it).
                    let at_riser = self.terrain.at_next_riser(l, toes[l], pitch, c.riser_match);
                    if !at_riser && bound.obstacle(leg, gait_t, current, toes[l]) {
                        self.bound = Some(bound);
                        // The bound's clock goes on: the mode changes, not the gait time.
                        let start = self.mode_start;
                        self.change(t, Mode::Recover, ChangeReason::Obstacle, Some(leg));
                        self.mode_start = start;
                        return;
                    }
                }
                if bound.timeline().phase(gait_t) == BoundPhase::Extend {
                    self.aim_landing(&mut bound, gait_t, pitch);
                    self.bound = Some(bound);
                }
                if bound.done(gait_t) {
                    let before = self.terrain.standing_on()[0];
                    let on =
                        self.terrain.landed(bound.pair == Pair::Front, toes, &self.load, pitch);
                    match bound.pair {
                        Pair::Front => {
                            self.end_bound();
                            if on > before {
                                self.failed_climbs = 0;
                            } else if self.climbing_bound {
                                self.failed_climbs += 1;
                            }
                            if self.failed_climbs >= c.climb_attempts {
                                self.change(t, Mode::Refused, ChangeReason::RiserOutOfReach, None);
                            } else {
                                self.change(t, Mode::TreadTrot, ChangeReason::FrontPairUp, None);
                            }
                        }
                        Pair::Rear => {
                            self.bounds_done += 1;
                            self.end_bound();
                            if pitch.abs() < c.level_pitch_deg.to_radians() {
                                self.change(
                                    t,
                                    Mode::Exit,
                                    ChangeReason::PitchLevelAfterBound,
                                    None,
                                );
                            } else {
                                self.change(t, Mode::TreadTrot, ChangeReason::RearPairUp, None);
                            }
                        }
                    }
                }
            }
            Mode::TreadTrot => {
                // A riser met by either pair lines the robot up for that pair's bound: the
                // front pair meets the next riser, or the rear pair the one the front already
                // climbed (the hips are about 1.5 treads apart). A tread met early looks much
                // like a riser in one swing; a riser is met again in the next swings, so a
                // pair's contact counts once `tread_confirmations` of them came within 1.5
                // periods of each other.
                let min_done = gait_t >= c.tread_trot_min_ms * 1e-3;
                let level = pitch.abs() < c.level_pitch_deg.to_radians();
                self.level_since = if level { Some(self.level_since.unwrap_or(t)) } else { None };
                let level_long = self.level_since.is_some_and(|s| t - s >= c.level_ms * 1e-3);
                match det {
                    // A riser is met ahead of the hip; a toe stopped further behind it struck
                    // something standing on the tread (the brick's face): no bound, which would
                    // pitch the body onto it, but the elevator reflex, which steps over it.
                    Some((DetectionKind::Stair, leg))
                        if toes[leg.index()].x < -c.riser_behind_max
                            && !self.terrain.at_next_riser(
                                leg.index(),
                                toes[leg.index()],
                                pitch,
                                c.riser_match,
                            ) =>
                    {
                        self.elevate_until[leg.index()] = t + c.elevator_ms * 1e-3;
                    }
                    Some((DetectionKind::Stair, leg)) if min_done => {
                        self.terrain.riser_contact(leg.index(), toes, &self.load, pitch);
                        let pair = if leg.index() < 2 { Pair::Front } else { Pair::Rear };
                        let p = usize::from(pair == Pair::Rear);
                        let window = 1.5 * self.tread.period_s();
                        let (n, last) = self.confirmations[p];
                        let n = if t - last <= window { n + 1 } else { 1 };
                        self.confirmations[p] = (n, t);
                        if n >= c.tread_confirmations {
                            self.start_bound(t, pair, ChangeReason::StairContact, Some(leg));
                        }
                    }
                    // No riser met and the body level for `level_ms` (the rear pair's last
                    // bound may leave a little pitch that the trot on the landing then evens
                    // out), or at the end of the tread trot: the top.
                    _ if (min_done && level_long)
                        || (gait_t >= c.tread_trot_max_ms * 1e-3 && level) =>
                    {
                        self.change(t, Mode::Exit, ChangeReason::NoRiserAhead, None);
                    }
                    _ if gait_t >= c.tread_trot_max_ms * 1e-3 => {
                        self.start_bound(t, Pair::Front, ChangeReason::TreadTrotTime, None);
                    }
                    _ => {}
                }
            }
            Mode::Exit if gait_t >= c.exit_cycles * self.ground.period_s() => {
                self.change(t, Mode::Done, ChangeReason::ExitDistanceTrotted, None);
            }
            _ => {}
        }
    }

    fn end_bound(&mut self) {
        self.bound = None;
        self.bound_end = self.last_toe;
    }

    /// The pitch limiter (beyond the paper, whose robot could only be tuned open loop): on the
    /// stairs, a pitch above `pitch_max_deg` shortens the front legs and lengthens the rear
    /// ones by `posture_gain` m per rad over it, at most `posture_max` m, low-passed with
    /// `posture_tau_ms`. The front pair climbs a tread before the rear pair reaches its riser
    /// (the hips are 1.5 treads apart), which alone would pitch the body up to 45°. The rear
    /// pair's `rear_deeper` ([`Self::rear_deeper_now`]) is low-passed the same way, with
    /// `rear_deeper_tau_ms`.
    fn update_posture(&mut self, pitch: f64, gait_t: f64) {
        let c = &self.climb;
        let on_stairs = self.on_stairs();
        let over = (pitch - c.pitch_max_deg.to_radians()).max(0.0);
        let goal = if on_stairs { (c.posture_gain * over).min(c.posture_max) } else { 0.0 };
        let a = (1e-3 / (c.posture_tau_ms * 1e-3).max(1e-3)).min(1.0);
        self.posture += a * (goal - self.posture);
        let goal = if self.rear_deeper_now(gait_t) { c.rear_deeper } else { 0.0 };
        let a =
            if c.rear_deeper_tau_ms > 0.0 { (1.0 / c.rear_deeper_tau_ms).min(1.0) } else { 1.0 };
        self.rear_extra += a * (goal - self.rear_extra);
    }

    /// Whether the robot is climbing: between the first bound and the exit.
    fn on_stairs(&self) -> bool {
        matches!(self.mode, Mode::BoundFront | Mode::BoundRear | Mode::Recover | Mode::TreadTrot)
    }

    /// The footing on the stairs (see [`crate::footing`]) from the momentum observer's toe
    /// loads (the momentum observer's, [`Self::load`]); off them, back to none.
    fn update_footing(&mut self, t: f64, toes: &[Vec2; 4]) {
        let dt = (t - self.last_t).clamp(0.0, 0.01);
        self.last_t = t;
        let on_stairs = self.on_stairs();
        if on_stairs {
            let found = std::array::from_fn(|l| self.nominal_y[l] - toes[l].y);
            self.footing.step(dt, self.standing, self.load, found);
        } else {
            self.footing.relax(dt);
        }
    }

    /// Whether the rear pair should stand `rear_deeper` deeper at gait time `gait_t`: while
    /// the front pair stands two treads above it as felt ([`Terrain::standing_on`]: a bound
    /// that landed back on its tread climbed nothing, so counting bounds would keep the rear
    /// deeper on the landing and the body nose-down), or one tread above it in a tread trot
    /// that met no riser for `rear_deeper_after_ms` (the front pair on the top, where no front
    /// bound comes first), so that the back of the body clears the riser the rear legs are
    /// about to climb.
    fn rear_deeper_now(&self, gait_t: f64) -> bool {
        let c = &self.climb;
        let [front, rear] = self.terrain.standing_on();
        // A front bound under way counts as climbed, as it will have once it lands.
        let bounding = self.bound.is_some_and(|b| b.pair == Pair::Front);
        front + usize::from(bounding) >= rear + 2
            || (self.mode == Mode::TreadTrot
                && front > rear
                && gait_t >= c.rear_deeper_after_ms * 1e-3)
    }

    /// The posture correction of `leg`: deeper for the rear pair, shallower for the front, and
    /// the rear pair's [`Self::rear_deeper_now`] on top.
    fn deeper(&self, leg: Leg) -> f64 {
        if leg.index() < 2 {
            -self.posture
        } else {
            self.posture + self.rear_extra
        }
    }

    fn start_bound(&mut self, t: f64, pair: Pair, reason: ChangeReason, leg: Option<Leg>) {
        let (mut config, mode) = match pair {
            Pair::Front => (self.climb.bound_front, Mode::BoundFront),
            Pair::Rear => (self.climb.bound_rear, Mode::BoundRear),
        };
        config.push_length = config.push_length_for(self.felt_rise(pair));
        self.bound = Some(Bound::new(pair, config, self.climb.recover, self.last_toe));
        for leg in Leg::ALL.into_iter().filter(|&l| pair.contains(l)) {
            self.footing.reset(leg);
        }
        self.confirmations = [(0, f64::NEG_INFINITY); 2];
        self.climbing_bound = reason == ChangeReason::StairContact;
        self.change(t, mode, reason, leg);
    }

    /// The felt rise of the step `pair` climbs next: the rear pair's was measured when the
    /// front pair landed on it; the front pair has only the steps below (stairs repeat their
    /// rise). `None` before any tread was felt.
    fn felt_rise(&self, pair: Pair) -> Option<f64> {
        self.felt(pair, |e| e.rise)
    }

    /// The felt run of the tread `pair` lands on next: the rear pair's was measured when the
    /// front pair felt the riser after it; the front pair has only the steps below. `None`
    /// before any run was felt.
    fn felt_run(&self, pair: Pair) -> Option<f64> {
        self.felt(pair, |e| e.run)
    }

    /// `of` the step `pair` climbs next, else of the highest step below it where it is known.
    fn felt(&self, pair: Pair, of: fn(&StepEstimate) -> Option<f64>) -> Option<f64> {
        let [front, rear] = self.terrain.standing_on();
        let next = if pair == Pair::Front { front + 1 } else { rear + 1 };
        (1..=next).rev().find_map(|k| self.terrain.estimate(k).as_ref().and_then(of))
    }

    /// In the bound's extension, aims each bounding leg's touchdown `land_run_fraction` of the
    /// felt run past the felt face of the tread it lands on, anew each cycle as the body moves
    /// (nothing while either is unknown: `land_x` stays, the cautious default).
    fn aim_landing(&self, bound: &mut Bound, gait_t: f64, pitch: f64) {
        let config = match bound.pair {
            Pair::Front => &self.climb.bound_front,
            Pair::Rear => &self.climb.bound_rear,
        };
        if config.land_run_fraction <= 0.0 {
            return;
        }
        let Some(run) = self.felt_run(bound.pair) else { return };
        let pair = bound.pair;
        for leg in Leg::ALL.into_iter().filter(|&l| pair.contains(l)) {
            if let Some(face) = self.terrain.next_riser_ahead(leg.index(), pitch) {
                bound.aim(leg, face + config.land_run_fraction * run, gait_t);
            }
        }
    }

    /// The target of `leg` at gait time `t`, filling its part of `status`.
    fn target(&self, leg: Leg, t: f64, pitch: f64, status: &mut BehaviorStatus) -> LegTarget {
        let l = leg.index();
        let stand = LegTarget::at(Vec2::new(0.0, -self.climb.stand_depth), self.ground.gains());
        let trot = |trot: &Trot, gait: GaitId, status: &mut BehaviorStatus| {
            let phase = trot.phase(leg, t);
            status.gait = gait.code();
            status.phase[l] = phase;
            status.in_expected_flight[l] = u8::from(trot.in_expected_flight(phase));
            let period = trot.period_s();
            let flight = trot.flight_window();
            let cycle = (t / period + leg.trot_offset() - phase).round();
            let swing = if phase < flight.start { cycle - 1.0 } else { cycle };
            status.expect_touchdown_s[l] = (swing + flight.end - leg.trot_offset()) * period;
            // The ground trot runs in the leg frame; the tread trot in the level frame, so that
            // its triangle stays level with the treads whatever the body's pitch (the paper's
            // triangle rotated to the stairs' slope). The observer compares each in its frame.
            let toe = trot.toe_at_phase(phase);
            let toe = if gait == GaitId::GroundTrot { leg_to_level(toe, pitch) } else { toe };
            let mut target = LegTarget::at(toe, trot.gains());
            if self.mode == Mode::Trot {
                let reach = self.climb.approach_reach;
                target.toe.x += if l < 2 { reach } else { -reach };
            }
            if gait == GaitId::TreadTrot {
                target.toe.y -= self.deeper(leg) + self.footing.extra(leg);
                // The elevator reflex: the swing goes higher (the toe's length is kept within
                // reach when the command is made).
                if self.mode_start + t < self.elevate_until[l] && trot.in_expected_flight(phase) {
                    target.toe.y += self.climb.elevator_lift;
                }
                // From where the bound left the toe onto the triangle.
                let s = t / (self.climb.tread_trot_blend_ms * 1e-3).max(1e-3);
                target.toe = crate::legs::blend(self.bound_end[l], target.toe, s);
            }
            // Only the swing is placed: a standing toe held off the edge pushes the body back.
            if self.climb.nosing_margin > 0.0 && trot.in_expected_flight(phase) {
                if let Some(least) = self.terrain.nosing_limit(l, pitch, self.climb.nosing_margin) {
                    target.toe.x = target.toe.x.max(least);
                }
            }
            target
        };
        match self.mode {
            Mode::Stand | Mode::Done => {
                status.gait = GaitId::None.code();
                stand
            }
            Mode::Refused => {
                // From where the bound left the toes (the front ones high on the riser's face:
                // a jump to the stand pushed the body back over) down to the stand, the toes
                // ahead of the hips.
                status.gait = GaitId::None.code();
                let stand = Vec2::new(self.climb.refused_toe_x, -self.climb.stand_depth);
                let s = t / (self.climb.tread_trot_blend_ms * 1e-3).max(1e-3);
                LegTarget::at(crate::legs::blend(self.bound_end[l], stand, s), self.ground.gains())
            }
            Mode::Trot if self.ramp.is_some() => {
                // The identification swing: no gait the observer has a reference of.
                let Some(ramp) = &self.ramp else { return stand };
                status.gait = GaitId::None.code();
                status.phase[l] = ramp.phase(leg, t);
                LegTarget::at(leg_to_level(ramp.target_toe(leg, t), pitch), ramp.gains())
            }
            Mode::Trot | Mode::Exit => trot(&self.ground, GaitId::GroundTrot, status),
            Mode::TreadTrot => trot(&self.tread, GaitId::TreadTrot, status),
            Mode::BoundFront | Mode::BoundRear | Mode::Recover => {
                let Some(bound) = &self.bound else { return stand };
                status.gait = GaitId::Bound.code();
                let (flying, td) = bound.expectation(leg, t);
                status.in_expected_flight[l] = u8::from(flying);
                status.expect_touchdown_s[l] = td.unwrap_or(NO_TOUCHDOWN);
                status.phase[l] = (t / bound.timeline().done).clamp(0.0, 1.0 - 1e-9);
                let mut target = bound.target(leg, t, self.deeper(leg));
                if bound.standing(leg, t) {
                    target.toe.y -= self.footing.extra(leg);
                }
                target
            }
        }
    }
}
