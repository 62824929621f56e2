//! The state machine on synthetic inputs: which detections move it, and the open-loop terms'
//! supply scaling.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_behavior::legs::{leg_pwm, LegTarget, Supply};
use proprio_behavior::{Behavior, ChangeReason, Task};
use proprio_bus::{
    leg_pair, set_leg_pair, Detection, DetectionKind, GaitId, Mode, Residuals, State, NUM_MOTORS,
};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg};
use proprio_model::motor::PdGains;
use proprio_model::{inverse_kinematics, Vec2};
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

fn configs() -> (RobotConfig, GaitConfig) {
    (
        proprio_config::load(config("robot.toml")).unwrap(),
        proprio_config::load(config("gait.toml")).unwrap(),
    )
}

/// Legs standing at the stand depth, level, armed.
fn state(robot: &RobotConfig, gait: &GaitConfig, ms: u64) -> State {
    state_ahead(robot, gait, ms, None)
}

/// As [`state`], with one leg's toe `dx` m ahead of its hip.
fn state_ahead(
    robot: &RobotConfig,
    gait: &GaitConfig,
    ms: u64,
    ahead: Option<(Leg, f64)>,
) -> State {
    let params = robot.leg_params();
    let mut s = State { seq: ms + 1, board_time_us: ms * 1000, supply_v: 16.0, ..State::default() };
    for leg in 0..4 {
        let dx = ahead.filter(|(l, _)| l.index() == leg).map_or(0.0, |(_, dx)| dx);
        let th = inverse_kinematics(&params, Vec2::new(dx, -gait.climb.stand_depth)).unwrap();
        set_leg_pair(&mut s.theta, leg, th.into());
    }
    s.board_status = proprio_wire::Status::ARMED.0;
    s
}

/// A detection with its residual over the stair rule's threshold (the paper's event).
fn detection(kind: DetectionKind, leg: Leg, total: u64, t: f64) -> Residuals {
    Residuals {
        detection: Detection {
            t_s: t,
            r_pos: 0.06,
            leg: leg.index() as u8,
            kind: kind.code(),
            ..Detection::default()
        },
        detections_total: total,
        ..Residuals::default()
    }
}

#[test]
fn stands_then_trots_and_a_front_stair_contact_starts_the_front_bound() {
    let (robot, gait) = configs();
    let mut b = Behavior::new(&robot, &gait, Task::Climb).unwrap();
    let none = Residuals::default();
    let stand_ms = gait.climb.stand_ms as u64;
    for ms in 0..stand_ms {
        let out = b.step(&state(&robot, &gait, ms), &none, 0);
        assert_eq!(out.status.mode(), Some(Mode::Stand));
        assert_eq!((out.command.seq, out.command.state_seq), (out.status.seq, ms + 1));
    }
    let out = b.step(&state(&robot, &gait, stand_ms), &none, 0);
    let change = out.change.expect("a mode change");
    assert_eq!((change.from, change.to), (Mode::Stand, Mode::Trot));
    assert_eq!(out.status.gait(), Some(GaitId::GroundTrot));
    // A rear leg's "stair" does not start a bound; a touchdown neither.
    let ms = stand_ms + 100;
    let out = b.step(
        &state(&robot, &gait, ms),
        &detection(DetectionKind::Stair, Leg::RearLeft, 1, 0.6),
        0,
    );
    assert!(out.change.is_none());
    let out = b.step(
        &state(&robot, &gait, ms + 1),
        &detection(DetectionKind::Touchdown, Leg::FrontLeft, 2, 0.6),
        0,
    );
    assert!(out.change.is_none());
    // A riser felt by the toe's force alone (the residual under the threshold) waits for the
    // residual's event.
    let mut felt = detection(DetectionKind::Stair, Leg::FrontLeft, 3, 0.65);
    felt.detection.r_pos = 0.01;
    let out = b.step(&state(&robot, &gait, ms + 2), &felt, 0);
    assert!(out.change.is_none());
    let stair = detection(DetectionKind::Stair, Leg::FrontRight, 4, 0.7);
    let out = b.step(&state(&robot, &gait, ms + 3), &stair, 0);
    let change = out.change.expect("the stair starts the bound");
    assert_eq!(
        (change.to, change.leg, change.reason),
        (Mode::BoundFront, Some(Leg::FrontRight), ChangeReason::StairContact)
    );
    assert_eq!(out.status.gait(), Some(GaitId::Bound));
    // The same count again is not a new detection.
    let out = b.step(&state(&robot, &gait, ms + 4), &stair, 0);
    assert!(out.change.is_none());
    assert_eq!(b.mode(), Mode::BoundFront);
}

