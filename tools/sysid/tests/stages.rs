//! The linear stage, the cost and the data pairing on data whose truth is known exactly: one
//! leg simulated with the model itself (RK4, 0.1 ms) under PD tracking the ramp, the command
//! reaching the delay line two ticks after its state (the runtime's link lag), noise-free.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

use proprio_bus::{Command, State};
use proprio_gait::{GaitConfig, Leg, SpeedRamp, Trot};
use proprio_model::motor::pd;
use proprio_model::{step, DelayLine, Drive, Integrator, LegParams, LegState, ModelKind, Vec2};
use proprio_sysid::cost::{Cost, CostOptions};
use proprio_sysid::data::{LegSeries, Segment};
use proprio_sysid::{fit_linear, DataOptions, Dataset, GatewayClamp, Values};
use proprio_wire::Status;

const LAG: usize = 2;

fn truth() -> LegParams {
    let n = LegParams::TABLE_I;
    LegParams {
        i1: n.i1 * 1.15,
        i2: n.i2 * 1.2,
        kt: n.kt * 0.95,
        r: n.r * 1.05,
        jr: n.jr * 0.8,
        ..n
    }
}

/// The ground trot of the repository's gait.toml, ramping 1 → 2.5 strides/s over 6 s.
fn ramp() -> SpeedRamp {
    let file = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/gait.toml");
    let gait: GaitConfig = proprio_config::load(file).unwrap();
    let trot = Trot::ground(&gait, &LegParams::TABLE_I).unwrap();
    SpeedRamp::new(&trot, 1.0, 2.5, 6.0).unwrap()
}

/// `ticks` ms of four legs (each its own diagonal phase) with truth `p` and board delay
/// `delay_ms`, noise-free, at 16 V.
fn simulate(p: &LegParams, delay_ms: f64, ticks: usize) -> Dataset {
    let r = ramp();
    let nominal = LegParams::TABLE_I;
    let mut seg = Segment { first_seq: 1, ..Segment::default() };
    for (l, leg) in Leg::ALL.into_iter().enumerate() {
        let start = r.target_theta(&nominal, leg, 0.0).unwrap();
        let mut s = LegState::new(start, Vec2::zeros());
        let mut line = DelayLine::<64>::new(delay_ms * 1e-3, 1e-3).unwrap();
        let mut cmds: Vec<Vec2> = Vec::new();
        let mut series = LegSeries::default();
        for j in 0..ticks {
            series.theta.push(s.theta);
            series.dtheta.push(s.dtheta);
            let t = j as f64 * 1e-3;
            let target = r.target_theta(&nominal, leg, t).unwrap();
            cmds.push(pd(r.gains(), target, s.theta, s.dtheta));
            let u_in = if j >= LAG { cmds[j - LAG] } else { Vec2::zeros() };
            series.pwm_in.push(Some(u_in));
            let acting = line.push(u_in);
            for _ in 0..10 {
                s = step(p, ModelKind::Full, Integrator::Rk4, &s, &Drive::pwm(acting, 16.0), 1e-4);
            }
        }
        seg.legs[l] = series;
    }
    seg.voltage = vec![16.0; ticks];
    seg.pitch = vec![0.0; ticks];
    Dataset { segments: vec![seg], missing_states: 0, missing_commands: 0 }
}

#[test]
fn linear_stage_recovers_the_linear_combinations_from_exact_data() {
    let p = truth();
    let data = simulate(&p, 4.0, 6000);
    let e = fit_linear(&data, &LegParams::TABLE_I, 0.0, 10.0, 0.5, 500).unwrap();
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert_eq!(e.delay_ms, 4.0, "{e:?}");
    assert!(rel(e.i1_plus_jr, p.i1 + p.jr) < 0.01, "{e:?}");
    assert!(rel(e.i2, p.i2) < 0.01, "{e:?}");
    assert!(rel(e.kt_over_r, p.kt / p.r) < 0.01, "{e:?}");
    assert!(rel(e.kt2_over_r, p.kt * p.kt / p.r) < 0.01, "{e:?}");
    assert!(rel(e.kt, p.kt) < 0.01 && rel(e.r, p.r) < 0.01, "{e:?}");
    assert!(e.rows > 10_000);
}

