//! Obstacle and touchdown detection during a bound's swing of the rear pair (paper III.B,
//! Fig. 5): an impulse on one swinging leg is an obstacle on that leg, the same impulse on both
//! is not (cross-leg rejection), plain swinging is nothing, and reaching the floor at the end
//! of the swing is a touchdown.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_bus::{Detection, DetectionKind};
use proprio_model::{LegKinematics, LegParams, LegState, Vec2};
use proprio_observer::Observer;

/// Impulse: 80 N backwards for 5 ms, mid-way through the forward swing.
const HIT_AT: f64 = 0.22;
const HIT_FOR: f64 = 0.005;
const HIT: Vec2 = Vec2::new(-80.0, 0.0);

struct Outcome {
    events: Events,
    /// Peak online residuals (r_θ, r_θ̇) of each leg.
    peak: [(f64, f64); 4],
}

fn swing(truth_params: LegParams, force: Force<'_>) -> Outcome {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    let swing = BoundSwing::new();
    let mut truth = Truth::new(truth_params, swing.initial());
    let mut events = Events::default();
    let mut peak = [(0.0f64, 0.0f64); 4];
    run_swing(&mut observer, &mut truth, &swing, 500, force, |_, r, _, _| {
        events.collect(r);
        for (l, p) in peak.iter_mut().enumerate() {
            *p = (p.0.max(r.online_r_pos[l]), p.1.max(r.online_r_vel[l]));
        }
    });
    Outcome { events, peak }
}

fn impulse_on(legs: &'static [usize]) -> impl Fn(usize, f64, &LegState, &LegKinematics) -> Vec2 {
    move |leg, t, _, _| {
        if legs.contains(&leg) && (HIT_AT..HIT_AT + HIT_FOR).contains(&t) {
            HIT
        } else {
            Vec2::zeros()
        }
    }
}

fn show(name: &str, o: &Outcome) {
    eprintln!("{name}: peaks (r_θ rad, r_θ̇ rad/s) per leg {:?}", o.peak);
    for d in &o.events.list {
        eprintln!("  {d:?}");
    }
}

fn kinds(list: &[Detection]) -> Vec<(u8, u8)> {
    list.iter().map(|d| (d.leg, d.kind)).collect()
}

#[test]
fn plain_swing_is_nothing() {
    for (name, params) in [
        ("matched", nominal()),
        ("I2 × 1.05", {
            let mut p = nominal();
            p.i2 *= 1.05;
            p
        }),
    ] {
        let o = swing(params, &no_force);
        show(name, &o);
        assert!(o.events.list.is_empty(), "{name}: {:?}", o.events.list);
    }
}

#[test]
fn impulse_on_one_swinging_leg_is_an_obstacle_on_that_leg() {
    let o = swing(nominal(), &impulse_on(&[3]));
    show("impulse on RR", &o);
    assert_eq!(kinds(&o.events.list), vec![(3, DetectionKind::Obstacle.code())]);
    let d = o.events.list[0];
    assert!(d.t_s >= HIT_AT && d.t_s <= HIT_AT + 0.006, "detected at {} s", d.t_s);
    assert!(d.r_vel > 5.0);
}

#[test]
fn same_impulse_on_both_swinging_legs_is_rejected() {
    let o = swing(nominal(), &impulse_on(&[2, 3]));
    show("impulse on RL and RR", &o);
    // Both legs saw it...
    assert!(o.peak[2].1 > 5.0 && o.peak[3].1 > 5.0, "{:?}", o.peak);
    // ...so neither is an obstacle.
    assert!(o.events.of_kind(DetectionKind::Obstacle).is_empty(), "{:?}", o.events.list);
}

#[test]
fn reaching_the_floor_is_a_touchdown_not_an_obstacle() {
    // The floor 2.5 cm above the swing's last target: the toes meet it reaching down.
    let floor = |_: usize, _: f64, s: &_, k: &_| half_plane(k, s, Vec2::new(0.0, 1.0), -0.175);
    let o = swing(nominal(), &floor);
    show("floor", &o);
    let swing = BoundSwing::new();
    let td = o.events.of_kind(DetectionKind::Touchdown);
    assert_eq!(kinds(&td), vec![(2, 3), (3, 3)], "{:?}", o.events.list);
    for d in &td {
        assert!(d.t_s >= swing.touchdown - 0.020 && d.t_s <= swing.touchdown + 0.150, "{d:?}");
    }
    assert!(o.events.of_kind(DetectionKind::Obstacle).is_empty(), "{:?}", o.events.list);
}

#[test]
fn a_brick_blocking_one_toe_gives_one_obstacle_event() {
    // A brick under the rear-right hip only, its top 10 cm below it: the swinging toe runs
    // into its face and stays pressed against it.
    let brick = |leg: usize, _: f64, s: &LegState, k: &LegKinematics| {
        if leg == 3 && k.toe.y < -0.10 {
            // A brick is rigid: ten times the floor's stiffness.
            contact(k, s, Vec2::new(-1.0, 0.0), 0.0, 2.0e5, 400.0)
        } else {
            Vec2::zeros()
        }
    };
    let o = swing(nominal(), &brick);
    show("brick", &o);
    let obstacles = o.events.of_kind(DetectionKind::Obstacle);
    assert_eq!(kinds(&obstacles), vec![(3, DetectionKind::Obstacle.code())], "{:?}", o.events.list);
    assert!(obstacles[0].t_s < BoundSwing::new().touchdown - 0.020);
}
