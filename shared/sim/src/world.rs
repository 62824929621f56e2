//! The simulated world of docs/model.md §Simulated world, one 1 ms motor-board tick at a
//! time: the body on its four legs on the terrain, the actuation delay, the supply, the IMU
//! and the truth.
//!
//! Each tick: the commanded PWM is clamped to ±1 and pushed through each leg's actuation
//! [`DelayLine`] at the 1 ms tick (docs/model.md §Actuation delay); then `substeps`
//! substeps (default 10 → 0.1 ms), each of which
//! 1. finds every toe's and the body outline's contacts with the terrain and their forces
//!    (toe forces from the state at the start of the substep, see [`crate::contact`]);
//! 2. advances each leg with the model crate's full dynamics (paper eq. 1 with friction,
//!    motor model eqs. 2–4 from the delayed PWM and the supply voltage, the toe force in the
//!    leg frame) by RK4 in its hip frame;
//! 3. advances the body by semi-implicit Euler under gravity and the ground forces acting at
//!    the toes (and at the outline points that touch).
//!
//! Why RK4 for the legs: a swinging leg is what the observer predicts, so the truth's own
//! integration error must be far below the residuals it looks for (0.05 rad, 5 rad/s); RK4 at
//! 0.1 ms is accurate to far below the encoders' resolution, where semi-implicit Euler is
//! only first order. Contact stiffness does not limit it: the contact law is kept within what
//! the substep resolves (see [`crate::contact`]). The body is slow (5.5 kg on springs of a few kN/m
//! through the legs), so semi-implicit Euler, which keeps its oscillations from growing, is
//! enough.
//!
//! The legs' hip frames move with the body. The translational part of that is exact here: the
//! hip's acceleration `a_hip` acts on every link like gravity, so each leg is given the
//! effective gravity `g_b = Rᵀ·((0, −g) − a_hip)` in its leg frame (the model's [`step_in`]
//! takes it as a vector), using the body's acceleration of this substep. The rotational terms
//! (the body's angular acceleration and rate acting on the links' inertia about the hip, about
//! 0.006 kg·m²) are left out; they matter only in violent pitching and the legs'
//! reaction on the body is left out anyway (see [`crate::body`]).
//!
//! No allocation after [`World::new`], no I/O, no clock: the same scenario and seed give the
//! same outputs bit for bit.

use crate::body::{moment, BodyModel, BodyState, OUTLINE_POINTS};
use crate::contact::{body_mobility, touch_force, ContactParams};
use crate::imu::{Imu, ImuReading};
use crate::rng::Rng;
use crate::scenario::Scenario;
use crate::terrain::{obstacle_step, ContactKind, Terrain, TerrainFor, Touch, Touches};
use crate::truth::{Fall, TickEvents, Truth, TruthEvent};
use proprio_config::{Check, ConfigError, RobotConfig, Validate};
use proprio_model::dynamics::mass_matrix;
use proprio_model::motor::clamp_pwm;
use proprio_model::{
    gravity_in_leg_frame, inverse_kinematics, step_in, Actuation, DelayError, DelayLine, Drive,
    Integrator, LegKinematics, LegParams, LegState, Mat2, ModelKind, Vec2,
};
use std::path::Path;

/// The motor board's tick, s: one [`World::tick`].
pub const TICK_S: f64 = 1e-3;
/// Actuation delay-line capacity in ticks: 62 ms, above the largest delay a scenario allows.
pub const DELAY_CAPACITY: usize = 64;
/// The IMU's noise stream number (the board's encoders and faults use their own streams of
/// the same seed).
pub const IMU_STREAM: u64 = 0x5349_4D49_4D55;

/// Why a world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The robot config or the scenario has a bad value.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A value that is valid on its own but not for this robot (such as a start toe point
    /// the legs cannot reach).
    #[error("{key} = {value} is out of range (allowed: {allowed})")]
    OutOfRange { key: String, value: String, allowed: String },
}