#[test]
fn an_obstacle_in_a_bound_swing_starts_the_recovery_of_that_leg_only() {
    let (robot, gait) = configs();
    let mut b = Behavior::new(&robot, &gait, Task::Climb).unwrap();
    let stand_ms = gait.climb.stand_ms as u64;
    let mut ms = 0;
    while ms <= stand_ms {
        b.step(&state(&robot, &gait, ms), &Residuals::default(), 0);
        ms += 1;
    }
    b.step(&state(&robot, &gait, ms), &detection(DetectionKind::Stair, Leg::FrontLeft, 1, 0.0), 0);
    let f = gait.climb.bound_front;
    let swing_mid = (f.gather_ms + f.push_ms + f.retract_ms + 0.5 * f.swing_ms) as u64;
    // An obstacle before the swing (during the gather) is not one: the leg is not in the air.
    ms += 1;
    let early = b.step(
        &state(&robot, &gait, ms),
        &detection(DetectionKind::Obstacle, Leg::FrontRight, 2, 0.0),
        0,
    );
    assert!(early.change.is_none());
    let start = ms;
    let mut flight = None;
    while ms < start + swing_mid {
        ms += 1;
        let out = b.step(
            &state(&robot, &gait, ms),
            &detection(DetectionKind::Obstacle, Leg::FrontRight, 2, 0.0),
            0,
        );
        flight = Some(out.status.in_expected_flight);
    }
    assert_eq!(flight, Some([1, 1, 0, 0]), "the front pair swings, the rear supports");
    // The toes stand where the front-left one felt the riser: a toe stopped there met the
    // riser (the behavior's odometry has not moved: no toe carried a load).
    ms += 1;
    let at_riser = b.step(
        &state(&robot, &gait, ms),
        &detection(DetectionKind::Obstacle, Leg::FrontRight, 3, 0.0),
        0,
    );
    assert!(at_riser.change.is_none(), "an obstacle at the felt riser is the riser");
    // 10 cm past it, something stands on the tread.
    let out = b.step(
        &state_ahead(&robot, &gait, ms + 1, Some((Leg::FrontRight, 0.10))),
        &detection(DetectionKind::Obstacle, Leg::FrontRight, 4, 0.0),
        0,
    );
    let change = out.change.expect("recovery");
    assert_eq!(
        (change.from, change.to, change.leg),
        (Mode::BoundFront, Mode::Recover, Some(Leg::FrontRight))
    );
    // The recovering leg expects its touchdown later than its partner.
    let td = out.status.expect_touchdown_s;
    assert!(td[1] > td[0], "recovery touchdown {td:?}");
    // The bound's clock goes on through the recovery.
    assert!(out.status.gait_time_s > 0.1);
}

