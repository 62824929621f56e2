//! Conversions between SI values in `f64` and the fixed-point integers of the payloads.
//!
//! Every conversion to fixed point saturates at the integer's range and maps NaN to 0, so a
//! wild value from a controller becomes the nearest representable one instead of a panic or a
//! wrapped number of the opposite sign. Rounding is to nearest, ties away from zero.

/// Rounds to the nearest integer, ties away from zero.
///
/// `f64::round` lives in `std`, not `core`; this is the `no_std` equivalent. NaN stays NaN and
/// infinities stay infinite (the saturating `as` casts below then map them).
fn round(x: f64) -> f64 {
    // From 2^52 on every f64 is already an integer, and below that the truncating cast is exact.
    const INTEGRAL: f64 = 4_503_599_627_370_496.0;
    if x.is_nan() || x >= INTEGRAL || x <= -INTEGRAL {
        return x;
    }
    let t = x as i64 as f64;
    let frac = x - t;
    if frac >= 0.5 {
        t + 1.0
    } else if frac <= -0.5 {
        t - 1.0
    } else {
        t
    }
}

/// `value * per_unit`, rounded and saturated to `i32` (NaN → 0).
///
/// `per_unit` is how many integer steps one SI unit is, e.g. `1e6` for µrad.
pub fn to_i32(value: f64, per_unit: f64) -> i32 {
    // `as` from float saturates and maps NaN to 0.
    round(value * per_unit) as i32
}

/// `value * per_unit`, rounded and saturated to `u32` (negative and NaN → 0).
pub fn to_u32(value: f64, per_unit: f64) -> u32 {
    round(value * per_unit) as u32
}

/// `value * per_unit`, rounded and saturated to `u64` (negative and NaN → 0).
pub fn to_u64(value: f64, per_unit: f64) -> u64 {
    round(value * per_unit) as u64
}

/// Full-scale PWM value: ±`PWM_FULL_SCALE` is a duty cycle of ±1.0.
pub const PWM_FULL_SCALE: i16 = i16::MAX;

/// Duty cycle in [−1, 1] to PWM counts; out-of-range values are clamped, NaN → 0.
pub fn duty_to_pwm(duty: f64) -> i16 {
    if duty.is_nan() {
        return 0;
    }
    // Clamping first keeps −1.0 at −32767: −32768 would be a duty slightly beyond −1.
    round(duty.clamp(-1.0, 1.0) * f64::from(PWM_FULL_SCALE)) as i16
}

/// PWM counts to a duty cycle in [−1, 1]; −32768, one step beyond full scale, reads as −1.0.
pub fn pwm_to_duty(pwm: i16) -> f64 {
    (f64::from(pwm) / f64::from(PWM_FULL_SCALE)).max(-1.0)
}

/// Fixed point to SI: `raw / per_unit`.
pub fn from_fixed(raw: impl Into<f64>, per_unit: f64) -> f64 {
    raw.into() / per_unit
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_to_nearest_ties_away() {
        assert_eq!(to_i32(1.4e-6, 1e6), 1);
        assert_eq!(to_i32(1.6e-6, 1e6), 2);
        assert_eq!(to_i32(-1.6e-6, 1e6), -2);
        assert_eq!(to_i32(2.5, 1.0), 3);
        assert_eq!(to_i32(-2.5, 1.0), -3);
        assert_eq!(to_i32(0.49999999999999994, 1.0), 0);
        assert_eq!(to_i32(-0.0, 1.0), 0);
    }

    #[test]
    fn saturates_and_maps_nan_to_zero() {
        assert_eq!(to_i32(1e300, 1e6), i32::MAX);
        assert_eq!(to_i32(-1e300, 1e6), i32::MIN);
        assert_eq!(to_i32(f64::INFINITY, 1e6), i32::MAX);
        assert_eq!(to_i32(f64::NEG_INFINITY, 1e6), i32::MIN);
        assert_eq!(to_i32(f64::NAN, 1e6), 0);
        assert_eq!(to_i32(3000.0, 1e6), i32::MAX);
        assert_eq!(to_u32(-5.0, 1e3), 0);
        assert_eq!(to_u32(1e12, 1e3), u32::MAX);
        assert_eq!(to_u32(f64::NAN, 1e3), 0);
        assert_eq!(to_u64(-1.0, 1e6), 0);
        assert_eq!(to_u64(f64::INFINITY, 1e6), u64::MAX);
        assert_eq!(to_u64(f64::NAN, 1e6), 0);
    }

    #[test]
    fn pwm_clamps_to_full_scale() {
        assert_eq!(duty_to_pwm(1.0), 32767);
        assert_eq!(duty_to_pwm(-1.0), -32767);
        assert_eq!(duty_to_pwm(7.0), 32767);
        assert_eq!(duty_to_pwm(-7.0), -32767);
        assert_eq!(duty_to_pwm(f64::INFINITY), 32767);
        assert_eq!(duty_to_pwm(f64::NEG_INFINITY), -32767);
        assert_eq!(duty_to_pwm(f64::NAN), 0);
        assert_eq!(duty_to_pwm(0.5), 16384);
        assert_eq!(pwm_to_duty(32767), 1.0);
        assert_eq!(pwm_to_duty(-32767), -1.0);
        assert_eq!(pwm_to_duty(-32768), -1.0);
        assert_eq!(pwm_to_duty(0), 0.0);
    }

    #[test]
    fn pwm_round_trip_is_within_half_a_step() {
        for i in -1000..=1000 {
            let duty = f64::from(i) / 1000.0;
            let back = pwm_to_duty(duty_to_pwm(duty));
            assert!((back - duty).abs() <= 0.5 / 32767.0 + 1e-15, "{duty} -> {back}");
        }
    }
}
