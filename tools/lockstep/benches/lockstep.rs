//! Simulated seconds per wall second of the whole lockstep harness — world, simulated board
//! (sensors, frame encoding), gateway core (decoding, mapping, command frames) and a standing
//! PD — for 1 s of simulated time per iteration: 1/T simulated seconds per wall second.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, StandingPd};
use proprio_model::motor::PdGains;
use proprio_model::Vec2;
use proprio_sim::Scenario;
use std::path::PathBuf;

fn standing(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config");
    let robot: proprio_config::RobotConfig = proprio_config::load(dir.join("robot.toml")).unwrap();
    let scenario = Scenario::load(dir.join("scenarios/stairs.toml")).unwrap();
    let limits = Limits::for_robot(&robot, 5.0, 30.0);
    let make = || {
        let pd = StandingPd::new(
            &robot.leg_params(),
            Vec2::new(0.0, -0.2),
            PdGains { kp: 1.2, kd: 0.015 },
        )
        .unwrap();
        Harness::new(&robot, &scenario, None, limits, pd).unwrap()
    };
    c.bench_function("lockstep harness standing, 1 s simulated (1000 ticks)", |b| {
        b.iter_batched_ref(
            make,
            |h| {
                for _ in 0..1000 {
                    std::hint::black_box(h.step().state);
                }
            },
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, standing);
criterion_main!(benches);