#[test]
fn open_loop_push_is_scaled_by_nominal_over_measured_supply() {
    let (robot, _) = configs();
    let p = robot.leg_params();
    let toe = Vec2::new(0.0, -0.2);
    let theta = inverse_kinematics(&p, toe).unwrap();
    let target = LegTarget { extend_pwm: 0.2, ..LegTarget::at(toe, PdGains { kp: 1.0, kd: 0.0 }) };
    let at = |v: f64| {
        leg_pwm(&p, &target, 0.0, Supply { measured: v, scale: 16.0 / v }, theta, Vec2::zeros()).0
    };
    let (nominal, sagged) = (at(16.0), at(14.0));
    // On target only the open-loop term acts: extension is θ0 down, θ1 up.
    assert!(nominal[0] < 0.0 && nominal[1] > 0.0);
    assert!((nominal[1] - 0.2).abs() < 1e-9, "{nominal:?}");
    assert!((sagged[1] - 0.2 * 16.0 / 14.0).abs() < 1e-9, "{sagged:?}");
}

#[test]
fn free_swing_ramp_stands_then_swings_without_an_offline_gait() {
    let (robot, gait) = configs();
    let task = Task::FreeSwingRamp { from_strides_per_s: 1.0, to_strides_per_s: 2.5, ramp_s: 10.0 };
    let mut b = Behavior::new(&robot, &gait, task).unwrap();
    let mut targets = Vec::new();
    for ms in 0..2000 {
        let out = b.step(&state(&robot, &gait, ms), &Residuals::default(), 0);
        if ms > 600 {
            assert_eq!(
                (out.status.mode(), out.status.gait()),
                (Some(Mode::Trot), Some(GaitId::None))
            );
            targets.push(out.status.target_theta[0]);
        }
    }
    let (lo, hi) = targets.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(hi - lo > 0.1, "the legs trace the triangle: θ0 target spans {lo}..{hi}");
    let bad = Task::FreeSwingRamp { from_strides_per_s: -1.0, to_strides_per_s: 2.5, ramp_s: 10.0 };
    assert!(Behavior::new(&robot, &gait, bad).is_err());
}

#[test]
fn rearms_until_armed_and_after_a_latched_watchdog() {
    let (robot, gait) = configs();
    let mut b = Behavior::new(&robot, &gait, Task::Climb).unwrap();
    let mut s = state(&robot, &gait, 0);
    s.board_status = 0;
    assert_eq!(b.step(&s, &Residuals::default(), 0).command.rearm, 1, "not armed yet");
    let s = state(&robot, &gait, 1);
    assert_eq!(b.step(&s, &Residuals::default(), 0).command.rearm, 0, "armed");
    let mut s = state(&robot, &gait, 2);
    s.board_status = proprio_wire::Status::WATCHDOG_TIMEOUT.0;
    let out = b.step(&s, &Residuals::default(), 0);
    assert_eq!((out.command.rearm, out.command.arm), (1, 1), "the link stalled: re-arm");
}

#[test]
fn a_supporting_leg_without_load_reaches_deeper_and_a_loaded_one_does_not() {
    let (robot, gait) = configs();
    let mut b = Behavior::new(&robot, &gait, Task::Climb).unwrap();
    let none = Residuals::default();
    let stand_ms = gait.climb.stand_ms as u64;
    for ms in 0..=stand_ms {
        b.step(&state(&robot, &gait, ms), &none, 0);
    }
    let stair = detection(DetectionKind::Stair, Leg::FrontLeft, 1, 0.6);
    let start = stand_ms + 1;
    b.step(&state(&robot, &gait, start), &stair, 0);
    assert_eq!(b.mode(), Mode::BoundFront);
    // The rear pair supports: rear-left carries 30 N, rear-right nothing (its tread is lower).
    let mut loads = stair;
    loads.toe_force[2 * Leg::RearLeft.index() + 1] = 30.0;
    let f = gait.climb.footing;
    let ms = (f.grace_ms + 100.0) as u64;
    for k in 1..=ms {
        b.step(&state(&robot, &gait, start + k), &loads, 0);
    }
    assert_eq!(b.mode(), Mode::BoundFront);
    let reach = b.footing().extra(Leg::RearRight);
    let want = f.reach_rate * 0.1;
    assert!((reach - want).abs() < 2e-3 * f.reach_rate + 1e-9, "{reach} vs {want}");
    assert_eq!(b.footing().extra(Leg::RearLeft), 0.0);
    // The bounding pair's extras start from nothing at the bound.
    assert_eq!(b.footing().extra(Leg::FrontLeft), 0.0);
}

