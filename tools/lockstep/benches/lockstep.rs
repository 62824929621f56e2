//! Simulated seconds per wall second of the whole lockstep harness — world, simulated board
//! (sensors, frame encoding), gateway core (decoding, mapping, command frames) and a controller
//! — for 1 s of simulated time per iteration: 1/T simulated seconds per wall second.
//!
//! - `standing`: a standing PD, the harness alone;
//! - `climb`: the runtime `proprio sim --in-process` and the survey run (behavior + observer,
//!   the climb task) on `stairs.toml`, its second second: trotting toward riser 1, after the
//!   stand-up (set up outside the timing). What a survey case costs per simulated second,
//!   without the recording.
//!
//! `cargo bench -p proprio-lockstep --bench lockstep`

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use proprio_behavior::Task;
use proprio_gait::GaitConfig;
use proprio_gateway::config::GatewayConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, Runtime, StandingPd};
use proprio_model::motor::PdGains;
use proprio_model::Vec2;
use proprio_observer::ObserverConfig;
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

/// Ticks run before the timed second: the stand-up ends at 0.5 s, the trot follows.
const CLIMB_WARM_UP_TICKS: u32 = 1000;

fn climb(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config");
    let robot: proprio_config::RobotConfig = proprio_config::load(dir.join("robot.toml")).unwrap();
    let gait: GaitConfig = proprio_config::load(dir.join("gait.toml")).unwrap();
    let observer: ObserverConfig = proprio_config::load(dir.join("observer.toml")).unwrap();
    let gateway: GatewayConfig = proprio_config::load(dir.join("gateway.toml")).unwrap();
    let scenario = Scenario::load(dir.join("scenarios/stairs.toml")).unwrap();
    let limits = Limits::from_config(&gateway, &robot);
    let make = || {
        let runtime = Runtime::new(&robot, &observer, &gait, Task::Climb).unwrap();
        let mut h = Harness::new(&robot, &scenario, None, limits, runtime).unwrap();
        for _ in 0..CLIMB_WARM_UP_TICKS {
            h.step();
        }
        h
    };
    let mut g = c.benchmark_group("lockstep climb");
    // Each iteration is a simulated second, about a tenth of a wall second or more: ten
    // samples of one iteration each keep the run to a minute on the 2-core VM.
    g.sample_size(10);
    g.bench_function("behavior + observer, 1 s simulated (1000 ticks)", |b| {
        b.iter_batched_ref(
            make,
            |h| {
                for _ in 0..1000 {
                    std::hint::black_box(h.step().state);
                }
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

criterion_group!(benches, standing, climb);
criterion_main!(benches);
