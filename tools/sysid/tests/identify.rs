//! Issue 7's test: with the simulated robot's truth scaled (I1 × 1.15, I2 × 1.2, Kt × 0.95,
//! R × 1.05, Jr × 0.8, delay 4 ms) and quantised, noisy encoders, sysid on the free-swing ramp
//! recovers each parameter within 3 % and the delay within 0.5 ms, from every start.
//!
//! The data are made in-process: the lockstep harness (board + gateway core) runs
//! `config/scenarios/free-swing-ramp.toml` with `RampPd` tracing the speed ramp; the states and
//! commands it publishes are exactly what a recording holds, and the fit rebuilds the board's
//! input from them with the runtime's 2-tick link lag.
//!
//! I1 and Jr enter the model only as their sum (see `proprio_sysid::params`): no data can
//! tell them apart, so the test checks the sum, and that the report says so.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::RobotConfig;
use proprio_gait::GaitConfig;
use proprio_sim::Scenario;
use proprio_sysid::{
    identify, run_in_harness, DataOptions, Dataset, FitRequest, Param, RampPd, SysidConfig,
};
use std::path::PathBuf;
use std::time::Instant;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

#[test]
fn sysid_recovers_the_truth_of_the_free_swing_ramp_from_every_start() {
    let robot: RobotConfig = proprio_config::load(config("robot.toml")).unwrap();
    let gait: GaitConfig = proprio_config::load(config("gait.toml")).unwrap();
    let scenario = Scenario::load(config("scenarios/free-swing-ramp.toml")).unwrap();
    let sysid: SysidConfig = proprio_config::load(config("sysid.toml")).unwrap();
    let truth = scenario.truth_params(&robot);
    let truth_delay_ms = scenario.truth_delay_s(&robot) * 1e3;

    let t0 = Instant::now();
    let controller = RampPd::for_scenario(&robot, &gait, &scenario).unwrap();
    let run = run_in_harness(&robot, &scenario, controller).unwrap();
    let data = Dataset::from_bus(
        &run.states,
        &run.commands,
        &DataOptions::runtime(&robot, sysid.fit.link_lag_ticks),
    );
    eprintln!("data: {} samples in {:.1} s", data.samples(), t0.elapsed().as_secs_f64());
    assert_eq!(data.segments.len(), 1, "a clean link gives one gap-free segment");
    assert_eq!(data.missing_states, 0);

    let t1 = Instant::now();
    let req = FitRequest {
        data: &data,
        nominal: robot.leg_params(),
        nominal_delay_ms: robot.actuation.delay_ms,
        params: Param::ALL.to_vec(),
        config: sysid.clone(),
    };
    let report = identify(&req, |_| {}).unwrap();
    eprintln!(
        "fit: {:.1} s, {} windows, nominal cost {:.3e}",
        t1.elapsed().as_secs_f64(),
        report.windows,
        report.nominal_cost
    );
    let lin = &report.linear;
    eprintln!(
        "linear: I1+Jr {:+.2} %, I2 {:+.2} %, Kt {:+.2} %, R {:+.2} %, delay {:.1} ms",
        pct(lin.i1_plus_jr, truth.i1 + truth.jr),
        pct(lin.i2, truth.i2),
        pct(lin.kt, truth.kt),
        pct(lin.r, truth.r),
        lin.delay_ms
    );
    assert!(report.i1_jr_merged, "I1 and Jr must be fitted as one sum");
    assert!(report.notes.iter().any(|n| n.contains("I1") && n.contains("Jr")));
    assert_eq!(report.starts.len(), sysid.fit.starts);
    assert!(report.starts.len() >= 3);

    let mut failures = Vec::new();
    for (i, s) in report.starts.iter().enumerate() {
        let v = &s.values;
        let errs = [
            ("I1+Jr", pct(v.i1 + v.jr, truth.i1 + truth.jr)),
            ("I2", pct(v.i2, truth.i2)),
            ("Kt", pct(v.kt, truth.kt)),
            ("R", pct(v.r, truth.r)),
        ];
        let delay_err = v.delay_ms - truth_delay_ms;
        eprintln!(
            "start {i} ({:?}, {} evaluations, converged {}): cost {:.4e}; {}; delay {:+.3} ms",
            s.origin,
            s.evaluations,
            s.converged,
            s.cost,
            errs.iter().map(|(k, e)| format!("{k} {e:+.2} %")).collect::<Vec<_>>().join(", "),
            delay_err
        );
        for (k, e) in errs {
            if e.abs() > 3.0 {
                failures.push(format!("start {i}: {k} off by {e:+.2} %"));
            }
        }
        if delay_err.abs() > 0.5 {
            failures.push(format!("start {i}: delay off by {delay_err:+.3} ms"));
        }
        // The estimate explains the data better than the nominal model.
        assert!(s.cost < report.nominal_cost, "start {i}");
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

fn pct(est: f64, truth: f64) -> f64 {
    100.0 * (est - truth) / truth
}
