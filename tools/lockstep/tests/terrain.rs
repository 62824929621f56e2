//! The staircase as the legs feel it (`proprio_terrain`, through the behavior), against the
//! simulated staircase on three stair sizes: the first two steps' rise within 2.5 cm and run
//! within 5 cm (measured on the default gait: rise within 0.6 cm, run within 3.6 cm;
//! docs/climb.md §The staircase as felt).

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::config;
use proprio_lockstep::{Harness, Runtime};
use proprio_sim::Scenario;

/// Climbs `stairs.toml` with its staircase resized to `rise` × `run`, until done, a fall or
/// 60 s.
fn climb(rise: f64, run: f64) -> Harness<Runtime> {
    let mut scenario = Scenario::load(config("scenarios/stairs.toml")).unwrap();
    let stairs = scenario.world.stairs.as_mut().expect("stairs.toml has stairs");
    (stairs.rise, stairs.run) = (rise, run);
    common::climb(&scenario)
}

#[test]
fn rise_and_run_of_the_first_two_steps_are_felt_within_centimetres() {
    for (rise, run) in [(0.10, 0.22), (0.13, 0.25), (0.15, 0.26)] {
        let h = climb(rise, run);
        assert!(h.world().fell().is_none(), "{rise} × {run}: fell {:?}", h.world().fell());
        let terrain = h.controller().behavior().terrain();
        // Both pairs climbed every step and said so.
        assert_eq!(terrain.standing_on(), [10, 10], "{rise} × {run}");
        for k in 1..=2 {
            let e = terrain.estimate(k).unwrap();
            let (r, n) = (e.rise.unwrap(), e.run.unwrap());
            assert!((r - rise).abs() <= 0.025, "{rise} × {run}, step {k}: rise {r}");
            // The run from leg odometry, which drifts under the bounds: measured 0.0–3.6 cm
            // long on these (docs/climb.md §The staircase as felt).
            assert!((n - run).abs() <= 0.05, "{rise} × {run}, step {k}: run {n}");
            // Each riser was felt by both pairs, each tread stood on by both.
            let raw = terrain.raw_step(k).unwrap();
            assert!(raw.riser_x.n >= 1 && raw.rear_riser_x.n >= 1, "{rise} × {run}: {raw:?}");
            assert!(raw.tread_z.n >= 2, "{rise} × {run}: {raw:?}");
        }
        // The last `terrain` message says what the estimator holds.
        let m = h.controller().terrain();
        assert_eq!(m.measurements, terrain.measurements(), "{rise} × {run}");
        assert_eq!((m.steps, m.standing_on), (10, [10, 10]), "{rise} × {run}");
        for k in 1..=10 {
            let e = terrain.estimate(k).unwrap();
            assert_eq!(m.step(k), Some((e.riser_x, e.tread_z)), "{rise} × {run}, step {k}");
        }
    }
}
