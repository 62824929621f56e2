//! `World::tick` allocates nothing: counted by a global allocator on the test's own thread,
//! through contacts with the floor, a riser, an obstacle and the truth events they raise.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_model::Vec2;
use proprio_sim::{ObstacleSpec, Side, StairsSpec, World};

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

use proprio_testkit::allocations;

#[test]
fn ticking_allocates_nothing() {
    let robot = robot();
    let mut scenario = proprio_sim::Scenario::default();
    scenario.world.stairs = Some(StairsSpec { start_x: 0.30, rise: 0.15, run: 0.26, count: 3 });
    scenario.world.obstacles.push(ObstacleSpec {
        x: -0.15,
        height: 0.03,
        length: 0.05,
        side: Side::Right,
    });
    let mut world = World::new(&scenario, &robot).unwrap();
    let params = *world.params();
    let mut hold = Hold::all(&params, Vec2::new(0.0, -0.2));
    hold.set(&params, 0, Vec2::new(0.14, -0.12));
    hold.set(&params, 3, Vec2::new(0.12, -0.19));

    let before = allocations();
    let mut events = 0;
    run(&mut world, &hold, 2000, |out| events += out.events.as_slice().len());
    assert_eq!(allocations() - before, 0, "World::tick allocated");
    assert!(events >= 2, "the run should have raised truth events, got {events}");
}