/// `state` with `leg`'s toe at `toe` (hip frame, the body level).
fn state_with_toe(robot: &RobotConfig, gait: &GaitConfig, ms: u64, leg: Leg, toe: Vec2) -> State {
    let mut s = state(robot, gait, ms);
    let th = inverse_kinematics(&robot.leg_params(), toe).unwrap();
    set_leg_pair(&mut s.theta, leg.index(), th.into());
    s
}

/// A behavior in the tread trot after its first front bound, `tread_trot_min_ms` into it: the
/// behavior, its next board time (ms) and its detections so far.
fn in_tread_trot(robot: &RobotConfig, gait: &GaitConfig) -> (Behavior, u64, u64) {
    // These toes never move: the first riser would hold them, and the climb refuse it
    // (`a_first_bound_whose_toes_stay_at_the_riser_is_refused`). Off here.
    let mut unheld = gait.clone();
    unheld.climb.over_riser_min = -0.1;
    let mut b = Behavior::new(robot, &unheld, Task::Climb).unwrap();
    let quiet = |total| detection(DetectionKind::Touchdown, Leg::FrontLeft, total, 0.0);
    let mut ms = 0;
    while b.mode() != Mode::Trot {
        b.step(&state(robot, gait, ms), &quiet(0), 0);
        ms += 1;
    }
    b.step(&state(robot, gait, ms), &detection(DetectionKind::Stair, Leg::FrontLeft, 1, 0.0), 0);
    assert_eq!(b.mode(), Mode::BoundFront);
    while b.mode() != Mode::TreadTrot {
        ms += 1;
        b.step(&state(robot, gait, ms), &quiet(1), 0);
        assert!(ms < 5000, "the front bound ends");
    }
    let end = ms + gait.climb.tread_trot_min_ms as u64 + 1;
    while ms < end {
        ms += 1;
        b.step(&state(robot, gait, ms), &quiet(1), 0);
    }
    (b, ms + 1, 1)
}

#[test]
fn on_a_tread_a_toe_stopped_behind_its_hip_starts_no_bound_and_one_ahead_does() {
    let (robot, mut gait) = configs();
    // The hip rule alone: the felt riser (where the first bound's contact was, the toes never
    // moving here) is not to count as near.
    gait.climb.riser_match = 0.0;
    let (mut b, ms, total) = in_tread_trot(&robot, &gait);
    let depth = -gait.climb.stand_depth;
    let behind = Vec2::new(-gait.climb.riser_behind_max - 0.03, depth);
    let s = state_with_toe(&robot, &gait, ms, Leg::FrontRight, behind);
    let stair = |total| detection(DetectionKind::Stair, Leg::FrontRight, total, 0.0);
    let out = b.step(&s, &stair(total + 1), 0);
    assert!(out.change.is_none(), "a toe stopped behind its hip met no riser: {:?}", out.change);
    assert_eq!(b.mode(), Mode::TreadTrot);
    let ahead = Vec2::new(0.02, depth);
    let s = state_with_toe(&robot, &gait, ms + 1, Leg::FrontRight, ahead);
    let out = b.step(&s, &stair(total + 2), 0);
    let change = out.change.expect("a riser ahead of the hip starts the bound");
    assert_eq!((change.to, change.leg), (Mode::BoundFront, Some(Leg::FrontRight)));
}

