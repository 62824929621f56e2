//! The trots against the authors' numbers (docs/model.md §Gaits): corners, timing, continuity,
//! reachability, pairing and windows, and the config's checks. The shipped `config/gait.toml`
//! starts from those facts and tunes some of them for the simulated stairs (a deeper ground trot, a
//! wider tread trot kept level); the tests here run on the shipped file with the authors' numbers
//! put back, and check that the shipped file itself builds.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_config::ConfigError;
use proprio_gait::{GaitConfig, GaitError, Gaits, Leg, Trot, TrotKind};
use proprio_model::{LegKinematics, LegParams, Vec2};
use std::path::Path;

const SHIPPED: &str = include_str!("../../../config/gait.toml");

/// `text` with `key = value` set in `[section]` (the rest of the line, a comment, dropped).
fn set(text: &str, section: &str, key: &str, value: &str) -> String {
    let mut current = "";
    let mut found = false;
    let lines: Vec<String> = text
        .lines()
        .map(|line| {
            let trimmed = line.trim_start();
            if trimmed.starts_with('[') {
                current = trimmed.trim_start_matches('[').split(']').next().unwrap_or("");
            } else if current == section
                && trimmed.split('=').next().map(str::trim) == Some(key)
                && !found
            {
                found = true;
                return format!("{key} = {value}");
            }
            line.to_owned()
        })
        .collect();
    assert!(found, "{section}.{key} not in gait.toml");
    lines.join("\n")
}

/// The shipped gait.toml with the authors' numbers (docs/model.md §Gaits) for both trots.
fn model_md() -> String {
    let mut t = SHIPPED.to_owned();
    for (section, key, value) in [
        ("trot", "a", "0.12"),
        ("trot", "d", "0.18"),
        ("trot", "beta_deg", "15.0"),
        ("tread_trot", "a", "0.13"),
        ("tread_trot", "d", "0.18"),
        ("tread_trot", "beta_deg", "5.0"),
        ("tread_trot", "slope_deg", "30.0"),
        ("stair_detection", "window_end_ms", "465.0"),
    ] {
        t = set(&t, section, key, value);
    }
    t
}

fn config() -> GaitConfig {
    proprio_config::parse(Path::new("config/gait.toml"), &model_md()).unwrap()
}

#[test]
fn the_shipped_gait_toml_builds() {
    let shipped: GaitConfig =
        proprio_config::parse(Path::new("config/gait.toml"), SHIPPED).unwrap();
    Gaits::new(&shipped, &LegParams::TABLE_I).unwrap();
}

fn gaits() -> Gaits {
    Gaits::new(&config(), &LegParams::TABLE_I).unwrap()
}

fn close(a: Vec2, b: Vec2, tol: f64) -> bool {
    (a - b).norm() <= tol
}

/// The phase of `ms` into an 800 ms cycle.
fn at(ms: f64) -> f64 {
    ms / 800.0
}

