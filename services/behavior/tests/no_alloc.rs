//! `Behavior::step` allocates nothing after `Behavior::new` (docs/design.md §Real-time rules:
//! real-time paths allocate nothing after start-up), in every mode of the climb and in the
//! free-swing ramp: the synthetic inputs below walk the state machine through stand, trot, the
//! front bound and its obstacle recovery, the tread trot with the elevator reflex, the rear
//! bound, the exit and done, and through a board that is not armed.
//!
//! Counted with a global allocator that tallies the allocations of the current thread only,
//! around each `step` call alone (building the inputs may allocate; it does not count).

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_behavior::{Behavior, Task};
use proprio_bus::{set_leg_pair, Detection, DetectionKind, Mode, Residuals, State};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg};
use proprio_model::{inverse_kinematics, Vec2};
use proprio_testkit::allocations_during;
use std::path::PathBuf;

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

fn configs() -> (RobotConfig, GaitConfig) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config");
    (
        proprio_config::load(dir.join("robot.toml")).unwrap(),
        proprio_config::load(dir.join("gait.toml")).unwrap(),
    )
}

/// Legs at the stand depth (`toe_x` ahead of the hip for the front-right leg), level, armed.
fn state(robot: &RobotConfig, gait: &GaitConfig, ms: u64, front_right_x: f64) -> State {
    let p = robot.leg_params();
    let depth = -gait.climb.stand_depth;
    let th = inverse_kinematics(&p, Vec2::new(0.0, depth)).unwrap();
    let mut s = State { seq: ms + 1, board_time_us: ms * 1000, supply_v: 16.0, ..State::default() };
    for leg in 0..4 {
        set_leg_pair(&mut s.theta, leg, th.into());
    }
    let fr = inverse_kinematics(&p, Vec2::new(front_right_x, depth)).unwrap();
    set_leg_pair(&mut s.theta, Leg::FrontRight.index(), fr.into());
    s.board_status = proprio_wire::Status::ARMED.0;
    s
}

fn detection(kind: DetectionKind, leg: Leg, total: u64) -> Residuals {
    Residuals {
        // The residual over the stair rule's threshold: the paper's event.
        detection: Detection {
            leg: leg.index() as u8,
            kind: kind.code(),
            r_pos: 0.06,
            ..Detection::default()
        },
        detections_total: total,
        ..Residuals::default()
    }
}

#[test]
fn a_whole_climb_allocates_nothing_in_step() {
    let (robot, gait) = configs();
    let c = &gait.climb;
    let mut b = Behavior::new(&robot, &gait, Task::Climb).unwrap();
    let (mut allocations, mut visited) = (0u64, Vec::with_capacity(16));
    let (mut total, mut mode_ms, mut last_mode) = (0u64, 0u64, b.mode());
    let (mut recovered, mut reflexed, mut done_ms) = (false, false, 0u64);
    let behind = -c.riser_behind_max - 0.03;
    for ms in 0..60_000u64 {
        let mode = b.mode();
        if mode != last_mode || ms == 0 {
            visited.push(mode);
            (last_mode, mode_ms) = (mode, 0);
        }
        mode_ms += 1;
        let mut toe_x = 0.0;
        let mut kind_leg = None;
        match mode {
            // The first stair contact of a front leg on the floor: the front bound.
            Mode::Trot if mode_ms == 100 => kind_leg = Some((DetectionKind::Stair, Leg::FrontLeft)),
            // Obstacles on a front leg through the front bound until one is in its swing, the
            // toe 10 cm past the riser the front-left one felt (at the felt riser it would be
            // the riser's nosing, which starts no recovery).
            Mode::BoundFront if !recovered => {
                toe_x = 0.10;
                kind_leg = Some((DetectionKind::Obstacle, Leg::FrontRight));
            }
            // Once, a toe stopped behind its hip (the elevator reflex); then rear-leg risers.
            Mode::TreadTrot if !reflexed && mode_ms == 10 => {
                reflexed = true;
                toe_x = behind;
                kind_leg = Some((DetectionKind::Stair, Leg::FrontRight));
            }
            Mode::TreadTrot if mode_ms > c.tread_trot_min_ms as u64 && mode_ms % 50 == 0 => {
                kind_leg = Some((DetectionKind::Stair, Leg::RearLeft));
            }
            _ => {}
        }
        recovered |= mode == Mode::Recover;
        let residuals = match kind_leg {
            Some((kind, leg)) => {
                total += 1;
                detection(kind, leg, total)
            }
            None => detection(DetectionKind::Touchdown, Leg::FrontLeft, total),
        };
        let mut s = state(&robot, &gait, ms, toe_x);
        // Now and then the board is not armed (a latched watchdog): the re-arm path.
        if ms % 997 == 0 {
            s.board_status = proprio_wire::Status::WATCHDOG_TIMEOUT.0;
        }
        let (_, n) = allocations_during(|| b.step(&s, &residuals, ms * 1_000_000));
        allocations += n;
        if mode == Mode::Done {
            done_ms += 1;
            if done_ms > 200 {
                break;
            }
        }
    }
    for m in [
        Mode::Stand,
        Mode::Trot,
        Mode::BoundFront,
        Mode::Recover,
        Mode::TreadTrot,
        Mode::BoundRear,
        Mode::Exit,
        Mode::Done,
    ] {
        assert!(visited.contains(&m), "{m:?} never reached: {visited:?}");
    }
    assert!(reflexed);
    assert_eq!(allocations, 0, "step allocated {allocations} times in {visited:?}");
}

#[test]
fn the_free_swing_ramp_allocates_nothing_in_step() {
    let (robot, gait) = configs();
    let task = Task::FreeSwingRamp { from_strides_per_s: 1.0, to_strides_per_s: 2.5, ramp_s: 2.0 };
    let mut b = Behavior::new(&robot, &gait, task).unwrap();
    let none = Residuals::default();
    let mut allocations = 0;
    for ms in 0..4000 {
        let s = state(&robot, &gait, ms, 0.0);
        allocations += allocations_during(|| b.step(&s, &none, 0)).1;
    }
    assert_eq!(b.mode(), Mode::Trot);
    assert_eq!(allocations, 0, "step allocated {allocations} times");
}
