//! What the board measures and reports: encoders, rate sensing, supply voltage and the IMU,
//! turned into a wire [`State`] in the raw motor frame.
//!
//! Positions: true model angle plus Gaussian noise, mapped model → raw with
//! [`HardwareMap::to_raw`] (docs/model.md §Frames and angles: `raw = direction·θ + offset`), then
//! shifted by a mis-mounted encoder's offset ([`Wiring`], a scenario's `[wiring]`), then
//! quantised to `2π/2^bits` — in the raw frame, because the encoder counts in its own frame.
//! Noise before quantisation models the analogue noise in front of the encoder's converter, so
//! every reported angle is a whole number of counts (up to the wire's 1 µrad rounding).
//! Rates: true rate plus Gaussian noise, mapped the same way. The IMU of a level, still body
//! reads zero angles and rates and the reaction to gravity, `(0, 0, g)`.

use proprio_bus::motor_index;
use proprio_config::HardwareMap;
use proprio_model::LegState;
use proprio_wire::{State, Status};

use crate::config::{out_of_range, BoardError};
use crate::wiring::Wiring;
use proprio_sim::rng::Rng;

/// The allowed [`SensorConfig::encoder_bits`] (and `--encoder-bits`): 0 (ideal) to 24.
pub const ENCODER_BITS: std::ops::RangeInclusive<u32> = 0..=24;

/// Sensor quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Encoder resolution, bits per revolution; 0 = ideal (no quantisation).
    pub encoder_bits: u32,
    /// Standard deviation of encoder noise, rad.
    pub encoder_noise_rad: f64,
    /// Standard deviation of rate noise, rad/s.
    pub velocity_noise_rad_s: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self { encoder_bits: 14, encoder_noise_rad: 1e-4, velocity_noise_rad_s: 0.01 }
    }
}

impl SensorConfig {
    /// Ideal sensors: no quantisation, no noise.
    pub const IDEAL: SensorConfig =
        SensorConfig { encoder_bits: 0, encoder_noise_rad: 0.0, velocity_noise_rad_s: 0.0 };

    /// One encoder count, rad (0 for an ideal encoder).
    pub fn quantum_rad(&self) -> f64 {
        if self.encoder_bits == 0 {
            0.0
        } else {
            std::f64::consts::TAU / 2f64.powi(self.encoder_bits as i32)
        }
    }

    pub(crate) fn validate(&self) -> Result<(), BoardError> {
        if !ENCODER_BITS.contains(&self.encoder_bits) {
            return Err(out_of_range("encoder_bits", self.encoder_bits, "0 (ideal) to 24"));
        }
        if !(self.encoder_noise_rad.is_finite() && (0.0..=0.1).contains(&self.encoder_noise_rad)) {
            return Err(out_of_range("encoder_noise_rad", self.encoder_noise_rad, "0 to 0.1 rad"));
        }
        if !(self.velocity_noise_rad_s.is_finite()
            && (0.0..=100.0).contains(&self.velocity_noise_rad_s))
        {
            return Err(out_of_range(
                "velocity_noise_rad_s",
                self.velocity_noise_rad_s,
                "0 to 100 rad/s",
            ));
        }
        Ok(())
    }
}

/// The board's sensors, with their own noise stream.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    quantum: f64,
    map: HardwareMap,
    wiring: Wiring,
    g: f64,
    rng: Rng,
}

impl Sensors {
    pub fn new(config: SensorConfig, map: HardwareMap, wiring: Wiring, g: f64, rng: Rng) -> Self {
        Self { config, quantum: config.quantum_rad(), map, wiring, g, rng }
    }

    /// Fills the measurement fields of `out` (positions, velocities, supply, IMU) from the
    /// true leg states; the caller sets time, status and sequence fields.
    pub fn measure(&mut self, legs: &[LegState; 4], supply_v: f64, out: &mut State) {
        let mut pos = [0.0; 8];
        let mut vel = [0.0; 8];
        for (leg, s) in legs.iter().enumerate() {
            for j in 0..2 {
                pos[motor_index(leg, j)] =
                    s.theta[j] + self.rng.normal(self.config.encoder_noise_rad);
                vel[motor_index(leg, j)] =
                    s.dtheta[j] + self.rng.normal(self.config.velocity_noise_rad_s);
            }
        }
        let (mut raw_pos, raw_vel) = self.map.to_raw(&pos, &vel);
        self.wiring.shift_encoders(&mut raw_pos);
        if self.quantum > 0.0 {
            for p in &mut raw_pos {
                *p = (*p / self.quantum).round() * self.quantum;
            }
        }
        out.set_position_rad(&raw_pos);
        out.set_velocity_rad_s(&raw_vel);
        out.set_supply_v(supply_v);
        out.set_imu_orientation_rad(&[0.0; 3]);
        out.set_imu_rate_rad_s(&[0.0; 3]);
        out.set_imu_accel_m_s2(&[0.0, 0.0, self.g]);
        out.status = Status::NONE;
    }
}