/// A toe's contact, as truth.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ToeContact {
    /// The feature pressed deepest at the end of the tick among those that carry force
    /// (`None`: free).
    pub kind: ContactKind,
    /// Ground force on the toe, world frame, N, plus any external force set with
    /// [`World::set_external_toe_force`]: the mean over the tick's substeps (what a 1 kHz
    /// estimate of the toe force should be compared with).
    pub force: Vec2,
    /// Penetration into that feature at the end of the tick, m (0 when free).
    pub penetration: f64,
    /// Toe centre in the world at the end of the tick, m.
    pub position: Vec2,
}

/// Everything one tick produces.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TickOutput {
    /// Simulated time at the end of the tick, s.
    pub time_s: f64,
    /// True leg states in model angles (docs/model.md §Frames and angles), legs 0 FL, 1 FR, 2 RL,
    /// 3 RR.
    pub legs: [LegState; 4],
    /// PWM that acted during the tick (clamped, after the actuation delay), model order
    /// `2·leg + j`.
    pub pwm: [f64; 8],
    /// Supply voltage during the tick, V.
    pub supply_v: f64,
    /// The IMU, noisy.
    pub imu: ImuReading,
    /// The body's true pose and velocity at the end of the tick.
    pub body: BodyState,
    pub toes: [ToeContact; 4],
    /// What the body outline touches at the end of the tick (`None` normally).
    pub body_contact: ContactKind,
    /// The truth events of this tick.
    pub events: TickEvents,
}

impl TickOutput {
    /// Motor angles `θ`, model order `2·leg + j`, rad.
    pub fn theta(&self) -> [f64; 8] {
        std::array::from_fn(|m| self.legs[m / 2].theta[m % 2])
    }

    /// Motor rates `θ̇`, model order, rad/s.
    pub fn dtheta(&self) -> [f64; 8] {
        std::array::from_fn(|m| self.legs[m / 2].dtheta[m % 2])
    }
}

/// The simulated world.
#[derive(Debug, Clone)]
pub struct World {
    params: LegParams,
    body_model: BodyModel,
    contact: ContactParams,
    mu: f64,
    fixed_body: bool,
    g: f64,
    substeps: u32,
    dt: f64,
    /// Left (legs 0, 2) and right (legs 1, 3) terrain, and the union for the body.
    side_terrain: [Terrain; 2],
    body_terrain: Terrain,
    delay: [DelayLine<DELAY_CAPACITY>; 4],
    legs: [LegState; 4],
    body: BodyState,
    voltage0: f64,
    sag: f64,
    imu: Imu,
    truth: Truth,
    ticks: u64,
    toes: [ToeContact; 4],
    /// Stick anchors of the toes and of the outline points that touch (see
    /// [`crate::contact`]); `None` while free.
    toe_anchor: [Option<Vec2>; 4],
    /// External forces on the toes, world frame, N ([`World::set_external_toe_force`]).
    external: [Vec2; 4],
    outline_anchor: [Option<Vec2>; OUTLINE_POINTS],
    body_contact: ContactKind,
    out: TickOutput,
}

fn check<T: Validate>(what: &str, value: &T) -> Result<(), ConfigError> {
    let mut c = Check::new(Path::new(what));
    value.validate(&mut c);
    c.finish()
}

fn out_of_range(key: &str, value: impl std::fmt::Display, allowed: impl Into<String>) -> SimError {
    SimError::OutOfRange { key: key.to_owned(), value: value.to_string(), allowed: allowed.into() }
}

impl World {
    /// The world of `scenario` for the robot of `robot` (nominal parameters, scaled by the
    /// scenario's `[truth]`), with the default contact law.
    pub fn new(scenario: &Scenario, robot: &RobotConfig) -> Result<Self, SimError> {
        Self::with_contact(scenario, robot, ContactParams::DEFAULT)
    }