#[test]
fn a_toe_stopped_behind_its_hip_at_the_felt_riser_starts_the_bound() {
    let (robot, gait) = configs();
    let c = gait.climb;
    // The first bound's riser contact, toe at x = 0 (the toes never move here), put the face of
    // the riser the front pair climbs next 1 cm (the toe's radius) ahead of that toe. The bound
    // landed nowhere higher, so that riser is still the next.
    let depth = -c.stand_depth;
    let far = Vec2::new(-(c.riser_match + 0.03).max(c.riser_behind_max + 0.03), depth);
    let near = Vec2::new(-c.riser_behind_max - 0.01, depth);
    assert!(near.x.abs() < c.riser_match, "the shipped riser_match covers the rear toes' 2–3 cm");
    let stair = |total| detection(DetectionKind::Stair, Leg::FrontRight, total, 0.0);
    let (mut b, ms, total) = in_tread_trot(&robot, &gait);
    let out =
        b.step(&state_with_toe(&robot, &gait, ms, Leg::FrontRight, far), &stair(total + 1), 0);
    assert!(out.change.is_none(), "far from the felt riser: a brick's face: {:?}", out.change);
    let s = state_with_toe(&robot, &gait, ms + 1, Leg::FrontRight, near);
    let change = b.step(&s, &stair(total + 2), 0).change.expect("at the felt riser: a riser");
    assert_eq!((change.to, change.leg), (Mode::BoundFront, Some(Leg::FrontRight)));
}

#[test]
fn a_toe_stopped_behind_its_hip_swings_higher_for_a_while_and_only_that_leg() {
    let (robot, mut gait) = configs();
    gait.climb.riser_match = 0.0;
    // The body here is level throughout: no top for the length of the test.
    gait.climb.level_ms = 60_000.0;
    let params = robot.leg_params();
    let (mut reflexed, ms, total) = in_tread_trot(&robot, &gait);
    let mut plain = reflexed.clone();
    let behind = Vec2::new(-gait.climb.riser_behind_max - 0.03, -gait.climb.stand_depth);
    let s = state_with_toe(&robot, &gait, ms, Leg::FrontRight, behind);
    reflexed.step(&s, &detection(DetectionKind::Stair, Leg::FrontRight, total + 1, 0.0), 0);
    plain.step(&s, &detection(DetectionKind::Touchdown, Leg::FrontRight, total + 1, 0.0), 0);
    let length = |theta: &[f64; NUM_MOTORS], l: usize| {
        let toe = proprio_model::LegKinematics::new(&params, Vec2::from(leg_pair(theta, l))).toe;
        toe.norm()
    };
    let quiet = detection(DetectionKind::Touchdown, Leg::FrontRight, total + 1, 0.0);
    let reflex_ms = gait.climb.elevator_ms as u64;
    let (mut higher, mut after) = (0, 0);
    for k in 1..reflex_ms + 800 {
        let s = state(&robot, &gait, ms + k);
        let (r, p) = (reflexed.step(&s, &quiet, 0).status, plain.step(&s, &quiet, 0).status);
        assert_eq!(reflexed.mode(), Mode::TreadTrot);
        for l in [0, 2, 3] {
            let (a, b) = (length(&r.target_theta, l), length(&p.target_theta, l));
            assert!((a - b).abs() < 1e-9, "leg {l} moved too, at {k} ms: {a} vs {b}");
        }
        let (a, b) = (length(&r.target_theta, 1), length(&p.target_theta, 1));
        if k < reflex_ms {
            if b - a > 0.5 * gait.climb.elevator_lift {
                higher += 1;
            }
        } else if (a - b).abs() > 1e-9 {
            after += 1;
        }
    }
    assert!(higher > 50, "the reflexed swing went higher in {higher} cycles");
    assert_eq!(after, 0, "the reflex outlived elevator_ms in {after} cycles");
}

