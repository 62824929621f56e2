//! Resources of a crashed process are found and removed.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use std::process::Command as Process;

use common::unique_prefix;
use proprio_bus::{Bus, State, Topic, Wake};

const CRASH_ENV: &str = "PROPRIO_BUS_CRASH_PREFIX";

/// Not a test by itself: run as a child by `dead_nodes_are_cleaned_up`, it opens the bus and
/// dies without dropping anything, like a crashed gateway.
#[test]
#[ignore = "helper process for dead_nodes_are_cleaned_up"]
fn crash_helper() {
    let Ok(prefix) = std::env::var(CRASH_ENV) else {
        return;
    };
    let bus = Bus::named(&prefix, "crashing", Wake::Event).unwrap();
    let publisher = bus.publisher::<State>(Topic::State).unwrap();
    publisher.send(State::default()).unwrap();
    std::process::abort();
}

#[test]
fn dead_nodes_are_cleaned_up() {
    let prefix = unique_prefix("crash");
    let mut child = Process::new(std::env::current_exe().unwrap())
        .args(["--exact", "crash_helper", "--ignored", "--nocapture"])
        .env(CRASH_ENV, &prefix)
        .spawn()
        .unwrap();
    let pid = i32::try_from(child.id()).unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the helper must have crashed");

    // Another test's node creation may clean the dead node up concurrently (iceoryx2 does so
    // on every node creation), so check the outcome, not who did it.
    proprio_bus::cleanup_dead_nodes().unwrap();
    let dead = proprio_bus::dead_node_pids().unwrap();
    assert!(!dead.contains(&pid), "node of crashed pid {pid} still listed: {dead:?}");

    // The crashed publisher's service opens again and works.
    let bus = Bus::new(&prefix, Wake::Spin).unwrap();
    let sub = bus.subscriber::<State>(Topic::State).unwrap();
    let publisher = bus.publisher::<State>(Topic::State).unwrap();
    publisher.send(State::default()).unwrap();
    assert_eq!(sub.latest().unwrap(), Some(State::default()));
}
