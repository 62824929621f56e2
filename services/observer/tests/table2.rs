//! Paper Table II: position residuals of the online observer summed over one free-swing cycle
//! at 1.25 strides/s, full against reduced model, updating at 1000 Hz (1 ms steps) and at
//! 200 Hz (5 ms steps). The truth's parameters differ slightly from the observer's, as a real
//! leg's would.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_gait::Trot;
use proprio_model::LegParams;
use proprio_observer::config::ModelChoice;
use proprio_observer::Observer;

fn truth_params() -> LegParams {
    let mut p = nominal();
    p.i1 *= 1.05;
    p.i2 *= 1.05;
    p.kt *= 0.98;
    p.r *= 1.02;
    p.b_j *= 1.2;
    p
}

/// Sum over one cycle (after three to settle) of the front-left leg's online r_θ, per sample
/// (held between updates, as the paper's per-ms error), rad.
fn summed_residual(model: ModelChoice, horizon_ms: f64, every_ms: f64) -> f64 {
    let mut config = observer_config();
    config.online.model = model;
    config.online.horizon_ms = horizon_ms;
    config.online.update_every_ms = every_ms;
    let mut observer = Observer::new(&robot(), &config, &gait_config()).unwrap();
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    assert_eq!(trot.strides_per_s(), 1.25);
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(truth_params(), driver.initial(0.0));
    let n = trot.steps_per_period(DT).unwrap() as u64;
    let mut sum = 0.0;
    run_trot(&mut observer, &mut truth, &driver, 4 * n, &no_force, |k, r, _, _| {
        if k >= 3 * n {
            sum += r.online_r_pos[0];
        }
    });
    sum
}

#[test]
fn full_model_beats_reduced_at_both_update_rates() {
    let mut rows = Vec::new();
    for (rate, horizon, every) in
        [("1000 Hz", 1.0, 1.0), ("200 Hz", 5.0, 5.0), ("5 ms horizon at 1000 Hz", 5.0, 1.0)]
    {
        let full = summed_residual(ModelChoice::Full, horizon, every);
        let reduced = summed_residual(ModelChoice::Reduced, horizon, every);
        eprintln!(
            "{rate}: full {full:.4} rad, reduced {reduced:.4} rad (ratio {:.1})",
            reduced / full
        );
        rows.push((rate, full, reduced));
    }
    for (rate, full, reduced) in rows {
        assert!(full < reduced, "{rate}: full {full} ≥ reduced {reduced}");
    }
}