#[test]
fn ground_trot_corners_and_timing_match_model_md() {
    let g = gaits();
    let t = &g.ground;
    let (sb, cb) = 15f64.to_radians().sin_cos();
    let middle = Vec2::new(0.0, -0.18 * cb);
    let back = Vec2::new(-0.18 * sb, -0.18 * cb);
    let apex = Vec2::new(0.0, -0.12);
    let front = Vec2::new(0.18 * sb, -0.18 * cb);
    assert_eq!(t.period_s(), 0.8);
    assert!((t.strides_per_s() - 1.25).abs() < 1e-12);
    assert!(close(t.path().apex(), apex, 1e-15));
    assert!(close(t.path().back_corner(), back, 1e-15));
    assert!(close(t.path().front_corner(), front, 1e-15));

    // The cycle: 0 middle, 300 back corner, 400 apex, 500 front corner, 800 middle again.
    for (ms, p) in [(0.0, middle), (300.0, back), (400.0, apex), (500.0, front), (800.0, middle)] {
        assert!(
            close(t.toe_at_phase(at(ms)), p, 1e-12),
            "at {ms} ms: {:?}",
            t.toe_at_phase(at(ms))
        );
    }
    // Constant speed along each edge: halfway in time is halfway in space.
    for (ms, a, b) in
        [(150.0, middle, back), (350.0, back, apex), (450.0, apex, front), (650.0, front, middle)]
    {
        assert!(close(t.toe_at_phase(at(ms)), 0.5 * (a + b), 1e-12), "at {ms} ms");
    }
    assert_eq!(t.path().lift_off(), at(300.0));
    assert_eq!(t.path().apex_phase(), at(400.0));
    assert_eq!(t.path().touchdown(), at(500.0));
    // The stance is 600 ms, the expected flight 300–500 ms.
    let flight = t.flight_window();
    assert!((flight.start - at(300.0)).abs() < 1e-15 && (flight.end - at(500.0)).abs() < 1e-15);
    assert!(((1.0 - flight.len()) * 800.0 - 600.0).abs() < 1e-9);
}

#[test]
fn flight_and_stair_windows() {
    let g = gaits();
    let t = &g.ground;
    for (ms, inside) in [
        (0.0, false),
        (299.9, false),
        (300.0, true),
        (400.0, true),
        (499.9, true),
        (500.0, false),
        (799.0, false),
    ] {
        assert_eq!(t.in_expected_flight(at(ms)), inside, "flight at {ms} ms");
    }
    let w = g.stair_detection_window();
    assert!((w.start - at(400.0)).abs() < 1e-15 && (w.end - at(465.0)).abs() < 1e-15);
    for (ms, inside) in
        [(399.9, false), (400.0, true), (430.0, true), (464.9, true), (465.0, false)]
    {
        assert_eq!(w.contains(at(ms)), inside, "stair window at {ms} ms");
        // The stair window lies inside the expected flight.
        if inside {
            assert!(t.in_expected_flight(at(ms)));
        }
    }
    // Scaled with the period: at 2 strides/s (500 ms) the window is 250–290.6 ms.
    let fast = t.with_period(0.5).unwrap();
    let lf = Leg::FrontLeft;
    assert!(w.contains(fast.phase(lf, 0.2501)) && !w.contains(fast.phase(lf, 0.2495)));
    assert!(
        fast.in_expected_flight(fast.phase(lf, 0.19))
            && !fast.in_expected_flight(fast.phase(lf, 0.18))
    );
    assert!((fast.strides_per_s() - 2.0).abs() < 1e-12);
    assert_eq!(t.with_period(0.0), Err(GaitError::Period { period_s: 0.0 }));
}

#[test]
fn targets_are_continuous_and_reachable() {
    let g = gaits();
    let p = LegParams::TABLE_I;
    for trot in [&g.ground, &g.tread] {
        let n = 100_000;
        // Fastest edge: the longest side over the shortest segment time.
        let mut prev_toe = trot.toe_at_phase(0.0);
        let mut prev_theta = trot.theta_at_phase(&p, 0.0).unwrap();
        for i in 1..=n {
            let phase = i as f64 / n as f64;
            let toe = trot.toe_at_phase(phase);
            let theta = trot.theta_at_phase(&p, phase).unwrap_or_else(|e| panic!("{e}"));
            // 0.2 m per 1/8 of the cycle is a generous bound on any edge's speed.
            assert!((toe - prev_toe).norm() < 1.6 / n as f64, "{:?} jump at {phase}", trot.kind());
            assert!((theta - prev_theta).norm() < 40.0 / n as f64, "θ jump at {phase}");
            // IK round trip.
            let fk = LegKinematics::new(&p, theta).toe;
            assert!(close(fk, toe, 1e-12), "FK(IK) at {phase}: {fk:?} vs {toe:?}");
            prev_toe = toe;
            prev_theta = theta;
        }
    }
}

