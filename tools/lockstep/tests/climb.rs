//! The behavior and the observer together on the simulated world, in lockstep (issue 6): what
//! the climbing behavior does today, checked against the world's truth.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_behavior::{ChangeReason, Task};
use proprio_bus::{DetectionKind, Mode};
use proprio_config::RobotConfig;
use proprio_gateway::{GatewayConfig, Limits};
use proprio_lockstep::{Answering, Harness, Runtime};
use proprio_sim::{ContactKind, Event, Scenario};
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

fn robot() -> RobotConfig {
    proprio_config::load(config("robot.toml")).unwrap()
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(config(&format!("scenarios/{name}.toml"))).unwrap()
}

fn harness(scenario: &Scenario) -> Harness<Runtime> {
    let robot = robot();
    let runtime = Runtime::new(
        &robot,
        &proprio_config::load(config("observer.toml")).unwrap(),
        &proprio_config::load(config("gait.toml")).unwrap(),
        Task::Climb,
    )
    .unwrap();
    let limits = Limits::for_robot(&robot, 5.0, 30.0);
    Harness::new(&robot, scenario, None, limits, runtime).unwrap()
}

#[test]
fn thirty_seconds_of_flat_trot_see_no_stair_and_do_not_fall() {
    let mut h = harness(&scenario("flat"));
    let mut modes = Vec::new();
    for _ in 0..30_000 {
        h.step();
        let m = h.controller().behavior().mode();
        if modes.last() != Some(&m) {
            modes.push(m);
        }
    }
    assert_eq!(modes, [Mode::Stand, Mode::Trot]);
    let stairs = h
        .controller()
        .detections()
        .iter()
        .filter(|d| d.kind == DetectionKind::Stair.code())
        .count();
    assert_eq!(stairs, 0, "a stair detected on the flat floor");
    assert!(h.world().fell().is_none(), "fell: {:?}", h.world().fell());
    let x = h.world().output().body.x;
    assert!(x > 2.0, "the trot should walk on: {x} m in 29.5 s");
}

/// Runs `scenario` until the behavior is done, the robot falls or 60 s pass.
fn climb(scenario: &Scenario) -> Harness<Runtime> {
    let mut h = harness(scenario);
    for _ in 0..60_000 {
        h.step();
        if h.world().fell().is_some() || h.controller().behavior().mode() == Mode::Done {
            break;
        }
    }
    h
}

fn stair_detections(h: &Harness<Runtime>) -> Vec<proprio_bus::Detection> {
    h.controller()
        .detections()
        .iter()
        .filter(|d| d.kind == DetectionKind::Stair.code())
        .copied()
        .collect()
}

#[test]
fn all_ten_stairs_are_climbed_and_the_first_is_detected_in_its_riser_contact_cycle() {
    let stairs = scenario("stairs");
    let h = climb(&stairs);
    assert!(h.world().fell().is_none(), "fell: {:?}", h.world().fell());
    assert_eq!(h.world().stairs_climbed(), 10);
    assert_eq!(h.controller().behavior().mode(), Mode::Done, "stood at the top");
    let truth_contact = h
        .world()
        .events()
        .iter()
        .find(|e| {
            matches!(e.event, Event::ToeFirstContact { leg: 0 | 1, kind: ContactKind::Riser(1) })
        })
        .map(|e| e.time_s)
        .expect("a front toe meets the first riser");
    let first = stair_detections(&h)[0];
    assert!(first.leg < 2, "a front leg meets the riser first: {first:?}");
    let period = 0.8;
    let latency = first.t_s - truth_contact;
    assert!(
        (0.0..period).contains(&latency),
        "detected {latency} s after the first riser contact, not within its leg cycle"
    );
    let changes = h.controller().changes();
    let bound = changes.iter().find(|c| c.to == Mode::BoundFront).expect("a front bound");
    assert_eq!((bound.from, bound.reason), (Mode::Trot, ChangeReason::StairContact));
    // Both pairs bounded up every stair; the exit came after a level bound cycle or a level
    // tread trot with no riser ahead.
    let bounds = |m: Mode| changes.iter().filter(|c| c.to == m).count();
    assert!(bounds(Mode::BoundFront) >= 10 && bounds(Mode::BoundRear) >= 10, "{changes:?}");
    assert!(changes.iter().any(|c| c.to == Mode::Exit), "{changes:?}");
}

