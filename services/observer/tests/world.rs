//! The observer on world data: the simulated world of `proprio-sim` behind the simulated
//! board and the gateway's core, in lockstep on one thread (`proprio-lockstep`), trotting on
//! the schedule of `ScheduledTrot` with the observer watching — deterministic, faster than
//! real time. The free-swing scenario holds the body in the air, so the trot is a free swing.
//!
//! # The delay the observer sees
//! Through the board a command takes the link's lag from the state it was computed from before
//! the board applies it — 1 tick when the gateway answers each state frame with the command
//! computed from it (the harness's default, as the shipped gateway), 2 when it answers with the
//! newest, the one computed from the previous state ([`Answering::Newest`]) — and then the
//! world's own delay (`[truth] delay_ms`). The observer delays a command by the link's lag,
//! observer.toml's `online.link_lag_ticks` until the link health measures it, plus robot.toml's
//! `actuation.delay_ms` (docs/model.md §Actuation delay), so a truth whose delay is robot.toml's
//! matches it. [`the_observer_adds_the_measured_link_lag_to_the_actuation_delay`] measures it
//! with both answers.
//!
//! The momentum test drives the world directly (no board, no link: the command acts in the
//! tick after its state, so there the world's delay *is* the whole delay, and the observer is
//! given a link lag of 0), because it pushes a toe with [`World::set_external_toe_force`] and
//! the harness does not hand out its world.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::{leg_pair, Detection, DetectionKind, GaitId, Mode, Residuals, State};
use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_lockstep::{Answering, Controller, Harness, Limits, ScheduledTrot, TrotSchedule};
use proprio_model::motor::{clamp_pwm, pwm_limit};
use proprio_model::Vec2;
use proprio_observer::config::ModelChoice;
use proprio_observer::{Observer, ObserverConfig};
use proprio_sim::{ObstacleSpec, Scenario, SensorSpec, Side, TickOutput, TruthSpec, World};
use std::path::PathBuf;

/// One trot period, ms.
const PERIOD_MS: u64 = 800;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

fn robot() -> RobotConfig {
    proprio_config::load(config("robot.toml")).unwrap()
}

fn observer_config() -> ObserverConfig {
    proprio_config::load(config("observer.toml")).unwrap()
}

fn gait() -> GaitConfig {
    proprio_config::load(config("gait.toml")).unwrap()
}

/// The shipped free-swing scenario.
fn free_swing() -> Scenario {
    let s = Scenario::load(config("scenarios/free-swing.toml")).unwrap();
    assert!(s.world.fixed_body, "free-swing.toml holds the body");
    s
}

/// Free swing with ideal sensors and the truth factors given, the truth delay set to
/// `delay_ms`.
fn ideal(truth: TruthSpec, delay_ms: f64) -> Scenario {
    let mut s = free_swing();
    s.truth = TruthSpec { delay_ms: Some(delay_ms), ..truth };
    s.sensors = SensorSpec::IDEAL;
    s
}

/// The truth delay through the board that matches the observer's (robot.toml's delay: the
/// observer adds the link's measured lag to it), ms.
fn matched_delay_ms() -> f64 {
    robot().actuation.delay_ms
}

fn harness(scenario: &Scenario, trot: ScheduledTrot) -> Harness<ScheduledTrot> {
    harness_answering(scenario, trot, Answering::SameCycle)
}

fn harness_answering(
    scenario: &Scenario,
    trot: ScheduledTrot,
    answering: Answering,
) -> Harness<ScheduledTrot> {
    let robot = robot();
    let limits = Limits::for_robot(&robot, 5.0, 30.0);
    Harness::new(&robot, scenario, None, limits, trot).unwrap().answering(answering)
}

fn scheduled(config: &ObserverConfig) -> ScheduledTrot {
    ScheduledTrot::new(&robot(), config, &gait()).unwrap()
}

/// Runs `ms` ticks, calling `each(tick, residuals, truth)` after each.
fn run(
    h: &mut Harness<ScheduledTrot>,
    ms: u64,
    mut each: impl FnMut(u64, &Residuals, &TickOutput),
) {
    for k in 0..ms {
        let step = h.step();
        assert!(step.state.is_some(), "a state every tick on a clean link");
        let truth = *step.truth;
        each(k, h.controller().residuals(), &truth);
    }
}

