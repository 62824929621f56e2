//! The shipped scenario files load and run; bad files are refused by key.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]
// Tests read as "the default scenario, with this changed".
#![allow(clippy::field_reassign_with_default)]

mod common;

use common::*;
use proprio_model::Vec2;
use proprio_sim::{ContactKind, Scenario, Side, World};
use std::path::Path;

fn shipped() -> Vec<(String, Scenario)> {
    let mut all: Vec<_> = std::fs::read_dir(config_dir().join("scenarios"))
        .expect("config/scenarios")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let s = Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"));
            (name, s)
        })
        .collect();
    all.sort_by(|a, b| a.0.cmp(&b.0));
    all
}

#[test]
fn every_shipped_scenario_loads_and_runs_without_nan() {
    let robot = robot();
    let all = shipped();
    let names: Vec<_> = all.iter().map(|(n, _)| n.as_str()).collect();
    for want in ["flat.toml", "free-swing.toml", "stairs-obstacle.toml", "stairs.toml"] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    for (name, scenario) in &all {
        // The truth is never the nominal model and the encoders are never ideal.
        assert_ne!(scenario.truth_params(&robot), robot.leg_params(), "{name}");
        assert!(scenario.sensors.encoder_bits > 0, "{name}");

        let mut idle = World::new(scenario, &robot).unwrap();
        for _ in 0..2000 {
            assert_finite(idle.tick(&[0.0; 8]));
        }
        let mut standing = World::new(scenario, &robot).unwrap();
        let hold = Hold::all(standing.params(), Vec2::new(0.0, -0.2));
        run(&mut standing, &hold, 3000, assert_finite);
        if !scenario.world.fixed_body {
            assert!(standing.fell().is_none(), "{name}: {:?}", standing.fell());
            assert!(standing.output().toes.iter().all(|t| t.kind == ContactKind::Floor));
        }
    }
}

#[test]
fn the_behavior_reads_the_same_task_from_every_shipped_scenario() {
    let dir = config_dir().join("scenarios");
    for (name, scenario) in shipped() {
        let alone: proprio_config::task::ScenarioTask =
            proprio_config::load(dir.join(&name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(alone, scenario.scenario_task(), "{name}");
    }
}

#[test]
fn stairs_scenarios_are_the_ones_described() {
    let stairs = Scenario::load(config_dir().join("scenarios/stairs.toml")).unwrap();
    let s = stairs.world.stairs.unwrap();
    assert_eq!((s.rise, s.run, s.count), (0.15, 0.26, 10));
    assert_eq!(s.start_x - stairs.robot.start_x, 1.0);
    assert!(((s.rise / s.run).atan().to_degrees() - 30.0).abs() < 0.5);

    let with = Scenario::load(config_dir().join("scenarios/stairs-obstacle.toml")).unwrap();
    assert_eq!(with.world.stairs, stairs.world.stairs);
    let [brick] = with.world.obstacles[..] else { panic!("one obstacle expected") };
    assert_eq!((brick.height, brick.side), (0.05, Side::Right));
    // Entirely on the third tread.
    let third = s.start_x + 2.0 * s.run;
    assert!(brick.x >= third && brick.x + brick.length <= third + s.run);
    let robot = robot();
    let world = World::new(&with, &robot).unwrap();
    assert_eq!(world.terrain_of_leg(1).kind_at(brick.x + 0.05), ContactKind::Obstacle(0));
    assert_eq!(world.terrain_of_leg(0).kind_at(brick.x + 0.05), ContactKind::Tread(3));
    assert_eq!(world.terrain_of_leg(3).kind_at(brick.x + 0.05), ContactKind::Obstacle(0));
}

fn stairs_text() -> String {
    std::fs::read_to_string(config_dir().join("scenarios/stairs.toml")).unwrap()
}

fn parse_with(from: &str, to: &str) -> String {
    let text = stairs_text();
    assert!(text.contains(from), "test setup: `{from}` not in stairs.toml");
    Scenario::parse(Path::new("stairs.toml"), &text.replacen(from, to, 1))
        .expect_err("should be refused")
        .to_string()
}

#[test]
fn unknown_keys_are_refused_by_name() {
    let msg = parse_with("friction = 0.8", "frcition = 0.8");
    assert!(msg.contains("stairs.toml") && msg.contains("frcition"), "{msg}");
    let msg = parse_with("I1 = 1.04", "I3 = 1.04");
    assert!(msg.contains("I3"), "{msg}");
    let msg = parse_with("[run]", "[runs]");
    assert!(msg.contains("runs"), "{msg}");
}

#[test]
fn bad_values_name_key_value_and_range() {
    let msg = parse_with("rise = 0.15", "rise = -0.15");
    assert_eq!(
        msg,
        "stairs.toml: world.stairs.rise = -0.15 is out of range (allowed: 0.01 to 0.5)"
    );
    let msg = parse_with("Kt = 0.97", "Kt = 0.0");
    assert!(msg.contains("truth.Kt = 0") && msg.contains("> 0 and <= 10"), "{msg}");
    let msg = parse_with("count = 10", "count = 0");
    assert!(msg.contains("world.stairs.count = 0") && msg.contains("1 to 50"), "{msg}");
    let msg = parse_with("drop_rate = 0.0", "drop_rate = 1.5");
    assert!(msg.contains("link.drop_rate = 1.5") && msg.contains("0 to 1"), "{msg}");
    let msg = parse_with("delay_ms = 3.0", "delay_ms = 80.0");
    assert!(msg.contains("truth.delay_ms = 80") && msg.contains("0 to 50"), "{msg}");
    let msg = parse_with("count = 10", "count = \"ten\"");
    assert!(msg.contains("count"), "{msg}");
}

#[test]
fn bad_obstacle_entries_are_named() {
    let text = Scenario::parse(
        Path::new("x.toml"),
        "[[world.obstacles]]\nx = 1.0\nheight = 0.05\nlength = 0.1\nside = \"middle\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(text.contains("middle"), "{text}");
    let text = Scenario::parse(
        Path::new("x.toml"),
        "[[world.obstacles]]\nx = 1.0\nheight = 0.05\nlength = 0.1\nside = \"left\"\n\
         [[world.obstacles]]\nx = 2.0\nheight = 0.9\nlength = 0.1\nside = \"both\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(text.contains("world.obstacles[1].height = 0.9"), "{text}");
}

#[test]
fn an_empty_file_is_the_documented_defaults() {
    let s = Scenario::parse(Path::new("empty.toml"), "").unwrap();
    assert_eq!(s, Scenario::default());
    assert_eq!(s.world.friction, 0.8);
    assert_eq!(s.world.substeps, 10);
    assert!(s.world.stairs.is_none() && !s.world.fixed_body);
    assert_eq!(s.truth.kt, 1.0);
    let robot = robot();
    assert_eq!(s.truth_params(&robot), robot.leg_params());
    assert_eq!(s.truth_delay_s(&robot), robot.delay_s());
    assert_eq!(s.start_voltage(&robot), robot.supply.nominal_voltage);
}

#[test]
fn sensor_and_link_helpers() {
    let s = Scenario::load(config_dir().join("scenarios/stairs.toml")).unwrap();
    assert_eq!(s.sensors.encoder_quantum_rad(), std::f64::consts::TAU / 16384.0);
    assert_eq!(proprio_sim::SensorSpec::IDEAL.encoder_quantum_rad(), 0.0);
    assert_eq!(s.link.stall(), None);
    let stalled = proprio_sim::LinkSpec { stall_at_ms: 500, stall_ms: 20, ..s.link };
    assert_eq!(stalled.stall(), Some((500, 20)));
}