#[test]
fn diagonal_pairs_in_phase_other_pair_half_a_period_apart() {
    let g = gaits();
    let p = LegParams::TABLE_I;
    for trot in [&g.ground, &g.tread] {
        let half = 0.5 * trot.period_s();
        for k in 0..2000 {
            let t = k as f64 * 0.00137;
            let fl = trot.phase(Leg::FrontLeft, t);
            assert_eq!(fl, trot.phase(Leg::RearRight, t));
            assert_eq!(trot.phase(Leg::FrontRight, t), trot.phase(Leg::RearLeft, t));
            let fr = trot.phase(Leg::FrontRight, t);
            let d = (fr - fl).rem_euclid(1.0);
            assert!((d - 0.5).abs() < 1e-9, "pair offset {d} at {t}");
            assert!(close(
                trot.target_toe(Leg::FrontRight, t),
                trot.target_toe(Leg::FrontLeft, t + half),
                1e-9
            ));
            assert!(close(
                trot.target_theta(&p, Leg::RearLeft, t).unwrap(),
                trot.target_theta(&p, Leg::RearRight, t + half).unwrap(),
                1e-8
            ));
            // Exactly one pair is in the air, or neither (the trot has 600 ms stance of 800).
            let flying: Vec<bool> =
                Leg::ALL.iter().map(|&l| trot.in_expected_flight(trot.phase(l, t))).collect();
            assert!(!(flying[0] && flying[1]));
        }
    }
}

#[test]
fn expected_touchdown_ends_the_current_flight() {
    let g = gaits();
    let t = &g.ground;
    // FL lifts off at 300 ms and touches down at 500 ms of each cycle.
    assert_eq!(t.expected_touchdown(Leg::FrontLeft, 0.1), None);
    let td = t.expected_touchdown(Leg::FrontLeft, 0.8 + 0.35).unwrap();
    assert!((td - 1.3).abs() < 1e-12, "{td}");
    // FR runs half a period behind: in the air 700–900 ms.
    let td = t.expected_touchdown(Leg::FrontRight, 0.75).unwrap();
    assert!((td - 0.9).abs() < 1e-12, "{td}");
    assert_eq!(t.steps_per_period(1e-3), Some(800));
    assert_eq!(t.steps_per_period(0.3e-3), None);
}

#[test]
fn tread_trot_is_the_small_triangle_rotated_to_the_slope() {
    let g = gaits();
    let t = &g.tread;
    assert_eq!(t.kind(), TrotKind::Tread);
    assert!((t.period_s() - 0.6).abs() < 1e-15);
    let path = t.path();
    // Bottom edge along the slope, front up.
    let edge = path.front_corner() - path.back_corner();
    assert!((edge.y.atan2(edge.x) - 30f64.to_radians()).abs() < 1e-12);
    // The sides keep their lengths: a rotation about the bottom middle.
    let (sb, cb) = 5f64.to_radians().sin_cos();
    let middle = Vec2::new(0.0, -0.18 * cb);
    assert!(close(path.bottom_middle(), middle, 1e-15));
    let apex_height = 0.18 * cb - 0.13;
    assert!(((path.apex() - middle).norm() - apex_height).abs() < 1e-12);
    assert!(((path.front_corner() - middle).norm() - 0.18 * sb).abs() < 1e-12);
    // Timing: 200 ms per half bottom, 100 ms per side.
    let ph = |ms: f64| ms / 600.0;
    assert!(close(t.toe_at_phase(ph(200.0)), path.back_corner(), 1e-12));
    assert!(close(t.toe_at_phase(ph(300.0)), path.apex(), 1e-12));
    assert!(close(t.toe_at_phase(ph(400.0)), path.front_corner(), 1e-12));
    // Pairs 300 ms apart.
    assert!(close(t.target_toe(Leg::FrontRight, 0.1), t.target_toe(Leg::FrontLeft, 0.4), 1e-12));
}

