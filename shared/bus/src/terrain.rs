//! The staircase as the behavior feels it, published on `<prefix>/terrain` (behavior → any
//! reader: the recorder, a monitor) each time a measurement changes it — a riser contact or a
//! bound's landing, a few times per step, not every cycle. The estimate itself is the
//! `proprio_terrain` crate's; this is its fixed-size form for shared memory.

use iceoryx2::prelude::ZeroCopySend;

/// Steps a [`TerrainEstimate`] carries (the survey's longest staircase has 12; higher steps
/// are left out of the message, not of the estimate).
pub const TERRAIN_STEPS: usize = 16;

/// Step `k` (1 for the first above the floor) is at index `k − 1`; NaN marks what is not
/// measured. Distances are m in the world's sagittal plane: x from where the body's centre
/// started, ahead positive; heights above the floor the robot started on.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("proprio::TerrainEstimate")]
pub struct TerrainEstimate {
    /// Numbered by the behavior, one per message.
    pub seq: u64,
    /// Host `CLOCK_MONOTONIC` when it was published, ns.
    pub time_ns: u64,
    /// Board time of the state the last measurement came from, µs.
    pub board_time_us: u64,
    /// Measurements taken so far (riser contacts and landings): it grows by one or more with
    /// every message.
    pub measurements: u64,
    /// Leg odometry: the body's centre, m ahead of its start.
    pub body_x: f64,
    /// The step the front and the rear pair stand on (0 = the floor).
    pub standing_on: [u32; 2],
    /// How many steps are known (the highest step with anything measured), at most
    /// [`TERRAIN_STEPS`].
    pub steps: u32,
    /// Each step's riser face and its standard error, m.
    pub riser_x: [f64; TERRAIN_STEPS],
    pub riser_x_sd: [f64; TERRAIN_STEPS],
    /// Each step's tread height and its standard error, m.
    pub tread_z: [f64; TERRAIN_STEPS],
    pub tread_z_sd: [f64; TERRAIN_STEPS],
}

impl Default for TerrainEstimate {
    fn default() -> Self {
        Self {
            seq: 0,
            time_ns: 0,
            board_time_us: 0,
            measurements: 0,
            body_x: 0.0,
            standing_on: [0; 2],
            steps: 0,
            riser_x: [f64::NAN; TERRAIN_STEPS],
            riser_x_sd: [f64::NAN; TERRAIN_STEPS],
            tread_z: [f64::NAN; TERRAIN_STEPS],
            tread_z_sd: [f64::NAN; TERRAIN_STEPS],
        }
    }
}

impl TerrainEstimate {
    /// The known part of step `k` (1-based): riser x and tread height, `None` where
    /// unmeasured or beyond [`Self::steps`].
    pub fn step(&self, k: usize) -> Option<(Option<f64>, Option<f64>)> {
        let i = k.checked_sub(1).filter(|&i| i < (self.steps as usize).min(TERRAIN_STEPS))?;
        let known = |v: f64| v.is_finite().then_some(v);
        Some((known(self.riser_x[i]), known(self.tread_z[i])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_beyond_the_known_ones_are_none() {
        let mut t = TerrainEstimate { steps: 2, ..TerrainEstimate::default() };
        t.riser_x[0] = 1.0;
        t.tread_z[1] = 0.3;
        t.riser_x[2] = 9.0; // beyond `steps`: not read
        assert_eq!(t.step(0), None);
        assert_eq!(t.step(1), Some((Some(1.0), None)));
        assert_eq!(t.step(2), Some((None, Some(0.3))));
        assert_eq!(t.step(3), None);
        assert_eq!(t.step(TERRAIN_STEPS + 5), None);
    }
}
