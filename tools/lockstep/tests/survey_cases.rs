//! Cases of the default survey that fell for a reason since mended, each kept as the scenario
//! `proprio survey` wrote for it (`tests/scenarios/`), climbed in lockstep with the shipped
//! configuration: every one must now reach the top and stand (docs/climb.md §The top,
//! §Tread trot).

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::gait;
use proprio_behavior::ChangeReason;
use proprio_bus::Mode;
use proprio_lockstep::{Harness, Runtime};
use proprio_sim::Scenario;
use std::path::PathBuf;

/// Climbs the survey case `name` (`tests/scenarios/<name>.toml`).
fn climb(name: &str) -> Harness<Runtime> {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/scenarios/{name}.toml"));
    common::climb(&Scenario::load(path).unwrap())
}

fn assert_climbed(name: &str, h: &Harness<Runtime>) {
    assert!(h.world().fell().is_none(), "{name}: fell {:?}", h.world().fell());
    assert_eq!(h.controller().behavior().mode(), Mode::Done, "{name}");
}

#[test]
fn the_top_is_seen_from_a_level_pitch_on_the_landing() {
    let level_ms = gait().climb.level_ms;
    let max_ms = gait().climb.tread_trot_max_ms;
    for name in ["top-none-rise100-run250-s4", "top-none-rise100-run280-s3"] {
        let h = climb(name);
        assert_climbed(name, &h);
        let changes = h.controller().changes();
        // The top, at the end of the rear pair's last bound onto the landing, or from the
        // tread trot after it once the body stayed level for `level_ms`, well before the
        // tread trot's end.
        let exit = changes.iter().rposition(|c| c.to == Mode::Exit).unwrap();
        let (before, out) = (changes[exit - 1], changes[exit]);
        match out.reason {
            ChangeReason::PitchLevelAfterBound => assert_eq!(out.from, Mode::BoundRear),
            ChangeReason::NoRiserAhead => {
                assert_eq!(before.reason, ChangeReason::RearPairUp, "{name}: {changes:?}");
                let waited_ms = (out.t_s - before.t_s) * 1e3;
                assert!(waited_ms >= level_ms && waited_ms < max_ms / 2.0, "{name}: {changes:?}");
            }
            r => panic!("{name}: exit for {r:?}: {changes:?}"),
        }
    }
}

#[test]
fn a_rear_toe_stopped_behind_its_hip_at_the_felt_riser_bounds() {
    let name = "rear-riser-none-rise150-run320-s1";
    assert_climbed(name, &climb(name));
}

#[test]
fn the_rear_pair_walks_to_the_last_riser_deeper() {
    // Its last rear bound began with the body's back already on the last nosing: the front
    // pair on the landing, no front bound came to stand the rear deeper (docs/climb.md §Tread
    // trot, `climb.rear_deeper_after_ms`).
    let name = "top-rear-none-rise170-run280-s2";
    let h = climb(name);
    assert_climbed(name, &h);
    assert_eq!(h.world().stairs_climbed(), 6, "{name}");
}
