//! Motor model, PD and the actuation delay line.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_model::motor::{clamp_pwm, motor_current, motor_torque, pd, pwm_limit, PdGains};
use proprio_model::residual::{residual, Residual};
use proprio_model::{DelayError, DelayLine, LegParams, LegState, Vec2};

#[test]
fn motor_model_follows_eqs_2_to_4() {
    let p = LegParams::TABLE_I;
    // At stall, I = 0.95·V·PWM/R.
    let i = motor_current(&p, Vec2::new(0.5, -1.0), 16.0, Vec2::zeros());
    assert!((i[0] - 0.95 * 16.0 * 0.5 / 0.18).abs() < 1e-12);
    assert!((i[1] + 0.95 * 16.0 / 0.18).abs() < 1e-12);
    // Back-EMF: at the no-load speed 0.95·V·PWM/Kt the torque vanishes.
    let w0 = 0.95 * 16.0 * 0.5 / p.kt;
    let t = motor_torque(&p, Vec2::new(0.5, 0.5), 16.0, Vec2::new(w0, 0.0));
    assert!(t[0].abs() < 1e-12);
    assert!((t[1] - p.kt * 0.95 * 16.0 * 0.5 / p.r).abs() < 1e-12);
}

#[test]
fn pd_follows_eq_5_and_clamps() {
    let g = PdGains { kp: 0.9, kd: 0.01 };
    let pwm = pd(g, Vec2::new(1.0, -1.0), Vec2::new(0.9, -0.8), Vec2::new(2.0, 0.0));
    assert!((pwm[0] - (0.9 * 0.1 - 0.01 * 2.0)).abs() < 1e-15);
    assert!((pwm[1] - (0.9 * -0.2)).abs() < 1e-15);
    let sat = pd(g, Vec2::new(10.0, -10.0), Vec2::zeros(), Vec2::zeros());
    assert_eq!(sat, Vec2::new(1.0, -1.0));
    let nan = pd(g, Vec2::new(f64::NAN, 0.0), Vec2::zeros(), Vec2::zeros());
    assert_eq!(nan[0], 0.0, "a NaN target must never reach a motor");
    assert_eq!(clamp_pwm(0.8, 0.5), 0.5);
}

#[test]
fn current_limit_caps_pwm() {
    assert!((pwm_limit(60.0, 0.18, 16.0) - 0.675).abs() < 1e-12);
    assert_eq!(pwm_limit(60.0, 0.18, 5.0), 1.0);
    assert_eq!(pwm_limit(60.0, 0.18, 0.0), 0.0);
}

#[test]
fn whole_step_delay_shifts_commands() {
    let mut d: DelayLine<8> = DelayLine::new(0.003, 0.001).unwrap();
    assert_eq!(d.delay_steps(), 3.0);
    let out: Vec<f64> = (1..=6).map(|k| d.push(Vec2::new(k as f64, 0.0))[0]).collect();
    assert_eq!(out, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
}

#[test]
fn zero_delay_passes_through() {
    let mut d: DelayLine<4> = DelayLine::new(0.0, 0.001).unwrap();
    assert_eq!(d.push(Vec2::new(0.3, -0.3)), Vec2::new(0.3, -0.3));
}

#[test]
fn fractional_delay_is_the_step_average() {
    let mut d: DelayLine<8> = DelayLine::new(0.0025, 0.001).unwrap();
    let out: Vec<f64> = (1..=5).map(|k| d.push(Vec2::new(k as f64, 0.0))[0]).collect();
    // 2.5 steps: during step k the command of k−2 acts for the second half and that of k−3 for
    // the first half.
    assert_eq!(out, [0.0, 0.0, 0.5, 1.5, 2.5]);
}

#[test]
fn delay_line_rejects_what_it_cannot_hold() {
    assert!(matches!(DelayLine::<4>::new(0.003, 0.001), Err(DelayError::TooLong { .. })));
    assert!(matches!(DelayLine::<4>::new(-0.001, 0.001), Err(DelayError::Invalid { .. })));
    assert!(matches!(DelayLine::<4>::new(0.001, 0.0), Err(DelayError::Invalid { .. })));
    assert!(DelayLine::<5>::new(0.003, 0.001).is_ok());
}

#[test]
fn a_delay_changed_keeps_its_history() {
    let mut d: DelayLine<8> = DelayLine::new(0.004, 0.001).unwrap();
    for k in 1..=6 {
        d.push(Vec2::new(k as f64, 0.0));
    }
    assert_eq!(d.applied().x, 2.0);
    // One tick less of link lag: the command of 3 ms ago acts now, not a reset line's zero.
    d.set_delay(0.003, 0.001).unwrap();
    assert_eq!((d.delay_steps(), d.applied().x), (3.0, 3.0));
    assert_eq!(d.push(Vec2::new(7.0, 0.0)).x, 4.0);
    // What the line cannot hold is refused and the delay stays.
    assert!(matches!(d.set_delay(0.007, 0.001), Err(DelayError::TooLong { .. })));
    assert!(matches!(d.set_delay(f64::NAN, 0.001), Err(DelayError::Invalid { .. })));
    assert_eq!(d.delay_steps(), 3.0);
}

#[test]
fn residuals_follow_eqs_6_and_7() {
    let a = LegState::new(Vec2::new(1.0, -1.0), Vec2::new(2.0, 3.0));
    let b = LegState::new(Vec2::new(1.1, -1.3), Vec2::new(1.0, 5.0));
    let r = residual(&a, &b);
    assert!((r.pos - 0.2).abs() < 1e-12 && (r.vel - 1.5).abs() < 1e-12, "{r:?}");
    assert_eq!(residual(&a, &a), Residual::default());
}
