//! The shipped robot.toml and the errors of bad ones.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::{load, parse, ConfigError, RobotConfig};
use proprio_model::LegParams;
use std::path::{Path, PathBuf};

fn shipped_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robot.toml")
}

fn shipped_text() -> String {
    std::fs::read_to_string(shipped_path()).unwrap()
}

/// Parses robot.toml with one line replaced.
fn with_line(from: &str, to: &str) -> Result<RobotConfig, ConfigError> {
    let text = shipped_text();
    assert!(text.contains(from), "test setup: `{from}` not in robot.toml");
    parse::<RobotConfig>(Path::new("config/robot.toml"), &text.replacen(from, to, 1))
}

fn message(r: Result<RobotConfig, ConfigError>) -> String {
    r.expect_err("the config should have been refused").to_string()
}

#[test]
fn shipped_robot_toml_is_table_i() {
    let robot: RobotConfig = load(shipped_path()).unwrap();
    assert_eq!(robot.leg_params(), LegParams::TABLE_I);
    assert_eq!(robot.delay_s(), 0.003);
    assert_eq!(robot.supply.nominal_voltage, 16.0);
    assert!(robot.hardware_map().is_some());
}

#[test]
fn out_of_range_value_names_file_key_value_and_range() {
    let msg = message(with_line("R = 0.180 ", "R = -0.18 "));
    assert_eq!(msg, "config/robot.toml: motor.R = -0.18 is out of range (allowed: > 0)");
    let msg = message(with_line("l2 = 0.2 ", "l2 = 0.05 "));
    assert!(msg.contains("limb.l2 = 0.05") && msg.contains("> limb.l1 (0.1)"), "{msg}");
    let msg = message(with_line("delay_ms = 3.0", "delay_ms = 500.0"));
    assert!(msg.contains("actuation.delay_ms = 500") && msg.contains("0 to 50"), "{msg}");
    let msg = message(with_line("I2 = 0.00068", "I2 = nan"));
    assert!(msg.contains("limb.I2 = NaN"), "{msg}");
    let msg = message(with_line("tau_s = 0.056", "tau_s = 0.01"));
    assert!(msg.contains("motor.tau_s = 0.01") && msg.contains("motor.tau_k"), "{msg}");
}

#[test]
fn unknown_key_is_refused_by_name() {
    let msg = message(with_line("b_j = 0.0037", "b_j = 0.0037\nb_k = 1.0"));
    assert!(msg.contains("config/robot.toml") && msg.contains("b_k"), "{msg}");
}

#[test]
fn missing_key_is_refused_by_name() {
    let msg = message(with_line("Kt = 0.0959", ""));
    assert!(msg.contains("Kt"), "{msg}");
}

#[test]
fn wrong_type_is_refused() {
    let msg = message(with_line("m1 = 0.040", "m1 = \"heavy\""));
    assert!(msg.contains("m1") || msg.contains("heavy"), "{msg}");
}

#[test]
fn inconsistent_motor_map_is_refused() {
    let msg = message(with_line("channel = 7", "channel = 6"));
    assert!(msg.contains("motor_map[7].channel = 6") && msg.contains("each channel once"), "{msg}");
    let msg = message(with_line("direction = -1", "direction = 2"));
    assert!(msg.contains("motor_map[2].direction = 2") && msg.contains("1 or -1"), "{msg}");
}

#[test]
fn missing_file_names_the_file() {
    let err = load::<RobotConfig>("no/such/robot.toml").unwrap_err();
    assert!(matches!(err, ConfigError::Io { .. }));
    assert!(err.to_string().starts_with("no/such/robot.toml: cannot read"), "{err}");
}
