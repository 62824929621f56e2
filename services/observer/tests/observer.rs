//! The observer as a whole: its config, sample gaps, the PWM it is handed, what makes the
//! offline residuals meaningful, and the background rebuild of the offline reference.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_bus::{leg_pair, set_leg_pair, BehaviorStatus, GaitId};
use proprio_gait::{Trot, TrotKind};
use proprio_model::motor::{clamp_pwm, pwm_limit};
use proprio_model::{DelayLine, Vec2};
use proprio_observer::config::PwmSource;
use proprio_observer::{Observer, ObserverConfig};
use std::path::Path;

fn parse(text: &str) -> Result<ObserverConfig, proprio_config::ConfigError> {
    proprio_config::parse(Path::new("observer.toml"), text)
}

const OBSERVER_TOML: &str = include_str!("../../../config/observer.toml");

#[test]
fn config_is_checked() {
    assert!(parse(OBSERVER_TOML).is_ok());
    let e = parse(&OBSERVER_TOML.replace("[momentum]", "[momentum]\ngain = 3.0")).unwrap_err();
    assert!(e.to_string().contains("gain"), "{e}");
    let e = parse(&OBSERVER_TOML.replace("horizon_ms = 5", "horizon_ms = 40")).unwrap_err();
    assert!(e.to_string().contains("online.horizon_ms"), "{e}");
    let e = parse(&OBSERVER_TOML.replace("horizon_ms = 5", "horizon_ms = 2.5")).unwrap_err();
    assert!(e.to_string().contains("whole number"), "{e}");
    let e = parse(&OBSERVER_TOML.replace("model = \"full\"", "model = \"exact\"")).unwrap_err();
    assert!(e.to_string().contains("exact"), "{e}");
    let e = parse(&OBSERVER_TOML.replace("gain_per_s = 100.0", "gain_per_s = 2000.0")).unwrap_err();
    assert!(e.to_string().contains("momentum.gain_per_s"), "{e}");
}

/// Runs a free-air trot and returns the observer.
fn trot_with(
    config: &ObserverConfig,
    samples: u64,
    mut status: impl FnMut(&mut BehaviorStatus),
    mut each: impl FnMut(u64, &proprio_bus::Residuals),
) -> Observer {
    let mut observer = Observer::new(&robot(), config, &gait_config()).unwrap();
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(nominal(), driver.initial(0.0));
    for k in 0..samples {
        let state = truth.state(k);
        let (cmd, mut st) = driver.command(k, k as f64 * DT, &truth.legs, truth.voltage);
        status(&mut st);
        each(k, observer.step(&state, &cmd, &st));
        truth.step(&cmd, &no_force);
    }
    observer
}

#[test]
fn offline_residuals_only_for_a_settled_trot_with_its_gains() {
    let config = observer_config();
    trot_with(
        &config,
        600,
        |_| {},
        |k, r| {
            // 200 ms to settle.
            assert_eq!(r.offline_valid, u8::from(k >= 200), "sample {k}");
            assert_eq!(r.online_valid, u8::from(k >= 5), "sample {k}");
        },
    );
    trot_with(
        &config,
        300,
        |s| s.gait = GaitId::Bound.code(),
        |_, r| assert_eq!(r.offline_valid, 0),
    );
    trot_with(&config, 300, |s| s.gait = 42, |_, r| assert_eq!(r.offline_valid, 0));
    trot_with(&config, 300, |s| s.kp = 0.6, |_, r| assert_eq!(r.offline_valid, 0));
}

#[test]
fn a_gap_in_the_samples_restarts_the_online_history() {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    let swing = BoundSwing::new();
    let mut truth = Truth::new(nominal(), swing.initial());
    let mut valid = Vec::new();
    for k in 0..30u64 {
        let (cmd, status) = swing.command(k, k as f64 * DT, &truth.legs, truth.voltage);
        // Sample 12 is lost on the way.
        if k != 12 {
            valid.push((k, observer.step(&truth.state(k), &cmd, &status).online_valid));
        }
        truth.step(&cmd, &no_force);
    }
    for (k, v) in valid {
        let expected = (5..12).contains(&k) || k >= 13 + 5;
        assert_eq!(v, u8::from(expected), "sample {k}");
    }
}

