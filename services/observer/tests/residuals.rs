//! Offline and online residuals of a free-air trot against a model-simulated truth: small when
//! the truth has the observer's parameters, larger when it does not.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_gait::Trot;
use proprio_model::LegParams;
use proprio_observer::Observer;

/// Peak and summed residuals over the measured part of a run.
#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    offline_pos_max: f64,
    offline_vel_max: f64,
    online_pos_max: f64,
    online_vel_max: f64,
    offline_pos_sum: f64,
    online_pos_sum: f64,
}

/// Trots in free air for `warmup + measure` periods, then takes statistics over the last
/// `measure` periods, all legs.
fn free_trot(truth_params: LegParams, warmup: u64, measure: u64) -> Stats {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(truth_params, driver.initial(0.0));
    let n = trot.steps_per_period(DT).unwrap() as u64;
    let mut st = Stats::default();
    run_trot(
        &mut observer,
        &mut truth,
        &driver,
        (warmup + measure) * n,
        &no_force,
        |k, r, _, _| {
            if k < warmup * n {
                return;
            }
            assert_eq!((r.offline_valid, r.online_valid), (1, 1));
            for l in 0..4 {
                st.offline_pos_max = st.offline_pos_max.max(r.offline_r_pos[l]);
                st.offline_vel_max = st.offline_vel_max.max(r.offline_r_vel[l]);
                st.online_pos_max = st.online_pos_max.max(r.online_r_pos[l]);
                st.online_vel_max = st.online_vel_max.max(r.online_r_vel[l]);
                st.offline_pos_sum += r.offline_r_pos[l];
                st.online_pos_sum += r.online_r_pos[l];
            }
        },
    );
    st
}

#[test]
fn matched_truth_gives_small_residuals_scaled_truth_larger_ones() {
    let matched = free_trot(nominal(), 4, 2);
    eprintln!("matched truth: {matched:#?}");
    let mut scaled = nominal();
    scaled.i2 *= 1.3;
    scaled.kt *= 0.9;
    let off = free_trot(scaled, 4, 2);
    eprintln!("truth I2 × 1.3, Kt × 0.9: {off:#?}");

    // Measured: 2.1e-5 rad, 0.003 rad/s offline; 1.3e-5 rad, 0.003 rad/s online.
    assert!(matched.offline_pos_max < 2e-4, "{matched:?}");
    assert!(matched.offline_vel_max < 0.02, "{matched:?}");
    assert!(matched.online_pos_max < 1e-4, "{matched:?}");
    assert!(matched.online_vel_max < 0.02, "{matched:?}");

    assert!(off.offline_pos_sum > 10.0 * matched.offline_pos_sum, "{off:?} vs {matched:?}");
    assert!(off.online_pos_sum > 10.0 * matched.online_pos_sum, "{off:?} vs {matched:?}");
    // Measured: 0.011 rad offline, 0.0015 rad online.
    assert!(off.offline_pos_max > 0.005, "{off:?}");
}
