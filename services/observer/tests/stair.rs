//! Stair detection during the ground trot (paper III.A, IV.1): a toe blocked by a riser on the
//! descending side is flagged inside the window; the floor met at or after touchdown is not.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_bus::{Detection, DetectionKind};
use proprio_gait::Trot;
use proprio_model::{LegKinematics, LegState, Vec2};
use proprio_observer::Observer;

/// Obstacles appear after four warm-up cycles (3.2 s), at phase 0 of the front-left leg.
const APPEAR: f64 = 3.2;

struct Outcome {
    events: Vec<Detection>,
    /// Largest offline r_θ of leg 0 inside and outside the stair window after `APPEAR`.
    inside: f64,
    outside: f64,
}

fn trot(world: Force<'_>, cycles: u64) -> Outcome {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    let gaits = proprio_gait::Gaits::new(&gait_config(), &nominal()).unwrap();
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(nominal(), driver.initial(0.0));
    let mut events = Events::default();
    let (mut inside, mut outside) = (0.0f64, 0.0f64);
    let samples = ((APPEAR + cycles as f64 * trot.period_s()) / DT) as u64;
    run_trot(&mut observer, &mut truth, &driver, samples, world, |k, r, status, _| {
        events.collect(r);
        if (k as f64) * DT >= APPEAR {
            if gaits.stair.window.contains(status.phase[0]) {
                inside = inside.max(r.offline_r_pos[0]);
            } else {
                outside = outside.max(r.offline_r_pos[0]);
            }
        }
    });
    Outcome { events: events.of_kind(DetectionKind::Stair), inside, outside }
}

fn show(name: &str, o: &Outcome) {
    eprintln!(
        "{name}: leg 0 offline r_θ max {:.4} rad in the window, {:.4} outside",
        o.inside, o.outside
    );
    for d in &o.events {
        eprintln!("  {d:?}");
    }
}

/// A riser 4 mm ahead of the front-left hip axis, its top 12.5 cm below it.
fn riser(leg: usize, t: f64, s: &LegState, k: &LegKinematics) -> Vec2 {
    if t >= APPEAR && leg == 0 && k.toe.y < -0.125 {
        half_plane(k, s, Vec2::new(-1.0, 0.0), -0.004)
    } else {
        Vec2::zeros()
    }
}

#[test]
fn free_air_trot_is_no_stair() {
    let o = trot(&no_force, 3);
    show("free air", &o);
    assert!(o.events.is_empty(), "{:?}", o.events);
}

#[test]
fn toe_blocked_by_a_riser_inside_the_window_is_a_stair() {
    let o = trot(&riser, 1);
    show("riser", &o);
    // The front-left toe meets the riser on its way down: felt first by its force alone (the
    // residual still under the threshold), then by the paper's residual rule.
    assert_eq!(o.events.len(), 2, "{:?}", o.events);
    let [felt, d] = [o.events[0], o.events[1]];
    assert!(felt.r_pos <= 0.05 && d.r_pos > 0.05, "{:?}", o.events);
    assert!(felt.t_s < d.t_s);
    for e in [felt, d] {
        assert_eq!(e.leg, 0);
        let phase_ms = (e.t_s - APPEAR) * 1e3;
        assert!((400.0..495.0).contains(&phase_ms), "detected {phase_ms} ms into the cycle");
    }
}

#[test]
fn a_riser_that_stays_gives_one_event_per_cycle() {
    let o = trot(&riser, 3);
    show("riser, three cycles", &o);
    // Each of the two rules, the paper's residual and the force alone, at most once a cycle.
    for paper in [true, false] {
        let front: Vec<_> =
            o.events.iter().filter(|d| d.leg == 0 && (d.r_pos > 0.05) == paper).collect();
        assert!(!front.is_empty() && front.len() <= 3, "{:?}", o.events);
        for pair in front.windows(2) {
            assert!(pair[1].t_s - pair[0].t_s > 0.7, "{pair:?}");
        }
    }
}

#[test]
fn floor_met_at_touchdown_is_no_stair() {
    // A floor 9 mm above the lowest point of the toe's path in free air (the PD leaves it short
    // of the triangle's bottom edge): every toe lands on it a little before its scheduled
    // touchdown and stands on it through the stance, with large offline residuals there.
    let lowest = std::cell::Cell::new(0.0f64);
    let track = |leg: usize, t: f64, _: &LegState, k: &LegKinematics| {
        if leg == 0 && t >= APPEAR {
            lowest.set(lowest.get().min(k.toe.y));
        }
        Vec2::zeros()
    };
    trot(&track, 1);
    let height = lowest.get() + 0.009;
    let floor = |_: usize, t: f64, s: &LegState, k: &LegKinematics| {
        if t >= APPEAR {
            half_plane(k, s, Vec2::new(0.0, 1.0), height)
        } else {
            Vec2::zeros()
        }
    };
    let o = trot(&floor, 3);
    show("floor", &o);
    assert!(o.outside > 0.05, "the floor should disturb the stance: {}", o.outside);
    assert!(o.inside < 0.05, "{}", o.inside);
    assert!(o.events.is_empty(), "{:?}", o.events);
}
