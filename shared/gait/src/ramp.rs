//! The ground trot's triangle traced at a speed that ramps: the paper's identification
//! trajectory (II.B: "the triangular trajectory of the legs in the free air, and the speed
//! ramped up from 1 to 2.5 strides per second").
//!
//! The speed `s(t)` (strides/s) runs linearly from `from` to `to` over `ramp_s` seconds and
//! then holds `to`. The phase of the cycle is its integral, so it is continuous with no jump
//! however the speed changes:
//!
//! ```text
//! cycles(t) = from·t + (to − from)·t²/(2·ramp_s)                  for 0 ≤ t ≤ ramp_s
//!           = from·ramp_s + (to − from)·ramp_s/2 + to·(t − ramp_s)  for t > ramp_s
//! ```
//!
//! Leg `l` is at phase `frac(cycles(t) + offset(l))` with the trot's diagonal offsets
//! ([`Leg::trot_offset`]); the toe follows the trot's [`TrianglePath`] (segment fractions
//! kept), the motor-angle target is its inverse kinematics.

use crate::triangle::{wrap_phase, TrianglePath};
use crate::{GaitError, Leg, Trot};
use proprio_model::motor::PdGains;
use proprio_model::{inverse_kinematics, IkError, LegParams, Vec2};

/// Fastest speed a ramp may reach, strides/s (a 50 ms stride: far beyond what the legs follow).
pub const MAX_STRIDES_PER_S: f64 = 20.0;

/// Why a speed ramp cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RampError {
    #[error("speed ramp: {what} = {value} is out of range (allowed: {allowed})")]
    OutOfRange { what: &'static str, value: f64, allowed: String },
    #[error(transparent)]
    Gait(#[from] GaitError),
}

/// A trot's triangle traced at a linearly ramping speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedRamp {
    path: TrianglePath,
    gains: PdGains,
    from: f64,
    to: f64,
    ramp_s: f64,
}

impl SpeedRamp {
    /// The path and PD gains of `trot`, the speed ramping from `from` to `to` strides/s over
    /// `ramp_s` s (0: `to` from the start). Speeds must lie in `(0, MAX_STRIDES_PER_S]`.
    pub fn new(trot: &Trot, from: f64, to: f64, ramp_s: f64) -> Result<Self, RampError> {
        for (what, v) in [("from_strides_per_s", from), ("to_strides_per_s", to)] {
            if !(v.is_finite() && v > 0.0 && v <= MAX_STRIDES_PER_S) {
                return Err(RampError::OutOfRange {
                    what,
                    value: v,
                    allowed: format!("> 0 and <= {MAX_STRIDES_PER_S}"),
                });
            }
        }
        if !(ramp_s.is_finite() && ramp_s >= 0.0) {
            return Err(RampError::OutOfRange {
                what: "ramp_s",
                value: ramp_s,
                allowed: ">= 0".into(),
            });
        }
        Ok(Self { path: *trot.path(), gains: trot.gains(), from, to, ramp_s })
    }

    pub fn path(&self) -> &TrianglePath {
        &self.path
    }

    /// PD gains of eq. 5 (the trot's).
    pub fn gains(&self) -> PdGains {
        self.gains
    }

    /// Speed at gait time `t` (s), strides/s; `from` before 0.
    pub fn speed(&self, t: f64) -> f64 {
        if t <= 0.0 {
            self.from
        } else if t >= self.ramp_s {
            self.to
        } else {
            self.from + (self.to - self.from) * t / self.ramp_s
        }
    }

