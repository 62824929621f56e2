//! `Observer::step` allocates nothing (docs/design.md §Real-time rules: real-time paths allocate
//! nothing after start-up), not even while it rebuilds the offline reference for a drifted supply.
//!
//! Counted with a global allocator that tallies the allocations of the current thread only.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use proprio_gait::Trot;
use proprio_observer::Observer;

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

use proprio_testkit::allocations;

#[test]
fn step_allocates_nothing_even_while_rebuilding() {
    let mut observer = Observer::new(&robot(), &observer_config(), &gait_config()).unwrap();
    let gait = gait_config();
    let ground = TrotDriver::new(Trot::ground(&gait, &nominal()).unwrap());
    let tread = TrotDriver::new(Trot::tread(&gait, &nominal()).unwrap());
    let mut truth = Truth::new(nominal(), ground.initial(0.0));
    truth.voltage = 14.5;
    let mut during_steps = 0;
    // Ground trot, then the tread trot: both references get rebuilt for 14.5 V.
    for k in 0..6000u64 {
        let driver = if k < 3000 { &ground } else { &tread };
        let t = (k % 3000) as f64 * DT;
        let state = truth.state(k);
        let (cmd, status) = driver.command(k, t, &truth.legs, truth.voltage);
        let before = allocations();
        observer.step(&state, &cmd, &status);
        during_steps += allocations() - before;
        truth.step(&cmd, &no_force);
    }
    assert_eq!(observer.rebuilds(), 2);
    assert_eq!(during_steps, 0);
}
