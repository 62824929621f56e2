//! One 1 kHz observer cycle for four legs — offline residuals, online prediction over the 5 ms
//! horizon, momentum observer, detection — with the full (eq. 1) and the reduced (eq. 8) model
//! in the online observer.
//!
//! `CARGO_TARGET_DIR=/work/target-obs cargo bench -p proprio-observer --bench cycle`

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use proprio_bus::{motor_index, BehaviorStatus, GaitId, Mode, State};
use proprio_config::RobotConfig;
use proprio_gait::{GaitConfig, Leg, Trot};
use proprio_observer::config::ModelChoice;
use proprio_observer::{Observer, ObserverConfig};
use std::hint::black_box;
use std::path::Path;

fn configs() -> (RobotConfig, ObserverConfig, GaitConfig) {
    let p = Path::new("config");
    (
        proprio_config::parse(p, include_str!("../../../config/robot.toml")).unwrap(),
        proprio_config::parse(p, include_str!("../../../config/observer.toml")).unwrap(),
        proprio_config::parse(p, include_str!("../../../config/gait.toml")).unwrap(),
    )
}

/// A state on the trot's targets, moving, and the matching status.
fn inputs(robot: &RobotConfig, gait: &GaitConfig, t: f64) -> (State, [f64; 8], BehaviorStatus) {
    let params = robot.leg_params();
    let trot = Trot::ground(gait, &params).unwrap();
    let mut state = State { supply_v: robot.supply.nominal_voltage, ..State::default() };
    let mut status = BehaviorStatus {
        mode: Mode::Trot.code(),
        gait: GaitId::GroundTrot.code(),
        gait_time_s: t,
        kp: gait.pd.kp,
        kd: gait.pd.kd,
        supply_v: robot.supply.nominal_voltage,
        ..BehaviorStatus::default()
    };
    let mut pwm = [0.0; 8];
    for leg in Leg::ALL {
        let l = leg.index();
        let theta = trot.target_theta(&params, leg, t).unwrap();
        let ahead = trot.target_theta(&params, leg, t + 0.001).unwrap();
        status.phase[l] = trot.phase(leg, t);
        for j in 0..2 {
            state.theta[motor_index(l, j)] = theta[j];
            state.dtheta[motor_index(l, j)] = (ahead[j] - theta[j]) / 0.001;
            pwm[motor_index(l, j)] = 0.1 * (j as f64 - 0.5);
        }
    }
    (state, pwm, status)
}

fn cycle(c: &mut Criterion) {
    let (robot, config, gait) = configs();
    let (mut state, pwm, status) = inputs(&robot, &gait, 1.0);
    let mut g = c.benchmark_group("observer cycle, four legs");
    for (name, model) in [("full", ModelChoice::Full), ("reduced", ModelChoice::Reduced)] {
        let mut config = config.clone();
        config.online.model = model;
        let mut observer = Observer::new(&robot, &config, &gait).unwrap();
        // Fill the history so that every cycle predicts.
        for _ in 0..50 {
            state.seq += 1;
            observer.step(&state, &pwm, &status);
        }
        g.bench_function(name, |b| {
            b.iter(|| {
                state.seq += 1;
                black_box(observer.step(black_box(&state), black_box(&pwm), black_box(&status)));
            })
        });
    }
    g.finish();
}

criterion_group!(benches, cycle);
criterion_main!(benches);
