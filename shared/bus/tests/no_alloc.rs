//! The per-message path allocates nothing once the ports exist (docs/design.md §Real-time rules:
//! real-time paths allocate nothing after start-up) — except for one thing the bus cannot avoid:
//! iceoryx2 0.10's `Publisher::loan_uninit` puts the loan's bookkeeping in an `Rc`, one small heap
//! block per sent sample. Receiving and waiting allocate nothing.
//!
//! Counted with a global allocator that tallies the allocations of the current thread only, so
//! parallel tests do not interfere.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use std::cell::Cell;
use std::time::Duration;

use common::unique_prefix;
use proprio_bus::{Bus, Command, State, Topic, Wake};

#[global_allocator]
static GLOBAL: proprio_testkit::CountingAllocator = proprio_testkit::CountingAllocator;

use proprio_testkit::allocations;

/// Runs `f`, adding the allocations it made to `counter`.
fn counted<R>(counter: &Cell<u64>, f: impl FnOnce() -> R) -> R {
    let before = allocations();
    let r = f();
    counter.set(counter.get() + allocations() - before);
    r
}

fn control_cycle_allocates_nothing(wake: Wake) {
    let prefix = unique_prefix("no-alloc");
    let gateway = Bus::named(&prefix, "gateway", wake).unwrap();
    let behavior = Bus::named(&prefix, "behavior", wake).unwrap();
    let state_pub = gateway.publisher::<State>(Topic::State).unwrap();
    let command_sub = gateway.subscriber::<Command>(Topic::Command).unwrap();
    let state_sub = behavior.subscriber::<State>(Topic::State).unwrap();
    let command_pub = behavior.publisher::<Command>(Topic::Command).unwrap();

    // Allocations inside `send`, counted apart from everything else.
    let in_send = Cell::new(0);
    let cycle = |seq: u64| {
        let state = State { seq, received_ns: common::now_ns(), ..State::default() };
        counted(&in_send, || state_pub.send(state)).unwrap();
        let state = state_sub.wait(Duration::from_secs(5)).unwrap().unwrap();
        let command = Command {
            seq,
            state_seq: state.seq,
            computed_ns: common::now_ns(),
            ..Command::default()
        };
        counted(&in_send, || command_pub.send(command)).unwrap();
        let command = command_sub.latest().unwrap().unwrap();
        assert_eq!(command.state_seq, seq);
        // A wait that times out is part of the loop too.
        assert!(state_sub.wait(Duration::from_micros(100)).unwrap().is_none());
    };

    // Connections between ports are set up lazily on first use.
    for seq in 0..10 {
        cycle(seq);
    }
    in_send.set(0);
    let before = allocations();
    const CYCLES: u64 = 1_000;
    for seq in 10..10 + CYCLES {
        cycle(seq);
    }
    let total = allocations() - before;
    let in_send = in_send.get();
    assert_eq!(total - in_send, 0, "{wake:?}: allocations outside send");
    // iceoryx2 0.10: at most its one `Rc` per loan; more would be the bus's doing.
    let sends = 2 * CYCLES;
    assert!(in_send <= sends, "{wake:?}: {in_send} allocations in {sends} sends");
}

#[test]
fn event_control_cycle_allocates_nothing() {
    control_cycle_allocates_nothing(Wake::Event);
}

#[test]
fn spin_control_cycle_allocates_nothing() {
    control_cycle_allocates_nothing(Wake::Spin);
}
