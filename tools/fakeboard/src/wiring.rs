//! Mis-wiring of the simulated board (a scenario's `[wiring]` table, docs/scenarios.md): the
//! board's channels connected otherwise than robot.toml's `[[motor_map]]` says, applied
//! between the wire and the physics. The host still believes the map; `proprio calibrate` is
//! the tool that must notice.
//!
//! - PWM: the duty cycle received on channel `a` reaches the motor of channel `b` when the two
//!   are swapped, then that motor's leads may be reversed (its sign inverted) or loose (zero).
//! - Encoders: each channel's reading is shifted by its encoder's offset, in the raw frame,
//!   before quantisation (the encoder counts from its own zero).

use crate::config::{out_of_range, BoardError};
use proprio_sim::WiringSpec;

/// Board channels.
const CHANNELS: usize = 8;

/// The board's actual wiring, as arrays for the 1 kHz path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wiring {
    /// `source[c]`: the wire channel whose duty cycle reaches the motor of channel `c`.
    source: [usize; CHANNELS],
    /// +1, −1 (leads reversed) or 0 (leads loose), per motor channel.
    gain: [f64; CHANNELS],
    /// Added to each channel's raw encoder reading, rad.
    encoder_offset: [f64; CHANNELS],
}

impl Default for Wiring {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl Wiring {
    /// As robot.toml's motor map says.
    pub const NOMINAL: Wiring = Wiring {
        source: [0, 1, 2, 3, 4, 5, 6, 7],
        gain: [1.0; CHANNELS],
        encoder_offset: [0.0; CHANNELS],
    };

    /// The wiring of a scenario's `[wiring]` table; the error names the first bad key (a
    /// table that came through `Scenario::load` has none).
    pub fn from_spec(spec: &WiringSpec) -> Result<Self, BoardError> {
        let mut w = Self::NOMINAL;
        let channel = |key: &str, k: usize, ch: u32| -> Result<usize, BoardError> {
            let c = ch as usize;
            if c >= CHANNELS {
                return Err(out_of_range(&format!("wiring.{key}[{k}]"), ch, "0 to 7"));
            }
            Ok(c)
        };
        match spec.swapped.as_slice() {
            [] => {}
            &[a, b] if a != b => {
                let (a, b) = (channel("swapped", 0, a)?, channel("swapped", 1, b)?);
                w.source.swap(a, b);
            }
            other => {
                return Err(out_of_range(
                    "wiring.swapped",
                    format!("{other:?}"),
                    "none, or two different channels",
                ))
            }
        }
        for (k, &ch) in spec.flipped.iter().enumerate() {
            w.gain[channel("flipped", k, ch)?] *= -1.0;
        }
        for (k, &ch) in spec.disconnected.iter().enumerate() {
            w.gain[channel("disconnected", k, ch)?] = 0.0;
        }
        match spec.encoder_offset.len() {
            0 => {}
            CHANNELS => {
                for (k, &x) in spec.encoder_offset.iter().enumerate() {
                    if !(x.is_finite() && x.abs() <= std::f64::consts::PI) {
                        return Err(out_of_range(
                            &format!("wiring.encoder_offset[{k}]"),
                            x,
                            "-π to π",
                        ));
                    }
                    w.encoder_offset[k] = x;
                }
            }
            n => {
                return Err(out_of_range(
                    "wiring.encoder_offset",
                    format!("{n} values"),
                    "none, or 8 (one per channel)",
                ))
            }
        }
        Ok(w)
    }

    /// The raw duty cycle reaching each channel's motor, from the one received per channel.
    pub fn pwm(&self, wire: &[f64; CHANNELS]) -> [f64; CHANNELS] {
        std::array::from_fn(|c| self.gain[c] * wire[self.source[c]])
    }

    /// Shifts each channel's raw encoder reading by its encoder's offset.
    pub fn shift_encoders(&self, raw: &mut [f64; CHANNELS]) {
        for (r, off) in raw.iter_mut().zip(self.encoder_offset) {
            *r += off;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> WiringSpec {
        proprio_sim::Scenario::parse(std::path::Path::new("t.toml"), text).unwrap().wiring
    }

    #[test]
    fn nominal_passes_everything_through() {
        let w = Wiring::from_spec(&WiringSpec::default()).unwrap();
        assert_eq!(w, Wiring::NOMINAL);
        let pwm = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7, -0.8];
        assert_eq!(w.pwm(&pwm), pwm);
        let mut raw = pwm;
        w.shift_encoders(&mut raw);
        assert_eq!(raw, pwm);
    }

    #[test]
    fn each_miswiring_acts_on_its_channel_only() {
        let w = Wiring::from_spec(&spec(
            "[wiring]\nflipped = [2]\nswapped = [4, 5]\ndisconnected = [7]\n\
             encoder_offset = [0, 0, 0, 0.3, 0, 0, 0, 0]\n",
        ))
        .unwrap();
        let pwm = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
        assert_eq!(w.pwm(&pwm), [0.1, 0.2, -0.3, 0.4, 0.6, 0.5, 0.7, 0.0]);
        let mut raw = [1.0; 8];
        w.shift_encoders(&mut raw);
        assert_eq!(raw, [1.0, 1.0, 1.0, 1.3, 1.0, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn a_bad_table_is_named() {
        let bad = WiringSpec { swapped: vec![1], ..WiringSpec::default() };
        assert!(Wiring::from_spec(&bad).unwrap_err().to_string().contains("wiring.swapped"));
        let bad = WiringSpec { flipped: vec![9], ..WiringSpec::default() };
        assert!(Wiring::from_spec(&bad).unwrap_err().to_string().contains("wiring.flipped[0]"));
    }
}
