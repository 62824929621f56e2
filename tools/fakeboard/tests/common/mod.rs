//! Shared helpers of the board tests: the robot config, a minimal host (decoder + command
//! builder) and PD on decoded state frames.

#![allow(dead_code)]

use proprio_bus::{leg_pair, set_leg_pair};
use proprio_config::RobotConfig;
use proprio_fakeboard::{Board, Inbound, Tick};
use proprio_model::motor::{pd, PdGains};
use proprio_model::Vec2;
use proprio_wire::{Command, CommandFlags, Decoder, Frame, Hello, State};

pub fn robot() -> RobotConfig {
    proprio_config::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/robot.toml"))
        .expect("config/robot.toml loads")
}

pub fn command(model_pwm: &[f64; 8], flags: CommandFlags, seq: u32, board: &Board) -> Inbound {
    let raw = board.hardware_map().pwm_to_raw(model_pwm);
    Inbound::Frame { frame: Frame::Command(Command::from_duty(&raw, flags)), seq }
}

pub fn arm_and_clear() -> CommandFlags {
    CommandFlags::ARM | CommandFlags::CLEAR_TIMEOUT
}

/// What a host decoded from the board's bytes.
#[derive(Default)]
pub struct Host {
    pub decoder: Decoder,
    pub states: Vec<(u32, State)>,
    pub hellos: Vec<(u32, Hello)>,
}

impl Host {
    pub fn feed(&mut self, tick: &Tick<'_>) {
        let (states, hellos) = (&mut self.states, &mut self.hellos);
        self.decoder.feed(tick.bytes, |frame, seq| match frame {
            Frame::State(s) => states.push((seq, s)),
            Frame::Hello(h) => hellos.push((seq, h)),
            Frame::Command(_) => panic!("the board sent a command"),
        });
    }

    pub fn last_state(&self) -> &State {
        &self.states.last().expect("a state frame").1
    }
}

/// Model angles and rates of a decoded state frame.
pub fn model_of(board: &Board, s: &State) -> ([f64; 8], [f64; 8]) {
    board.hardware_map().to_model(&s.position_rad(), &s.velocity_rad_s())
}

/// PD on every leg toward `target` (model angles per leg).
pub fn pd_all(gains: PdGains, target: &[Vec2; 4], pos: &[f64; 8], vel: &[f64; 8]) -> [f64; 8] {
    let mut pwm = [0.0; 8];
    for (leg, &target) in target.iter().enumerate() {
        let theta = Vec2::from(leg_pair(pos, leg));
        let dtheta = Vec2::from(leg_pair(vel, leg));
        let u = pd(gains, target, theta, dtheta);
        set_leg_pair(&mut pwm, leg, u.into());
    }
    pwm
}
