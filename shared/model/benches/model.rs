//! One model step per leg, full vs reduced, and one 1 kHz cycle of four legs.
//!
//! `cargo bench -p proprio-model --bench model`

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use proprio_model::{step, Drive, Integrator, LegParams, LegState, ModelKind, Vec2};
use std::hint::black_box;

const DT: f64 = 1e-3;

fn leg_states() -> [LegState; 4] {
    [
        LegState::new(Vec2::new(1.2, -1.0), Vec2::new(0.5, -2.0)),
        LegState::new(Vec2::new(2.0, -0.6), Vec2::new(3.0, 1.0)),
        LegState::new(Vec2::new(0.9, -2.1), Vec2::new(-3.0, 1.5)),
        LegState::new(Vec2::new(1.5, -1.5), Vec2::new(1.0, 1.0)),
    ]
}

fn one_leg(c: &mut Criterion) {
    let p = LegParams::TABLE_I;
    let s = leg_states()[0];
    let drive = Drive::pwm(Vec2::new(0.3, -0.2), 16.0);
    let mut g = c.benchmark_group("one leg step");
    for (name, model, integrator) in [
        ("full, semi-implicit Euler", ModelKind::Full, Integrator::SemiImplicitEuler),
        ("reduced, semi-implicit Euler", ModelKind::Reduced, Integrator::SemiImplicitEuler),
        ("full, RK4", ModelKind::Full, Integrator::Rk4),
        ("reduced, RK4", ModelKind::Reduced, Integrator::Rk4),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| step(&p, model, integrator, black_box(&s), black_box(&drive), DT))
        });
    }
    g.finish();
}

fn four_legs(c: &mut Criterion) {
    let p = LegParams::TABLE_I;
    let states = leg_states();
    let drive = Drive::pwm(Vec2::new(0.3, -0.2), 16.0);
    let mut g = c.benchmark_group("four-leg cycle");
    for (name, model, integrator) in [
        ("full, semi-implicit Euler", ModelKind::Full, Integrator::SemiImplicitEuler),
        ("full, RK4", ModelKind::Full, Integrator::Rk4),
        ("reduced, RK4", ModelKind::Reduced, Integrator::Rk4),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(&states).map(|s| step(&p, model, integrator, &s, black_box(&drive), DT))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, one_leg, four_legs);
criterion_main!(benches);
