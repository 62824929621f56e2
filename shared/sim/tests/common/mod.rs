//! Helpers shared by the world's tests: the shipped configs and a standing PD controller.

#![allow(dead_code)]

use proprio_config::RobotConfig;
use proprio_model::motor::{pd, PdGains};
use proprio_model::{inverse_kinematics, LegParams, Vec2};
use proprio_sim::{Scenario, TickOutput, World};
use std::path::PathBuf;

pub fn config_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config")
}

pub fn robot() -> RobotConfig {
    proprio_config::load(config_dir().join("robot.toml")).expect("shipped robot.toml loads")
}

pub fn scenario(name: &str) -> Scenario {
    Scenario::load(config_dir().join("scenarios").join(name)).expect("shipped scenario loads")
}

/// Gains in the paper's range (Kp 0.9–1.5 PWM/rad, Kd 0.01–0.02 PWM/(rad/s)).
pub const GAINS: PdGains = PdGains { kp: 1.2, kd: 0.015 };

/// A PD hold of one toe target per leg (leg frame), through inverse kinematics.
#[derive(Debug, Clone, Copy)]
pub struct Hold {
    pub gains: PdGains,
    pub theta_d: [Vec2; 4],
}

impl Hold {
    pub fn new(params: &LegParams, gains: PdGains, toes: [Vec2; 4]) -> Self {
        Self {
            gains,
            theta_d: toes.map(|t| inverse_kinematics(params, t).expect("target in reach")),
        }
    }

    /// Every toe at `toe`.
    pub fn all(params: &LegParams, toe: Vec2) -> Self {
        Self::new(params, GAINS, [toe; 4])
    }

    pub fn set(&mut self, params: &LegParams, leg: usize, toe: Vec2) {
        self.theta_d[leg] = inverse_kinematics(params, toe).expect("target in reach");
    }

    pub fn pwm(&self, out: &TickOutput) -> [f64; 8] {
        let mut pwm = [0.0; 8];
        for leg in 0..4 {
            let s = out.legs[leg];
            let u = pd(self.gains, self.theta_d[leg], s.theta, s.dtheta);
            pwm[2 * leg] = u[0];
            pwm[2 * leg + 1] = u[1];
        }
        pwm
    }
}

/// Runs `ticks` ticks under `hold`, calling `each` with every output.
pub fn run(world: &mut World, hold: &Hold, ticks: usize, mut each: impl FnMut(&TickOutput)) {
    for _ in 0..ticks {
        let pwm = hold.pwm(world.output());
        each(world.tick(&pwm));
    }
}

pub fn assert_finite(out: &TickOutput) {
    let b = out.body;
    let ok = out.theta().iter().chain(out.dtheta().iter()).all(|v| v.is_finite())
        && [b.x, b.z, b.pitch, b.vx, b.vz, b.pitch_rate].iter().all(|v| v.is_finite())
        && [out.imu.pitch, out.imu.pitch_rate, out.imu.accel_x, out.imu.accel_z]
            .iter()
            .all(|v| v.is_finite())
        && out.toes.iter().all(|t| t.force.iter().all(|v| v.is_finite()));
    assert!(ok, "non-finite output at t = {}: {out:?}", out.time_s);
}
