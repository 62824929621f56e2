//! Test rig: a "truth" of four legs simulated with the model crate (free air plus whatever toe
//! forces a test applies), the gateway's clamp and the board's actuation delay, and stand-ins
//! for the behavior (a PD-tracked trot, a bound's swing) that publish its status.
//!
//! The truth integrates the full model with RK4 at a quarter of the observer's step, so that
//! even with matched parameters the observer's predictions are not identical by construction.

#![allow(dead_code)]

use proprio_bus::{
    leg_pair, motor_index, BehaviorStatus, GaitId, Mode, Residuals, State, NUM_MOTORS,
};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg, Trot};
use proprio_model::motor::{clamp_pwm, pd, pwm_limit, PdGains};
use proprio_model::{
    inverse_kinematics, step, DelayLine, Drive, Integrator, LegKinematics, LegParams, LegState,
    ModelKind, Vec2,
};
use proprio_observer::{Observer, ObserverConfig};
use std::path::Path;

pub const DT: f64 = 1e-3;

pub fn robot() -> RobotConfig {
    proprio_config::parse(Path::new("robot.toml"), include_str!("../../../../config/robot.toml"))
        .unwrap()
}

/// observer.toml, with no link lag: these tests' truth applies a command after robot.toml's
/// delay alone, with no board in between.
pub fn observer_config() -> ObserverConfig {
    let mut c: ObserverConfig = proprio_config::parse(
        Path::new("observer.toml"),
        include_str!("../../../../config/observer.toml"),
    )
    .unwrap();
    c.online.link_lag_ticks = 0;
    c
}

pub fn gait_config() -> GaitConfig {
    proprio_config::parse(Path::new("gait.toml"), include_str!("../../../../config/gait.toml"))
        .unwrap()
}

pub fn nominal() -> LegParams {
    robot().leg_params()
}

/// An external toe force on `leg` at time `t` (s) given the leg's state and geometry, N.
pub type Force<'a> = &'a dyn Fn(usize, f64, &LegState, &LegKinematics) -> Vec2;

pub fn no_force(_: usize, _: f64, _: &LegState, _: &LegKinematics) -> Vec2 {
    Vec2::zeros()
}

/// The simulated legs.
pub struct Truth {
    pub params: LegParams,
    pub legs: [LegState; 4],
    delays: [DelayLine<64>; 4],
    pub substeps: usize,
    pub voltage: f64,
    i_max: f64,
    /// Time of the current sample, s.
    pub t: f64,
    /// Toe forces applied during the last sample (at its last substep), N.
    pub last_force: [Vec2; 4],
}

impl Truth {
    pub fn new(params: LegParams, legs: [LegState; 4]) -> Self {
        let robot = robot();
        Self {
            params,
            legs,
            delays: [DelayLine::new(robot.delay_s(), DT).unwrap(); 4],
            substeps: 4,
            voltage: robot.supply.nominal_voltage,
            i_max: robot.motor.i_max,
            t: 0.0,
            last_force: [Vec2::zeros(); 4],
        }
    }

    /// The board's state frame for the current sample `seq`.
    pub fn state(&self, seq: u64) -> State {
        let mut s = State {
            seq,
            board_time_us: seq * 1000,
            supply_v: self.voltage,
            received_ns: seq * 1_000_000,
            ..State::default()
        };
        for (l, leg) in self.legs.iter().enumerate() {
            for j in 0..2 {
                s.theta[motor_index(l, j)] = leg.theta[j];
                s.dtheta[motor_index(l, j)] = leg.dtheta[j];
            }
        }
        s
    }

    /// Applies the command computed from the current sample (clamped as the gateway does,
    /// delayed as the board does) and advances to the next sample.
    pub fn step(&mut self, cmd: &[f64; NUM_MOTORS], force: Force<'_>) {
        let limit = pwm_limit(self.i_max, self.params.r, self.voltage);
        let h = DT / self.substeps as f64;
        for l in 0..4 {
            let c = Vec2::from(leg_pair(cmd, l)).map(|u| clamp_pwm(u, limit));
            let applied = self.delays[l].push(c);
            let mut s = self.legs[l];
            for i in 0..self.substeps {
                let k = LegKinematics::new(&self.params, s.theta);
                let f = force(l, self.t + i as f64 * h, &s, &k);
                self.last_force[l] = f;
                let drive = Drive::pwm(applied, self.voltage).with_toe_force(f);
                s = step(&self.params, ModelKind::Full, Integrator::Rk4, &s, &drive, h);
            }
            self.legs[l] = s;
        }
        self.t += DT;
    }
}

