//! `proprio survey` end to end on a tiny grid (`tests/data/survey-tiny.toml`: five short
//! cases): rows, report and figures written; shards merged equal the whole; `--resume` skips
//! what is done; a bad grid key is refused by name.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{proprio, TempDir};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tiny() -> PathBuf {
    repo().join("tests/data/survey-tiny.toml")
}

fn survey(args: &[&str]) -> Output {
    let mut c = proprio();
    c.current_dir(repo()).arg("survey").args(args);
    c.output().expect("proprio survey runs")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The rows of a results file by case id, without the one field that differs between runs.
fn rows(dir: &Path) -> BTreeMap<String, Value> {
    let text = std::fs::read_to_string(dir.join("results.jsonl")).expect("results.jsonl");
    text.lines()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).expect("a JSON row");
            v["timing"]["wall_s"] = Value::Null;
            (v["id"].as_str().expect("an id").to_owned(), v)
        })
        .collect()
}

/// Rows in a results file, duplicates counted.
fn lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("results.jsonl")).unwrap().lines().count()
}

fn run_tiny(dir: &Path, extra: &[&str]) -> Output {
    let grid = tiny();
    let mut args = vec!["--grid", grid.to_str().unwrap(), "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    survey(&args)
}

#[test]
fn a_tiny_survey_writes_rows_report_figures_and_rerunnable_cases() {
    let tmp = TempDir::new("survey-tiny");
    let dir = tmp.path("all");
    let o = run_tiny(&dir, &["--jobs", "2", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = rows(&dir);
    assert_eq!(rows.len(), 5, "four stair cases and one flat one");
    for (id, r) in &rows {
        assert!(dir.join("cases").join(format!("{id}.toml")).exists(), "{id} has no scenario");
        assert!(r["outcome"].is_string() && r["commit"].is_string(), "{r}");
        assert!(r["timing"]["sim_s"].as_f64().unwrap() > 0.0);
    }
    let bricks: Vec<&Value> =
        rows.values().filter(|r| r["params"]["obstacles"] == "bricks").collect();
    assert_eq!(bricks.len(), 2);
    assert!(bricks.iter().all(|r| !r["params"]["bricks"].as_array().unwrap().is_empty()));
    let totals: Value = serde_json::from_slice(&o.stdout).expect("--json prints the totals");
    assert_eq!(totals["cases"], 5);
    assert_eq!(totals["flat_cases"], 1);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("| rise \\ run |") && report.contains("0.15 m"), "{report}");
    for fig in ["success-none", "success-bricks", "failures"] {
        for ext in ["png", "svg"] {
            let f = dir.join(format!("{fig}.{ext}"));
            assert!(std::fs::metadata(&f).map(|m| m.len() > 0).unwrap_or(false), "{f:?}");
        }
    }
    // A case's scenario re-runs alone to the same end.
    let (id, row) = rows.iter().next().unwrap();
    let out = tmp.path("rerun");
    let mut c = proprio();
    c.current_dir(repo()).args(["sim", "--in-process", "--scenario"]);
    c.arg(dir.join("cases").join(format!("{id}.toml"))).arg("--out").arg(&out);
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["outcome"]["stairs_climbed"], row["stairs_climbed"]);
    assert_eq!(summary["outcome"]["final_mode"], row["final_mode"]);

    // The same output again is refused; --resume runs nothing new and changes no row.
    let o = run_tiny(&dir, &[]);
    assert!(!o.status.success() && text(&o).contains("--resume"), "{}", text(&o));
    let o = run_tiny(&dir, &["--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(lines(&dir), 5, "--resume ran a finished case again");
    assert_eq!(self::rows(&dir), rows);
}

#[test]
fn shards_merged_equal_the_whole_and_resume_finishes_a_cut_survey() {
    let tmp = TempDir::new("survey-shards");
    let (whole, a, b, merged) =
        (tmp.path("whole"), tmp.path("a"), tmp.path("b"), tmp.path("merged"));
    assert!(run_tiny(&whole, &["--jobs", "1"]).status.success());
    let o = run_tiny(&a, &["--shard", "1/2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(run_tiny(&b, &["--shard", "2/2"]).status.success());
    let (na, nb) = (rows(&a).len(), rows(&b).len());
    assert_eq!((na, nb), (3, 2), "cases 0, 2, 4 and 1, 3");
    let o = survey(&[
        "merge",
        "--out",
        merged.to_str().unwrap(),
        a.to_str().unwrap(),
        b.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(rows(&merged), rows(&whole));
    assert!(merged.join("report.md").exists());

    // Cut the whole survey's file to two rows, as a Ctrl-C would have left it: --resume runs
    // the other three and gives the same rows.
    let file = whole.join("results.jsonl");
    let text_all = std::fs::read_to_string(&file).unwrap();
    let kept: Vec<&str> = text_all.lines().take(2).collect();
    std::fs::write(&file, kept.join("\n") + "\n").unwrap();
    let before = rows(&merged);
    let o = run_tiny(&whole, &["--resume"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(lines(&whole), 5, "the two kept rows and the three others, none twice");
    assert_eq!(rows(&whole), before);
}

#[test]
fn a_bad_grid_is_refused_naming_the_key() {
    let tmp = TempDir::new("survey-bad");
    let good = std::fs::read_to_string(tiny()).unwrap();
    for (bad, key) in [
        (good.replace("seeds = 1", "seedz = 1"), "seedz"),
        (good.replace("rise = [0.12, 0.15]", "rise = [0.12, 0.9]"), "stairs.rise[1]"),
        (
            good.replace("count = { min = 1, max = 2 }", "count = { min = 2, max = 1 }"),
            "bricks.count.max",
        ),
    ] {
        let grid = tmp.path("grid.toml");
        std::fs::write(&grid, bad).unwrap();
        let o =
            survey(&["--grid", grid.to_str().unwrap(), "--out", tmp.path("out").to_str().unwrap()]);
        assert!(!o.status.success(), "accepted a grid with a bad {key}");
        assert!(text(&o).contains(key), "{key} not named: {}", text(&o));
        assert!(!tmp.path("out").join("results.jsonl").exists(), "ran a bad grid");
    }
}