    /// The same with other contact constants.
    pub fn with_contact(
        scenario: &Scenario,
        robot: &RobotConfig,
        contact: ContactParams,
    ) -> Result<Self, SimError> {
        check("robot config", robot)?;
        check("scenario", scenario)?;
        for (key, v) in [
            ("contact.toe_radius", contact.toe_radius),
            ("contact.stiffness", contact.stiffness),
            ("contact.tangential_stiffness", contact.tangential_stiffness),
            ("contact.slip_velocity", contact.slip_velocity),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(out_of_range(key, v, "> 0"));
            }
        }
        if !(contact.damping.is_finite() && contact.damping >= 0.0) {
            return Err(out_of_range("contact.damping", contact.damping, ">= 0"));
        }

        let params = scenario.truth_params(robot);
        let start = &scenario.robot;
        let theta = inverse_kinematics(&params, start.toe()).map_err(|_| {
            out_of_range(
                "robot.toe_x, robot.toe_z",
                format!("({}, {})", start.toe_x, start.toe_z),
                format!("a point {:.3} to {:.3} m from the hip", params.r_min(), params.r_max()),
            )
        })?;
        let delay_s = scenario.truth_delay_s(robot);
        let line = DelayLine::new(delay_s, TICK_S).map_err(|e| match e {
            DelayError::TooLong { max_s, .. } => {
                out_of_range("truth.delay_ms", delay_s * 1e3, format!("0 to {} ms", max_s * 1e3))
            }
            DelayError::Invalid { .. } => out_of_range("truth.delay_ms", delay_s * 1e3, ">= 0"),
        })?;

