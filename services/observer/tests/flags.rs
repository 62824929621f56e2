//! `proprio-observer` refuses a bad `--seconds` with its range, never with a panic (issue 14; every
//! flag of every subcommand is tested through `proprio` in the repository's tests/flags.rs).

use std::process::Command;

#[test]
fn a_bad_duration_is_refused_with_its_range_not_a_panic() {
    for value in ["nan", "inf", "-1", "0", "1e19", "1e300"] {
        let out = Command::new(env!("CARGO_BIN_EXE_proprio-observer"))
            .arg(format!("--seconds={value}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--seconds={value}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("--seconds") && err.contains("allowed: > 0 and <= 1000000 s"),
            "--seconds={value}: {err}"
        );
    }
}