#[test]
fn a_battery_sagging_from_16_8_to_14_volts_still_climbs() {
    let mut stairs = scenario("stairs");
    // 16.8 V at the start, 14.0 V after 35 s: about where the climb ends.
    stairs.power.voltage = Some(16.8);
    stairs.power.sag_v_per_s = 2.8 / 35.0;
    let h = climb(&stairs);
    assert!(h.world().output().supply_v < 14.5, "{} V", h.world().output().supply_v);
    assert!(h.world().fell().is_none(), "fell: {:?}", h.world().fell());
    assert_eq!(h.world().stairs_climbed(), 10);
}

#[test]
fn the_brick_is_an_obstacle_on_the_right_leg_that_hit_it_and_the_robot_recovers() {
    let obstacle = scenario("stairs-obstacle");
    let mut h = harness(&obstacle);
    // Every toe's first contact with the brick, in order: the front-right toe meets it in its
    // bound's swing; the rear-right one may meet it later.
    let mut hits = Vec::new();
    for _ in 0..60_000 {
        let s = h.step();
        hits.extend(s.truth.events.as_slice().iter().filter_map(|e| match e.event {
            Event::ToeFirstContact { leg, kind: ContactKind::Obstacle(_) } => Some((leg, e.time_s)),
            _ => None,
        }));
        if h.world().fell().is_some() || h.controller().behavior().mode() == Mode::Done {
            break;
        }
    }
    let (leg, t_hit) = *hits.first().expect("a toe meets the brick");
    assert!(leg == 1 || leg == 3, "the brick lies on the right: leg {leg}");
    let obstacles: Vec<_> = h
        .controller()
        .detections()
        .iter()
        .filter(|d| d.kind == DetectionKind::Obstacle.code())
        .copied()
        .collect();
    assert!(!obstacles.is_empty(), "no obstacle detected");
    // Each detection is on a leg whose toe had met the brick by then: never on a leg that did not.
    for d in &obstacles {
        assert!(
            hits.iter().any(|&(l, t)| d.leg == l && t <= d.t_s),
            "{d:?} on a leg that had not met the brick (hits {hits:?})"
        );
    }
    assert_eq!(obstacles[0].leg, leg, "the first detection is the first hit's leg");
    let latency = obstacles[0].t_s - t_hit;
    assert!((0.0..0.05).contains(&latency), "obstacle detected {latency} s after the hit");
    let changes = h.controller().changes();
    let recover = changes.iter().position(|c| c.to == Mode::Recover).expect("a recovery");
    assert_eq!(changes[recover].leg.map(|l| l.index() as u8), Some(leg));
    // The bound completes after the recovery.
    assert!(changes[recover + 1..]
        .iter()
        .any(|c| matches!(c.to, Mode::BoundFront | Mode::BoundRear)));
}

#[test]
fn the_brick_scenario_is_climbed_from_several_seeds() {
    // Before the recovery backed off the brick's face (`climb.recover.back_off`) one seed of
    // 40 climbed it; with it, 15 of seeds 1–40 answered at once (lag 2), 11 same-cycle (lag 1,
    // the shipped gateway's), and 13 (6 of seeds 1–20) after the fourth speed round's rounding
    // (docs/results.md). As `proprio sim --in-process` runs it: the shipped gateway.toml's
    // timeout and answer wait.
    let obstacle = scenario("stairs-obstacle");
    let robot = robot();
    let observer = proprio_config::load(config("observer.toml")).unwrap();
    let gait = proprio_config::load(config("gait.toml")).unwrap();
    let gateway: GatewayConfig = proprio_config::load(config("gateway.toml")).unwrap();
    let mut top = Vec::new();
    for seed in 1..=20 {
        let runtime = Runtime::new(&robot, &observer, &gait, Task::Climb).unwrap();
        let limits = Limits::from_config(&gateway, &robot);
        let mut h = Harness::new(&robot, &obstacle, Some(seed), limits, runtime)
            .unwrap()
            .answering(Answering::for_wait_us(gateway.bus.answer_wait_us));
        for _ in 0..60_000 {
            h.step();
            if h.world().fell().is_some() || h.controller().behavior().mode() == Mode::Done {
                break;
            }
        }
        if h.world().stairs_climbed() == 10 && h.world().fell().is_none() {
            top.push(seed);
        }
    }
    assert!(top.len() >= 3, "to the top from seeds {top:?} of 1–20");
}