/// Peaks and sums of all legs' residuals.
#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    offline_pos_max: f64,
    offline_vel_max: f64,
    online_pos_max: f64,
    online_vel_max: f64,
    offline_pos_sum: f64,
    online_pos_sum: f64,
}

impl Stats {
    fn add(&mut self, r: &Residuals) {
        assert_eq!((r.offline_valid, r.online_valid), (1, 1), "{r:?}");
        for l in 0..4 {
            self.offline_pos_max = self.offline_pos_max.max(r.offline_r_pos[l]);
            self.offline_vel_max = self.offline_vel_max.max(r.offline_r_vel[l]);
            self.online_pos_max = self.online_pos_max.max(r.online_r_pos[l]);
            self.online_vel_max = self.online_vel_max.max(r.online_r_vel[l]);
            self.offline_pos_sum += r.offline_r_pos[l];
            self.online_pos_sum += r.online_r_pos[l];
        }
    }
}

/// Four periods to settle, statistics over the next two.
fn free_trot(scenario: &Scenario) -> Stats {
    free_trot_answering(scenario, Answering::SameCycle).0
}

/// [`free_trot`] with the harness answering as `answering` says; also the link lag the
/// observer used at the end.
fn free_trot_answering(scenario: &Scenario, answering: Answering) -> (Stats, u32) {
    let mut h = harness_answering(scenario, scheduled(&observer_config()), answering);
    let mut st = Stats::default();
    run(&mut h, 6 * PERIOD_MS, |k, r, truth| {
        assert!(truth.toes.iter().all(|t| !t.kind.is_contact()), "free air");
        if k >= 4 * PERIOD_MS {
            st.add(r);
        }
    });
    assert!(h.controller().detections().is_empty(), "{:?}", h.controller().detections());
    (st, h.controller().observer().link_lag_ticks())
}

#[test]
fn matched_truth_gives_small_residuals_scaled_truth_larger_ones() {
    let matched = free_trot(&ideal(TruthSpec::NOMINAL, matched_delay_ms()));
    eprintln!("matched truth, ideal sensors: {matched:#?}");
    let scaled_truth = TruthSpec { i2: 1.3, kt: 0.9, ..TruthSpec::NOMINAL };
    let scaled = free_trot(&ideal(scaled_truth, matched_delay_ms()));
    eprintln!("truth I2 × 1.3, Kt × 0.9: {scaled:#?}");

    // Measured: 2.3e-5 rad, 0.003 rad/s offline; 1.2e-5 rad, 0.003 rad/s online — the same as
    // against the observer's own model-simulated truth (tests/residuals.rs): the world, the
    // board's encoders and the wire's scaling add nothing visible.
    assert!(matched.offline_pos_max < 2e-4, "{matched:?}");
    assert!(matched.offline_vel_max < 0.02, "{matched:?}");
    assert!(matched.online_pos_max < 1e-4, "{matched:?}");
    assert!(matched.online_vel_max < 0.02, "{matched:?}");

    assert!(scaled.offline_pos_sum > 10.0 * matched.offline_pos_sum, "{scaled:?} vs {matched:?}");
    assert!(scaled.online_pos_sum > 10.0 * matched.online_pos_sum, "{scaled:?} vs {matched:?}");
    assert!(scaled.offline_pos_max > 0.005, "{scaled:?}");
    // Still far from a stair.
    assert!(scaled.offline_pos_max < 0.05, "{scaled:?}");
}