#[test]
fn applied_pwm_gives_the_same_residuals_as_delaying_the_commands() {
    let robot = robot();
    let commanded = observer_config();
    let mut applied_config = observer_config();
    applied_config.online.pwm = PwmSource::Applied;
    let mut a = Observer::new(&robot, &commanded, &gait_config()).unwrap();
    let mut b = Observer::new(&robot, &applied_config, &gait_config()).unwrap();
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(nominal(), driver.initial(0.0));
    let mut delays = [DelayLine::<64>::new(robot.delay_s(), DT).unwrap(); 4];
    let limit = pwm_limit(robot.motor.i_max, robot.motor.r, truth.voltage);
    for k in 0..1000 {
        let state = truth.state(k);
        let (cmd, status) = driver.command(k, k as f64 * DT, &truth.legs, truth.voltage);
        let mut applied = [0.0; 8];
        for (l, delay) in delays.iter_mut().enumerate() {
            let c = Vec2::from(leg_pair(&cmd, l)).map(|u| clamp_pwm(u, limit));
            let u = delay.push(c);
            set_leg_pair(&mut applied, l, u.into());
        }
        let ra = *a.step(&state, &cmd, &status);
        let rb = *b.step(&state, &applied, &status);
        assert_eq!(ra, rb, "sample {k}");
        truth.step(&cmd, &no_force);
    }
}

#[test]
fn supply_drift_rebuilds_the_offline_reference_in_the_background() {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    // The same observer that never rebuilds, for comparison.
    let mut fixed_config = observer_config();
    fixed_config.offline.voltage_tolerance_v = 10.0;
    let mut fixed = Observer::new(&robot(), &fixed_config, &gait_config()).unwrap();
    assert_eq!(observer.offline_reference(TrotKind::Ground).voltage(), 16.0);
    let trot = Trot::ground(&gait_config(), &nominal()).unwrap();
    let driver = TrotDriver::new(trot);
    let mut truth = Truth::new(nominal(), driver.initial(0.0));
    // The battery has run down to 15 V.
    truth.voltage = 15.0;
    let n = 800;
    let mut rebuilt_at = None;
    let (mut peak, mut peak_fixed) = (0.0f64, 0.0f64);
    for k in 0..4 * n {
        let state = truth.state(k);
        let (cmd, status) = driver.command(k, k as f64 * DT, &truth.legs, truth.voltage);
        let r = *observer.step(&state, &cmd, &status);
        let rf = *fixed.step(&state, &cmd, &status);
        if rebuilt_at.is_none() && observer.rebuilds() == 1 {
            rebuilt_at = Some(k);
        }
        if k >= 3 * n {
            peak = peak.max(r.offline_r_pos[0]);
            peak_fixed = peak_fixed.max(rf.offline_r_pos[0]);
        }
        truth.step(&cmd, &no_force);
    }
    let at = rebuilt_at.expect("no rebuild");
    let reference = observer.offline_reference(TrotKind::Ground);
    eprintln!(
        "rebuilt by sample {at} ({} periods simulated); peak offline r_θ {peak:.2e} rad rebuilt, \
         {peak_fixed:.2e} rad with the 16 V reference",
        reference.periods()
    );
    assert_eq!(reference.voltage(), 15.0);
    assert_eq!(fixed.rebuilds(), 0);
    assert!(!observer.rebuilding());
    assert!(observer.last_rebuild_error().is_none());
    // A bounded number of model steps per sample: the rebuild spans many samples.
    assert!(at > 20, "{at}");
    assert!(peak < 0.1 * peak_fixed, "rebuilt {peak}, fixed {peak_fixed}");
}
