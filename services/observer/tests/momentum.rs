//! The momentum observer recovers a constant external toe force applied to the simulated truth.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_bus::leg_pair;
use proprio_gait::Trot;
use proprio_model::Vec2;
use proprio_observer::Observer;

const START: f64 = 2.45;
const LENGTH: f64 = 0.1;

/// Worst relative error of the leg-0 estimate over the settled part of the force window, the
/// largest estimate on any leg with no force, and on leg 0 before the window.
fn recover(force: Vec2) -> (f64, f64) {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(nominal(), driver.initial(0.0));
    let push = move |leg: usize, t: f64, _: &_, _: &_| {
        if leg == 0 && (START..START + LENGTH).contains(&t) {
            force
        } else {
            Vec2::zeros()
        }
    };
    let (mut worst, mut idle) = (0.0f64, 0.0f64);
    let samples = ((START + LENGTH + 0.1) / DT) as u64;
    run_trot(&mut observer, &mut truth, &driver, samples, &push, |k, r, _, _| {
        let t = k as f64 * DT;
        let est = |l: usize| Vec2::from(leg_pair(&r.toe_force, l));
        if t < 1.0 {
            return;
        }
        // Settled: five time constants (1/K_O = 10 ms) into the window, to its end.
        if (START + 0.05..START + LENGTH).contains(&t) {
            worst = worst.max((est(0) - force).norm() / force.norm());
        }
        let quiet_legs = if (START..START + LENGTH + 0.05).contains(&t) { 1..4 } else { 0..4 };
        for l in quiet_legs {
            idle = idle.max(est(l).norm());
        }
    });
    (worst, idle)
}

#[test]
fn constant_toe_force_is_recovered_within_ten_percent() {
    for force in
        [Vec2::new(0.0, 10.0), Vec2::new(-15.0, 0.0), Vec2::new(6.0, -8.0), Vec2::new(12.0, 14.0)]
    {
        let (worst, idle) = recover(force);
        eprintln!("F = {force:?} N: worst relative error {worst:.4}, largest estimate without force {idle:.3} N");
        assert!(worst < 0.1, "F = {force:?}: error {worst}");
        assert!(idle < 1.0, "F = {force:?}: {idle} N with no force");
    }
}
