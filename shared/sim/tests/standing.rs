//! The robot standing, dropped and at rest on four legs under the paper's PD hold.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]
// Tests read as "the default scenario, with this changed".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use proprio_model::Vec2;
use proprio_sim::{Scenario, World};

const UNDER_HIP: Vec2 = Vec2::new(0.0, -0.2);

#[test]
fn stands_for_ten_seconds_without_drift() {
    let robot = robot();
    let mut world = World::new(&Scenario::default(), &robot).unwrap();
    let hold = Hold::all(world.params(), UNDER_HIP);
    let (mut z_min, mut z_max, mut pitch_max, mut x_max) = (f64::MAX, f64::MIN, 0.0f64, 0.0f64);
    let mut z_at_1s = 0.0;
    run(&mut world, &hold, 10_000, |out| {
        assert_finite(out);
        if out.time_s > 0.5 {
            z_min = z_min.min(out.body.z);
            z_max = z_max.max(out.body.z);
            pitch_max = pitch_max.max(out.body.pitch.abs());
            x_max = x_max.max(out.body.x.abs());
        }
        if (out.time_s - 1.0).abs() < 1e-9 {
            z_at_1s = out.body.z;
        }
    });
    let end = *world.output();
    // The PD sags under the weight by a few mm; the height stays within a couple of cm of
    // the start and does not creep.
    assert!((0.19..=0.21).contains(&z_min) && z_max <= 0.21, "z in [{z_min}, {z_max}]");
    assert!((end.body.z - z_at_1s).abs() < 1e-3, "drift {}", end.body.z - z_at_1s);
    assert!(pitch_max < 0.01, "pitch {pitch_max}");
    assert!(x_max < 0.01, "x {x_max}");
    assert!(world.fell().is_none());
    assert_eq!(world.stairs_climbed(), 0);
    assert!(world.events().is_empty(), "{:?}", world.events());
}

#[test]
fn penetration_under_own_weight_is_below_a_millimetre() {
    let robot = robot();
    let mut world = World::new(&Scenario::default(), &robot).unwrap();
    let hold = Hold::all(world.params(), UNDER_HIP);
    let mut worst = 0.0f64;
    run(&mut world, &hold, 3000, |out| {
        for toe in &out.toes {
            worst = worst.max(toe.penetration);
        }
    });
    let out = world.output();
    let weight = robot.body.mass * robot.world.g;
    let k = world.contact_params().stiffness;
    for toe in &out.toes {
        assert_eq!(toe.kind, proprio_sim::ContactKind::Floor);
        // Each toe carries a quarter of the weight on the contact spring.
        assert!((toe.force.y - weight / 4.0).abs() < 0.05, "{toe:?}");
        assert!((toe.penetration - weight / 4.0 / k).abs() < 2e-5, "{toe:?}");
    }
    assert!(worst < 1e-3, "max penetration {worst}");
    // The IMU of a body at rest reads +g up.
    assert!((out.imu.accel_z - robot.world.g).abs() < 0.3);
}

#[test]
fn body_dropped_from_seven_centimetres_comes_to_rest() {
    let robot = robot();
    let mut scenario = Scenario::default();
    scenario.robot.start_z = 0.28;
    let mut world = World::new(&scenario, &robot).unwrap();
    let hold = Hold::all(world.params(), UNDER_HIP);
    let mut worst = 0.0f64;
    let mut landed = false;
    run(&mut world, &hold, 3000, |out| {
        assert_finite(out);
        landed |= out.toes.iter().all(|t| t.kind.is_contact());
        for toe in &out.toes {
            worst = worst.max(toe.penetration);
        }
    });
    let b = world.output().body;
    assert!(landed);
    assert!(
        b.vx.abs() < 1e-3 && b.vz.abs() < 1e-3 && b.pitch_rate.abs() < 1e-2,
        "still moving: {b:?}"
    );
    assert!((0.19..0.21).contains(&b.z), "{b:?}");
    assert!(worst < 5e-3, "impact penetration {worst}");
    assert!(world.fell().is_none());
}

#[test]
fn collapsing_legs_let_the_body_hit_the_floor_and_that_is_a_fall() {
    let robot = robot();
    let mut scenario = Scenario::default();
    // Toes splayed wide and no drive: the legs fold under the weight.
    scenario.robot.toe_x = 0.15;
    scenario.robot.toe_z = -0.15;
    scenario.robot.start_z = 0.16;
    let mut world = World::new(&scenario, &robot).unwrap();
    for _ in 0..2000 {
        assert_finite(world.tick(&[0.0; 8]));
    }
    let fall = world.fell().expect("the body should have hit the floor");
    assert!(matches!(
        fall.reason,
        proprio_sim::FallReason::BodyContact { .. } | proprio_sim::FallReason::Pitch { .. }
    ));
    assert!(world
        .events()
        .iter()
        .any(|e| matches!(e.event, proprio_sim::Event::BodyContact { .. })));
}
