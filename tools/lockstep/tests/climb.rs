//! The behavior and the observer together on the simulated world, in lockstep (issue 6): what
//! the climbing behavior does today, checked against the world's truth.

use proprio_behavior::Task;
use proprio_bus::{DetectionKind, Mode};
use proprio_config::RobotConfig;
use proprio_gateway::Limits;
use proprio_lockstep::{Harness, Runtime};
use proprio_sim::{ContactKind, Event, Scenario};
use std::path::PathBuf;

fn config(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config").join(name)
}

fn robot() -> RobotConfig {
    proprio_config::load(config("robot.toml")).unwrap()
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(config(&format!("scenarios/{name}.toml"))).unwrap()
}

fn harness(scenario: &Scenario) -> Harness<Runtime> {
    let robot = robot();
    let runtime = Runtime::new(
        &robot,
        &proprio_config::load(config("observer.toml")).unwrap(),
        &proprio_config::load(config("gait.toml")).unwrap(),
        Task::Climb,
    )
    .unwrap();
    let limits = Limits {
        command_timeout_ns: 5_000_000,
        max_pwm: 1.0,
        i_max: robot.motor.i_max,
        r: robot.motor.r,
    };
    Harness::new(&robot, scenario, None, limits, runtime).unwrap()
}

#[test]
fn thirty_seconds_of_flat_trot_see_no_stair_and_do_not_fall() {
    let mut h = harness(&scenario("flat"));
    let mut modes = Vec::new();
    for _ in 0..30_000 {
        h.step();
        let m = h.controller().behavior().mode();
        if modes.last() != Some(&m) {
            modes.push(m);
        }
    }
    assert_eq!(modes, [Mode::Stand, Mode::Trot]);
    let stairs = h
        .controller()
        .detections()
        .iter()
        .filter(|d| d.kind == DetectionKind::Stair.code())
        .count();
    assert_eq!(stairs, 0, "a stair detected on the flat floor");
    assert!(h.world().fell().is_none(), "fell: {:?}", h.world().fell());
    let x = h.world().output().body.x;
    assert!(x > 2.0, "the trot should walk on: {x} m in 29.5 s");
}

/// Runs `scenario` until the front pair stands on tread 1 or `seconds` pass; returns the time
/// both front toes first pressed tread 1.
fn front_pair_onto_first_tread(
    scenario: &Scenario,
    seconds: u64,
) -> (Harness<Runtime>, Option<f64>) {
    let mut h = harness(scenario);
    for _ in 0..seconds * 1000 {
        let s = h.step();
        let toes = s.truth.toes;
        if toes[0].kind == ContactKind::Tread(1) && toes[1].kind == ContactKind::Tread(1) {
            let t = s.truth.time_s;
            return (h, Some(t));
        }
    }
    (h, None)
}

#[test]
fn first_stair_is_detected_in_the_riser_contact_cycle_and_the_front_pair_bounds_onto_it() {
    let stairs = scenario("stairs");
    let (h, on_tread) = front_pair_onto_first_tread(&stairs, 12);
    let truth_contact = h
        .world()
        .events()
        .iter()
        .find(|e| {
            matches!(e.event, Event::ToeFirstContact { leg: 0 | 1, kind: ContactKind::Riser(1) })
        })
        .map(|e| e.time_s)
        .expect("a front toe meets the first riser");
    let first_stair = h
        .controller()
        .detections()
        .iter()
        .find(|d| d.kind == DetectionKind::Stair.code())
        .expect("the stair is detected");
    assert!(first_stair.leg < 2, "a front leg meets the riser first: {first_stair:?}");
    let period = 0.8;
    let latency = first_stair.t_s - truth_contact;
    assert!(
        (0.0..period).contains(&latency),
        "detected {latency} s after the first riser contact, not within its leg cycle"
    );
    let changes = h.controller().changes();
    let bound = changes.iter().find(|c| c.to == Mode::BoundFront).expect("a front bound");
    assert_eq!((bound.from, bound.reason), (Mode::Trot, "stair contact"));
    assert!(bound.t_s >= first_stair.t_s - 0.01);
    assert!(on_tread.is_some(), "both front toes should stand on tread 1 after the bound");
    assert!(h.world().fell().is_none());
}

#[test]
fn a_sagging_supply_still_bounds_the_front_pair_onto_the_tread() {
    let mut stairs = scenario("stairs");
    // 16.8 V falling towards 14.0 V: 14.5 V or so by the first bound.
    stairs.power.voltage = Some(16.8);
    stairs.power.sag_v_per_s = 0.4;
    let (h, on_tread) = front_pair_onto_first_tread(&stairs, 12);
    assert!(h.world().output().supply_v < 15.0);
    assert!(on_tread.is_some(), "the bound fell short on a sagging supply");
    assert!(h.world().fell().is_none());
}
