//! `proprio-gateway` refuses a bad `--seconds` with its range, never with a panic (issue 14; every
//! flag of every subcommand is tested through `proprio` in the repository's tests/flags.rs).

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_testkit::assert_flag_refused;
use std::path::Path;

const GATEWAY: &str = env!("CARGO_BIN_EXE_proprio-gateway");

#[test]
fn a_bad_duration_is_refused_with_its_range_not_a_panic() {
    assert_flag_refused(
        GATEWAY,
        Path::new(env!("CARGO_MANIFEST_DIR")),
        "--seconds",
        &["nan", "inf", "-1", "0", "1e19", "1e300"],
        2,
        &["--seconds", "allowed: > 0 and <= 1000000 s"],
    );
}

#[test]
fn a_bad_command_timeout_is_refused_with_gateway_toml_s_range() {
    // Run from the repository, where the default config/gateway.toml is.
    assert_flag_refused(
        GATEWAY,
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."),
        "--command-timeout-ms",
        &["nan", "-5", "0", "1e12"],
        1,
        &["--command-timeout-ms = ", "(allowed: 1 to 1000)"],
    );
}

#[test]
fn a_bad_answer_wait_is_refused_with_gateway_toml_s_range_naming_the_flag() {
    assert_flag_refused(
        GATEWAY,
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."),
        "--answer-wait-us",
        &["nan", "inf", "-1", "1000", "900.5"],
        1,
        &[
            "--answer-wait-us = ",
            "(allowed: 0 to 900); it overrides bus.answer_wait_us of config/gateway.toml",
        ],
    );
}