/// The front toes still where the riser stopped them at the end of the first bound's swing:
/// the riser held them, the climb refuses it before the extension and stands for good.
#[test]
fn a_first_bound_whose_toes_stay_at_the_riser_is_refused() {
    let (robot, gait) = configs();
    let mut b = Behavior::new(&robot, &gait, Task::Climb).unwrap();
    let quiet = |total| detection(DetectionKind::Touchdown, Leg::FrontLeft, total, 0.0);
    let mut ms = 0;
    while b.mode() != Mode::Trot {
        b.step(&state(&robot, &gait, ms), &quiet(0), 0);
        ms += 1;
    }
    b.step(&state(&robot, &gait, ms), &detection(DetectionKind::Stair, Leg::FrontLeft, 1, 0.0), 0);
    assert_eq!(b.mode(), Mode::BoundFront);
    let c = gait.climb.bound_front;
    let swing_end = ms + (c.gather_ms + c.push_ms + c.retract_ms + c.swing_ms) as u64;
    let mut changes = Vec::new();
    for _ in 0..3000 {
        ms += 1;
        let out = b.step(&state(&robot, &gait, ms), &quiet(1), 0);
        changes.extend(out.change);
        if b.mode() != Mode::BoundFront {
            break;
        }
    }
    assert_eq!(b.mode(), Mode::Refused);
    let last = changes.last().unwrap();
    assert_eq!((last.from, last.reason), (Mode::BoundFront, ChangeReason::RiserOutOfReach));
    // At the end of the swing, not at the bound's end.
    assert!(ms.abs_diff(swing_end) <= 2, "refused at {ms} ms, the swing ended at {swing_end}");
    // And for good: it stands.
    for _ in 0..1000 {
        ms += 1;
        b.step(&state(&robot, &gait, ms), &quiet(1), 0);
    }
    assert_eq!(b.mode(), Mode::Refused);
}

#[test]
fn a_body_level_for_level_ms_in_the_tread_trot_is_the_top_and_a_pitched_one_is_not() {
    let (robot, gait) = configs();
    let c = gait.climb;
    let quiet = |total| detection(DetectionKind::Touchdown, Leg::FrontLeft, total, 0.0);
    // Pitched as on the stairs (the pairs a rise apart): no top, however long.
    let (mut pitched, ms, total) = in_tread_trot(&robot, &gait);
    for k in 0..3 * c.level_ms as u64 {
        let mut s = state(&robot, &gait, ms + k);
        s.imu_orientation[1] = 0.25;
        pitched.step(&s, &quiet(total), 0);
        assert_eq!(pitched.mode(), Mode::TreadTrot, "at {k} ms");
    }
    // Level (as `in_tread_trot` has been since its tread trot began, `tread_trot_min_ms` + 1
    // ago): the top once `level_ms` have passed, long before the tread trot's end.
    let (mut level, ms, total) = in_tread_trot(&robot, &gait);
    let mut exit = None;
    for k in 0..c.tread_trot_max_ms as u64 {
        if let Some(change) = level.step(&state(&robot, &gait, ms + k), &quiet(total), 0).change {
            exit = Some((k, change));
            break;
        }
    }
    let (k, change) = exit.expect("a level tread trot ends");
    assert_eq!((change.to, change.reason), (Mode::Exit, ChangeReason::NoRiserAhead));
    let since_start = (k + c.tread_trot_min_ms as u64 + 1) as f64;
    assert!((since_start - c.level_ms).abs() <= 2.0, "after {since_start} ms");
}

/// `state` with both front toes `higher` m less deep than the stand (the front pair on a tread
/// above the rear's), the body pitched `pitch` rad.
fn state_front_up(
    robot: &RobotConfig,
    gait: &GaitConfig,
    ms: u64,
    higher: f64,
    pitch: f64,
) -> State {
    let mut s = state(robot, gait, ms);
    let th =
        inverse_kinematics(&robot.leg_params(), Vec2::new(0.0, higher - gait.climb.stand_depth))
            .unwrap();
    for leg in 0..2 {
        set_leg_pair(&mut s.theta, leg, th.into());
    }
    s.imu_orientation[1] = pitch;
    s
}