#[test]
fn the_observer_adds_the_measured_link_lag_to_the_actuation_delay() {
    let robot_delay = robot().actuation.delay_ms;
    let configured = observer_config().online.link_lag_ticks;
    // Same cycle (lag 1, observer.toml's guess) and answering at once (lag 2, which the
    // observer only knows from the link health).
    for (answering, lag) in [(Answering::SameCycle, 1), (Answering::Newest, 2)] {
        let sums: Vec<(f64, Stats, u32)> = [1.0, 2.0, 3.0, 4.0, 5.0]
            .into_iter()
            .map(|d| {
                let (st, used) = free_trot_answering(&ideal(TruthSpec::NOMINAL, d), answering);
                (d, st, used)
            })
            .collect();
        for (d, s, used) in &sums {
            eprintln!(
                "{answering:?}: truth delay {d} ms (robot.toml {robot_delay} ms), link lag used \
                 {used} (observer.toml {configured}): offline r_θ max {:.2e} rad, sum {:.4} rad",
                s.offline_pos_max, s.offline_pos_sum
            );
            assert_eq!(*used, lag, "{answering:?}: the observer follows the measured lag");
        }
        let best = sums.iter().min_by(|a, b| a.1.offline_pos_sum.total_cmp(&b.1.offline_pos_sum));
        assert_eq!(best.unwrap().0, robot_delay, "{answering:?}");
        // A truth delay a tick short of robot.toml's — what an observer counting one tick too
        // many would have matched — gives residuals far above the matched ones, though still
        // below the stair threshold.
        let at = |d: f64| sums.iter().find(|(x, _, _)| *x == d).unwrap().1;
        let (early, matched) = (at(robot_delay - 1.0), at(robot_delay));
        assert!(early.offline_pos_sum > 10.0 * matched.offline_pos_sum, "{early:?} {matched:?}");
        assert!(early.offline_pos_max < 0.05, "{early:?}");
    }

    // Handing the observer the command the board takes in (a tick late) on top of its own
    // link lag is a tick too late for the online prediction.
    let lagged = |lag: usize| {
        let trot = scheduled(&observer_config()).with_command_lag(lag);
        let mut h = harness(&ideal(TruthSpec::NOMINAL, robot_delay), trot);
        let mut worst = 0.0f64;
        run(&mut h, 4 * PERIOD_MS, |k, r, _| {
            if k >= 3 * PERIOD_MS {
                worst = worst.max(r.online_r_pos.iter().fold(0.0, |a: f64, b| a.max(*b)));
            }
        });
        worst
    };
    let (lag0, lag1) = (lagged(0), lagged(1));
    eprintln!(
        "truth delay {robot_delay} ms: online r_θ max {lag0:.2e} rad, {lag1:.2e} with the \
         command lagged 1"
    );
    assert!(lag0 < 1e-4 && lag1 > 10.0 * lag0, "{lag0} vs {lag1}");
}

/// Drives `world` directly with `ctl`: the state of each tick (ideal sensors: the truth, as
/// the board would measure it with `encoder_bits = 0` and no noise) → the command → the next
/// tick, with the gateway's PWM clamp. `push(t)` sets the external toe forces before each
/// tick; `each(t, residuals, output)` sees the residuals of the state at `t` and the tick that
/// follows it.
fn drive_world(
    world: &mut World,
    ctl: &mut ScheduledTrot,
    ms: u64,
    mut push: impl FnMut(f64, &mut World),
    mut each: impl FnMut(f64, &Residuals, &TickOutput),
) {
    let robot = robot();
    for k in 0..ms {
        let out = *world.output();
        let state = State {
            seq: k,
            board_time_us: k * 1000,
            theta: out.theta(),
            dtheta: out.dtheta(),
            supply_v: out.supply_v,
            imu_orientation: [0.0, out.imu.pitch, 0.0],
            received_ns: k * 1_000_000,
            // The motors on, as the board this loop stands in for would report: the observer
            // takes a board that is off to apply zero PWM.
            board_status: proprio_wire::Status::ARMED.0,
            ..State::default()
        };
        let cmd = ctl.step(&state, state.received_ns);
        let limit = pwm_limit(robot.motor.i_max, robot.motor.r, state.supply_v);
        let pwm = cmd.pwm.map(|u| clamp_pwm(u, limit));
        let t = k as f64 * 1e-3;
        push(t, world);
        let r = *ctl.residuals();
        let next = *world.tick(&pwm);
        each(t, &r, &next);
    }
}

/// [`push_and_estimate_gain`] at observer.toml's momentum gain.
fn push_and_estimate(truth: TruthSpec, leg: usize, start: f64, force: Vec2) -> (f64, f64) {
    push_and_estimate_gain(truth, leg, start, force, observer_config().momentum.gain_per_s)
}