#[test]
fn unreachable_gait_is_refused() {
    let mut c = config();
    c.trot.d = 0.35;
    c.trot.a = 0.2;
    let e = Gaits::new(&c, &LegParams::TABLE_I).unwrap_err();
    assert!(matches!(e, GaitError::OutOfReach { gait: "trot", .. }), "{e}");
    assert!(e.to_string().contains("outside the leg's workspace"), "{e}");
}

fn parse(text: &str) -> Result<GaitConfig, ConfigError> {
    proprio_config::parse(Path::new("gait.toml"), text)
}

#[test]
fn config_errors_name_the_key() {
    let gait_toml = model_md();
    let unknown = gait_toml.replace("[pd]", "[pd]\nki = 0.1");
    let e = parse(&unknown).unwrap_err().to_string();
    assert!(e.contains("ki"), "{e}");

    let bad_sum = gait_toml.replace("stance_front_ms = 300.0", "stance_front_ms = 310.0");
    let e = parse(&bad_sum).unwrap_err().to_string();
    assert!(e.contains("trot.stance_front_ms") && e.contains("adding up to period_ms"), "{e}");

    let window = set(&gait_toml, "stair_detection", "window_end_ms", "520.0");
    let e = parse(&window).unwrap_err().to_string();
    assert!(e.contains("stair_detection.window_end_ms"), "{e}");

    let fractional = gait_toml
        .replace("period_ms = 800.0", "period_ms = 800.5")
        .replace("stance_front_ms = 300.0", "stance_front_ms = 300.5");
    let e = parse(&fractional).unwrap_err().to_string();
    assert!(e.contains("trot.period_ms") && e.contains("whole number"), "{e}");

    let flat = gait_toml.replace("a = 0.12", "a = 0.19");
    let e = parse(&flat).unwrap_err().to_string();
    assert!(e.contains("trot.a"), "{e}");

    let missing = gait_toml.replace("slope_deg = 30.0", "");
    let e = parse(&missing).unwrap_err().to_string();
    assert!(e.contains("slope_deg"), "{e}");
}

#[test]
fn shapes_built_in_code_are_checked_too() {
    let c = config();
    let mut shape = c.trot;
    shape.swing_up_ms = 0.0;
    let gains = proprio_model::motor::PdGains { kp: 0.9, kd: 0.01 };
    let e = Trot::new(TrotKind::Ground, &shape, 0.0, gains, &LegParams::TABLE_I).unwrap_err();
    assert_eq!(e, GaitError::Shape { gait: "trot" });
}

#[test]
fn the_bound_s_stroke_follows_the_felt_rise_up_to_its_limit() {
    let mut b = config().climb.bound_rear;
    (b.push_length, b.push_rise_gain, b.push_rise_from, b.push_length_max) =
        (0.26, 2.0, 0.155, 0.28);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(b.push_length_for(None), 0.26), "nothing felt: the configured stroke");
    assert!(close(b.push_length_for(Some(0.10)), 0.26), "below push_rise_from: unchanged");
    assert!(close(b.push_length_for(Some(0.16)), 0.27));
    assert!(close(b.push_length_for(Some(0.19)), 0.28), "capped at push_length_max");
    b.push_rise_gain = 0.0;
    assert!(close(b.push_length_for(Some(0.19)), 0.26), "gain 0: off");

    let shipped = SHIPPED.to_owned();
    let short = set(&shipped, "climb.bound_rear", "push_length_max", "0.2");
    let e = parse(&short).unwrap_err().to_string();
    assert!(e.contains("climb.bound_rear.push_length_max"), "{e}");
    let gain = set(&shipped, "climb.bound_front", "push_rise_gain", "-1.0");
    let e = parse(&gain).unwrap_err().to_string();
    assert!(e.contains("climb.bound_front.push_rise_gain"), "{e}");
}