/// The rear toes' target depth (level frame) in `status`, m.
fn rear_target_depth(robot: &RobotConfig, status: &proprio_bus::BehaviorStatus, pitch: f64) -> f64 {
    let params = robot.leg_params();
    let depth = |l| {
        let toe = proprio_model::LegKinematics::new(
            &params,
            Vec2::from(leg_pair(&status.target_theta, l)),
        )
        .toe;
        -proprio_model::leg_to_level(toe, pitch).y
    };
    (depth(2) + depth(3)) / 2.0
}

#[test]
fn the_rear_stands_deeper_once_the_tread_trot_one_tread_up_met_no_riser_for_a_while() {
    let (robot, mut gait) = configs();
    // The toes never move: off, the refusal of a riser that held them (see `in_tread_trot`).
    gait.climb.over_riser_min = -0.1;
    let c = gait.climb;
    let mut never = gait.clone();
    never.climb.rear_deeper_after_ms = 60_000.0;
    // Every toe loaded (20 N up): the footing does not reach for ground, in neither run.
    let quiet = |total| {
        let mut r = detection(DetectionKind::Touchdown, Leg::FrontLeft, total, 0.0);
        for l in 0..4 {
            set_leg_pair(&mut r.toe_force, l, [0.0, 20.0]);
        }
        r
    };
    // The first front bound lands 10 cm up (the front toes that much shallower than the rear):
    // the front pair stands one tread above the rear.
    let higher = 0.10;
    let mut runs = [&gait, &never].map(|g| {
        let mut b = Behavior::new(&robot, g, Task::Climb).unwrap();
        let mut ms = 0;
        while b.mode() != Mode::Trot {
            b.step(&state(&robot, &gait, ms), &quiet(0), 0);
            ms += 1;
        }
        let stair = detection(DetectionKind::Stair, Leg::FrontLeft, 1, 0.0);
        b.step(&state_front_up(&robot, &gait, ms, higher, 0.0), &stair, 0);
        assert_eq!(b.mode(), Mode::BoundFront);
        while b.mode() != Mode::TreadTrot {
            ms += 1;
            b.step(&state_front_up(&robot, &gait, ms, higher, 0.0), &quiet(1), 0);
            assert!(ms < 5000, "the front bound ends");
        }
        assert_eq!(b.terrain().standing_on(), [1, 0], "the front pair landed a tread up");
        (b, ms)
    });
    // Pitched as on the stairs (no top), no riser met: the rear pair comes `rear_deeper` down
    // after `rear_deeper_after_ms`, blended in with `rear_deeper_tau_ms`.
    let pitch = 0.25;
    let after = c.rear_deeper_after_ms as u64;
    let tau = (c.rear_deeper_tau_ms as u64).max(1);
    let mut extra = Vec::new();
    for k in 1..after + 3 * tau {
        let [(a, ms_a), (b, ms_b)] = &mut runs;
        let sa =
            a.step(&state_front_up(&robot, &gait, *ms_a + k, higher, pitch), &quiet(1), 0).status;
        let sb =
            b.step(&state_front_up(&robot, &gait, *ms_b + k, higher, pitch), &quiet(1), 0).status;
        assert_eq!((a.mode(), b.mode()), (Mode::TreadTrot, Mode::TreadTrot), "at {k} ms");
        extra.push(rear_target_depth(&robot, &sa, pitch) - rear_target_depth(&robot, &sb, pitch));
    }
    let before = extra[..after as usize - 2].iter().fold(0.0_f64, |m, e| m.max(e.abs()));
    assert!(before < 1e-9, "deeper before rear_deeper_after_ms, by {before} m");
    let one_tau = extra[(after + tau) as usize];
    let expect = c.rear_deeper * (1.0 - (-1.0_f64).exp());
    assert!(
        (one_tau - expect).abs() < 0.2 * c.rear_deeper,
        "one τ in: {one_tau} m, {expect} expected"
    );
    let end = *extra.last().unwrap();
    assert!((end - c.rear_deeper).abs() < 0.1 * c.rear_deeper, "three τ in: {end} m");
}
