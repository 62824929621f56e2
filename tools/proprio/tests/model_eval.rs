//! `proprio model eval` end to end: the built binary against the model library and the
//! reference vectors, at the vectors and at random states of the workspace.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_model::dynamics::{coriolis_matrix, energy, gravity, mass_matrix};
use proprio_model::{LegKinematics, LegParams, LegState, Mat2, Vec2};
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn robot_toml() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/robot.toml")
}

fn eval(theta: [f64; 2], dtheta: [f64; 2], pitch: f64) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .args(["model", "eval", "--json"])
        .arg(format!("--theta={},{}", theta[0], theta[1]))
        .arg(format!("--dtheta={},{}", dtheta[0], dtheta[1]))
        .arg(format!("--pitch={pitch}"))
        .arg("--config")
        .arg(robot_toml())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn mat(v: &Value) -> Mat2 {
    let e = |r: usize, c: usize| v[r][c].as_f64().unwrap();
    Mat2::new(e(0, 0), e(0, 1), e(1, 0), e(1, 1))
}

fn vec2(v: &Value) -> Vec2 {
    Vec2::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
}

#[test]
fn json_matches_the_reference_vectors() {
    let file: Value =
        serde_json::from_str(include_str!("../../../shared/model/tests/data/model-vectors.json"))
            .unwrap();
    for v in file["vectors"].as_array().unwrap() {
        let th = vec2(&v["theta"]);
        let dth = vec2(&v["dtheta"]);
        let out = eval([th[0], th[1]], [dth[0], dth[1]], v["pitch"].as_f64().unwrap());
        for key in ["M", "C", "J"] {
            let (got, want) = (mat(&out[key]), mat(&v[key]));
            assert!((got - want).norm() <= 1e-9 * want.norm().max(1e-12), "{key}: {got} vs {want}");
        }
        for key in ["G", "toe"] {
            let (got, want) = (vec2(&out[key]), vec2(&v[key]));
            assert!((got - want).norm() <= 1e-9 * want.norm(), "{key}: {got} vs {want}");
        }
        let (e, want) = (out["energy"].as_f64().unwrap(), v["energy"].as_f64().unwrap());
        assert!((e - want).abs() <= 1e-9 * want.abs());
    }
}

#[test]
fn json_matches_the_model_anywhere_in_the_workspace() {
    let p = LegParams::TABLE_I;
    // A deterministic spread of states: φ over a full turn, ψ over (0, π), rates and pitch.
    for n in 0..12 {
        let x = n as f64;
        let phi = -3.0 + 0.5 * x;
        let psi = 0.1 + 0.25 * x;
        let th = Vec2::new(phi + psi, phi - psi);
        let dth = Vec2::new(3.0 * (x * 0.7).sin(), -4.0 * (x * 1.3).cos());
        let pitch = 0.6 * (x * 0.9).sin();
        let out = eval([th[0], th[1]], [dth[0], dth[1]], pitch);
        let k = LegKinematics::new(&p, th);
        assert_eq!(mat(&out["M"]), mass_matrix(&p, &k));
        assert_eq!(mat(&out["C"]), coriolis_matrix(&p, &k, dth));
        assert_eq!(mat(&out["J"]), k.jacobian());
        assert_eq!(vec2(&out["G"]), gravity(&p, &k, pitch));
        assert_eq!(vec2(&out["toe"]), k.toe);
        assert_eq!(
            out["energy"].as_f64().unwrap(),
            energy(&p, &LegState::new(th, dth), pitch).total()
        );
    }
}

#[test]
fn readable_output_without_json() {
    let out = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .args(["model", "eval", "--theta", "1.2,-1.0", "--dtheta", "0.5,-2.0", "--config"])
        .arg(robot_toml())
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["M ", "C ", "J ", "G ", "toe", "energy", "1.988227e-3", "-0.227478778"] {
        assert!(text.contains(needle), "missing `{needle}` in:\n{text}");
    }
}

#[test]
fn bad_config_fails_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("proprio-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("robot.toml");
    let text =
        std::fs::read_to_string(robot_toml()).unwrap().replacen("m2 = 0.081", "m2 = -0.081", 1);
    std::fs::write(&bad, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_proprio"))
        .args(["model", "eval", "--theta", "1,-1", "--config"])
        .arg(&bad)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("limb.m2 = -0.081") && err.contains("> 0") && err.contains("robot.toml"),
        "{err}"
    );
}

#[test]
fn bad_arguments_are_refused() {
    for args in [&["--theta", "1.0"][..], &["--theta", "1,x"], &["--theta", "1,nan"], &[]] {
        let out = Command::new(env!("CARGO_BIN_EXE_proprio"))
            .args(["model", "eval"])
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} accepted");
    }
}

#[test]
fn every_subcommand_has_help() {
    for args in [&["--help"][..], &["model", "--help"], &["model", "eval", "--help"]] {
        let out = Command::new(env!("CARGO_BIN_EXE_proprio")).args(args).output().unwrap();
        assert!(out.status.success(), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"), "{args:?}");
    }
}