/// Free swing with ideal sensors and `truth` (the world's delay robot.toml's: no link here),
/// the observer's momentum gain `gain` (1/s); pushes leg `leg`'s toe with `force` (world
/// frame) for `LENGTH` from `start`. Returns the worst relative error of the estimate (leg
/// frame) over the settled part of the push and the largest estimate on a leg not pushed.
fn push_and_estimate_gain(
    truth: TruthSpec,
    leg: usize,
    start: f64,
    force: Vec2,
    gain: f64,
) -> (f64, f64) {
    const LENGTH: f64 = 0.1;
    // Five time constants of the momentum observer (1/K_O = 10 ms).
    const SETTLE: f64 = 0.05;
    let robot = robot();
    let mut scenario = ideal(truth, robot.actuation.delay_ms);
    scenario.run.seed = 7;
    let mut world = World::new(&scenario, &robot).unwrap();
    let mut cfg = observer_config();
    cfg.momentum.gain_per_s = gain;
    // No board here: the command acts in the tick after its state.
    cfg.online.link_lag_ticks = 0;
    let mut ctl = scheduled(&cfg);
    let (mut worst, mut idle) = (0.0f64, 0.0f64);
    let ms = ((start + LENGTH + 0.05) * 1e3) as u64;
    drive_world(
        &mut world,
        &mut ctl,
        ms,
        |t, w| {
            let on = (start..start + LENGTH).contains(&t);
            w.set_external_toe_force(leg, if on { force } else { Vec2::zeros() });
        },
        |t, r, out| {
            if t < 1.0 {
                return;
            }
            // Leg frame = world frame rotated by the body pitch (0: the body is held level).
            let pitch = out.body.pitch;
            let rot = proprio_model::pitch_rotation(pitch);
            let est = |l: usize| rot * Vec2::from(leg_pair(&r.toe_force, l));
            // The estimate at state t lags the force: the push acts on the tick after t.
            if (start + SETTLE..start + LENGTH).contains(&t) {
                let truth_leg = rot.transpose() * out.toes[leg].force;
                assert!((truth_leg - force).norm() < 1e-9, "pitch {pitch}: {truth_leg:?}");
                worst = worst.max((est(leg) - force).norm() / force.norm());
            }
            for l in (0..4).filter(|&l| l != leg) {
                idle = idle.max(est(l).norm());
            }
        },
    );
    (worst, idle)
}

#[test]
fn a_known_toe_force_is_recovered_by_the_momentum_estimate() {
    let gain = observer_config().momentum.gain_per_s;
    // Leg 0 at 2.45 s is early in its backward stroke, at 2.9 s early in its forward stroke
    // (both slow, as a stance), at 2.72 s in its swing over the apex (fast).
    let slow = [
        (2.45, Vec2::new(0.0, 15.0)),
        (2.45, Vec2::new(-15.0, 0.0)),
        (2.45, Vec2::new(9.0, -12.0)),
        (2.9, Vec2::new(0.0, 15.0)),
    ];
    for (start, force) in slow {
        let (worst, idle) = push_and_estimate(TruthSpec::NOMINAL, 0, start, force);
        eprintln!(
            "matched truth, F = {force:?} N from {start} s: worst relative error {worst:.4}, \
             largest estimate on the other legs {idle:.3} N"
        );
        // Measured 0.011, 0.031, 0.012, 0.013 and 0.024 N.
        assert!(worst < 0.1, "F = {force:?} at {start} s: error {worst}");
        assert!(idle < 0.5, "{idle} N on a leg not pushed");

        let (worst, idle) = push_and_estimate(free_swing().truth, 0, start, force);
        eprintln!("  shipped truth: worst relative error {worst:.4}, others {idle:.3} N");
        // The shipped truth's inertias and motor constants are off by 3–6 %: the swinging
        // legs' inertial torques show up as up to 1.7 N of force that is not there, and the
        // error here is 6–9 %.
        assert!(worst < 0.15, "shipped truth, F = {force:?} at {start} s: error {worst}");
    }
    // In the fast part of the swing the force's joint torque Jᵀ·F changes as the leg turns,
    // and the estimate lags it by the observer's time constant 1/K_O: measured 16 % at the
    // shipped K_O = 100/s on the shipped ground trot (11 % on the authors' smaller triangle,
    // docs/model.md §Gaits), about a third of that at 300/s (for 15 N up).
    let swing = (2.72, Vec2::new(0.0, 15.0));
    let (at_shipped, _) = push_and_estimate(TruthSpec::NOMINAL, 0, swing.0, swing.1);
    let (faster, _) = push_and_estimate_gain(TruthSpec::NOMINAL, 0, swing.0, swing.1, 3.0 * gain);
    eprintln!(
        "matched truth, in the swing: error {at_shipped:.4} at K_O {gain}, {faster:.4} at {}",
        3.0 * gain
    );
    assert!(at_shipped < 0.2, "{at_shipped}");
    assert!(faster < 0.1 && faster < at_shipped / 2.0, "{faster} vs {at_shipped}");
}

