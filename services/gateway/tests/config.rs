//! `config/gateway.toml`: the shipped file loads, and a key out of its range is refused with
//! the file, the key, the value and the range named — in the file or by the flag over it.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::ConfigError;
use proprio_gateway::GatewayConfig;
use std::path::{Path, PathBuf};

fn shipped() -> (PathBuf, String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/gateway.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    (path, text)
}

/// The shipped file with `answer_wait_us` set to `value` (TOML text).
fn with_answer_wait(value: &str) -> Result<GatewayConfig, ConfigError> {
    let (_, text) = shipped();
    let line = text.lines().find(|l| l.starts_with("answer_wait_us = ")).unwrap();
    let changed = text.replace(line, &format!("answer_wait_us = {value}"));
    assert_ne!(changed, text, "{value}");
    proprio_config::parse(Path::new("config/gateway.toml"), &changed)
}

#[test]
fn the_shipped_file_loads_and_waits_for_each_states_own_command() {
    let (path, text) = shipped();
    let cfg: GatewayConfig = proprio_config::parse(&path, &text).unwrap();
    // Same-cycle answers by default (issue 14): 700 µs, the wait measured to give ≥ 99.9 %.
    assert_eq!(cfg.bus.answer_wait_us, 700.0);
}

#[test]
fn the_answer_wait_is_0_to_900_us() {
    for ok in ["0.0", "300.0", "500.0", "900.0"] {
        with_answer_wait(ok).unwrap();
    }
    for (bad, shown) in [
        ("1000.0", "1000"),
        ("900.5", "900.5"),
        ("-1.0", "-1"),
        ("nan", "NaN"),
        ("inf", "inf"),
        ("-inf", "-inf"),
    ] {
        let err = with_answer_wait(bad).unwrap_err();
        assert!(matches!(err, ConfigError::OutOfRange { .. }), "{bad}: {err:?}");
        assert_eq!(
            err.to_string(),
            format!(
                "config/gateway.toml: bus.answer_wait_us = {shown} is out of range (allowed: 0 \
                 to 900)"
            )
        );
    }
    // Not a number at all: the parser names the key.
    let err = with_answer_wait("\"500\"").unwrap_err().to_string();
    assert!(err.contains("answer_wait_us"), "{err}");
}

#[test]
fn the_answer_wait_flag_has_the_key_s_range_and_is_named() {
    let (path, text) = shipped();
    let mut cfg: GatewayConfig = proprio_config::parse(&path, &text).unwrap();
    for bad in [1000.0, f64::NAN, -1.0] {
        cfg.bus.answer_wait_us = bad;
        let err = proprio_config::check_overrides(
            &cfg,
            Path::new("config/gateway.toml"),
            &[("bus.answer_wait_us", "--answer-wait-us", true)],
        )
        .unwrap_err();
        assert!(matches!(err, ConfigError::Flag { .. }), "{err:?}");
        let text = err.to_string();
        assert!(
            text.starts_with("--answer-wait-us = ")
                && text.ends_with(
                    "is out of range (allowed: 0 to 900); it overrides bus.answer_wait_us of \
                     config/gateway.toml"
                ),
            "{text}"
        );
    }
}