/// The toe's velocity, m/s.
pub fn toe_velocity(k: &LegKinematics, s: &LegState) -> Vec2 {
    k.jacobian() * s.dtheta
}

/// A spring-damper contact pushing the toe out of the half plane `n·P < c` (n unit).
pub fn half_plane(k: &LegKinematics, s: &LegState, n: Vec2, c: f64) -> Vec2 {
    contact(k, s, n, c, 2.0e4, 150.0)
}

/// [`half_plane`] with a given stiffness (N/m) and damping (N·s/m).
pub fn contact(
    k: &LegKinematics,
    s: &LegState,
    n: Vec2,
    c: f64,
    stiffness: f64,
    damping: f64,
) -> Vec2 {
    let depth = c - n.dot(&k.toe);
    if depth <= 0.0 {
        return Vec2::zeros();
    }
    let rate = -n.dot(&toe_velocity(k, s));
    // Never pulling.
    let push = (stiffness * depth + damping * rate).max(0.0);
    push * n
}

/// A behavior stand-in running a trot with the PD law.
pub struct TrotDriver {
    pub trot: Trot,
    pub params: LegParams,
    pub gait: GaitId,
}

impl TrotDriver {
    pub fn new(trot: Trot) -> Self {
        let gait = match trot.kind() {
            proprio_gait::TrotKind::Ground => GaitId::GroundTrot,
            proprio_gait::TrotKind::Tread => GaitId::TreadTrot,
        };
        Self { trot, params: nominal(), gait }
    }

    /// Each leg at rest on its target at gait time `t`.
    pub fn initial(&self, t: f64) -> [LegState; 4] {
        Leg::ALL.map(|l| {
            LegState::new(self.trot.target_theta(&self.params, l, t).unwrap(), Vec2::zeros())
        })
    }

    /// The command and the status for the sample at gait time `t`.
    pub fn command(
        &self,
        seq: u64,
        t: f64,
        legs: &[LegState; 4],
        voltage: f64,
    ) -> ([f64; 8], BehaviorStatus) {
        let gains = self.trot.gains();
        let mut cmd = [0.0; 8];
        let mut status = BehaviorStatus {
            seq,
            time_ns: seq * 1_000_000,
            mode: if self.gait == GaitId::GroundTrot {
                Mode::Trot.code()
            } else {
                Mode::TreadTrot.code()
            },
            gait: self.gait.code(),
            gait_time_s: t,
            kp: gains.kp,
            kd: gains.kd,
            supply_v: voltage,
            ..BehaviorStatus::default()
        };
        let period = self.trot.period_s();
        let td_phase = self.trot.path().touchdown();
        for leg in Leg::ALL {
            let l = leg.index();
            let theta_d = self.trot.target_theta(&self.params, leg, t).unwrap();
            let u = pd(gains, theta_d, legs[l].theta, legs[l].dtheta);
            let phase = self.trot.phase(leg, t);
            status.phase[l] = phase;
            status.in_expected_flight[l] = u8::from(self.trot.in_expected_flight(phase));
            // The current swing's touchdown, or the last one's, kept through the stance.
            status.expect_touchdown_s[l] = self
                .trot
                .expected_touchdown(leg, t)
                .unwrap_or(t - (phase - td_phase).rem_euclid(1.0) * period);
            for j in 0..2 {
                cmd[motor_index(l, j)] = u[j];
                status.target_theta[motor_index(l, j)] = theta_d[j];
            }
        }
        (cmd, status)
    }
}

/// The loop of every test run: the observer steps on each sample with the command and status
/// that `schedule(k, t, legs, voltage)` gives, then `each(k, residuals, status, truth)` runs
/// (before the truth moves on).
fn run_schedule(
    observer: &mut Observer,
    truth: &mut Truth,
    samples: u64,
    force: Force<'_>,
    schedule: impl Fn(u64, f64, &[LegState; 4], f64) -> ([f64; 8], BehaviorStatus),
    mut each: impl FnMut(u64, &Residuals, &BehaviorStatus, &Truth),
) {
    for k in 0..samples {
        let t = k as f64 * DT;
        let state = truth.state(k);
        let (cmd, status) = schedule(k, t, &truth.legs, truth.voltage);
        let r = observer.step(&state, &cmd, &status);
        each(k, r, &status, truth);
        truth.step(&cmd, force);
    }
}

/// Runs `samples` samples of a trot, calling `each(k, residuals, status, truth)` after the
/// observer's step for sample `k` (before the truth moves on).
pub fn run_trot(
    observer: &mut Observer,
    truth: &mut Truth,
    driver: &TrotDriver,
    samples: u64,
    force: Force<'_>,
    each: impl FnMut(u64, &Residuals, &BehaviorStatus, &Truth),
) {
    run_schedule(observer, truth, samples, force, |k, t, l, v| driver.command(k, t, l, v), each);
}