/// A box in front of the front-right hip whose near face the toe meets on its way down, just
/// past the apex of its swing (its top is above the whole toe path, below the held body): a
/// riser, on the right side only.
fn brick() -> ObstacleSpec {
    ObstacleSpec { x: 0.21 + 0.01, height: 0.42, length: 0.10, side: Side::Right }
}

/// 3 s of the shipped free swing with `obstacles` through the harness, the trot's status
/// reported as the ground trot or, from 0.3 s on, as a bound; every detection.
fn swing(obstacles: Vec<ObstacleSpec>, bound: bool) -> Vec<Detection> {
    let mut scenario = free_swing();
    scenario.world.obstacles = obstacles;
    let robot = robot();
    let mut schedule = TrotSchedule::ground(&robot, &gait()).unwrap();
    if bound {
        schedule = schedule.reported_as_bound(Mode::BoundFront, 0.3);
    }
    let observer = Observer::new(&robot, &observer_config(), &gait()).unwrap();
    let mut h = harness(&scenario, ScheduledTrot::with_parts(schedule, observer));
    let mut contacts = [0u32; 4];
    let mut online_max = [0.0f64; 2];
    run(&mut h, 3000, |k, r, truth| {
        for (l, toe) in truth.toes.iter().enumerate() {
            contacts[l] += u32::from(toe.kind.is_contact());
        }
        if k >= 300 {
            online_max[0] = online_max[0].max(r.online_r_pos[1]);
            online_max[1] = online_max[1].max(r.online_r_vel[1]);
        }
    });
    let expected = if bound { GaitId::Bound } else { GaitId::GroundTrot };
    assert_eq!(h.controller().status().gait(), Some(expected));
    let d = h.controller().detections().to_vec();
    eprintln!(
        "{} obstacle(s), {}: leg 1 online r_θ max {:.4} rad, r_θ̇ max {:.2} rad/s; {} \
         detections",
        scenario.world.obstacles.len(),
        if bound { "reported as a bound" } else { "ground trot" },
        online_max[0],
        online_max[1],
        d.len()
    );
    for e in &d {
        eprintln!("  {e:?}");
    }
    if scenario.world.obstacles.is_empty() {
        assert_eq!(contacts, [0; 4]);
    } else {
        assert!(contacts[1] > 0 && contacts[0] + contacts[2] + contacts[3] == 0, "{contacts:?}");
    }
    d
}

fn of_kind(d: &[Detection], kind: DetectionKind) -> Vec<Detection> {
    d.iter().copied().filter(|e| e.kind() == Some(kind)).collect()
}

#[test]
fn a_brick_in_the_swing_path_during_the_ground_trot_is_a_stair_on_that_leg_only() {
    let d = swing(vec![brick()], false);
    let (paper, felt): (Vec<_>, Vec<_>) =
        of_kind(&d, DetectionKind::Stair).into_iter().partition(|e| e.r_pos > 0.05);
    // Once per swing of the front-right leg after the offline residuals start (0.2 s): its
    // swings come down at 0.9, 1.7 and 2.5 s. Each hit is felt by its force alone first, a
    // few ms before the paper's residual rule.
    assert_eq!(paper.len(), 3, "{d:?}");
    assert_eq!(felt.len(), 3, "{d:?}");
    for (f, e) in felt.iter().zip(&paper) {
        assert!(f.t_s < e.t_s && e.t_s - f.t_s < 0.02, "{f:?} {e:?}");
    }
    for e in paper.iter().chain(&felt) {
        assert_eq!(e.leg, 1, "{e:?}");
        let phase_ms = ((e.t_s / 0.8 + 0.5).fract()) * 800.0;
        assert!((400.0..495.0).contains(&phase_ms), "{e:?} at {phase_ms} ms of the cycle");
    }
    assert!(of_kind(&d, DetectionKind::Obstacle).is_empty(), "no bound, no obstacle: {d:?}");
}

#[test]
fn swinging_forward_alone_triggers_nothing() {
    for bound in [false, true] {
        let d = swing(Vec::new(), bound);
        assert!(d.is_empty(), "bound {bound}: {d:?}");
    }
}

