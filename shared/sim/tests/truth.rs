//! Truth events from the world: a toe pushed into a riser, an obstacle on one side only,
//! stairs climbed.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]
// Tests read as "the default scenario, with this changed".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use proprio_model::Vec2;
use proprio_sim::{
    ContactKind, Event, ObstacleSpec, Scenario, SensorSpec, Side, StairsSpec, World,
};

const UNDER_HIP: Vec2 = Vec2::new(0.0, -0.2);

fn first_contacts(world: &World, leg: usize) -> Vec<ContactKind> {
    world
        .events()
        .iter()
        .filter_map(|e| match e.event {
            Event::ToeFirstContact { leg: l, kind } if usize::from(l) == leg => Some(kind),
            _ => None,
        })
        .collect()
}

/// Standing on the floor 9 cm before the first riser (front toes at x = 0.21).
fn before_the_stairs() -> Scenario {
    let mut s = Scenario::default();
    s.world.stairs = Some(StairsSpec { start_x: 0.30, rise: 0.15, run: 0.26, count: 3 });
    s.sensors = SensorSpec::IDEAL;
    s
}

#[test]
fn toe_pushed_into_the_riser_is_a_riser_contact_with_stair_one() {
    let robot = robot();
    let mut world = World::new(&before_the_stairs(), &robot).unwrap();
    let params = *world.params();
    let mut hold = Hold::all(&params, UNDER_HIP);
    run(&mut world, &hold, 500, |_| {});
    assert!(world.events().is_empty(), "{:?}", world.events());

    // The front-left toe reaches forward and up, into the riser at x = 0.30.
    hold.set(&params, 0, Vec2::new(0.14, -0.12));
    let mut riser_ticks = 0;
    let mut tick_event = None;
    run(&mut world, &hold, 1500, |out| {
        assert_finite(out);
        if out.toes[0].kind == ContactKind::Riser(1) {
            riser_ticks += 1;
            // The riser pushes back (−x) on the toe.
            assert!(out.toes[0].force.x < 0.0, "{:?}", out.toes[0]);
        }
        for e in out.events.as_slice() {
            tick_event.get_or_insert(*e);
        }
    });
    assert!(riser_ticks > 1000, "toe on the riser for {riser_ticks} ticks");
    assert_eq!(first_contacts(&world, 0), vec![ContactKind::Riser(1)]);
    let e = tick_event.expect("the event is in its tick's output");
    assert_eq!(e.leg(), Some(0));
    assert!(e.time_s > 0.5 && e.time_s < 0.7, "{e:?}");
    for leg in 1..4 {
        assert!(first_contacts(&world, leg).is_empty(), "leg {leg}");
    }
    assert!(world.fell().is_none());
    assert_eq!(world.stairs_climbed(), 0);
}

#[test]
fn obstacle_on_the_right_is_met_by_the_right_leg_only() {
    let robot = robot();
    let mut scenario = Scenario::default();
    scenario.sensors = SensorSpec::IDEAL;
    scenario.world.obstacles.push(ObstacleSpec {
        x: 0.28,
        height: 0.05,
        length: 0.10,
        side: Side::Right,
    });
    let mut world = World::new(&scenario, &robot).unwrap();
    let params = *world.params();
    let mut hold = Hold::all(&params, UNDER_HIP);
    run(&mut world, &hold, 300, |_| {});
    // Both front toes sweep forward, low, to x ≈ 0.33: the right one into the obstacle's
    // face at 0.28, the left one along the floor.
    for leg in [0, 1] {
        hold.set(&params, leg, Vec2::new(0.12, -0.19));
    }
    let (mut left_on_obstacle, mut right_on_obstacle) = (0, 0);
    run(&mut world, &hold, 1500, |out| {
        assert_finite(out);
        left_on_obstacle += usize::from(matches!(out.toes[0].kind, ContactKind::Obstacle(_)));
        right_on_obstacle += usize::from(out.toes[1].kind == ContactKind::Obstacle(0));
    });
    assert_eq!(left_on_obstacle, 0);
    assert!(right_on_obstacle > 100, "{right_on_obstacle}");
    assert_eq!(first_contacts(&world, 1), vec![ContactKind::Obstacle(0)]);
    assert!(first_contacts(&world, 0).is_empty());
    // The left toe went where the right one was stopped by the obstacle's face at x = 0.28.
    let out = world.output();
    assert!(out.toes[0].position.x > 0.28, "{:?}", out.toes[0]);
    assert!(out.toes[1].position.x < 0.28 - 0.009, "{:?}", out.toes[1]);
}

#[test]
fn stairs_climbed_counts_the_tread_under_front_and_rear_feet() {
    let robot = robot();
    let mut scenario = Scenario::default();
    scenario.sensors = SensorSpec::IDEAL;
    // Deep treads: the whole robot (hips 0.42 m apart) fits on tread 1.
    scenario.world.stairs = Some(StairsSpec { start_x: -0.5, rise: 0.1, run: 1.0, count: 2 });
    scenario.robot.start_z = 0.1 + 0.21;
    let mut world = World::new(&scenario, &robot).unwrap();
    let hold = Hold::all(world.params(), UNDER_HIP);
    run(&mut world, &hold, 500, |_| {});
    assert_eq!(world.stairs_climbed(), 1);
    let climbed: Vec<_> =
        world.events().iter().filter(|e| matches!(e.event, Event::StairsClimbed { .. })).collect();
    assert_eq!(climbed.len(), 1);
    assert!(matches!(climbed[0].event, Event::StairsClimbed { tread: 1 }));
    for leg in 0..4 {
        assert_eq!(first_contacts(&world, leg), vec![ContactKind::Tread(1)]);
        assert_eq!(world.output().toes[leg].kind, ContactKind::Tread(1));
    }
}

/// Legs folded short and no drive, the body dropped onto what is under it.
fn dropped_folded(scenario: &mut Scenario) -> World {
    scenario.robot.toe_x = 0.0;
    scenario.robot.toe_z = -0.1;
    scenario.robot.start_z = 0.27;
    let mut world = World::new(scenario, &robot()).unwrap();
    for _ in 0..1500 {
        assert_finite(world.tick(&[0.0; 8]));
    }
    world
}

#[test]
fn the_body_meets_obstacles_of_either_side() {
    let mut scenario = Scenario::default();
    scenario.world.obstacles.push(ObstacleSpec {
        x: -0.1,
        height: 0.1,
        length: 0.2,
        side: Side::Left,
    });
    let world = dropped_folded(&mut scenario);
    let fall = world.fell().expect("a fall");
    assert_eq!(
        fall.reason,
        proprio_sim::FallReason::BodyContact { kind: ContactKind::Obstacle(0) }
    );
    assert_eq!(world.output().body_contact, ContactKind::Obstacle(0));
    // Resting on the brick's top at 0.1 m, the outline's bottom 4 cm below the centre.
    assert!((world.output().body.z - 0.14).abs() < 2e-3, "{:?}", world.output().body);
}

#[test]
fn a_nosing_between_the_outline_samples_is_felt_by_the_body() {
    let mut scenario = Scenario::default();
    // The nosing of step 1 lies between two sampled points of the outline's bottom edge.
    scenario.world.stairs = Some(StairsSpec { start_x: 0.04, rise: 0.15, run: 0.26, count: 3 });
    let world = dropped_folded(&mut scenario);
    let fall = world.fell().expect("a fall");
    assert_eq!(fall.reason, proprio_sim::FallReason::BodyContact { kind: ContactKind::Edge(1) });
}
