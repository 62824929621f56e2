//! The motor board's wiring: which channel drives which motor of which leg, in which direction,
//! with which zero (docs/model.md §Frames and angles: `θ = direction·(raw − offset)` per
//! motor). Nothing outside the gateway and the simulated board sees raw angles.

use serde::{Deserialize, Serialize};

/// Number of motors (and board channels).
pub const MOTORS: usize = 8;

/// Which motor of a leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Joint {
    Theta0,
    Theta1,
}

/// One board channel (`[[motor_map]]` in robot.toml).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorMap {
    /// Board channel, 0–7.
    pub channel: usize,
    /// Leg, 0 front-left, 1 front-right, 2 rear-left, 3 rear-right.
    pub leg: usize,
    pub joint: Joint,
    /// +1 or −1.
    pub direction: i8,
    /// Raw reading (rad) at model angle zero.
    pub offset: f64,
}

impl MotorMap {
    /// Model motor index `2·leg + j`.
    pub fn model_index(&self) -> usize {
        2 * self.leg + if self.joint == Joint::Theta0 { 0 } else { 1 }
    }
}

/// The mapping as fixed arrays, indexed by board channel and by model motor, for the 1 kHz
/// path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardwareMap {
    /// `model_of[channel]` is the model motor index `2·leg + j`.
    model_of: [usize; MOTORS],
    direction: [f64; MOTORS],
    offset: [f64; MOTORS],
}

impl HardwareMap {
    /// Checks that every channel and every (leg, joint) appears exactly once, directions are
    /// ±1 and offsets finite. On failure returns `(key, value, allowed)`.
    pub fn new(entries: &[MotorMap]) -> Result<Self, (String, String, String)> {
        if entries.len() != MOTORS {
            return Err((
                "motor_map".into(),
                format!("{} entries", entries.len()),
                format!("exactly {MOTORS}"),
            ));
        }
        let mut model_of = [usize::MAX; MOTORS];
        let mut direction = [0.0; MOTORS];
        let mut offset = [0.0; MOTORS];
        let mut seen_model = [false; MOTORS];
        for (n, e) in entries.iter().enumerate() {
            let key = |field: &str| format!("motor_map[{n}].{field}");
            if e.channel >= MOTORS {
                return Err((key("channel"), e.channel.to_string(), "0 to 7".into()));
            }
            if model_of[e.channel] != usize::MAX {
                return Err((key("channel"), e.channel.to_string(), "each channel once".into()));
            }
            if e.leg >= MOTORS / 2 {
                return Err((key("leg"), e.leg.to_string(), "0 to 3".into()));
            }
            if seen_model[e.model_index()] {
                return Err((
                    key("joint"),
                    format!("{:?} of leg {}", e.joint, e.leg),
                    "each joint of each leg once".into(),
                ));
            }
            if e.direction != 1 && e.direction != -1 {
                return Err((key("direction"), e.direction.to_string(), "1 or -1".into()));
            }
            if !(e.offset.is_finite() && e.offset.abs() <= 2.0 * std::f64::consts::PI) {
                return Err((key("offset"), e.offset.to_string(), "-2π to 2π rad".into()));
            }
            seen_model[e.model_index()] = true;
            model_of[e.channel] = e.model_index();
            direction[e.channel] = e.direction as f64;
            offset[e.channel] = e.offset;
        }
        Ok(Self { model_of, direction, offset })
    }

    /// Raw channel positions and rates → model angles and rates, indexed `2·leg + j`.
    pub fn to_model(
        &self,
        raw_pos: &[f64; MOTORS],
        raw_vel: &[f64; MOTORS],
    ) -> ([f64; MOTORS], [f64; MOTORS]) {
        let mut pos = [0.0; MOTORS];
        let mut vel = [0.0; MOTORS];
        for ch in 0..MOTORS {
            let m = self.model_of[ch];
            pos[m] = self.direction[ch] * (raw_pos[ch] - self.offset[ch]);
            vel[m] = self.direction[ch] * raw_vel[ch];
        }
        (pos, vel)
    }

    /// Model angles and rates → raw channel readings (what a board's encoders would report).
    pub fn to_raw(
        &self,
        pos: &[f64; MOTORS],
        vel: &[f64; MOTORS],
    ) -> ([f64; MOTORS], [f64; MOTORS]) {
        let mut raw_pos = [0.0; MOTORS];
        let mut raw_vel = [0.0; MOTORS];
        for ch in 0..MOTORS {
            let m = self.model_of[ch];
            raw_pos[ch] = self.direction[ch] * pos[m] + self.offset[ch];
            raw_vel[ch] = self.direction[ch] * vel[m];
        }
        (raw_pos, raw_vel)
    }

    /// Model PWM (indexed `2·leg + j`) → raw channel PWM.
    pub fn pwm_to_raw(&self, pwm: &[f64; MOTORS]) -> [f64; MOTORS] {
        let mut raw = [0.0; MOTORS];
        for (ch, r) in raw.iter_mut().enumerate() {
            *r = self.direction[ch] * pwm[self.model_of[ch]];
        }
        raw
    }

    /// Raw channel PWM → model PWM.
    pub fn pwm_to_model(&self, raw: &[f64; MOTORS]) -> [f64; MOTORS] {
        let mut pwm = [0.0; MOTORS];
        for ch in 0..MOTORS {
            pwm[self.model_of[ch]] = self.direction[ch] * raw[ch];
        }
        pwm
    }
}
