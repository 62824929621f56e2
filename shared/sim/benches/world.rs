//! Simulated seconds per wall second of the full world: the robot standing on four legs under
//! a PD hold (the test's controller), 1 s of simulated time (1000 ticks, 10 substeps each)
//! per iteration. Criterion's time per iteration T gives 1/T simulated seconds per wall
//! second.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use proprio_model::motor::{pd, PdGains};
use proprio_model::{inverse_kinematics, Vec2};
use proprio_sim::{Scenario, World};
use std::hint::black_box;
use std::path::PathBuf;

fn standing(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config");
    let robot = proprio_config::load(dir.join("robot.toml")).expect("robot.toml");
    let scenario = Scenario::load(dir.join("scenarios/stairs.toml")).expect("stairs.toml");
    let world = World::new(&scenario, &robot).expect("world");
    let gains = PdGains { kp: 1.2, kd: 0.015 };
    let theta_d = inverse_kinematics(world.params(), Vec2::new(0.0, -0.2)).expect("reach");
    c.bench_function("world standing, 1 s simulated (1000 ticks)", |b| {
        b.iter_batched_ref(
            || world.clone(),
            |w| {
                for _ in 0..1000 {
                    let out = w.output();
                    let mut pwm = [0.0; 8];
                    for leg in 0..4 {
                        let s = out.legs[leg];
                        let u = pd(gains, theta_d, s.theta, s.dtheta);
                        pwm[2 * leg] = u[0];
                        pwm[2 * leg + 1] = u[1];
                    }
                    black_box(w.tick(&pwm));
                }
            },
            criterion::BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, standing);
criterion_main!(benches);
