//! The force path (issue 19, item 3): toe forces commanded through the behavior's own
//! [`impedance_force`] and [`leg_pwm`] (`τ = Jᵀ·F`, then the motor model at the measured
//! supply), held against the world's truth contact force and against the momentum observer's
//! estimate, in lockstep through the real byte path.
//!
//! Two set-ups on the flat floor:
//! - **the jig**: the body held at its start pose (`world.fixed_body`), the toes on the floor
//!   under the hips, every leg commanded a pure normal force (no vertical spring) stepped
//!   10 → 20 → 40 N, as on a force plate: the weight does not share the force out, so the
//!   commanded force is the only thing the truth can follow;
//! - **standing**: the free robot on the behavior's stance spring-damper with its 10 N push, the
//!   law's force against the truth on every leg (here the weight sets how much each pair
//!   carries and the spring settles to it).
//!
//! Each on the nominal robot (the flat scenario's truth: Kt ×0.97, R ×1.03) and on a
//! mismatched one: Kt ×0.92, R ×1.08 (both the way that weakens the motor: torque per PWM
//! ×0.85) with the supply sagged from 16 to 14 V and sagging on. The measured supply is in the
//! mapping, so the sag costs nothing; Kt and R are not measured, and a force fed forward through
//! the nominal motor model comes out short by what they are off, `(Kt'/Kt)·(R/R')` — and the
//! momentum observer, which turns the PWM into torque through the same nominal model, cannot see
//! that (it agrees with the command, not with the truth). The tolerances below say so.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_behavior::legs::{impedance_force, leg_pwm, Impedance, LegTarget, Supply};
use proprio_bus::{leg_pair, set_leg_pair, BehaviorStatus, Command, State};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Controller, Harness};
use proprio_model::motor::PdGains;
use proprio_model::{leg_to_level, LegKinematics, LegParams, Vec2};
use proprio_observer::{Observer, ObserverConfig, Pairing};
use proprio_sim::Scenario;
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

fn robot() -> RobotConfig {
    proprio_config::load(config("robot.toml")).unwrap()
}

fn gait() -> GaitConfig {
    proprio_config::load(config("gait.toml")).unwrap()
}

/// Every leg on an impedance towards its own target, the observer beside it (as the runtime
/// runs it: its own pairing of states with the commands computed from them).
struct ForceStand {
    params: LegParams,
    target: Vec2,
    impedance: Impedance,
    observer: Observer,
    pairing: Pairing,
    /// The force each toe was last told to exert on the floor, level frame, N.
    commanded: [Vec2; 4],
    /// The observer's estimate of the floor's force on each toe, level frame, N.
    estimate: [Vec2; 4],
    seq: u64,
    armed_seen: bool,
}

impl ForceStand {
    fn new(robot: &RobotConfig, target: Vec2, impedance: Impedance) -> Self {
        let observer: ObserverConfig = proprio_config::load(config("observer.toml")).unwrap();
        Self {
            params: robot.leg_params(),
            target,
            impedance,
            observer: Observer::new(robot, &observer, &gait()).unwrap(),
            pairing: Pairing::new(),
            commanded: [Vec2::zeros(); 4],
            estimate: [Vec2::zeros(); 4],
            seq: 0,
            armed_seen: false,
        }
    }
}