/// The trot reported as a bound from 0.3 s, the world driven directly, the front-right toe
/// pushed back with `force` N for `length` s from 1.62 s, in the descending half of its
/// swing (1.5–1.7 s, touchdown at 1.7 s): every detection.
fn pulse_during_swing(force: f64, length: f64) -> Vec<Detection> {
    const START: f64 = 1.62;
    let robot = robot();
    let mut world =
        World::new(&ideal(free_swing().truth, robot.actuation.delay_ms), &robot).unwrap();
    let schedule =
        TrotSchedule::ground(&robot, &gait()).unwrap().reported_as_bound(Mode::BoundFront, 0.3);
    let observer = Observer::new(&robot, &observer_config(), &gait()).unwrap();
    let mut ctl = ScheduledTrot::with_parts(schedule, observer);
    let mut online_max = [0.0f64; 2];
    drive_world(
        &mut world,
        &mut ctl,
        2500,
        |t, w| {
            let on = (START..START + length).contains(&t);
            w.set_external_toe_force(1, if on { Vec2::new(-force, 0.0) } else { Vec2::zeros() });
        },
        |t, r, _| {
            if (1.5..1.7).contains(&t) {
                assert_eq!(r.online_valid, 1);
                online_max[0] = online_max[0].max(r.online_r_pos[1]);
                online_max[1] = online_max[1].max(r.online_r_vel[1]);
            }
        },
    );
    let d = ctl.detections().to_vec();
    eprintln!(
        "{force} N for {} ms: leg 1 online r_θ max {:.4} rad, r_θ̇ max {:.2} rad/s during the \
         swing; {d:?}",
        length * 1e3,
        online_max[0],
        online_max[1]
    );
    d
}

#[test]
fn a_hard_knock_during_a_bound_swing_is_an_obstacle_on_that_leg_only() {
    // The trot's swing is slow next to a bound's (0.7 m/s at the toe): a brick in its way
    // (above) stops it with online residuals of 0.015 rad and 4 rad/s, under the obstacle
    // rule's 0.03 rad margin. A knock of 60 N for 20 ms stands in for a bound's impact.
    let d = pulse_during_swing(60.0, 0.02);
    assert_eq!(d.len(), 1, "{d:?}");
    let e = d[0];
    assert_eq!((e.leg, e.kind()), (1, Some(DetectionKind::Obstacle)), "{e:?}");
    assert!(e.t_s > 1.62 && e.t_s < 1.64, "{e:?}");
    // A third of it is not enough (measured 0.012 rad, 4.7 rad/s).
    assert!(pulse_during_swing(20.0, 0.02).is_empty());
}

/// Sum over one cycle (after three to settle) of the online r_θ of all legs, per leg (the
/// paper's Table II: one leg's residual per ms summed over a free-swing cycle), rad.
fn summed_online(scenario: &Scenario, model: ModelChoice, horizon_ms: f64, every_ms: f64) -> f64 {
    let mut config = observer_config();
    config.online.model = model;
    config.online.horizon_ms = horizon_ms;
    config.online.update_every_ms = every_ms;
    let mut h = harness(scenario, scheduled(&config));
    let mut sum = 0.0;
    run(&mut h, 4 * PERIOD_MS, |k, r, _| {
        if k >= 3 * PERIOD_MS {
            sum += r.online_r_pos.iter().sum::<f64>();
        }
    });
    sum / 4.0
}

#[test]
fn table_ii_full_model_beats_reduced_on_world_data() {
    let shipped = free_swing();
    let mut ideal_sensors = free_swing();
    ideal_sensors.sensors = SensorSpec::IDEAL;
    let mut rows = Vec::new();
    for (sensors, scenario) in [("ideal sensors", &ideal_sensors), ("shipped sensors", &shipped)] {
        for (rate, horizon, every) in
            [("1000 Hz", 1.0, 1.0), ("200 Hz", 5.0, 5.0), ("5 ms horizon at 1000 Hz", 5.0, 1.0)]
        {
            let full = summed_online(scenario, ModelChoice::Full, horizon, every);
            let reduced = summed_online(scenario, ModelChoice::Reduced, horizon, every);
            eprintln!(
                "shipped truth, {sensors}, {rate}: full {full:.4} rad, reduced {reduced:.4} rad \
                 (ratio {:.2})",
                reduced / full
            );
            rows.push((sensors, rate, full, reduced));
        }
    }
    for (sensors, rate, full, reduced) in rows {
        // With the shipped 14-bit, noisy encoders a 1 ms prediction is as good as the encoders
        // with either model (measured: both 0.136 rad, the encoders' noise floor): no ordering.
        if sensors == "shipped sensors" && rate == "1000 Hz" {
            continue;
        }
        assert!(full < reduced, "{sensors}, {rate}: full {full} ≥ reduced {reduced}");
    }
}
