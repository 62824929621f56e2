//! `proprio experiment table2` end to end: the built binary on the shipped configs, its JSON
//! table (Table II's ordering) and the figures it writes.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

/// A directory under the system's temp dir, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("proprio-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn table2(out: &Path, extra: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .args(["experiment", "table2", "--out"])
        .arg(out)
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--observer-config")
        .arg(config("observer.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--scenario")
        .arg(config("scenarios/free-swing.toml"))
        .arg("--floor-scenario")
        .arg(config("scenarios/flat.toml"))
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

const FIGURES: [&str; 4] = [
    "fig3a-free-swing-position",
    "fig3b-free-swing-velocity",
    "fig4a-floor-position",
    "fig4b-floor-velocity",
];

#[test]
fn json_has_the_four_rows_with_full_below_reduced_and_the_figures_are_written() {
    let dir = TempDir::new("table2-json");
    let out = table2(&dir.0, &["--json"]);
    let rows: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)));
    let rows = rows.as_array().expect("an array of rows");
    assert_eq!(rows.len(), 4, "{rows:?}");
    let error = |model: &str, rate: u64| {
        let row = rows
            .iter()
            .find(|r| r["model"] == model && r["rate_hz"].as_u64() == Some(rate))
            .unwrap_or_else(|| panic!("no {model} {rate} Hz row in {rows:?}"));
        assert_eq!(row.as_object().unwrap().len(), 3, "{row}");
        let e = row["error_rad"].as_f64().unwrap();
        assert!(e.is_finite() && e > 0.0, "{row}");
        e
    };
    for rate in [1000, 200] {
        let (full, reduced) = (error("full", rate), error("reduced", rate));
        assert!(full < reduced, "{rate} Hz: full {full} rad is not below reduced {reduced} rad");
    }
    // As in the paper, the lower update rate changes little (7.57 → 7.68, 16.60 → 16.86).
    for model in ["full", "reduced"] {
        let (fast, slow) = (error(model, 1000), error(model, 200));
        assert!((slow / fast - 1.0).abs() < 0.1, "{model}: {fast} at 1 kHz, {slow} at 200 Hz");
    }

    for stem in FIGURES {
        let png = dir.0.join(format!("{stem}.png"));
        let bytes = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{stem}.png: {e}"));
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap_or_else(|e| panic!("{stem}.png: {e}"));
        assert!(
            info.width >= 400 && info.height >= 300,
            "{stem}.png is {}×{}",
            info.width,
            info.height
        );
        // Not blank: the stance shading, the lines and the text are there.
        let px = &buf[..info.buffer_size()];
        let distinct: std::collections::HashSet<&[u8]> = px.chunks(3).collect();
        assert!(distinct.len() > 20, "{stem}.png has {} colours", distinct.len());

        let svg = std::fs::read_to_string(dir.0.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{stem}.svg");
        for label in [
            "time in the cycle (ms)",
            "residual, tracking error",
            "offline residual",
            "online residual",
            "expected stance",
        ] {
            assert!(svg.contains(label), "{stem}.svg lacks the label `{label}`");
        }
    }
    let floor = std::fs::read_to_string(dir.0.join("fig4a-floor-position.svg")).unwrap();
    assert!(floor.contains("touchdown (truth)"), "the floor figure marks the truth's touchdown");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.0.join("table2.json")).unwrap()).unwrap();
    assert_eq!(report["rows"].as_array().unwrap().len(), 4);
}

#[test]
fn table_prints_ours_beside_the_papers_with_the_ratios() {
    let dir = TempDir::new("table2-text");
    let out = table2(&dir.0, &[]);
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in
        ["7.57", "7.68", "16.60", "16.86", "reduced/full at 1000 Hz", "reduced/full at  200 Hz"]
    {
        assert!(text.contains(needle), "no `{needle}` in:\n{text}");
    }
    assert!(text.contains("full below reduced at both rates: holds"), "{text}");
    for stem in FIGURES {
        assert!(dir.0.join(format!("{stem}.png")).exists());
    }
}

#[test]
fn a_missing_scenario_is_a_clear_error() {
    let dir = TempDir::new("table2-missing");
    let out = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .args(["experiment", "table2", "--json", "--out"])
        .arg(&dir.0)
        .arg("--robot")
        .arg(config("robot.toml"))
        .arg("--observer-config")
        .arg(config("observer.toml"))
        .arg("--gait")
        .arg(config("gait.toml"))
        .arg("--scenario")
        .arg(config("scenarios/no-such-world.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no-such-world.toml"), "{err}");
    assert!(out.stdout.is_empty());
}