#[test]
fn cost_vanishes_at_the_truth_and_grows_away_from_it() {
    let p = truth();
    let data = simulate(&p, 4.0, 3000);
    let opts = CostOptions {
        horizon: 20,
        max_windows: 400,
        skip: 200,
        substeps: 10,
        threads: 2,
        max_delay_ms: 10.0,
    };
    let cost = Cost::new(&data, LegParams::TABLE_I, &opts).unwrap();
    let at_truth = Values::of(&p, 4.0);
    let c0 = cost.eval(&at_truth);
    // The same integrator and step as the simulation: only rounding is left.
    assert!(c0 < 1e-9, "{c0}");
    for (what, v) in [
        ("I2", Values { i2: p.i2 * 1.03, ..at_truth }),
        ("Kt", Values { kt: p.kt * 1.03, ..at_truth }),
        ("R", Values { r: p.r * 1.03, ..at_truth }),
        ("I1", Values { i1: p.i1 * 1.03, ..at_truth }),
        ("delay", Values { delay_ms: 4.5, ..at_truth }),
    ] {
        let c = cost.eval(&v);
        assert!(c > 100.0 * c0.max(1e-12) && c > 1e-6, "{what}: {c} vs {c0}");
    }
    // Parameters the model cannot use are refused, not simulated.
    assert_eq!(cost.eval(&Values { i2: -1.0, ..at_truth }), f64::INFINITY);
    assert_eq!(cost.eval(&Values { delay_ms: 11.0, ..at_truth }), f64::INFINITY);
}

fn state(seq: u64, status: u32, theta0: f64, v: f64) -> State {
    let mut s = State {
        seq,
        board_time_us: seq * 1000,
        supply_v: v,
        board_status: status,
        ..State::default()
    };
    s.theta[0] = theta0;
    s
}

fn command(state_seq: u64, pwm0: f64) -> Command {
    let mut pwm = [0.0; 8];
    pwm[0] = pwm0;
    pwm[7] = -pwm0;
    Command { seq: state_seq, pwm, arm: 1, rearm: 0, state_seq, computed_ns: 0 }
}

#[test]
fn bus_data_pair_commands_by_state_seq_with_the_link_lag() {
    let armed = Status::ARMED.0;
    // States 10..=20 then a gap (21, 22 missing) and 23..=27; commands for every state but 14.
    let mut states: Vec<State> =
        (10..=20).chain(23..=27).map(|k| state(k, armed, k as f64, 16.0)).collect();
    states[0].board_status = 0; // not armed yet: the board applied nothing
    let commands: Vec<Command> =
        (10..=27).filter(|&k| k != 14).map(|k| command(k, 0.01 * k as f64)).collect();
    let clamp = GatewayClamp { max_pwm: 1.0, i_max: 60.0, r: 0.18 };
    let d = Dataset::from_bus(&states, &commands, &DataOptions { link_lag_ticks: LAG, clamp });
    assert_eq!(d.segments.len(), 2);
    assert_eq!(d.missing_states, 2);
    let (a, b) = (&d.segments[0], &d.segments[1]);
    assert_eq!((a.first_seq, a.len(), b.first_seq, b.len()), (10, 11, 23, 5));
    let u = |seg: &Segment, j: usize| seg.legs[0].pwm_in[j].map(|v| v[0]);
    assert_eq!(u(a, 0), Some(0.0), "unarmed board");
    assert_eq!(u(a, 1), None, "state 11 needs the command of state 9: not recorded");
    // State 12 took in the command computed from state 10 (quantised to 1/32767).
    assert!((u(a, 2).unwrap() - 0.10).abs() < 1e-4);
    assert!((u(a, 5).unwrap() - 0.13).abs() < 1e-4);
    assert_eq!(u(a, 6), None, "state 16 needs the missing command of state 14");
    assert!((u(b, 0).unwrap() - 0.21).abs() < 1e-4, "state 23 ← command of state 21");
    // Leg 3's second motor had the opposite sign.
    assert!((b.legs[3].pwm_in[0].unwrap()[1] + 0.21).abs() < 1e-4);
    assert_eq!(a.legs[0].theta[3], Vec2::new(13.0, 0.0));
}

#[test]
fn bus_data_replay_the_gateways_current_limit() {
    let armed = Status::ARMED.0;
    let states: Vec<State> = (1..=5).map(|k| state(k, armed, 0.0, 16.0)).collect();
    let commands: Vec<Command> = (1..=5).map(|k| command(k, 0.9)).collect();
    let clamp = GatewayClamp { max_pwm: 1.0, i_max: 60.0, r: 0.18 };
    let d = Dataset::from_bus(&states, &commands, &DataOptions { link_lag_ticks: LAG, clamp });
    // I_max·R/V = 60·0.18/16 = 0.675.
    let u = d.segments[0].legs[0].pwm_in[3].unwrap()[0];
    assert!((u - 0.675).abs() < 1e-4, "{u}");
}