impl Controller for ForceStand {
    fn step(&mut self, s: &State, now_ns: u64) -> Command {
        if proprio_wire::Status(s.board_status).driving() {
            self.armed_seen = true;
        }
        let pitch = s.imu_orientation[1];
        let supply = Supply { measured: s.supply_v, scale: 16.0 / s.supply_v.max(1.0) };
        let target = LegTarget {
            impedance: Some(self.impedance),
            ..LegTarget::at(self.target, PdGains { kp: 0.0, kd: 0.0 })
        };
        let mut pwm = [0.0; 8];
        for leg in 0..4 {
            let (th, dth) = (Vec2::from(s.leg(leg).theta), Vec2::from(s.leg(leg).dtheta));
            let (u, _, _) = leg_pwm(&self.params, &target, pitch, supply, th, dth);
            set_leg_pair(&mut pwm, leg, u.into());
            let k = LegKinematics::new(&self.params, th);
            let (p, v) = (leg_to_level(k.toe, pitch), leg_to_level(k.jacobian() * dth, pitch));
            self.commanded[leg] = impedance_force(&self.impedance, self.target, p, v);
        }
        self.seq += 1;
        let command = Command {
            seq: self.seq,
            pwm,
            arm: 1,
            rearm: u8::from(!self.armed_seen),
            state_seq: s.seq,
            computed_ns: now_ns,
        };
        let status = BehaviorStatus { seq: self.seq, time_ns: now_ns, ..Default::default() };
        let inputs = self.pairing.computed(s, command, status);
        let r = self.observer.step(s, &inputs.pwm, &inputs.status);
        for leg in 0..4 {
            self.estimate[leg] = leg_to_level(Vec2::from(leg_pair(&r.toe_force, leg)), pitch);
        }
        command
    }
}

/// The robots the force is tried on.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Robot {
    /// The flat scenario's truth (Kt ×0.97, R ×1.03) at 16 V.
    Nominal,
    /// The same, the supply sagged to 14 V and sagging on at 0.5 V/s.
    Sagged,
    /// Sagged, and Kt ×0.92, R ×1.08.
    WeakMotor,
}

/// The flat floor, with the body held (the jig) or free, for `robot`.
fn scenario(jig: bool, robot: Robot) -> Scenario {
    let mut s = Scenario::load(config("scenarios/flat.toml")).unwrap();
    s.world.fixed_body = jig;
    if robot != Robot::Nominal {
        s.power.voltage = Some(14.0);
        s.power.sag_v_per_s = 0.5;
    }
    if robot == Robot::WeakMotor {
        s.truth.kt = 0.92;
        s.truth.r = 1.08;
    }
    s
}

/// Truth torque per PWM over the nominal model's, at stall: what a force fed forward through
/// the nominal model comes out as.
fn motor_ratio(s: &Scenario) -> f64 {
    s.truth.kt / s.truth.r
}

/// Per-tick errors of one hold, N, normal components, largest over legs and ticks.
#[derive(Debug, Default)]
struct Errors {
    /// |truth − commanded|.
    truth: f64,
    /// |truth − ratio·commanded|: the error beyond the motor's own mismatch.
    tracking: f64,
    /// Largest |estimate − truth|, normal component.
    observer: f64,
    /// Mean truth over mean commanded, normal component, over legs and ticks.
    ratio: f64,
}

/// Runs `ms` ticks and measures the errors over those after `settle_ms`, with `ratio` the
/// expected truth over command (1 on a robot whose motor matches the model).
fn hold(h: &mut Harness<ForceStand>, ms: usize, settle_ms: usize, ratio: f64) -> Errors {
    let mut e = Errors::default();
    let (mut truth_sum, mut cmd_sum) = (0.0, 0.0);
    for t in 0..ms {
        let step = h.step();
        let truth: [f64; 4] = std::array::from_fn(|l| step.truth.toes[l].force.y);
        let c = h.controller();
        if t < settle_ms {
            continue;
        }
        for ((truth, commanded), estimate) in truth.iter().zip(&c.commanded).zip(&c.estimate) {
            // The floor's force on the toe is the opposite of the toe's on the floor.
            let cmd = -commanded.y;
            e.truth = e.truth.max((truth - cmd).abs());
            e.tracking = e.tracking.max((truth - ratio * cmd).abs());
            e.observer = e.observer.max((estimate.y - truth).abs());
            truth_sum += truth;
            cmd_sum += cmd;
        }
    }
    e.ratio = truth_sum / cmd_sum;
    e
}

fn harness(s: &Scenario, target: Vec2, impedance: Impedance) -> Harness<ForceStand> {
    let robot = robot();
    let limits = Limits::for_robot(&robot, 5.0, 30.0);
    Harness::new(&robot, s, None, limits, ForceStand::new(&robot, target, impedance)).unwrap()
}

