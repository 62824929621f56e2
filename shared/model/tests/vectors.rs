//! The reference values of `model-vectors.json` (copied from the project notes into this
//! crate's test data): M, C, G, J, toe and energy at five states, to 1e-9 relative.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_model::dynamics::{coriolis_matrix, energy, gravity, mass_matrix};
use proprio_model::{LegKinematics, LegParams, LegState, Mat2, Vec2};
use serde::Deserialize;

#[derive(Deserialize)]
struct File {
    vectors: Vec<Vector>,
}

#[derive(Deserialize)]
struct Vector {
    theta: [f64; 2],
    dtheta: [f64; 2],
    pitch: f64,
    #[serde(rename = "M")]
    m: [[f64; 2]; 2],
    #[serde(rename = "C")]
    c: [[f64; 2]; 2],
    #[serde(rename = "G")]
    g: [f64; 2],
    #[serde(rename = "J")]
    j: [[f64; 2]; 2],
    toe: [f64; 2],
    energy: f64,
}

const REL: f64 = 1e-9;

/// Relative agreement element by element; an exact zero in the reference is compared against the
/// largest element of the same quantity (C vanishes at rest).
fn assert_close(what: &str, i: usize, got: &[f64], want: &[f64]) {
    let scale = want.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        let denom = if *w == 0.0 { scale.max(f64::MIN_POSITIVE) } else { w.abs() };
        let rel = (g - w).abs() / denom;
        assert!(
            rel <= REL || (scale == 0.0 && *g == 0.0),
            "vector {i}: {what}[{k}] = {g:e}, reference {w:e} (relative error {rel:e})"
        );
    }
}

fn rows(m: &Mat2) -> [f64; 4] {
    [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]
}

#[test]
fn reproduces_every_reference_vector() {
    let file: File = serde_json::from_str(include_str!("data/model-vectors.json")).unwrap();
    assert_eq!(file.vectors.len(), 5);
    let p = LegParams::TABLE_I;
    for (i, v) in file.vectors.iter().enumerate() {
        let theta = Vec2::from(v.theta);
        let dtheta = Vec2::from(v.dtheta);
        let k = LegKinematics::new(&p, theta);
        let flat = |m: &[[f64; 2]; 2]| [m[0][0], m[0][1], m[1][0], m[1][1]];
        assert_close("M", i, &rows(&mass_matrix(&p, &k)), &flat(&v.m));
        assert_close("C", i, &rows(&coriolis_matrix(&p, &k, dtheta)), &flat(&v.c));
        let g = gravity(&p, &k, v.pitch);
        assert_close("G", i, g.as_slice(), &v.g);
        assert_close("J", i, &rows(&k.jacobian()), &flat(&v.j));
        assert_close("toe", i, k.toe.as_slice(), &v.toe);
        let e = energy(&p, &LegState::new(theta, dtheta), v.pitch).total();
        assert_close("energy", i, &[e], &[v.energy]);
    }
}
