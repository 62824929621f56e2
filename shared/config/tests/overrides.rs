//! A command-line flag over a config key goes through the key's own check and is named.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::{check_overrides, Check, ConfigError, Validate};
use std::path::Path;

struct Timeouts {
    command_ms: f64,
    hold_ms: f64,
}

impl Validate for Timeouts {
    fn validate(&self, c: &mut Check) {
        c.within("safety.command_timeout_ms", self.command_ms, 1.0, 1000.0);
        c.greater_than(
            "safety.hold_ms",
            self.hold_ms,
            "safety.command_timeout_ms",
            self.command_ms,
        );
    }
}

fn check(command_ms: f64, given: bool) -> Result<(), ConfigError> {
    check_overrides(
        &Timeouts { command_ms, hold_ms: 100.0 },
        Path::new("config/gateway.toml"),
        &[("safety.command_timeout_ms", "--command-timeout-ms", given)],
    )
}

#[test]
fn a_valid_override_passes() {
    check(10.0, true).unwrap();
}

#[test]
fn a_bad_override_names_the_flag_the_value_the_range_and_the_key() {
    for (value, shown) in [
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (-5.0, "-5"),
        (0.0, "0"),
        (1e12, "1000000000000"),
    ] {
        let err = check(value, true).unwrap_err();
        assert!(matches!(err, ConfigError::Flag { .. }), "{err:?}");
        assert_eq!(
            err.to_string(),
            format!(
                "--command-timeout-ms = {shown} is out of range (allowed: 1 to 1000); it \
                 overrides safety.command_timeout_ms of config/gateway.toml"
            )
        );
    }
}

#[test]
fn a_key_checked_against_an_overridden_one_is_named_as_in_the_file() {
    let err = check(500.0, true).unwrap_err().to_string();
    assert!(err.starts_with("config/gateway.toml: safety.hold_ms = 100 is out of range"), "{err}");
}

#[test]
fn a_flag_not_given_is_not_named() {
    let err = check(f64::NAN, false).unwrap_err().to_string();
    assert!(err.starts_with("config/gateway.toml: safety.command_timeout_ms = NaN"), "{err}");
}