/// The jig: a pure normal force stepped 10 → 20 → 40 N on every leg, each held 300 ms and
/// judged after 50 ms (five of the observer's time constants).
fn jig(robot: Robot) -> Vec<(f64, Errors)> {
    let s = scenario(true, robot);
    // Horizontally stiff enough to keep the toe under the hip; no vertical spring, no damping:
    // the normal force is the push alone.
    let imp = Impedance { kx: 200.0, kz: 0.0, dx: 10.0, dz: 0.0, push: 0.0 };
    let mut h = harness(&s, Vec2::new(0.0, -0.2), imp);
    hold(&mut h, 300, 300, 1.0);
    [10.0, 20.0, 40.0]
        .into_iter()
        .map(|push| {
            h.controller_mut().impedance.push = push;
            (push, hold(&mut h, 300, 50, motor_ratio(&s)))
        })
        .collect()
}

/// Measured, the largest error after the 50 ms at 10 / 20 / 40 N: truth − command 0.9 / 0.4 /
/// 0.7 N on the nominal robot and the same to 0.01 N sagged (the measured supply is in the
/// mapping), the observer against the truth 1.2 / 1.7 / 2.7 N. The weak motor's floor force is
/// 1.00 / 0.93 / 0.89 of the command (0.85 expected at stall; the leg's own weight adds about
/// 1 N), truth − command 0.0 / 1.5 / 4.4 N, within 1.6 N of the expected ratio times the command,
/// its observer 2.1 / 3.5 / 6.3 N off. Stated with margin: within 2 N + 10 % of the command and
/// the observer within 2 N + 10 % of the command of the truth, on the nominal and the sagged
/// robot; on the weak motor within 2 N of (Kt'/Kt)·(R/R') times the command and within
/// 2 N + 20 % of the command, the observer within 2 N + 20 % (it sees the motor through the
/// same nominal model, so a motor off by 8 % is a force off by up to 15 % that only a force
/// sensor, or the weight, could tell).
#[test]
fn a_commanded_normal_force_on_the_jig_is_what_the_floor_feels() {
    for robot in [Robot::Nominal, Robot::Sagged, Robot::WeakMotor] {
        let motor_off = if robot == Robot::WeakMotor { 0.2 } else { 0.1 };
        for (push, e) in jig(robot) {
            eprintln!("jig {robot:?} {push} N: {e:?}");
            let what = format!("{robot:?} robot, {push} N commanded");
            assert!(e.truth <= 2.0 + motor_off * push, "{what}: truth off by {:.2} N", e.truth);
            assert!(e.tracking <= 2.0, "{what}: off by {:.2} N beyond the motor", e.tracking);
            assert!(
                e.observer <= 2.0 + motor_off * push,
                "{what}: the observer off the truth by {:.2} N",
                e.observer
            );
        }
    }
}

/// Standing, each toe carries about 13.5 N (a quarter of 5.5 kg). Measured, the largest error
/// over 1 s after 1 s of settling: truth − law 1.7 N nominal and sagged (the leg's own weight
/// and the motors' static friction), 0.4 N on the weak motor; the observer 0.6 / 0.5 / 1.8 N.
/// Stated: within 3 N, the observer within 2.5 N.
#[test]
fn standing_on_the_stance_spring_the_floor_feels_the_law_force() {
    let g = gait();
    let c = &g.climb.bound_front;
    let imp = Impedance {
        kx: c.stance_kx,
        kz: c.stance_kz,
        dx: c.stance_dx,
        dz: c.stance_dz,
        push: c.support_push,
    };
    for robot in [Robot::Nominal, Robot::Sagged, Robot::WeakMotor] {
        let s = scenario(false, robot);
        let mut h = harness(&s, Vec2::new(0.0, -0.2), imp);
        hold(&mut h, 1000, 1000, 1.0);
        let e = hold(&mut h, 1000, 0, 1.0);
        eprintln!("standing {robot:?}: {e:?}");
        assert!(h.world().fell().is_none(), "{robot:?}: fell standing");
        assert!(e.truth <= 3.0, "{robot:?}: truth off the law by {:.2} N", e.truth);
        assert!(e.observer <= 2.5, "{robot:?}: the observer off the truth by {:.2} N", e.observer);
    }
}
