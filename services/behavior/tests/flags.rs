//! `proprio-behavior` refuses a bad `--seconds` with its range, never with a panic (issue 14; every
//! flag of every subcommand is tested through `proprio` in the repository's tests/flags.rs).

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_testkit::assert_flag_refused;

#[test]
fn a_bad_duration_is_refused_with_its_range_not_a_panic() {
    assert_flag_refused(
        env!("CARGO_BIN_EXE_proprio-behavior"),
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")),
        "--seconds",
        &["nan", "inf", "-1", "0", "1e19", "1e300"],
        2,
        &["--seconds", "allowed: > 0 and <= 1000000 s"],
    );
}
