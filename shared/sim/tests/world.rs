//! The world's contract: determinism, the actuation delay and clamp, the supply, the held
//! body, and the errors of bad start poses.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]
// Tests read as "the default scenario, with this changed".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use proprio_model::Vec2;
use proprio_sim::{Scenario, SimError, TickOutput, World};

const UNDER_HIP: Vec2 = Vec2::new(0.0, -0.2);

/// A PD hold with a moving target, so that every part of the state changes.
fn wobble(world: &mut World, ticks: usize) -> Vec<TickOutput> {
    let params = *world.params();
    let mut out = Vec::with_capacity(ticks);
    for i in 0..ticks {
        let phase = i as f64 * 1e-3 * std::f64::consts::TAU * 2.0;
        let mut hold = Hold::all(&params, UNDER_HIP);
        hold.set(&params, 0, Vec2::new(0.03 * phase.sin(), -0.2 + 0.02 * phase.cos()));
        let pwm = hold.pwm(world.output());
        out.push(*world.tick(&pwm));
    }
    out
}

#[test]
fn same_seed_is_bit_identical_and_another_seed_changes_only_the_noise() {
    let robot = robot();
    let mut scenario = scenario("stairs.toml");
    let a = wobble(&mut World::new(&scenario, &robot).unwrap(), 2000);
    let b = wobble(&mut World::new(&scenario, &robot).unwrap(), 2000);
    assert!(a == b, "same scenario and seed must replay bit for bit");

    scenario.run.seed += 1;
    let c = wobble(&mut World::new(&scenario, &robot).unwrap(), 2000);
    // The physics does not depend on the sensor noise; the IMU does.
    assert!(a.iter().zip(&c).all(|(a, c)| a.legs == c.legs && a.body == c.body));
    let differing = a.iter().zip(&c).filter(|(a, c)| a.imu != c.imu).count();
    assert_eq!(differing, a.len());
}

#[test]
fn pwm_is_clamped_and_arrives_after_the_truth_delay() {
    let robot = robot();
    let mut scenario = Scenario::default();
    scenario.truth.delay_ms = Some(3.0);
    let mut world = World::new(&scenario, &robot).unwrap();
    assert_eq!(world.delay_ticks(), 3.0);
    let mut cmd = [0.0; 8];
    cmd[0] = 2.0;
    cmd[1] = f64::NAN;
    cmd[2] = -0.25;
    let mut applied = Vec::new();
    for _ in 0..6 {
        applied.push(world.tick(&cmd).pwm);
    }
    for (k, pwm) in applied.iter().enumerate() {
        if k < 3 {
            assert_eq!(pwm, &[0.0; 8], "tick {k}");
        } else {
            assert_eq!(pwm[..3], [1.0, 0.0, -0.25], "tick {k}");
        }
    }
}

#[test]
fn supply_starts_at_the_scenario_voltage_and_sags() {
    let robot = robot();
    let mut scenario = Scenario::default();
    assert_eq!(
        World::new(&scenario, &robot).unwrap().output().supply_v,
        robot.supply.nominal_voltage
    );
    scenario.power.voltage = Some(15.0);
    scenario.power.sag_v_per_s = 2.0;
    let mut world = World::new(&scenario, &robot).unwrap();
    let mut last = 0.0;
    for _ in 0..500 {
        last = world.tick(&[0.0; 8]).supply_v;
    }
    // The tick starting at 0.499 s.
    assert!((last - (15.0 - 2.0 * 0.499)).abs() < 1e-9, "{last}");
}

#[test]
fn fixed_body_stays_put_while_the_legs_swing() {
    let robot = robot();
    let scenario = scenario("free-swing.toml");
    assert!(scenario.world.fixed_body);
    let mut world = World::new(&scenario, &robot).unwrap();
    let start = world.output().body;
    let outs = wobble(&mut world, 3000);
    let mut swing = 0.0f64;
    for out in &outs {
        assert_finite(out);
        assert_eq!(out.body, start);
        assert!(out.toes.iter().all(|t| !t.kind.is_contact()));
        swing = swing.max((out.legs[0].theta - outs[0].legs[0].theta).norm());
        // Held still: the IMU reads gravity's reaction only (plus noise).
        assert!((out.imu.accel_z - robot.world.g).abs() < 0.5);
    }
    assert!(swing > 0.1, "the front-left leg should swing, moved {swing} rad");
    assert!(world.events().is_empty());
}

#[test]
fn a_start_toe_out_of_reach_is_refused_by_name() {
    let robot = robot();
    let mut scenario = Scenario::default();
    scenario.robot.toe_z = -0.29;
    scenario.robot.toe_x = 0.1;
    match World::new(&scenario, &robot) {
        Err(e @ SimError::OutOfRange { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("robot.toe_x, robot.toe_z = (0.1, -0.29)"), "{msg}");
            assert!(msg.contains("0.100 to 0.300 m from the hip"), "{msg}");
        }
        other => panic!("expected a range error, got {other:?}"),
    }
}

#[test]
fn a_programmatic_scenario_is_validated_too() {
    let robot = robot();
    let mut scenario = Scenario::default();
    scenario.world.friction = -1.0;
    let msg = World::new(&scenario, &robot).unwrap_err().to_string();
    assert!(msg.contains("world.friction = -1") && msg.contains("0 to 2"), "{msg}");
}

#[test]
fn an_external_toe_force_pushes_that_toe_until_cleared() {
    let robot = robot();
    let mut scenario = scenario("free-swing.toml");
    scenario.sensors = proprio_sim::SensorSpec::IDEAL;
    let mut world = World::new(&scenario, &robot).unwrap();
    let params = *world.params();
    let hold = Hold::all(&params, UNDER_HIP);
    run(&mut world, &hold, 500, |_| {});
    let push = Vec2::new(8.0, 3.0);
    world.set_external_toe_force(0, push);
    // Out of range or non-finite: ignored.
    world.set_external_toe_force(4, push);
    world.set_external_toe_force(1, Vec2::new(f64::NAN, 0.0));
    assert_eq!(world.external_toe_force(0), push);
    assert_eq!(world.external_toe_force(1), Vec2::zeros());
    let toe = |w: &World, leg: usize| w.output().toes[leg].position - w.output().body.position();
    let before = [toe(&world, 0), toe(&world, 1)];
    run(&mut world, &hold, 200, |out| {
        assert!((out.toes[0].force - push).norm() < 1e-12, "{:?}", out.toes[0]);
        assert_eq!(out.toes[1].force, Vec2::zeros());
        assert!(!out.toes[0].kind.is_contact());
    });
    // The PD spring gives way in the direction of the push; the other leg stays.
    let moved = toe(&world, 0) - before[0];
    assert!(moved.dot(&push) / push.norm() > 0.005, "toe moved {moved:?}");
    assert!((toe(&world, 1) - before[1]).norm() < 1e-6);
    world.set_external_toe_force(0, Vec2::zeros());
    run(&mut world, &hold, 500, |out| assert_eq!(out.toes[0].force, Vec2::zeros()));
    assert!((toe(&world, 0) - before[0]).norm() < 1e-3, "back after clearing");
    assert!(world.events().is_empty(), "a push is no contact");
}
