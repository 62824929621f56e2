//! `Queue`: every sample of a topic, in order, and a wait that wakes on the next one.

// Test code: a failed unwrap is a failed test (clippy.toml covers only `#[test]` and
// `#[cfg(test)]` code, not an integration test's helpers).
#![allow(clippy::unwrap_used)]

mod common;

use std::time::Duration;

use common::unique_prefix;
use proprio_bus::{Bus, State, Topic, Wake};

#[test]
fn a_queue_keeps_every_sample_in_order_and_wakes_on_them() {
    let prefix = unique_prefix("queue");
    let reader = Bus::named(&prefix, "reader", Wake::Event).unwrap();
    let queue = reader.queue::<State>(Topic::State).unwrap();
    let writer = Bus::named(&prefix, "writer", Wake::Event).unwrap();
    let publisher = writer.publisher::<State>(Topic::State).unwrap();
    for seq in 1..=5 {
        publisher.send(State { seq, ..State::default() }).unwrap();
    }
    // Samples are waiting: the wait returns at once (the timeout is never reached).
    queue.wait(Duration::from_secs(20)).unwrap();
    let mut buf = [State::default(); 8];
    let n = queue.drain_into(&mut buf).unwrap();
    assert_eq!(buf[..n].iter().map(|s| s.seq).collect::<Vec<_>>(), [1, 2, 3, 4, 5]);
    publisher.send(State { seq: 6, ..State::default() }).unwrap();
    let mut seen = Vec::new();
    assert_eq!(queue.drain(|s| seen.push(s.seq)).unwrap(), 1);
    assert_eq!(seen, [6]);
    assert_eq!(queue.drain_into(&mut buf).unwrap(), 0);
}
