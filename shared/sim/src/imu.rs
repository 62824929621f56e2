//! The body's IMU (docs/model.md §Simulated world; the board reports orientation, rates and
//! acceleration, docs/design.md §Serial protocol): pitch, pitch rate and the body-frame specific
//! force, each with seeded Gaussian noise from `[sensors]`.
//!
//! The world is sagittal, so roll, yaw, their rates and the lateral acceleration are zero and
//! left to the board to fill in. The accelerometer measures specific force, acceleration minus
//! gravity, `Rᵀ·(a − (0, −g))`: a body at rest and level reads `(0, +g)`. The acceleration is
//! the mean over the tick (velocity change over 1 ms), as the sensor's own filtering would
//! give, rather than the last substep's contact spike.

use crate::body::BodyState;
use crate::rng::Rng;
use crate::scenario::SensorSpec;
use proprio_model::Vec2;

/// One IMU sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ImuReading {
    /// Pitch, rad, nose-up positive.
    pub pitch: f64,
    /// Pitch rate, rad/s.
    pub pitch_rate: f64,
    /// Specific force along the body's x (forward) and z (up) axes, m/s².
    pub accel_x: f64,
    pub accel_z: f64,
}

/// The IMU with its own noise stream.
#[derive(Debug, Clone)]
pub struct Imu {
    pitch_noise: f64,
    rate_noise: f64,
    accel_noise: f64,
    g: f64,
    rng: Rng,
}

impl Imu {
    pub fn new(sensors: &SensorSpec, g: f64, rng: Rng) -> Self {
        Self {
            pitch_noise: sensors.imu_pitch_noise,
            rate_noise: sensors.imu_rate_noise,
            accel_noise: sensors.imu_accel_noise,
            g,
            rng,
        }
    }

    /// The noise-free reading of a body with world acceleration `accel`.
    pub fn ideal(&self, body: &BodyState, accel: Vec2) -> ImuReading {
        let f = body.rotation().transpose() * (accel + Vec2::new(0.0, self.g));
        ImuReading { pitch: body.pitch, pitch_rate: body.pitch_rate, accel_x: f.x, accel_z: f.y }
    }

    /// A noisy reading.
    pub fn measure(&mut self, body: &BodyState, accel: Vec2) -> ImuReading {
        let ideal = self.ideal(body, accel);
        ImuReading {
            pitch: ideal.pitch + self.rng.normal(self.pitch_noise),
            pitch_rate: ideal.pitch_rate + self.rng.normal(self.rate_noise),
            accel_x: ideal.accel_x + self.rng.normal(self.accel_noise),
            accel_z: ideal.accel_z + self.rng.normal(self.accel_noise),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_rest_reads_plus_g_up_and_tilts_with_pitch() {
        let imu = Imu::new(&SensorSpec::IDEAL, 9.81, Rng::new(0, 0));
        let level = imu.ideal(&BodyState::default(), Vec2::zeros());
        assert_eq!((level.accel_x, level.accel_z), (0.0, 9.81));
        let nose_up = BodyState { pitch: 0.2, ..BodyState::default() };
        let r = imu.ideal(&nose_up, Vec2::zeros());
        assert!((r.accel_x - 9.81 * 0.2f64.sin()).abs() < 1e-12);
        let falling = imu.ideal(&BodyState::default(), Vec2::new(0.0, -9.81));
        assert_eq!(falling.accel_z, 0.0);
    }
}
