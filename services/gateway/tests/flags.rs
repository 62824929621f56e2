//! `proprio-gateway` refuses a bad `--seconds` with its range, never with a panic (issue 14; every
//! flag of every subcommand is tested through `proprio` in the repository's tests/flags.rs).

use std::process::Command;

#[test]
fn a_bad_duration_is_refused_with_its_range_not_a_panic() {
    for value in ["nan", "inf", "-1", "0", "1e19", "1e300"] {
        let out = Command::new(env!("CARGO_BIN_EXE_proprio-gateway"))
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

#[test]
fn a_bad_command_timeout_is_refused_with_gateway_toml_s_range() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for value in ["nan", "-5", "0", "1e12"] {
        let out = Command::new(env!("CARGO_BIN_EXE_proprio-gateway"))
            .current_dir(&root)
            .arg(format!("--command-timeout-ms={value}"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "--command-timeout-ms={value}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("--command-timeout-ms = ") && err.contains("(allowed: 1 to 1000)"),
            "--command-timeout-ms={value}: {err}"
        );
    }
}