    /// Strides completed at gait time `t` (s), the integral of [`speed`](Self::speed) from 0
    /// (negative before 0, at speed `from`).
    pub fn cycles(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return self.from * t;
        }
        let r = t.min(self.ramp_s);
        let ramped = self.from * r
            + 0.5 * (self.to - self.from) * r * r / self.ramp_s.max(f64::MIN_POSITIVE);
        ramped + self.to * (t - r)
    }

    /// Phase of `leg` at gait time `t`, in `[0, 1)`.
    pub fn phase(&self, leg: Leg, t: f64) -> f64 {
        wrap_phase(self.cycles(t) + leg.trot_offset())
    }

    /// Toe target of `leg` at gait time `t` in the leg frame, m.
    pub fn target_toe(&self, leg: Leg, t: f64) -> Vec2 {
        self.path.toe(self.phase(leg, t))
    }

    /// Motor-angle target `θd` of `leg` at gait time `t`, by the model's inverse kinematics.
    /// Cannot fail for the `params` the trot was checked against.
    pub fn target_theta(&self, params: &LegParams, leg: Leg, t: f64) -> Result<Vec2, IkError> {
        inverse_kinematics(params, self.target_toe(leg, t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrotConfig;
    use crate::TrotKind;

    fn trot() -> Trot {
        let shape = TrotConfig {
            a: 0.12,
            d: 0.18,
            beta_deg: 15.0,
            period_ms: 800.0,
            stance_back_ms: 300.0,
            swing_up_ms: 100.0,
            swing_down_ms: 100.0,
            stance_front_ms: 300.0,
        };
        let gains = PdGains { kp: 0.9, kd: 0.01 };
        Trot::new(TrotKind::Ground, &shape, 0.0, gains, &LegParams::TABLE_I).unwrap()
    }

    #[test]
    fn speed_ramps_linearly_then_holds() {
        let r = SpeedRamp::new(&trot(), 1.0, 2.5, 10.0).unwrap();
        assert_eq!(r.speed(0.0), 1.0);
        assert!((r.speed(5.0) - 1.75).abs() < 1e-12);
        assert_eq!(r.speed(10.0), 2.5);
        assert_eq!(r.speed(30.0), 2.5);
    }

    #[test]
    fn cycles_are_the_integral_of_the_speed() {
        let r = SpeedRamp::new(&trot(), 1.0, 2.5, 10.0).unwrap();
        // Closed form at the end of the ramp: (1 + 2.5)/2 · 10 = 17.5 strides.
        assert!((r.cycles(10.0) - 17.5).abs() < 1e-12);
        assert!((r.cycles(12.0) - 22.5).abs() < 1e-12);
        // Numerical derivative equals the speed everywhere, across the ramp's end too.
        for &t in &[0.3, 4.0, 9.9995, 10.0005, 15.0] {
            let h = 1e-6;
            let d = (r.cycles(t + h) - r.cycles(t - h)) / (2.0 * h);
            assert!((d - r.speed(t)).abs() < 1e-6, "t {t}: {d} vs {}", r.speed(t));
        }
    }

    #[test]
    fn phase_is_continuous_and_pairs_are_half_a_stride_apart() {
        let r = SpeedRamp::new(&trot(), 1.0, 2.5, 10.0).unwrap();
        let dt = 1e-3;
        let mut last = r.phase(Leg::FrontLeft, 0.0);
        for k in 1..14_000 {
            let t = k as f64 * dt;
            let p = r.phase(Leg::FrontLeft, t);
            // Advance per ms is speed·dt ≤ 2.5e-3 (mod 1).
            let step = wrap_phase(p - last);
            assert!(step > 0.0 && step <= 2.5e-3 + 1e-12, "t {t}: step {step}");
            last = p;
            let q = r.phase(Leg::FrontRight, t);
            assert!((wrap_phase(q - p) - 0.5).abs() < 1e-9);
            assert_eq!(p, r.phase(Leg::RearRight, t));
        }
    }

    #[test]
    fn constant_speed_matches_the_trot_at_that_period() {
        let t = trot();
        let r = SpeedRamp::new(&t, 1.25, 1.25, 0.0).unwrap();
        let p = LegParams::TABLE_I;
        for k in 0..2000 {
            let time = k as f64 * 1.3e-3;
            for leg in Leg::ALL {
                let a = r.target_theta(&p, leg, time).unwrap();
                let b = t.target_theta(&p, leg, time).unwrap();
                assert!((a - b).norm() < 1e-9, "leg {leg:?} t {time}");
            }
        }
    }

    #[test]
    fn bad_speeds_are_refused_by_name() {
        let e = SpeedRamp::new(&trot(), 0.0, 2.5, 1.0).unwrap_err();
        assert!(e.to_string().contains("from_strides_per_s"), "{e}");
        let e = SpeedRamp::new(&trot(), 1.0, f64::NAN, 1.0).unwrap_err();
        assert!(e.to_string().contains("to_strides_per_s"), "{e}");
        let e = SpeedRamp::new(&trot(), 1.0, 2.0, -1.0).unwrap_err();
        assert!(e.to_string().contains("ramp_s"), "{e}");
    }
}