        let w = &scenario.world;
        let stairs = w.stairs.map_or(0, |s| s.count);
        let obstacle_steps = w.obstacles.iter().map(|o| obstacle_step(w.stairs, o)).collect();
        let body = BodyState {
            x: start.start_x,
            z: start.start_z,
            pitch: start.start_pitch,
            ..BodyState::default()
        };
        let legs = [LegState::new(theta, Vec2::zeros()); 4];
        let voltage0 = scenario.start_voltage(robot);
        let mut world = Self {
            params,
            body_model: BodyModel::new(robot.body.mass, robot.body.pitch_inertia, robot.body.hip_x),
            contact,
            mu: w.friction,
            fixed_body: w.fixed_body,
            g: robot.world.g,
            substeps: w.substeps,
            dt: TICK_S / f64::from(w.substeps),
            side_terrain: [Terrain::new(w, TerrainFor::Left), Terrain::new(w, TerrainFor::Right)],
            body_terrain: Terrain::new(w, TerrainFor::Body),
            delay: [line; 4],
            legs,
            body,
            voltage0,
            sag: scenario.power.sag_v_per_s,
            imu: Imu::new(
                &scenario.sensors,
                robot.world.g,
                Rng::new(scenario.run.seed, IMU_STREAM),
            ),
            truth: Truth::new(stairs, obstacle_steps),
            ticks: 0,
            toes: [ToeContact::default(); 4],
            toe_anchor: [None; 4],
            external: [Vec2::zeros(); 4],
            outline_anchor: [None; OUTLINE_POINTS],
            body_contact: ContactKind::None,
            out: TickOutput::default(),
        };
        let rot = world.body.rotation();
        for leg in 0..4 {
            let k = LegKinematics::new(&world.params, world.legs[leg].theta);
            world.toes[leg].position = world.toe_world(leg, &k, &rot).0;
        }
        world.out = TickOutput {
            legs,
            supply_v: voltage0,
            imu: world.imu.ideal(&body, Vec2::zeros()),
            body,
            toes: world.toes,
            ..TickOutput::default()
        };
        Ok(world)
    }

    /// Advances exactly one 1 ms tick with `pwm` (model order `2·leg + j`, clamped to ±1; a
    /// NaN counts as 0) commanded at its start, and returns what the tick produced. The
    /// truth events of the tick are copied into the output's fixed-capacity
    /// [`TickEvents`]; the whole run's stay in [`World::events`], reserved at construction
    /// for every event a run can have (see [`crate::truth`]), so nothing needs draining.
    pub fn tick(&mut self, pwm: &[f64; 8]) -> &TickOutput {
        self.truth.begin_tick();
        let t0 = self.ticks as f64 * TICK_S;
        let mut applied = [Vec2::zeros(); 4];
        for (leg, a) in applied.iter_mut().enumerate() {
            let cmd = Vec2::new(clamp_pwm(pwm[2 * leg], 1.0), clamp_pwm(pwm[2 * leg + 1], 1.0));
            *a = self.delay[leg].push(cmd);
        }
        let voltage = (self.voltage0 - self.sag * t0).max(0.0);
        let v_start = self.body.velocity();
        let mut force_sum = [Vec2::zeros(); 4];
        for s in 0..self.substeps {
            let t = t0 + f64::from(s + 1) * self.dt;
            self.substep(t, &applied, voltage, &mut force_sum);
        }
        self.ticks += 1;

        let accel =
            if self.fixed_body { Vec2::zeros() } else { (self.body.velocity() - v_start) / TICK_S };
        let mut toes = self.toes;
        for (toe, sum) in toes.iter_mut().zip(force_sum) {
            toe.force = sum / f64::from(self.substeps);
        }
        self.out = TickOutput {
            time_s: self.ticks as f64 * TICK_S,
            legs: self.legs,
            pwm: std::array::from_fn(|m| applied[m / 2][m % 2]),
            supply_v: voltage,
            imu: self.imu.measure(&self.body, accel),
            body: self.body,
            toes,
            body_contact: self.body_contact,
            events: *self.truth.tick_events(),
        };
        &self.out
    }

    /// World position of toe `leg` and its offset from the body centre, from the leg's
    /// kinematics `k` and the body's rotation `rot` (taken once per substep: the body turns
    /// only at its end).
    fn toe_world(&self, leg: usize, k: &LegKinematics, rot: &Mat2) -> (Vec2, Vec2) {
        let r = rot * (self.body_model.hip(leg) + k.toe);
        (self.body.position() + r, r)
    }

    fn substep(&mut self, t: f64, applied: &[Vec2; 4], voltage: f64, force_sum: &mut [Vec2; 4]) {
        let rot = self.body.rotation();
        let free = !self.fixed_body;
        let mut net_f = Vec2::zeros();
        let mut net_m = 0.0;
        let mut toe_f = [Vec2::zeros(); 4];
        let mut treads = [None; 4];
        // Each leg's kinematics at the start of the substep: the contact search's, and the
        // first RK4 stage's (the legs do not move in between).
        // (An array literal, built in place: `array::from_fn` was not inlined and copied them.)
        let kin = |leg: usize| LegKinematics::new(&self.params, self.legs[leg].theta);
        let kin = [kin(0), kin(1), kin(2), kin(3)];

        for (leg, k) in kin.iter().enumerate() {
            let (toe, r) = self.toe_world(leg, k, &rot);
            let touches = self.side_terrain[leg % 2].touches(toe, self.contact.toe_radius);
            let mut f = Vec2::zeros();
            let (mut kind, mut deepest) = (ContactKind::None, 0.0);
            if touches.is_empty() {
                self.toe_anchor[leg] = None;
            } else {
                let anchor = self.toe_anchor[leg].get_or_insert(toe);
                let s = self.legs[leg];
                let jac = k.jacobian();
                let v = self.body.point_velocity(r) + rot * (jac * s.dtheta);
                // M is positive definite for any valid parameters, so the inverse exists.
                let m_inv = mass_matrix(&self.params, k).try_inverse().unwrap_or_else(Mat2::zeros);
                let mut w = rot * jac * m_inv * jac.transpose() * rot.transpose();
                if free {
                    w += body_mobility(self.body_model.mass, self.body_model.inertia, r);
                }
                for touch in touches.as_slice() {
                    let (ft, f_n) = touch_force(
                        &self.contact,
                        self.mu,
                        touch,
                        toe,
                        v,
                        &w,
                        self.dt,
                        Some(&mut *anchor),
                    );
                    f += ft;
                    // A touch that carries no force (leaving fast) is not a contact.
                    if f_n > 0.0 {
                        self.truth.toe_touch(t, leg, touch.kind);
                        treads[leg] = treads[leg].max(self.truth.tread_of(touch.kind));
                        if touch.depth > deepest {
                            (kind, deepest) = (touch.kind, touch.depth);
                        }
                    }
                }
            }
            // A test's push on the toe acts like any contact: on the leg and, through the hip,
            // on the body.
            f += self.external[leg];
            self.toes[leg] = ToeContact { kind, force: f, penetration: deepest, position: toe };
            toe_f[leg] = f;
            net_f += f;
            net_m += moment(r, f);
            force_sum[leg] += f;
        }

        self.body_contact = self.body_contacts(t, &mut net_f, &mut net_m);

        let (accel, alpha) = if free {
            (net_f / self.body_model.mass - Vec2::new(0.0, self.g), net_m / self.body_model.inertia)
        } else {
            (Vec2::zeros(), 0.0)
        };
        let omega = self.body.pitch_rate;
        for leg in 0..4 {
            // The effective gravity in the leg frame, handed to the model as it is: not as a
            // magnitude and a pitch (a square root and an `atan2` here, and a sine and cosine
            // in the model to turn them back into this vector, for every leg and substep).
            let gb = if free {
                let r_hip = rot * self.body_model.hip(leg);
                let a_hip = accel + alpha * Vec2::new(-r_hip.y, r_hip.x) - omega * omega * r_hip;
                rot.transpose() * (Vec2::new(0.0, -self.g) - a_hip)
            } else {
                gravity_in_leg_frame(self.g, self.body.pitch)
            };
            let drive = Drive {
                actuation: Actuation::Pwm { pwm: applied[leg], voltage },
                toe_force: rot.transpose() * toe_f[leg],
                // Not used by `step_in`, which takes `gb`.
                pitch: self.body.pitch,
            };
            let s = self.legs[leg];
            let (p, dt) = (&self.params, self.dt);
            self.legs[leg] =
                step_in(p, ModelKind::Full, Integrator::Rk4, &kin[leg], &s, &drive, gb, dt);
        }
        if free {
            self.body_model.step(&mut self.body, net_f, net_m, self.g, self.dt);
        }
        self.truth.pitch(t, self.body.pitch);
        self.truth.stance(t, treads);
    }

    /// Contacts of the body outline with the union terrain: the outline's sampled points in
    /// the terrain, and the terrain's corners inside the outline (a nosing between two
    /// samples). Adds their forces to the body's and returns the deepest feature.
    fn body_contacts(&mut self, t: f64, net_f: &mut Vec2, net_m: &mut f64) -> ContactKind {
        let b = self.body;
        let bm = &self.body_model;
        let (s, c) = (b.pitch.sin().abs(), b.pitch.cos().abs());
        let half_w = bm.half_length * c + bm.half_height * s;
        let half_h = bm.half_length * s + bm.half_height * c;
        let (x0, x1) = (b.x - half_w, b.x + half_w);
        if b.z - half_h > self.body_terrain.max_height_between(x0, x1) {
            self.outline_anchor = [None; OUTLINE_POINTS];
            return ContactKind::None;
        }
        let rot = b.rotation();
        let free = !self.fixed_body;
        let (mut kind, mut deepest) = (ContactKind::None, 0.0);
        let mut apply = |touch: &Touch,
                         r: Vec2,
                         anchor: Option<&mut Vec2>,
                         net_f: &mut Vec2,
                         net_m: &mut f64| {
            let w = if free { body_mobility(bm.mass, bm.inertia, r) } else { Mat2::zeros() };
            let (f, f_n) = touch_force(
                &self.contact,
                self.mu,
                touch,
                b.position() + r,
                b.point_velocity(r),
                &w,
                self.dt,
                anchor,
            );
            *net_f += f;
            *net_m += moment(r, f);
            if f_n > 0.0 && touch.depth > deepest {
                (kind, deepest) = (touch.kind, touch.depth);
            }
        };
        for (p, anchor) in bm.outline.iter().zip(self.outline_anchor.iter_mut()) {
            let r = rot * p;
            let q = b.position() + r;
            let touches: Touches = self.body_terrain.touches(q, 0.0);
            if touches.is_empty() {
                *anchor = None;
                continue;
            }
            let anchor = anchor.get_or_insert(q);
            for touch in touches.as_slice() {
                apply(touch, r, Some(&mut *anchor), net_f, net_m);
            }
        }
        for (q, corner_kind) in self.body_terrain.corners_between(x0, x1) {
            if let Some((depth, edge_normal)) = bm.inside(&b, q) {
                // The corner pushes the body out through its nearest edge; the body slides
                // over it with the tanh law (a corner has no anchor of its own).
                let touch = Touch { depth, normal: -edge_normal, kind: corner_kind };
                apply(&touch, q - b.position(), None, net_f, net_m);
            }
        }
        if kind.is_contact() {
            self.truth.body_touch(t, kind);
        }
        kind
    }

    /// Applies `force_world` (N, world frame) to toe `leg` (0..4) from the next tick on, in
    /// every substep until changed; zero clears it. It adds to the terrain's contact force: it
    /// acts on the leg as a toe force (paper eq. 1, `+ Jᵀ·F` in the leg frame) and, through the
    /// hip, on a free body, and it is part of the tick's [`ToeContact::force`] (which a toe
    /// force estimate is compared with). It does not make a contact: [`ToeContact::kind`] and
    /// the truth events see only the terrain. For tests that push a leg with a known force; a
    /// `leg` out of range or a non-finite force is ignored. Allocates nothing.
    pub fn set_external_toe_force(&mut self, leg: usize, force_world: Vec2) {
        if let Some(f) = self.external.get_mut(leg) {
            if force_world.iter().all(|x| x.is_finite()) {
                *f = force_world;
            }
        }
    }

    /// The external force on toe `leg` set by
    /// [`set_external_toe_force`](Self::set_external_toe_force), world frame, N (zero for a leg
    /// out of range).
    pub fn external_toe_force(&self, leg: usize) -> Vec2 {
        self.external.get(leg).copied().unwrap_or_else(Vec2::zeros)
    }

    /// The last tick's output (before the first tick: the start state).
    pub fn output(&self) -> &TickOutput {
        &self.out
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.ticks as f64 * TICK_S
    }

    /// Ticks run so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The highest tread that has carried a front and a rear foot at once.
    pub fn stairs_climbed(&self) -> u32 {
        self.truth.stairs_climbed()
    }

    /// Whether, when and why the robot fell.
    pub fn fell(&self) -> Option<Fall> {
        self.truth.fall()
    }

    /// Every truth event so far, in order.
    pub fn events(&self) -> &[TruthEvent] {
        self.truth.events()
    }

    /// The simulated robot's leg parameters (the truth).
    pub fn params(&self) -> &LegParams {
        &self.params
    }

    /// The body's mass, inertia and outline.
    pub fn body_model(&self) -> &BodyModel {
        &self.body_model
    }

    /// The contact constants.
    pub fn contact_params(&self) -> &ContactParams {
        &self.contact
    }

    /// The terrain leg `leg` meets.
    pub fn terrain_of_leg(&self, leg: usize) -> &Terrain {
        &self.side_terrain[leg % 2]
    }

    /// The terrain the body meets (both sides' obstacles).
    pub fn body_terrain(&self) -> &Terrain {
        &self.body_terrain
    }

    /// Substeps per tick.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Actuation delay of the truth, in ticks.
    pub fn delay_ticks(&self) -> f64 {
        self.delay[0].delay_steps()
    }
}
