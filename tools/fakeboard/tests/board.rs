//! The pure board in lockstep: physics (PD hold, free fall, actuation delay), watchdog and
//! arming, sensors (quantisation, determinism), Hello and command echo.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::{arm_and_clear, command, model_of, pd_all, robot, Host};
use proprio_bus::motor_index;
use proprio_fakeboard::{Board, BoardConfig, Inbound, InitialPose, SensorConfig};
use proprio_model::motor::PdGains;
use proprio_model::{inverse_kinematics, LegKinematics, LegParams, Vec2};
use proprio_wire::{CommandFlags, Frame, Hello, Role, Status, PROTOCOL_VERSION};

const NONE: std::iter::Empty<Inbound> = std::iter::empty();

fn max_abs(xs: impl IntoIterator<Item = f64>) -> f64 {
    xs.into_iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn pd_commands_hold_a_pose() {
    let robot = robot();
    let mut board = Board::new(&robot, &BoardConfig::default()).unwrap();
    let p = robot.leg_params();
    // A pose away from the start pose (toe (0, −0.2)), so the legs have to move to it.
    let targets = [
        Vec2::new(0.04, -0.22),
        Vec2::new(-0.03, -0.18),
        Vec2::new(0.0, -0.25),
        Vec2::new(0.05, -0.15),
    ]
    .map(|toe| inverse_kinematics(&p, toe).unwrap());
    let gains = PdGains { kp: 0.9, kd: 0.01 };
    let mut host = Host::default();
    let mut inbound = None;
    for k in 0..1000u32 {
        let tick = board.tick(inbound.take());
        host.feed(&tick);
        let (pos, vel) = model_of(&board, host.last_state());
        let pwm = pd_all(gains, &targets, &pos, &vel);
        let flags = if k == 0 { arm_and_clear() } else { CommandFlags::ARM };
        inbound = Some(command(&pwm, flags, k, &board));
    }
    assert!(board.status().contains(Status::ARMED));
    for (leg, target) in targets.iter().enumerate() {
        let s = board.truth_state(leg);
        let err = max_abs((s.theta - target).iter().copied());
        assert!(err < 0.05, "leg {leg}: error {err} rad after 1 s");
    }
    assert_eq!(board.counters().watchdog_trips, 0);
    assert_eq!(board.counters().commands_ok, 999);
}

#[test]
fn without_pwm_the_legs_fall_under_gravity_then_rest() {
    let robot = robot();
    let mut board = Board::new(&robot, &BoardConfig::default()).unwrap();
    let p = *board.truth_params();
    let toe_z = |b: &Board, leg| LegKinematics::new(&p, b.truth_state(leg).theta).toe.y;
    let z0 = toe_z(&board, 0);
    let mut peak_rate: f64 = 0.0;
    for _ in 0..6000 {
        board.tick(NONE);
        let s = board.truth_state(0);
        peak_rate = peak_rate.max(max_abs(s.dtheta.iter().copied()));
    }
    let z1 = toe_z(&board, 0);
    assert!(peak_rate > 0.5, "the legs fell ({peak_rate} rad/s)");
    assert!(z1 < z0 - 0.05, "toe went down: {z0} → {z1}");
    for leg in 0..4 {
        let s = board.truth_state(leg);
        let rate = max_abs(s.dtheta.iter().copied());
        assert!(rate < 2e-3, "leg {leg} still moving at {rate} rad/s");
        assert!(s.theta[0] > 0.0 && s.theta[1] < 0.0, "ψ stays positive");
    }
    // Zero PWM throughout: the watchdog latched at 50 ms and nothing was ever armed.
    assert_eq!(board.counters().watchdog_trips, 1);
    assert!(board.applied_pwm().iter().all(|&u| u == 0.0));
}

/// Ticks until the first one after which leg 0 has moved, for a PWM step at tick `step_at`.
fn ticks_until_motion(delay_ms: f64, step_at: u32) -> u32 {
    let mut robot = robot();
    // Without gravity the legs rest wherever they are, so any motion is the step's.
    robot.world.g = 0.0;
    let config = BoardConfig {
        truth: proprio_fakeboard::TruthScale {
            delay_ms: Some(delay_ms),
            ..proprio_fakeboard::TruthScale::NOMINAL
        },
        sensors: SensorConfig::IDEAL,
        ..BoardConfig::default()
    };
    let mut board = Board::new(&robot, &config).unwrap();
    let start = board.truth_state(0);
    for k in 0..step_at + 40 {
        let pwm = if k >= step_at { [0.5; 8] } else { [0.0; 8] };
        board.tick([command(&pwm, arm_and_clear(), k, &board)]);
        if board.truth_state(0) != start {
            assert!(k >= step_at, "moved before the step");
            return k - step_at;
        }
    }
    panic!("no motion after the step");
}

#[test]
fn a_pwm_step_moves_the_legs_no_earlier_than_the_truth_delay() {
    // The tick that applies the command integrates [t, t + 1 ms); with delay d the PWM acts
    // from t + d, i.e. inside the tick that ends after it.
    assert_eq!(ticks_until_motion(0.0, 5), 0);
    assert_eq!(ticks_until_motion(3.0, 5), 3);
    assert_eq!(ticks_until_motion(7.5, 5), 7);
    assert_eq!(ticks_until_motion(12.0, 20), 12);
}

#[test]
fn the_default_truth_delay_is_robot_toml_s() {
    let robot = robot();
    let board = Board::new(&robot, &BoardConfig::default()).unwrap();
    assert_eq!(board.truth_delay_ms(), robot.actuation.delay_ms);
    let too_long = BoardConfig {
        truth: proprio_fakeboard::TruthScale {
            delay_ms: Some(5.0),
            ..proprio_fakeboard::TruthScale::NOMINAL
        },
        substeps: 200,
        ..BoardConfig::default()
    };
    let err = Board::new(&robot, &too_long).unwrap_err().to_string();
    assert!(err.starts_with("truth.delay_ms = 5"), "{err}");
}

#[test]
fn watchdog_latches_without_commands_and_clears_only_with_clear_timeout_and_arm() {
    let robot = robot();
    let mut board = Board::new(&robot, &BoardConfig::default()).unwrap();
    // Power-up: 50 ms without a command latch the timeout at board time 50 ms.
    for k in 0..50 {
        let t = board.tick(NONE);
        assert!(!t.events.watchdog_tripped, "tick {k}");
    }
    let t = board.tick(NONE);
    assert!(t.events.watchdog_tripped);
    assert_eq!(t.board_time_us, 50_000);
    assert!(board.status().contains(Status::WATCHDOG_TIMEOUT));

    // Ordinary armed commands keep it latched, PWM zero, not armed.
    for k in 0..100 {
        board.tick([command(&[0.5; 8], CommandFlags::ARM, k, &board)]);
        assert!(board.status().contains(Status::WATCHDOG_TIMEOUT));
        assert!(!board.status().contains(Status::ARMED));
        assert!(board.applied_pwm().iter().all(|&u| u == 0.0));
    }
    // CLEAR_TIMEOUT without ARM does not clear it either.
    board.tick([command(&[0.5; 8], CommandFlags::CLEAR_TIMEOUT, 100, &board)]);
    assert!(board.status().contains(Status::WATCHDOG_TIMEOUT));

    let t = board.tick([command(&[0.5; 8], arm_and_clear(), 101, &board)]);
    assert!(t.events.watchdog_cleared && t.events.armed);
    assert_eq!(board.status(), Status::ARMED);
    // 0.5 after the wire's 1/32767 steps.
    let half = f64::from(proprio_wire::fixed::duty_to_pwm(0.5)) / 32767.0;
    assert_eq!(board.applied_pwm(), [half; 8]);

    // The held command keeps acting until the timeout, then PWM goes to zero again.
    for k in 1..50 {
        let t = board.tick(NONE);
        assert!(!t.events.watchdog_tripped, "quiet tick {k}");
        assert_eq!(board.applied_pwm(), [half; 8]);
    }
    let t = board.tick(NONE);
    assert!(t.events.watchdog_tripped);
    assert!(board.applied_pwm().iter().all(|&u| u == 0.0));
    assert_eq!(board.counters().watchdog_trips, 2);
    assert_eq!(board.counters().watchdog_clears, 1);
    // The power-up trip came before any host armed the drivers; only the second is a host's.
    assert_eq!(board.counters().watchdog_trips_armed, 1);
}

#[test]
fn state_frames_carry_status_and_echo_the_last_command_seq() {
    let robot = robot();
    let mut board = Board::new(&robot, &BoardConfig::default()).unwrap();
    let mut host = Host::default();
    let t = board.tick([command(&[0.0; 8], arm_and_clear(), 77, &board)]);
    host.feed(&t);
    let s = host.last_state();
    assert_eq!(s.last_command_seq, 77);
    assert!(s.status.contains(Status::ARMED));
    // Two commands before a tick: the last one is applied.
    let t = board.tick([
        command(&[0.1; 8], CommandFlags::ARM, 78, &board),
        command(&[0.2; 8], CommandFlags::NONE, 79, &board),
    ]);
    host.feed(&t);
    let s = host.last_state();
    assert_eq!(s.last_command_seq, 79);
    assert_eq!(s.status, Status::NONE);
    assert!((s.supply_v() - robot.supply.nominal_voltage).abs() < 1e-9);
    assert_eq!(s.imu_accel_m_s2(), [0.0, 0.0, robot.world.g]);
    assert_eq!(s.imu_orientation_rad(), [0.0; 3]);
    assert_eq!(board.counters().commands_ok, 3);
}

#[test]
fn raw_pwm_is_mapped_to_the_model_and_clamped() {
    let robot = robot();
    let mut board = Board::new(&robot, &BoardConfig::default()).unwrap();
    // Channels 2 and 3 are leg 1 with direction −1 in robot.toml.
    let raw = [0.25, -0.5, 0.75, 1.0, 0.0, 0.0, 0.0, 0.0];
    let cmd = proprio_wire::Command::from_duty(&raw, arm_and_clear());
    board.tick([Inbound::Frame { frame: Frame::Command(cmd), seq: 1 }]);
    let got = board.applied_pwm();
    let expected = board.hardware_map().pwm_to_model(&cmd.duty());
    assert_eq!(got, expected);
    assert!(got[2] < 0.0 && got[3] <= -0.999);
}

#[test]
fn encoder_positions_are_whole_counts_in_the_raw_frame() {
    let mut robot = robot();
    // Offsets make the raw frame differ from the model frame.
    for (i, m) in robot.motor_map.iter_mut().enumerate() {
        m.offset = 0.1 + 0.37 * i as f64;
    }
    for bits in [10u32, 14] {
        let config = BoardConfig {
            sensors: SensorConfig {
                encoder_bits: bits,
                encoder_noise_rad: 1e-3,
                velocity_noise_rad_s: 0.1,
            },
            ..BoardConfig::default()
        };
        let q = config.sensors.quantum_rad();
        let mut board = Board::new(&robot, &config).unwrap();
        let mut host = Host::default();
        let mut distinct = std::collections::BTreeSet::new();
        for _ in 0..300 {
            let t = board.tick(NONE);
            host.feed(&t);
        }
        for (_, s) in &host.states {
            for &p in &s.position_urad {
                let rad = f64::from(p) * 1e-6;
                let counts = rad / q;
                // The wire rounds to 1 µrad.
                assert!(
                    (counts - counts.round()).abs() * q <= 0.5e-6 + 1e-12,
                    "{bits} bits: {rad} rad is not a whole count"
                );
                distinct.insert(p);
            }
        }
        assert!(distinct.len() > 16, "positions vary");
    }
}

#[test]
fn ideal_sensors_report_the_truth_through_the_mapping() {
    let robot = robot();
    let config = BoardConfig { sensors: SensorConfig::IDEAL, ..BoardConfig::default() };
    let mut board = Board::new(&robot, &config).unwrap();
    let mut host = Host::default();
    for _ in 0..200 {
        let before: Vec<_> = (0..4).map(|l| board.truth_state(l)).collect();
        let t = board.tick(NONE);
        host.feed(&t);
        let (pos, vel) = model_of(&board, host.last_state());
        for (leg, s) in before.iter().enumerate() {
            for j in 0..2 {
                assert!((pos[motor_index(leg, j)] - s.theta[j]).abs() <= 0.5e-6 + 1e-12);
                assert!((vel[motor_index(leg, j)] - s.dtheta[j]).abs() <= 0.5e-6 + 1e-12);
            }
        }
    }
}

fn run_bytes(seed: u64, ticks: u32) -> Vec<u8> {
    let robot = robot();
    let config = BoardConfig {
        seed,
        faults: proprio_fakeboard::FaultConfig {
            corrupt_rate: 1e-3,
            drop_rate: 0.05,
            duplicate_rate: 0.05,
            garbage_rate: 0.05,
            stall: None,
        },
        ..BoardConfig::default()
    };
    let mut board = Board::new(&robot, &config).unwrap();
    let mut bytes = Vec::new();
    for k in 0..ticks {
        let t = board.tick([command(&[0.05; 8], arm_and_clear(), k, &board)]);
        bytes.extend_from_slice(t.bytes);
    }
    bytes
}

#[test]
fn the_same_seed_gives_identical_bytes_and_another_seed_different_ones() {
    let a = run_bytes(42, 500);
    assert_eq!(a, run_bytes(42, 500));
    assert_ne!(a, run_bytes(43, 500));
}

#[test]
fn another_seed_changes_the_sensor_noise() {
    let robot = robot();
    let frames = |seed| {
        let config = BoardConfig { seed, ..BoardConfig::default() };
        let mut board = Board::new(&robot, &config).unwrap();
        let mut host = Host::default();
        for _ in 0..50 {
            let t = board.tick(NONE);
            host.feed(&t);
        }
        host.states
    };
    let a = frames(1);
    assert_eq!(a, frames(1));
    let b = frames(2);
    let differing =
        a.iter().zip(&b).filter(|((_, x), (_, y))| x.velocity_urad_s != y.velocity_urad_s).count();
    assert!(differing > 40, "{differing} of 50 frames differ");
}

#[test]
fn hellos_at_start_and_in_reply_with_the_configured_version() {
    let robot = robot();
    let config = BoardConfig {
        protocol_version: PROTOCOL_VERSION + 6,
        board_id: 1234,
        ..BoardConfig::default()
    };
    let mut board = Board::new(&robot, &config).unwrap();
    let mut host = Host::default();
    let t = board.tick(NONE);
    host.feed(&t);
    assert_eq!(host.hellos.len(), 1);
    let (seq, hello) = host.hellos[0];
    assert_eq!(seq, 0, "the Hello goes first");
    assert_eq!(hello.role, Role::Board);
    assert_eq!(hello.board_id, 1234);
    assert_eq!(hello.version, PROTOCOL_VERSION + 6);
    for _ in 0..10 {
        let t = board.tick(NONE);
        host.feed(&t);
    }
    assert_eq!(host.hellos.len(), 1, "no Hello without a host Hello");
    let host_hello = |version| Inbound::Frame {
        frame: Frame::Hello(Hello { version, ..Hello::new(Role::Host, 0) }),
        seq: 0,
    };
    let t = board.tick([host_hello(PROTOCOL_VERSION), host_hello(PROTOCOL_VERSION + 1)]);
    assert_eq!(t.events.hellos_received, 2);
    assert!(t.events.hello_mismatch.is_some());
    host.feed(&t);
    assert_eq!(host.hellos.len(), 3, "one reply per host Hello");
    let c = board.counters();
    assert_eq!((c.hellos_received, c.hello_mismatches, c.hello_frames), (2, 1, 3));
    // Sequence numbers run over all frames without gaps.
    let mut seqs: Vec<u32> = host.states.iter().map(|(s, _)| *s).collect();
    seqs.extend(host.hellos.iter().map(|(s, _)| *s));
    seqs.sort_unstable();
    assert!(seqs.iter().enumerate().all(|(i, &s)| s == i as u32));
}

#[test]
fn supply_sags_linearly_and_is_reported() {
    let robot = robot();
    let config = BoardConfig { supply_v: Some(16.8), sag_v_per_s: 2.0, ..BoardConfig::default() };
    let mut board = Board::new(&robot, &config).unwrap();
    let mut host = Host::default();
    for _ in 0..=500 {
        let t = board.tick(NONE);
        host.feed(&t);
    }
    assert!((host.last_state().supply_v() - 15.8).abs() < 1e-3);
}

#[test]
fn truth_scaling_and_bad_poses_are_checked() {
    let robot = robot();
    let config = BoardConfig {
        truth: proprio_fakeboard::parse_truth("I1=1.2,Kt=0.9").unwrap(),
        ..BoardConfig::default()
    };
    let board = Board::new(&robot, &config).unwrap();
    let nominal: LegParams = robot.leg_params();
    assert!((board.truth_params().i1 - 1.2 * nominal.i1).abs() < 1e-15);
    assert!((board.truth_params().kt - 0.9 * nominal.kt).abs() < 1e-15);
    let unreachable = BoardConfig {
        initial_pose: InitialPose::Toe([Vec2::new(0.0, -0.5); 4]),
        ..BoardConfig::default()
    };
    let err = Board::new(&robot, &unreachable).unwrap_err().to_string();
    assert!(err.starts_with("initial_pose.toe[0]"), "{err}");
}

#[test]
fn the_report_reads_back_as_written_and_refuses_a_renamed_key() {
    let robot = robot();
    let scenario = proprio_sim::Scenario::parse(
        std::path::Path::new("fall.toml"),
        "[robot]\nstart_z = 0.4\nstart_pitch = 1.0\n",
    )
    .unwrap();
    let mut board = Board::new(&robot, &BoardConfig::for_scenario(&scenario)).unwrap();
    for _ in 0..200 {
        board.tick(NONE);
    }
    let report = board.report(proprio_fakeboard::LinkCounters::default());
    let world = report.world.as_ref().expect("a scenario has a world");
    assert!(world.fell.is_some() && !world.events.is_empty(), "{world:?}");
    let text = serde_json::to_string_pretty(&report).unwrap();
    let back: proprio_fakeboard::Report = serde_json::from_str(&text).unwrap();
    assert_eq!(back, report);
    let renamed = text.replace("\"stairs_climbed\"", "\"stairs_up\"");
    let err = serde_json::from_str::<proprio_fakeboard::Report>(&renamed).unwrap_err();
    assert!(err.to_string().contains("stairs_up"), "{err}");
}