/// A bound's swing of the rear pair (paper III.B, Fig. 6), as the behavior might run it: the
/// front legs hold, the rear legs retract, swing forward and reach down to touchdown.
pub struct BoundSwing {
    pub params: LegParams,
    pub gains: PdGains,
    /// Swing start and expected touchdown, s.
    pub start: f64,
    pub touchdown: f64,
    /// Toe waypoints of the swing and the times (from `start`) they are reached at.
    pub waypoints: [(f64, Vec2); 4],
    pub hold_front: Vec2,
}

impl BoundSwing {
    pub fn new() -> Self {
        let waypoints = [
            (0.0, Vec2::new(-0.06, -0.17)),
            (0.07, Vec2::new(-0.03, -0.11)),
            (0.17, Vec2::new(0.06, -0.13)),
            (0.25, Vec2::new(0.07, -0.20)),
        ];
        Self {
            params: nominal(),
            gains: PdGains { kp: 0.9, kd: 0.01 },
            start: 0.1,
            touchdown: 0.1 + 0.25,
            waypoints,
            hold_front: Vec2::new(0.0, -0.17),
        }
    }

    pub fn rear_toe(&self, t: f64) -> Vec2 {
        let s = (t - self.start).max(0.0);
        let w = &self.waypoints;
        for i in 0..3 {
            let (t0, p0) = w[i];
            let (t1, p1) = w[i + 1];
            if s < t1 {
                return p0 + (s - t0) / (t1 - t0) * (p1 - p0);
            }
        }
        w[3].1
    }

    pub fn initial(&self) -> [LegState; 4] {
        let front = inverse_kinematics(&self.params, self.hold_front).unwrap();
        let rear = inverse_kinematics(&self.params, self.waypoints[0].1).unwrap();
        [front, front, rear, rear].map(|th| LegState::new(th, Vec2::zeros()))
    }

    pub fn command(
        &self,
        seq: u64,
        t: f64,
        legs: &[LegState; 4],
        voltage: f64,
    ) -> ([f64; 8], BehaviorStatus) {
        let swinging = t >= self.start && t < self.touchdown;
        let mut status = BehaviorStatus {
            seq,
            time_ns: seq * 1_000_000,
            mode: Mode::BoundRear.code(),
            gait: GaitId::Bound.code(),
            gait_time_s: t,
            kp: self.gains.kp,
            kd: self.gains.kd,
            supply_v: voltage,
            ..BehaviorStatus::default()
        };
        let mut cmd = [0.0; 8];
        for l in 0..4 {
            let rear = l >= 2;
            let toe = if rear { self.rear_toe(t) } else { self.hold_front };
            let theta_d = inverse_kinematics(&self.params, toe).unwrap();
            let u = pd(self.gains, theta_d, legs[l].theta, legs[l].dtheta);
            if rear {
                status.in_expected_flight[l] = u8::from(swinging);
                if t >= self.start {
                    status.expect_touchdown_s[l] = self.touchdown;
                }
            }
            status.phase[l] = if rear {
                ((t - self.start) / (self.touchdown - self.start)).clamp(0.0, 0.999)
            } else {
                0.0
            };
            for j in 0..2 {
                cmd[motor_index(l, j)] = u[j];
                status.target_theta[motor_index(l, j)] = theta_d[j];
            }
        }
        (cmd, status)
    }
}

impl Default for BoundSwing {
    fn default() -> Self {
        Self::new()
    }
}

/// Runs the bound's swing for `samples` samples.
pub fn run_swing(
    observer: &mut Observer,
    truth: &mut Truth,
    swing: &BoundSwing,
    samples: u64,
    force: Force<'_>,
    each: impl FnMut(u64, &Residuals, &BehaviorStatus, &Truth),
) {
    run_schedule(observer, truth, samples, force, |k, t, l, v| swing.command(k, t, l, v), each);
}

/// Every detection published during a run, deduplicated by the running total.
#[derive(Debug, Default)]
pub struct Events {
    pub list: Vec<proprio_bus::Detection>,
    total: u64,
}

impl Events {
    pub fn collect(&mut self, r: &Residuals) {
        assert!(r.detections_total <= self.total + 1, "a detection was skipped");
        if r.detections_total > self.total {
            self.total = r.detections_total;
            self.list.push(r.detection);
        }
    }

    pub fn of_kind(&self, kind: proprio_bus::DetectionKind) -> Vec<proprio_bus::Detection> {
        self.list.iter().copied().filter(|d| d.kind == kind.code()).collect()
    }
}
